// The profiler's calibration dispatch: stream one froxel volume (read a texel, a little
// ALU, write a texel), the work every fog pass does at least once per cell. Its time on a
// device, against its time on the device a budget table was written for, scales the table
// (crates/brume-profiler/budgets/ac4.toml).
[[vk::binding(0, 0)]] RWTexture3D<float4> source;
[[vk::binding(1, 0)]] RWTexture3D<float4> target;

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    uint3 size;
    target.GetDimensions(size.x, size.y, size.z);
    if (any(id >= size)) return;
    float4 v = source[id];
    target[id] = float4(v.rgb * exp(-v.a), v.a + 1.0);
}

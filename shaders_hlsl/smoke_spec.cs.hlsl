// Smoke-test kernel for specialization constants: out[i] = i * SCALE + OFFSET, with both
// set at pipeline creation.
[[vk::constant_id(0)]] const uint SCALE = 1;
[[vk::constant_id(1)]] const uint OFFSET = 0;
[[vk::binding(0, 0)]] RWStructuredBuffer<uint> output;

[numthreads(64, 1, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    if (id.x < 256)
        output[id.x] = id.x * SCALE + OFFSET;
}

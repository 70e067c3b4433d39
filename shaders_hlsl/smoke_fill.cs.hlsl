// Smoke-test kernel: out[i] = i * i + bias. Used by brume-vk's tests to prove that a
// real HLSL compute shader runs and its results read back.
struct Params { uint bias; uint count; };
[[vk::push_constant]] ConstantBuffer<Params> params;
[[vk::binding(0, 0)]] RWStructuredBuffer<uint> output;

[numthreads(64, 1, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    if (id.x < params.count)
        output[id.x] = id.x * id.x + params.bias;
}

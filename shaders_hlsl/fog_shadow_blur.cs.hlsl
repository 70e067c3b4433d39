// Separable 3-tap binomial blur of the exponential shadow map, in log space, kept inside
// each cascade's tile. Run twice: direction (1,0) then (0,1).
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_common.hlsli"

struct BlurParams { int2 direction; uint tile_width; uint pad; };
[[vk::push_constant]] ConstantBuffer<BlurParams> params;
[[vk::binding(1, 0)]] Texture2D<float> src_esm;
[[vk::binding(2, 0)]] RWTexture2D<float> dst_esm;

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    if (any(float2(id.xy) >= fog.shadow_atlas.xy)) return;
    float c = esm_exponent(esm_tile(id.x));
    int2 size = int2(fog.shadow_atlas.xy);
    int tile0 = int(id.x / params.tile_width) * int(params.tile_width);
    int2 lo = int2(tile0, 0);
    int2 hi = int2(tile0 + int(params.tile_width) - 1, size.y - 1);
    static const float w[3] = { 0.25, 0.5, 0.25 };
    float d[3];
    float m = -1e30;
    [unroll] for (int i = 0; i < 3; ++i)
    {
        int2 p = clamp(int2(id.xy) + (i - 1) * params.direction, lo, hi);
        d[i] = src_esm.Load(int3(p, 0));
        m = max(m, d[i]);
    }
    float sum = 0.0;
    [unroll] for (int j = 0; j < 3; ++j) sum += w[j] * exp(c * (d[j] - m));
    dst_esm[id.xy] = m + log(sum) / c;
}

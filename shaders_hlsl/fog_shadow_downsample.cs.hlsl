// Shadow downsample: the host's sun cascades (light depth in [0,1], one tile per cascade
// side by side) -> half-resolution exponential shadow map. Filtering happens in log space
// (log of the mean of e^(c d)), so nothing overflows whatever the exponent c; c is the
// sharpness (1/m) times the cascade's depth range.
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_common.hlsli"

[[vk::binding(1, 0)]] Texture2D<float> cascades;     // D32 atlas
[[vk::binding(2, 0)]] RWTexture2D<float> out_esm;    // R32F, half size

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    if (any(float2(id.xy) >= fog.shadow_atlas.xy)) return;
    float c = esm_exponent(esm_tile(id.x));
    int2 src = int2(id.xy) * 2;
    float d00 = cascades.Load(int3(src, 0));
    float d10 = cascades.Load(int3(src + int2(1, 0), 0));
    float d01 = cascades.Load(int3(src + int2(0, 1), 0));
    float d11 = cascades.Load(int3(src + int2(1, 1), 0));
    float m = max(max(d00, d10), max(d01, d11));
    float sum = exp(c * (d00 - m)) + exp(c * (d10 - m)) + exp(c * (d01 - m)) + exp(c * (d11 - m));
    out_esm[id.xy] = m + log(0.25 * sum) / c;
}

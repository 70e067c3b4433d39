// The sun's visibility at a fog point, from the host's cascades: either the filtered
// exponential shadow map (ESM, built by the downsample and blur passes) or a bilinear
// percentage-closer lookup of the raw cascade depths (FLAG_SUN_PCF), which keeps the
// shadow edge where the geometry puts it.
#ifndef BRUME_FOG_SUN_SHADOW
#define BRUME_FOG_SUN_SHADOW
#include "fog_common.hlsli"

[[vk::binding(2, 0)]] Texture2D<float> esm_atlas;      // filtered light depth, log space
[[vk::binding(3, 0)]] SamplerState linear_clamp;
[[vk::binding(8, 0)]] Texture2D<float> sun_cascades;   // raw D32 cascade atlas

// Bilinear weights and the four texels around atlas position pos (texel units), clamped
// to the tile [lo, hi].
void bilinear_taps(float2 pos, int2 lo, int2 hi, out int2 t[4], out float w[4])
{
    pos -= 0.5;
    int2 base = int2(floor(pos));
    float2 f = pos - float2(base);
    t[0] = clamp(base, lo, hi);
    t[1] = clamp(base + int2(1, 0), lo, hi);
    t[2] = clamp(base + int2(0, 1), lo, hi);
    t[3] = clamp(base + int2(1, 1), lo, hi);
    w[0] = (1.0 - f.x) * (1.0 - f.y);
    w[1] = f.x * (1.0 - f.y);
    w[2] = (1.0 - f.x) * f.y;
    w[3] = f.x * f.y;
}

float sun_visibility_esm(uint i, float3 s, float3 depth_row)
{
    // Bilinear filtering in the exponential domain, like the downsample and blur: the
    // four filtered depths o are combined as visibility = sum w e^(c (o - receiver)),
    // evaluated around their maximum so nothing overflows.
    float c = fog.ambient.w / length(depth_row);  // esm_exponent(i), its row given
    int tile_w = int(fog.shadow_atlas.x) / int(fog.screen.w);
    int2 lo = int2(int(i) * tile_w, 0);
    int2 hi = int2(int(i) * tile_w + tile_w - 1, int(fog.shadow_atlas.y) - 1);
    int2 t[4];
    float w[4];
    bilinear_taps(float2((float(i) + s.x) * float(tile_w), s.y * fog.shadow_atlas.y), lo, hi, t, w);
    float o[4];
    float m = -1e30;
    [unroll] for (int k = 0; k < 4; ++k) { o[k] = esm_atlas.Load(int3(t[k], 0)); m = max(m, o[k]); }
    float sum = 0.0;
    [unroll] for (int j = 0; j < 4; ++j) sum += w[j] * exp(c * (o[j] - m));
    // Capped exponent: e^(c (m - z)) may overflow while sum underflows (inf * 0 = NaN);
    // e^80 times any sum of at least e^-80 already saturates.
    return saturate(exp(min(c * (m - min(s.z, 1.0)), 80.0)) * sum);
}

// bias_row: the cascade's light-depth row (fog.cascade_rows[3 i + 2]), which sun_visibility
// picked with its cascade (read at a varying index, it was a branch per row on lavapipe).
float sun_visibility_pcf(uint i, float3 s, float3 bias_row)
{
    uint aw, ah;
    sun_cascades.GetDimensions(aw, ah);
    int tile_w = int(aw) / int(fog.screen.w);
    int2 lo = int2(int(i) * tile_w, 0);
    int2 hi = int2(int(i) * tile_w + tile_w - 1, int(ah) - 1);
    int2 t[4];
    float w[4];
    bilinear_taps(float2((float(i) + s.x) * float(tile_w), s.y * float(ah)), lo, hi, t, w);
    // 5 cm along the sun, in the cascade's [0, 1] depth units (the row is direction / range).
    float bias = 0.05 * length(bias_row);
    float v = 0.0;
    [unroll] for (int k = 0; k < 4; ++k) v += sun_cascades.Load(int3(t[k], 0)) + bias >= s.z ? w[k] : 0.0;
    return v;
}

// Visibility of the sun at p (view depth z); 1 outside every cascade. The first cascade
// that reaches z and covers p is chosen with selects, then looked up once: as a loop that
// returned from its lookup, lavapipe ran the lookup once per cascade any lane of a batch
// used (it runs a loop while any lane is in it, every lane's path masked).
float sun_visibility(float3 p, float z)
{
    if (!HAS(V_SUN_SHADOWS) || (fog.screen.z & FLAG_SUN_SHADOWS) == 0u) return 1.0;
    uint found = 4u;
    float3 s_found = 0.0;
    float3 row_found = fog.cascade_rows[2].xyz;
    float4 p1 = float4(p, 1.0);
    [unroll] for (uint i = 0; i < 4; ++i)
    {
        float3 s = float3(dot(fog.cascade_rows[3 * i], p1), dot(fog.cascade_rows[3 * i + 1], p1),
                          dot(fog.cascade_rows[3 * i + 2], p1));
        bool covers = found == 4u && i < fog.screen.w && z <= fog.cascade_far[i]
                      && all(s.xy >= 0.0) && all(s.xy <= 1.0);
        found = covers ? i : found;
        s_found = covers ? s : s_found;
        row_found = covers ? fog.cascade_rows[3 * i + 2].xyz : row_found;
    }
    // Lanes that no cascade covers look up cascade 0 and discard it.
    uint c = found == 4u ? 0u : found;
    // One filter compiled in where the plan picked it (V_SUN_PCF, V_SUN_ESM); both where
    // the pipeline is not specialised, the frame's flag choosing.
    float v;
    if (HAS(V_SUN_PCF) && HAS(V_SUN_ESM))
        v = (fog.screen.z & FLAG_SUN_PCF) != 0u ? sun_visibility_pcf(c, s_found, row_found) : sun_visibility_esm(c, s_found, row_found);
    else if (HAS(V_SUN_PCF))
        v = sun_visibility_pcf(c, s_found, row_found);
    else
        v = sun_visibility_esm(c, s_found, row_found);
    return found == 4u ? 1.0 : v;
}
#endif

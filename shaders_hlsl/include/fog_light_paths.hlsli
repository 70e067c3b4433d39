// The light paths' table (V_LIGHT_PATHS): for each light slot, the fog volumes' optical
// depth from the light out along LIGHT_PATH_DIRS^2 octahedral directions, at LIGHT_PATH_STEPS
// distances r = reach * s^2 (fine near the lamp, where most of its in-scatter is). reach is
// where the last volume ends seen from the light (or the light's range), and is in every
// entry's w. fog_light_paths.cs fills it once a frame; density + lighting reads one entry
// per light and segment where it ran every nearby volume's chord and edge-fade quadrature
// (docs/frame-plan.md, "Where lamp_volumes' cost goes").
#ifndef BRUME_FOG_LIGHT_PATHS
#define BRUME_FOG_LIGHT_PATHS
#include "fog_common.hlsli"

#define LIGHT_PATH_DIRS  48u
#define LIGHT_PATH_STEPS 64u

// The octahedral map of unit d to [0, 1]^2 (d = 0, a node on the light, maps to the
// centre instead of NaN).
float2 octahedral_uv(float3 d)
{
    float2 p = d.xy / max(abs(d.x) + abs(d.y) + abs(d.z), 1e-30);
    if (d.z < 0.0)
        p = (1.0 - abs(p.yx)) * float2(p.x >= 0.0 ? 1.0 : -1.0, p.y >= 0.0 ? 1.0 : -1.0);
    return p * 0.5 + 0.5;
}

// Its inverse: the unit direction at uv.
float3 octahedral_dir(float2 uv)
{
    float2 p = uv * 2.0 - 1.0;
    float z = 1.0 - abs(p.x) - abs(p.y);
    if (z < 0.0)
        p = (1.0 - abs(p.yx)) * float2(p.x >= 0.0 ? 1.0 : -1.0, p.y >= 0.0 ? 1.0 : -1.0);
    return normalize(float3(p, z));
}

// Entry (x, y, k) of slot i.
uint light_path_index(uint i, uint x, uint y, uint k)
{
    return ((i * LIGHT_PATH_STEPS + k) * LIGHT_PATH_DIRS + y) * LIGHT_PATH_DIRS + x;
}

#ifndef LIGHT_PATHS_WRITER
[[vk::binding(24, 0)]] Buffer<float4> light_paths;  // fog_light_paths.cs's table, as RGBA32F texels

// The fog volumes' optical depth from light slot i to the point d away from it: bilinear in
// the direction, linear in s. The map's folds are not filtered across (the texels clamp).
float3 light_path_depth(uint i, float3 d)
{
    float r = length(d);
    float reach = light_paths.Load(int(light_path_index(i, 0u, 0u, 0u))).w;
    float2 f = clamp(octahedral_uv(d / max(r, 1e-20)) * float(LIGHT_PATH_DIRS) - 0.5, 0.0, float(LIGHT_PATH_DIRS - 1u));
    float fk = sqrt(saturate(r / reach)) * float(LIGHT_PATH_STEPS - 1u);
    uint2 i0 = uint2(f);
    uint2 i1 = min(i0 + 1u, LIGHT_PATH_DIRS - 1u);
    uint k0 = min(uint(fk), LIGHT_PATH_STEPS - 1u), k1 = min(k0 + 1u, LIGHT_PATH_STEPS - 1u);
    float2 w = f - float2(i0);
    float wk = fk - float(k0);
    float3 near = lerp(lerp(light_paths.Load(int(light_path_index(i, i0.x, i0.y, k0))).rgb,
                            light_paths.Load(int(light_path_index(i, i1.x, i0.y, k0))).rgb, w.x),
                       lerp(light_paths.Load(int(light_path_index(i, i0.x, i1.y, k0))).rgb,
                            light_paths.Load(int(light_path_index(i, i1.x, i1.y, k0))).rgb, w.x), w.y);
    float3 far = lerp(lerp(light_paths.Load(int(light_path_index(i, i0.x, i0.y, k1))).rgb,
                           light_paths.Load(int(light_path_index(i, i1.x, i0.y, k1))).rgb, w.x),
                      lerp(light_paths.Load(int(light_path_index(i, i0.x, i1.y, k1))).rgb,
                           light_paths.Load(int(light_path_index(i, i1.x, i1.y, k1))).rgb, w.x), w.y);
    return lerp(near, far, wk);
}
#endif
#endif

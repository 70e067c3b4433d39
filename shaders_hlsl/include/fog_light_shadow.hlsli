// Shadows of point and spot lights from the host's light shadow atlas. Each shadowed
// light owns consecutive faces (6 for a point light: +x, -x, +y, -y, +z, -z; 1 for a
// spot); each face is a reversed-Z, infinite-far perspective view of the light rendered
// into its own square tile, so the stored depth d gives the occluder's distance along
// the face's axis as near / d. Lookup: bilinear percentage-closer filtering of 4 taps.
#ifndef BRUME_FOG_LIGHT_SHADOW
#define BRUME_FOG_LIGHT_SHADOW
#include "fog_common.hlsli"

// Per face, 5 RGBA32F texels: 4 rows of world -> clip, then (tile x, tile y, tile size,
// near). A uniform texel buffer: read per node, a storage buffer went lane by lane
// (docs/frame-plan.md, "Tables as texel buffers").
[[vk::binding(6, 0)]] Buffer<float4> light_face_table;
[[vk::binding(7, 0)]] Texture2D<float> light_shadow_atlas;  // D32, reversed-Z

float light_visibility(LocalLight light, float3 p)
{
    int first = int(light.spot_extra.y);
    if (first < 0) return 1.0;
    uint face = uint(first);
    if (light.intensity.w < 0.5)  // point light: the cube face the direction falls in
    {
        float3 v = p - light.pos_range.xyz;
        float3 m = abs(v);
        if (m.x >= m.y && m.x >= m.z) face += v.x > 0.0 ? 0u : 1u;
        else if (m.y >= m.z) face += v.y > 0.0 ? 2u : 3u;
        else face += v.z > 0.0 ? 4u : 5u;
    }
    float4 p1 = float4(p, 1.0);
    int row = int(5u * face);
    float4 clip = float4(dot(light_face_table.Load(row), p1), dot(light_face_table.Load(row + 1), p1),
                         dot(light_face_table.Load(row + 2), p1), dot(light_face_table.Load(row + 3), p1));
    if (clip.w <= 1e-6) return 1.0;  // behind a spot: its cone has no light there
    float2 uv = clip.xy / clip.w * 0.5 + 0.5;
    if (any(uv < 0.0) || any(uv > 1.0)) return 1.0;
    float4 tile = light_face_table.Load(row + 4);
    int2 lo = int2(tile.xy);
    int2 hi = lo + int(tile.z) - 1;
    float2 pos = tile.xy + uv * tile.z - 0.5;
    int2 base = int2(floor(pos));
    float2 f = pos - float2(base);
    // Occluder distance along the face axis: near / d (d = 0: nothing drawn there).
    // Bias: two texels' width at the receiver's distance (tiles span 90 degrees or less).
    float receiver = clip.w;
    float bias = 0.02 + 4.0 * receiver / tile.z;
    float vis = 0.0;
    [unroll] for (int k = 0; k < 4; ++k)
    {
        int2 o = int2(k & 1, k >> 1);
        float d = light_shadow_atlas.Load(int3(clamp(base + o, lo, hi), 0));
        float occluder = d > 0.0 ? tile.w / d : 1e30;
        float w = (o.x == 1 ? f.x : 1.0 - f.x) * (o.y == 1 ? f.y : 1.0 - f.y);
        vis += receiver <= occluder + bias ? w : 0.0;
    }
    return vis;
}
#endif

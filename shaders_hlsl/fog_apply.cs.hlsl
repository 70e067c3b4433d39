// Apply: each pixel reads the scatter volume at its own depth; out = surface * T + S.
// With V_NEAR_LIGHTS S also takes the near field of every light the pixel's ray passes
// close to, along that ray (fog_near_lights.hlsli); the froxels hold the far field. With
// V_VOLUMES the fog volumes' optical depth is made exact along the pixel's own ray
// (fog_volume_edges.hlsli): sharp volume silhouettes, and with V_VOLUME_SOURCE their
// in-scatter from density + lighting's own volumes along that ray. With V_SUN_EDGES the four columns'
// share of S is re-weighed by the sun's shadow along the pixel's own ray where they differ
// (fog_sun_edges.hlsli): sharp shafts.
// The composite goes into the host's target (any float colour format it can store:
// the pipeline's storage images are declared without a format). With FLAG_DEBUG_OUTPUTS
// it also writes S and T themselves (for tools and tests).
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_apply.hlsli"
#include "fog_near_lights.hlsli"
#include "fog_volume_edges.hlsli"
#include "fog_sun_edges.hlsli"

[[vk::binding(9, 0)]] Texture3D<float4> q_volume;
[[vk::binding(10, 0)]] Texture3D<float4> tau_volume;
[[vk::binding(12, 0)]] Texture2D<float> scene_depth;   // d = a + b / z (view_depth_of)
[[vk::binding(13, 0)]] Texture2D<float4> scene_color;  // the host's shaded surfaces
[[vk::binding(14, 0)]] RWTexture2D<float4> out_final;
[[vk::binding(15, 0)]] RWTexture2D<float4> out_inscatter;
[[vk::binding(16, 0)]] RWTexture2D<float4> out_transmittance;
// density + lighting's J and sigma_t (after the temporal blend): the volume edges' local
// source (V_VOLUME_SOURCE, fog_volume_edges.hlsli)
[[vk::binding(21, 0)]] Texture3D<float4> source_volume;
[[vk::binding(22, 0)]] Texture3D<float4> extinction_volume;

[numthreads(8, 8, 1)]
void main(uint3 group : SV_GroupID, uint3 thread : SV_GroupThreadID)
{
    // Each row of eight threads takes a 2x4 block of pixels, not a row of 8: lavapipe runs a
    // workgroup 8 invocations at a time, in order, and a batch pays for any of its lanes'
    // probes and near lights, which follow edges that are more often upright than level
    // (a shaft's, a pillar's).
    uint2 block = uint2(thread.y & 3u, thread.y >> 2u);
    uint2 id = group.xy * 8u + block * uint2(2u, 4u) + uint2(thread.x & 1u, thread.x >> 1u);
    FOG_LOAD_CONSTANTS();
    if (any(id.xy >= fog.screen.xy)) return;
    float2 uv = (float2(id.xy) + 0.5) / float2(fog.screen.xy);
    float3 surface = scene_color.Load(int3(id.xy, 0)).rgb;
    FogSample f;
    f.inscatter = 0.0;
    f.transmittance = 1.0;
    if (HAS(V_APPLY_FOG))  // without it (no medium) the surface is copied through
    {
        float z = view_depth_of(scene_depth.Load(int3(id.xy, 0)));
        SunEdgeColumns cols;
        if (sun_edges_on())
            f = sun_edge_columns(q_volume, tau_volume, uv, z, cols);  // the plain lookup, from the columns
        if (HAS(V_VOLUMES))
            f = volume_edge_fog(q_volume, tau_volume, source_volume, extinction_volume, linear_clamp, uv, z);  // exact volume edges
        else if (!sun_edges_on())
            f = fog_lookup(q_volume, tau_volume, linear_clamp, uv, z);
        if (sun_edges_on())
            f.inscatter = sun_edge_inscatter(cols, uv, z, f.inscatter);
        if (HAS(V_NEAR_LIGHTS))
            f.inscatter += near_lights_inscatter(uv, z, tau_volume, linear_clamp);
    }
    out_final[id.xy] = float4(surface * f.transmittance + f.inscatter, 1.0);
    if ((fog.screen.z & FLAG_DEBUG_OUTPUTS) != 0u)
    {
        out_inscatter[id.xy] = float4(f.inscatter, 1.0);
        out_transmittance[id.xy] = float4(f.transmittance, 1.0);
    }
}

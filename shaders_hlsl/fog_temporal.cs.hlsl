// Temporal reprojection: one thread per froxel. Density + lighting took this frame's sun
// and light nodes along each cell's segment at a per-frame stratified offset (Halton);
// here each cell's source J and extinction are blended with last frame's, fetched where
// this cell's centre was in last frame's volume (the previous camera), so over frames a
// cell averages many more shadow samples along its segment. History that falls outside last frame's volume, or is not
// finite, is dropped; nothing non-finite is ever written into the history.
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_common.hlsli"

[[vk::binding(1, 0)]] RWTexture3D<float4> io_source;      // this frame's J, blended in place
[[vk::binding(2, 0)]] RWTexture3D<float4> io_extinction;  // this frame's sigma_t, blended in place
[[vk::binding(3, 0)]] Texture3D<float4> history_source;
[[vk::binding(4, 0)]] Texture3D<float4> history_extinction;
[[vk::binding(5, 0)]] SamplerState linear_clamp;
[[vk::binding(6, 0)]] RWTexture3D<float4> next_source;    // the history next frame reads
[[vk::binding(7, 0)]] RWTexture3D<float4> next_extinction;

bool finite3(float3 v) { return all(v == v) && all(abs(v) < 3.0e38); }

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    if (any(id >= fog.volume.xyz)) return;
    float3 j = io_source[id].rgb;
    float3 e = io_extinction[id].rgb;
    if (!finite3(j) || !finite3(e)) { j = 0.0; e = 0.0; }
    float weight = 0.0;
    float3 hj = 0.0, he = 0.0;
    if (fog.temporal.x > 0.0)
    {
        // The cell's centre in the world, then in last frame's froxel coordinates.
        float2 uv = (float2(id.xy) + 0.5) / float2(fog.volume.xy);
        // The centre in slice coordinates, so a still camera lands on texel centres.
        float z = slice_boundary_depth(float(id.z) + 0.5);
        float3 p = fog.cam_pos.xyz + ray_dir(uv) * z;
        float3 d = p - fog.prev_cam_pos.xyz;
        float pz = dot(d, fog.prev_cam_fwd.xyz);
        if (pz > 0.0)
        {
            float3 dir = d / pz;
            float2 ndc = float2(dot(dir, fog.prev_cam_right.xyz) / dot(fog.prev_cam_right.xyz, fog.prev_cam_right.xyz)
                                    - fog.prev_cam_right.w / length(fog.prev_cam_right.xyz),
                                dot(dir, fog.prev_cam_up.xyz) / dot(fog.prev_cam_up.xyz, fog.prev_cam_up.xyz)
                                    - fog.prev_cam_up.w / length(fog.prev_cam_up.xyz));
            float3 c = float3(0.5 * ndc.x + 0.5, 0.5 - 0.5 * ndc.y, slice_of_depth(pz) / float(fog.volume.z));
            if (all(c >= 0.0) && all(c <= 1.0))
            {
                hj = history_source.SampleLevel(linear_clamp, c, 0).rgb;
                he = history_extinction.SampleLevel(linear_clamp, c, 0).rgb;
                // The history moved by this many cells: each resample blurs it by up to
                // half a cell, so a moving view trusts it less (1 / (1 + cells moved)).
                float moved = length(c * float3(fog.volume.xyz) - (float3(id) + 0.5));
                if (finite3(hj) && finite3(he)) weight = fog.temporal.x / (1.0 + moved);
            }
        }
    }
    j = lerp(j, hj, weight);
    e = lerp(e, he, weight);
    io_source[id] = float4(j, 0.0);
    io_extinction[id] = float4(e, 0.0);
    next_source[id] = float4(j, 0.0);
    next_extinction[id] = float4(e, 0.0);
}

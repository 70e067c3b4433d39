// The light paths' table (fog_light_paths.hlsli): one thread per entry, the fog volumes'
// optical depth from the light to the entry's point in closed form (volumes_depth_along,
// the chords and their edge-fade quadrature). An empty slot, or a light the medium does not
// dim, gets 0 with a reach of 1 m.
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#define LIGHT_PATHS_WRITER
#include "fog_media.hlsli"
#include "fog_light_paths.hlsli"

[[vk::binding(1, 0)]] Buffer<float4> light_table;  // four texels a light (light_from_table)
[[vk::binding(24, 0)]] RWStructuredBuffer<float4> out_light_paths;

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    uint slot = id.z / LIGHT_PATH_STEPS, k = id.z % LIGHT_PATH_STEPS;
    if (any(id.xy >= LIGHT_PATH_DIRS) || slot >= fog.volume.w) return;
    LocalLight light = light_from_table(light_table, slot);
    float4 entry = float4(0.0, 0.0, 0.0, 1.0);
    if (light.pos_range.w >= 0.0 && light.spot_extra.z > 0.5)
    {
        float3 a = light.pos_range.xyz - fog.cam_pos.xyz;
        // Past the farthest volume the depth no longer grows: the last step holds it.
        float reach = 0.0;
        for (uint v = 0u; v < fog.media.w; ++v)
        {
            float4 c = fog_volume_table.Load(int(8u * v + 0u));
            float radius = fog_volume_table.Load(int(8u * v + 3u)).w;
            reach = max(reach, length(c.xyz - a) + radius);
        }
        if (light.pos_range.w > 0.0) reach = min(reach, light.pos_range.w);
        reach = max(reach, 1e-3);
        float s = float(k) / float(LIGHT_PATH_STEPS - 1u);
        float3 d = octahedral_dir((float2(id.xy) + 0.5) / float(LIGHT_PATH_DIRS)) * (reach * s * s);
        entry = float4(k == 0u ? 0.0 : volumes_depth_along(a, d, 1.0), reach);
    }
    out_light_paths[light_path_index(slot, id.x, id.y, k)] = entry;
}

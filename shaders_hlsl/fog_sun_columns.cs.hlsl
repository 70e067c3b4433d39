// Sun columns (V_SUN_EDGES): the sun's visibility along each froxel column's centre ray,
// SUN_COLUMN_STEPS depths a slice from the camera out. The apply's sun edges compare the
// pixel's own ray with the four columns its filter blends (fog_sun_edges.hlsli); with this
// table a column costs two loads a probe instead of a shadow lookup, and the lookups are
// paid once per column, not once per pixel that blends it. A column stops at its farthest
// visible depth (the early out's 3x3 maximum, which covers every pixel that blends it).
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_common.hlsli"
#include "fog_sun_shadow.hlsli"

[[vk::binding(11, 0)]] Texture2D<float> tile_depth;          // fog_depth_tiles.cs
// Visibility in [0, 1], entry k of column (x, y) at (k * rows + y) * columns + x
// (sun_column_index): a buffer, since slices * 2 + 1 can pass a 3D image's depth limit.
[[vk::binding(23, 0)]] RWStructuredBuffer<float> out_sun_columns;

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    if (any(id.xy >= fog.volume.xy)) return;
    float3 dir = ray_dir((float2(id.xy) + 0.5) / float2(fog.volume.xy));
    uint n = fog.volume.z * SUN_COLUMN_STEPS + 1u;
    if (HAS(V_EARLY_OUT))
    {
        // Two entries past the farthest depth: the apply interpolates between neighbours.
        float last = slice_of_depth(clamp(tile_depth.Load(int3(id.xy, 0)), 0.0, fog.cam_fwd.w));
        n = min(n, uint(ceil(last * float(SUN_COLUMN_STEPS))) + 2u);
    }
    for (uint k = 0u; k < n; ++k)
    {
        float z = slice_boundary_depth(float(k) / float(SUN_COLUMN_STEPS));
        out_sun_columns[sun_column_index(id.xy, k)] = sun_visibility(fog.cam_pos.xyz + dir * z, z);
    }
}

// Early out, step 1 and 2 (push constant `mode`): per froxel column, the farthest view
// depth of the opaque surfaces in its screen footprint (mode 0), then the maximum over
// its 3x3 neighbourhood of columns (mode 1): the apply pass blends each pixel's column with
// its neighbours, so a column may skip only what none of them can see. Density + lighting
// then leaves out every cell whose segment starts beyond it.
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_common.hlsli"

struct TileParams { uint mode; uint3 pad; };
[[vk::push_constant]] ConstantBuffer<TileParams> params;
[[vk::binding(1, 0)]] Texture2D<float> scene_depth;
[[vk::binding(2, 0)]] RWTexture2D<float> column_depth;   // mode 0 writes, mode 1 reads
[[vk::binding(3, 0)]] RWTexture2D<float> tile_depth;     // mode 1 writes

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    if (any(id.xy >= fog.volume.xy)) return;
    if (params.mode == 0u)
    {
        uint2 lo = id.xy * fog.screen.xy / fog.volume.xy;
        uint2 hi = min(((id.xy + 1u) * fog.screen.xy + fog.volume.xy - 1u) / fog.volume.xy, fog.screen.xy);
        hi = max(hi, lo + 1u);
        float z = 0.0;
        for (uint y = lo.y; y < hi.y; ++y)
            for (uint x = lo.x; x < hi.x; ++x)
                z = max(z, view_depth_of(scene_depth.Load(int3(x, y, 0))));
        column_depth[id.xy] = z;
    }
    else
    {
        float z = 0.0;
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx)
            {
                int2 c = clamp(int2(id.xy) + int2(dx, dy), int2(0, 0), int2(fog.volume.xy) - 1);
                z = max(z, column_depth[c]);
            }
        tile_depth[id.xy] = z;
    }
}

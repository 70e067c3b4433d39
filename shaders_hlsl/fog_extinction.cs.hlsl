// The extinction volume: a world-space grid aligned with the sun (axis 2 points toward it)
// over the froxel frustum. One thread per column along the sun axis walks it from the sun
// side and stores, per texel, what density noise adds to sigma_t (at the texel centre) and
// that extra sigma_t's optical depth from the centre to the grid's sun face (midpoint
// rule). Density + lighting reads the second for the sun, the first for each dimmed light;
// the noise-free global medium and the fog volumes keep their closed forms
// (volumes_depth_along).
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_media.hlsli"

[[vk::binding(21, 0)]] RWTexture3D<float4> out_sigma;
[[vk::binding(22, 0)]] RWTexture3D<float4> out_sun_depth;

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    uint3 n;
    out_sigma.GetDimensions(n.x, n.y, n.z);
    if (any(id.xy >= n.xy)) return;
    float dw = fog.grid_origin.w;
    float3 base = fog.grid_origin.xyz + fog.grid_step[0].xyz * (float(id.x) + 0.5)
                + fog.grid_step[1].xyz * (float(id.y) + 0.5);
    float3 depth = 0.0;
    for (int k = int(n.z) - 1; k >= 0; --k)
    {
        float3 r = base + fog.grid_step[2].xyz * (float(k) + 0.5);
        float3 extra = extra_sigma_t(r, fog.cam_pos.xyz + r, 0u);
        out_sigma[uint3(id.xy, k)] = float4(extra, 0.0);
        out_sun_depth[uint3(id.xy, k)] = float4(depth + extra * (0.5 * dw), 0.0);
        depth += extra * dw;
    }
}

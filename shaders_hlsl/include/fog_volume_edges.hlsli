// Sharp fog-volume edges in the apply. The froxels hold a volume's optical depth along
// their column rays, and the apply's bilinear filter mixes four columns, so a volume's
// silhouette is a ramp a froxel column wide. Per pixel, the volumes near its ray add the
// difference between their chords along the pixel's own ray and the same chords along the
// four column rays, mixed with the filter's weights: what the froxels hold of the volumes
// is swapped for the exact value, the rest of the medium is left as it is. The in-scatter
// follows through the composite's q (1 - e^-tau): q, the opacity-weighted mean source, is
// smooth across the edge.
#ifndef BRUME_FOG_VOLUME_EDGES
#define BRUME_FOG_VOLUME_EDGES
#include "fog_media.hlsli"

// The correction to the optical depth from the camera to view depth z along the pixel ray
// through uv (secant sec), for the first 32 fog volumes in view.
float3 volume_edge_correction(float2 uv, float z, float sec)
{
    float3 dir = ray_dir(uv);
    float3 view = dir / sec;
    // The four columns the filter mixes: texel centres around uv, clamped at the edges.
    float2 x = uv * float2(fog.volume.xy) - 0.5;
    float2 i0 = floor(x);
    float2 f = x - i0;
    float2 hi = float2(fog.volume.xy) - 1.0;
    // Volumes whose bounding sphere comes within two columns of the pixel ray, in front of
    // z: a loop over their bits, which lavapipe leaves at once when no lane has any.
    float column = 2.0 * length(fog.cam_right.xyz) / float(fog.volume.x);  // width per metre of depth
    uint near = 0u;
    for (uint i = 0; i < min(fog.media.x, 32u); ++i)
    {
        float4 c = fog_volumes[i].center_shape;
        float radius = fog_volumes[i].row2_radius.w;
        float tc = dot(c.xyz, view);
        float3 off = c.xyz - view * tc;
        float reach = radius + 2.0 * column * max(dot(c.xyz, fog.cam_fwd.xyz) + radius, 0.0);
        if (dot(off, off) < reach * reach && tc + radius > 0.0 && tc - radius < z * sec) near |= 1u << i;
    }
    float3 correction = 0.0;
    for (uint m = near; m != 0u; m &= m - 1u)
    {
        uint i = firstbitlow(m);
        float3 d = dir * z;
        correction += volume_depth_along(i, 0.0, d, 1.0, length(d));
        [unroll] for (int k = 0; k < 4; ++k)
        {
            float2 o = float2(k & 1, k >> 1);
            float2 uv_c = (clamp(i0 + o, 0.0, hi) + 0.5) / float2(fog.volume.xy);
            float w = (o.x > 0.5 ? f.x : 1.0 - f.x) * (o.y > 0.5 ? f.y : 1.0 - f.y);
            float3 dc = ray_dir(uv_c) * z;
            float len_c = length(dc);
            // The froxels store depth per metre of view depth; the pixel reads it times its secant.
            correction -= w * (sec * z / max(len_c, 1e-30)) * volume_depth_along(i, 0.0, dc, 1.0, len_c);
        }
    }
    return correction;
}
#endif

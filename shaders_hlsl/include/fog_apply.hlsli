// The fog lookup: what the apply pass does per pixel, and what a forward-shaded
// transparent surface calls with its own position:
//     FogSample f = fog_lookup(q_volume, tau_volume, linear_clamp, uv, view_depth);
//     color = color * f.transmittance + f.inscatter;
// uv is the screen position in [0,1]^2 (v down), view_depth the distance along the view
// axis in metres (beyond the fog range it is clamped to the range).
#ifndef BRUME_FOG_APPLY
#define BRUME_FOG_APPLY
#include "fog_common.hlsli"

struct FogSample
{
    float3 inscatter;
    float3 transmittance;
};

// Where view depth z reads the scatter volumes: the texture coordinate, and the factor on
// tau for the first slice (whose near boundary, the camera, is not stored).
float4 fog_coord(float2 uv, float view_depth)
{
    float z = clamp(view_depth, 0.0, fog.cam_fwd.w);
    float sl = slice_of_depth(z);
    int b0 = clamp(int(floor(sl)), 0, int(fog.volume.z) - 1);
    float z0 = slice_boundary_depth(float(b0));
    float z1 = slice_boundary_depth(float(b0 + 1));
    float f = saturate((z - z0) / max(z1 - z0, 1e-30));  // linear in depth: exact for tau
    // Boundary b is stored in slice b - 1, so the volume's own linear filter between
    // slices b0 - 1 and b0 at weight f is exactly lerp(boundary b0, boundary b0 + 1, f):
    // one sample per volume. Boundary 0 is the camera (tau = 0, q = boundary 1's).
    float zc = b0 == 0 ? 0.5 : float(b0 - 1) + f + 0.5;
    return float4(uv, zc / float(fog.volume.z), b0 == 0 ? f : 1.0);
}

// q and tau at a fog_coord (whose screen point may be moved to a column's centre: the
// depth part depends on the view depth only).
void fog_q_tau_at(Texture3D<float4> q_vol, Texture3D<float4> tau_vol, SamplerState s, float4 c, float sec,
                  out float3 q, out float3 tau)
{
    float4 qt = q_vol.SampleLevel(s, c.xyz, 0);
    q = qt.rgb;
    // A grey medium's optical depth rides in q.a (fog_scatter.cs): one 3D fetch, not two.
    tau = (HAS(V_CHROMATIC) ? tau_vol.SampleLevel(s, c.xyz, 0).rgb : qt.aaa) * (c.w * sec);
}

// The froxels' opacity-weighted mean source q and the optical depth tau along the pixel ray
// (secant sec) at uv and view depth z.
void fog_q_tau(Texture3D<float4> q_vol, Texture3D<float4> tau_vol, SamplerState s, float2 uv,
               float view_depth, float sec, out float3 q, out float3 tau)
{
    fog_q_tau_at(q_vol, tau_vol, s, fog_coord(uv, view_depth), sec, q, tau);
}

FogSample fog_lookup(Texture3D<float4> q_vol, Texture3D<float4> tau_vol, SamplerState s,
                     float2 uv, float view_depth)
{
    float3 q, tau;
    fog_q_tau(q_vol, tau_vol, s, uv, view_depth, length(ray_dir(uv)), q, tau);
    FogSample r;
    r.transmittance = exp_depth(-tau);
    r.inscatter = q * one_minus_exp(tau);
    return r;
}

// The four froxel columns the volumes' linear filter blends at uv: their centres as screen
// points (clamped at the edges, as the sampler clamps) and their filter weights.
void filter_columns(float2 uv, out float2 cuv[4], out float w[4])
{
    float2 n = float2(fog.volume.xy);
    float2 x = uv * n - 0.5;
    float2 i0 = floor(x);
    float2 f = x - i0;
    [unroll] for (int k = 0; k < 4; ++k)
    {
        float2 o = float2(k & 1, k >> 1);
        cuv[k] = (clamp(i0 + o, 0.0, n - 1.0) + 0.5) / n;
        w[k] = (o.x > 0.5 ? f.x : 1.0 - f.x) * (o.y > 0.5 ? f.y : 1.0 - f.y);
    }
}

// The camera's optical depth to view depth z along the ray through uv (secant sec).
float3 fog_depth_to(Texture3D<float4> tau_vol, SamplerState s, float2 uv, float view_depth, float sec)
{
    float4 c = fog_coord(uv, view_depth);
    return tau_vol.SampleLevel(s, c.xyz, 0).rgb * (c.w * sec);
}
#endif

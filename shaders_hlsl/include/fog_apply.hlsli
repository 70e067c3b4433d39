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

void fog_boundary(Texture3D<float4> q_vol, Texture3D<float4> tau_vol, SamplerState s,
                  float2 uv, int b, out float3 q, out float3 tau)
{
    // Boundary b is stored in slice b - 1; boundary 0 is the camera (tau = 0).
    int slice = max(b - 1, 0);
    float3 coord = float3(uv, (float(slice) + 0.5) / float(fog.volume.z));
    q = q_vol.SampleLevel(s, coord, 0).rgb;
    tau = b == 0 ? 0.0 : tau_vol.SampleLevel(s, coord, 0).rgb;
}

FogSample fog_lookup(Texture3D<float4> q_vol, Texture3D<float4> tau_vol, SamplerState s,
                     float2 uv, float view_depth)
{
    float z = clamp(view_depth, 0.0, fog.cam_fwd.w);
    float sl = slice_of_depth(z);
    int b0 = clamp(int(floor(sl)), 0, int(fog.volume.z) - 1);
    float z0 = slice_boundary_depth(float(b0));
    float z1 = slice_boundary_depth(float(b0 + 1));
    float f = saturate((z - z0) / max(z1 - z0, 1e-30));  // linear in depth: exact for tau
    float3 q0, tau0, q1, tau1;
    fog_boundary(q_vol, tau_vol, s, uv, b0, q0, tau0);
    fog_boundary(q_vol, tau_vol, s, uv, b0 + 1, q1, tau1);
    float sec = length(ray_dir(uv));
    float3 tau = lerp(tau0, tau1, f) * sec;
    FogSample r;
    r.transmittance = exp(-tau);
    r.inscatter = lerp(q0, q1, f) * one_minus_exp(tau);
    return r;
}
#endif

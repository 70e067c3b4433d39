// Scatter: one thread per froxel column, marching front to back with the energy-conserving
// slice integral (exact for a homogeneous slice; safe as sigma_t -> 0). For each slice
// boundary it stores what the apply pass needs to interpolate exactly in a homogeneous
// medium:
//   out_tau.rgb = optical depth per unit secant up to the boundary (sum sigma_t * dz),
//                 linear in view depth for a homogeneous medium;
//   out_q.rgb   = S / (1 - T) along the column's ray, constant in a homogeneous medium;
//   out_q.a     = out_tau.r, so that a grey medium's lookup is one fetch (fog_lookup).
// The pixel then takes T = e^(-tau * sec) and S = q * (1 - T) with its own secant.
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_common.hlsli"

[[vk::binding(1, 0)]] Texture3D<float4> in_source;
[[vk::binding(2, 0)]] Texture3D<float4> in_extinction;
[[vk::binding(3, 0)]] RWTexture3D<float4> out_q;
[[vk::binding(4, 0)]] RWTexture3D<float4> out_tau;

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    if (any(id.xy >= fog.volume.xy)) return;
    float2 uv = (float2(id.xy) + 0.5) / float2(fog.volume.xy);
    float sec = length(ray_dir(uv));
    float3 tau = 0.0;       // per unit secant
    float3 scattered = 0.0; // S along this column's ray
    // Transmittance and 1 - transmittance, both carried along: each slice needs one
    // expm1 per channel, e^-x = 1 + expm1(-x), and the absorbed part grows by
    // T * -expm1(-x) with no cancellation (1 - T would lose every digit while T ~ 1).
    float3 transmittance = 1.0;
    float3 absorbed = 0.0;
    float z0 = 0.0;
    for (uint k = 0; k < fog.volume.z; ++k)
    {
        float z1 = slice_boundary_depth(float(k + 1));
        float dz = z1 - z0;
        float3 source = in_source.Load(int4(id.xy, k, 0)).rgb;
        float3 sigma_t = in_extinction.Load(int4(id.xy, k, 0)).rgb;
        float3 x = sigma_t * dz * sec;
        float3 em = expm1_safe(-x);  // e^-x - 1, in [-1, 0]
        // Energy-conserving: the exact integral over a homogeneous slice, S (1 - e^-x) / sigma_t.
        // AC4's Riemann sum (FLAG_RIEMANN) takes the slice's source at its front: S d.
        float3 slice = (fog.screen.z & FLAG_RIEMANN) != 0u ? 1.0 : choose3(x > 1e-30, -em / max(x, 1e-30), 1.0);
        scattered += transmittance * source * (dz * sec) * slice;
        absorbed += transmittance * -em;
        transmittance *= 1.0 + em;
        tau += sigma_t * dz;
        float3 q = choose3(absorbed > 1e-30, scattered / max(absorbed, 1e-30), 0.0);
        out_q[uint3(id.xy, k)] = float4(q, tau.x);
        out_tau[uint3(id.xy, k)] = float4(tau, 0.0);
        z0 = z1;
    }
}

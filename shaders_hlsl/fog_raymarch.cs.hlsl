// The per-pixel ray march: the peer a user would otherwise pick (brume report). One
// thread per output pixel marches its own view ray from the camera to the opaque depth
// (or the fog range) in N steps and evaluates the lighting at every step: the same sun
// shadows, local lights, shadow maps, dimming and medium as density + lighting, with no
// froxel volume. Steps are equal in view depth over the part of the ray inside the
// medium; each step's sample sits at its midpoint (stratified) or at one per-pixel random
// offset shared by all steps (jittered, interleaved gradient noise, as Bevy's volumetric
// fog does). Each step is integrated as a homogeneous segment (energy conserving).
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_common.hlsli"
#include "fog_light_shadow.hlsli"
#include "fog_sun_shadow.hlsli"
#include "fog_light.hlsli"
#include "fog_media.hlsli"

[[vk::binding(1, 0)]] StructuredBuffer<LocalLight> lights;
[[vk::binding(12, 0)]] Texture2D<float> scene_depth;
[[vk::binding(13, 0)]] Texture2D<float4> scene_color;
[[vk::binding(14, 0)]] RWTexture2D<float4> out_final;
[[vk::binding(15, 0)]] RWTexture2D<float4> out_inscatter;
[[vk::binding(16, 0)]] RWTexture2D<float4> out_transmittance;

struct March
{
    uint steps;   // samples per pixel
    uint jitter;  // 0 stratified (midpoints), 1 jittered per pixel
    uint2 pad;
};
[[vk::push_constant]] ConstantBuffer<March> march;

// Jimenez's interleaved gradient noise in [0, 1).
float ign(float2 p)
{
    return frac(52.9829189 * frac(dot(p, float2(0.06711056, 0.00583715))));
}

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    if (any(id.xy >= fog.screen.xy)) return;
    float2 uv = (float2(id.xy) + 0.5) / float2(fog.screen.xy);
    float3 dir = ray_dir(uv);
    float sec = length(dir);
    float3 view = dir / sec;
    float z_end = min(view_depth_of(scene_depth.Load(int3(id.xy, 0))), fog.cam_fwd.w);
    float a = 0.0, b = z_end;
    // Noise or fog volumes: the medium sampled at every step (fog_media.hlsli).
    bool het = fog.media.x != 0u || fog.media.y != 0u;
    // The steps cover only where the medium can be: the global medium's bounds (the whole
    // ray when it is unbounded), and with fog volumes the span from the first bounding
    // sphere or global medium the ray enters to the last it leaves.
    float lo = 0.0, hi = 1e30;
    if ((fog.screen.z & FLAG_BOUNDED) != 0u)
    {
        float2 t = ray_box(fog.cam_pos.xyz, dir, fog.bounds_min.xyz, fog.bounds_max.xyz);
        lo = t.x;
        hi = t.y;
    }
    if (het && !any(fog.extinction.rgb > 0.0))
    {
        lo = 1e30;  // fog volumes in a vacuum: only their spheres
        hi = -1e30;
    }
    for (uint v = 0; v < fog.media.x; ++v)
    {
        // |dir z - c| = R in view depth z: (dir.dir) z^2 - 2 (dir.c) z + c.c - R^2 = 0.
        float3 c = fog_volume_table.Load(int(8u * v + 0u)).xyz;
        float radius = fog_volume_table.Load(int(8u * v + 3u)).w;
        float qa = dot(dir, dir), qb = dot(dir, c), qc = dot(c, c) - radius * radius;
        float disc = qb * qb - qa * qc;
        if (disc < 0.0) continue;
        float root = sqrt(disc);
        lo = min(lo, (qb - root) / qa);
        hi = max(hi, (qb + root) / qa);
    }
    a = max(a, lo);
    b = min(b, hi);
    float3 S = 0.0;
    float3 T = 1.0;
    float g = fog.scattering.w;
    if (b > a && (het || any(fog.extinction.rgb > 0.0)))
    {
        uint n = max(march.steps, 1u);
        float dz = (b - a) / float(n);
        float xi = march.jitter != 0u ? ign(float2(id.xy)) : 0.5;
        for (uint k = 0; k < n; ++k)
        {
            float z = a + (float(k) + xi) * dz;
            float3 r = dir * z;
            float3 p = fog.cam_pos.xyz + r;
            float3 sigma_t;
            float3 source;  // sigma_s-weighted in-scattered radiance plus emission
            float sun = (fog.screen.z & FLAG_SUN) != 0u ? 1.0 : 0.0;
            float3 sun_light = sun > 0.0 ? sun_visibility(p, z) * sun_transmittance_any(r, p) : 0.0;
            if (het)
            {
                MediumPoint m = medium_at(r, p, view, 0xFFFFFFFFu);
                sigma_t = m.sigma_t;
                source = m.emission + m.scatter_sky + fog.sun_illum.rgb * m.scatter_sun * sun_light;
            }
            else
            {
                float rho = density_unbounded(p.y);
                sigma_t = fog.extinction.rgb * rho;
                source = fog.scattering.rgb * rho * (fog.ambient.rgb + sky_in_scatter(view, g)
                         + fog.sun_illum.rgb * phase_hg_dirs(g, -fog.sun_dir.xyz, -view) * sun_light);
            }
            for (uint i = 0; i < fog.volume.w; ++i)
            {
                LocalLight light = lights[i];
                if (light.pos_range.w < 0.0) continue;  // an empty slot
                float3 to_light = light.pos_range.xyz - p;
                float r2 = max(dot(to_light, to_light), 1e-8);
                float3 l = to_light * rsqrt(r2);
                float3 scatter = het ? scatter_toward(r, p, -l, view)
                                     : fog.scattering.rgb * density_unbounded(p.y) * phase_hg_dirs(g, -l, -view);
                source += light.intensity.rgb / r2 * scatter * light_factor(light, p);
            }
            // The step as a homogeneous segment of length dz * sec: exact for constant
            // coefficients and source, finite as sigma_t -> 0.
            float3 tau = sigma_t * dz * sec;
            S += T * source * dz * sec * one_minus_exp_over_x(tau);
            T *= exp(-tau);
        }
    }
    float3 surface = scene_color.Load(int3(id.xy, 0)).rgb;
    out_final[id.xy] = float4(surface * T + S, 1.0);
    if ((fog.screen.z & FLAG_DEBUG_OUTPUTS) != 0u)
    {
        out_inscatter[id.xy] = float4(S, 1.0);
        out_transmittance[id.xy] = float4(T, 1.0);
    }
}

// The lights' near field (near_radius in fog_common.hlsli, near_weight in fog_light.hlsli)
// per pixel: every local light whose near sphere the pixel's own ray crosses, integrated
// along that ray in the light's equiangular angle (the 1/r^2 peak exact, as the reference
// does), with the medium, the light's cone, shadow and dimming at each node and the
// camera's transmittance from the froxels' optical depth. The apply pass adds it to the
// froxels' in-scatter, which hold the far field.
#ifndef BRUME_FOG_NEAR_LIGHTS
#define BRUME_FOG_NEAR_LIGHTS
#include "fog_apply.hlsli"
#include "fog_light.hlsli"
#include "fog_media.hlsli"

[[vk::binding(1, 0)]] Buffer<float4> light_table;  // four texels a light (light_from_table)
[[vk::binding(4, 0)]] Buffer<uint> near_bin_counts;  // fog_light_bins.cs's bin_counts, as texels
[[vk::binding(5, 0)]] Buffer<uint> near_bin_lights;  // and bin_lights

// Gauss-Legendre on [0, 1], 8 nodes: the near field's weight falls to 0 at the sphere
// with zero slope, so the integrand is smooth in the angle. Selects, not a table: the node
// loop holds loops (the volumes' bits), so spirv-opt leaves it rolled, and lavapipe turned a
// table read at its index into a branch per entry.
float near_node(int k)
{
    return k == 0 ? 0.0198550718 : (k == 1 ? 0.1016667613 : (k == 2 ? 0.2372337950 : (k == 3 ? 0.4082826788
         : (k == 4 ? 0.5917173212 : (k == 5 ? 0.7627662050 : (k == 6 ? 0.8983332387 : 0.9801449282))))));
}
float near_weight_gl(int k)
{
    int j = k < 4 ? k : 7 - k;  // symmetric
    return j == 0 ? 0.0506142681 : (j == 1 ? 0.1111905172 : (j == 2 ? 0.1568533229 : 0.1813418917));
}

// One light's near field along the pixel ray (unit view, secant sec, screen point uv) over
// ray distances [0, t_end].
float3 near_light_along(LocalLight light, float3 view, float sec, float2 uv, float t_end,
                        Texture3D<float4> tau_vol, SamplerState s)
{
    float R = near_radius(light);
    float3 rel = light.pos_range.xyz - fog.cam_pos.xyz;
    float tc = dot(rel, view);
    float3 off = rel - view * tc;
    float h2 = dot(off, off);
    if (!(h2 < R * R)) return 0.0;
    float half_chord = sqrt(R * R - h2);
    float2 inside = spot_cone_clip(light, fog.cam_pos.xyz, view, max(tc - half_chord, 0.0),
                                   min(tc + half_chord, t_end));
    float t0 = inside.x, t1 = inside.y;
    if (!(t1 > t0)) return 0.0;
    // t = tc + h tan(theta): dt / r^2 = dtheta / h. A ray through the light itself is
    // infinitely bright, as the reference's pixel-centre ray is; h is kept off 0.
    float h = max(sqrt(h2), 1e-4 * R);
    float th0 = atan((t0 - tc) / h), th1 = atan((t1 - tc) / h);
    uint mask = volumes_touching(rel, R);
    // The camera's optical depth at the segment's ends, linear between them (exact in a
    // homogeneous stretch; the segment is a few froxels long): two volume reads a light
    // instead of one a node.
    float3 tau0 = fog_depth_to(tau_vol, s, uv, t0 / sec, sec);
    float3 tau1 = fog_depth_to(tau_vol, s, uv, t1 / sec, sec);
    float3 sum = 0.0;
    [unroll] for (int k = 0; k < 8; ++k)
    {
        float t = tc + h * tan(lerp(th0, th1, near_node(k)));
        float3 r = view * t;
        float3 p = fog.cam_pos.xyz + r;
        float3 to_light = light.pos_range.xyz - p;
        float r2 = dot(to_light, to_light);
        float w = near_weight(r2, R);
        if (w <= 0.0) continue;
        float3 l = to_light * rsqrt(max(r2, 1e-30));
        float3 scatter = scatter_toward_rho(global_density(r, p), r, -l, view, mask);
        float3 camera = exp_depth(-lerp(tau0, tau1, saturate((t - t0) / (t1 - t0))));
        sum += near_weight_gl(k) * w * scatter * light_factor(light, p) * camera;
    }
    return light.intensity.rgb * sum * ((th1 - th0) / h);
}

// The near field of every light listed for the pixel's column of light clusters
// (fog_light_bins.cs: those whose near sphere can touch it) along the pixel ray through
// uv, up to view depth z_end (the opaque surface or the fog range). A pixel whose column
// lists none pays one load.
float3 near_lights_inscatter(float2 uv, float z_end, Texture3D<float4> tau_vol, SamplerState s)
{
    float3 dir = ray_dir(uv);
    float sec = length(dir);
    float3 view = dir / sec;
    float t_end = min(z_end, fog.cam_fwd.w) * sec;
    uint2 c = min(uint2(uv * float2(fog.volume.xy)), fog.volume.xy - 1u) / BIN_SIZE.xy;
    uint column = c.x + light_clusters().x * c.y;
    uint n = near_bin_counts.Load(int(near_bin_count_at(column)));
    bool listed = n <= NEAR_BIN_CAPACITY;
    uint count = listed ? n : fog.volume.w;
    float3 S = 0.0;
    for (uint k = 0; k < count; ++k)
    {
        uint i = listed ? near_bin_lights.Load(int(near_bin_light_at(column, k))) : k;
        LocalLight light = light_from_table(light_table, i);
        if (light.pos_range.w < 0.0) continue;  // an empty or unflagged slot
        S += near_light_along(light, view, sec, uv, t_end, tau_vol, s);
    }
    return S;
}
#endif

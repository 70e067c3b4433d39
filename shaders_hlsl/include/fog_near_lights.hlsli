// The lights' near field (fog_light.hlsli: near_radius, near_weight), per pixel: every
// local light whose near sphere the pixel's own ray crosses, integrated along that ray in
// the light's equiangular angle (the 1/r^2 peak exact, as the reference does), with the
// medium, the light's cone, shadow and dimming at each node and the camera's
// transmittance from the froxels' optical depth. The apply pass adds it to the froxels'
// in-scatter, which hold the far field. A tile of 8 x 8 pixels first lists the lights
// whose near sphere can touch its rays (near_tile_lights), so a pixel far from every
// light pays one load of the tile's count.
#ifndef BRUME_FOG_NEAR_LIGHTS
#define BRUME_FOG_NEAR_LIGHTS
#include "fog_apply.hlsli"
#include "fog_light.hlsli"
#include "fog_media.hlsli"

[[vk::binding(1, 0)]] StructuredBuffer<LocalLight> lights;

#define NEAR_TILE_CAPACITY 32u
groupshared uint near_count;
groupshared uint near_list[NEAR_TILE_CAPACITY];

// Gauss-Legendre on [0, 1], 8 nodes: the near field's weight falls to 0 at the sphere
// with zero slope, so the integrand is smooth in the angle.
static const float NEAR_X[8] = { 0.0198550718, 0.1016667613, 0.2372337950, 0.4082826788,
                                 0.5917173212, 0.7627662050, 0.8983332387, 0.9801449282 };
static const float NEAR_W[8] = { 0.0506142681, 0.1111905172, 0.1568533229, 0.1813418917,
                                 0.1813418917, 0.1568533229, 0.1111905172, 0.0506142681 };

// Whether the near sphere of a light can touch a ray of the tile whose side planes (inward
// normals through the eye) are n, in front of the camera and within the fog range.
bool near_touches(float3 rel, float R, float3 n[4])
{
    float z = dot(rel, fog.cam_fwd.xyz);
    bool touches = z > -R && z < fog.cam_fwd.w + R;
    [unroll] for (int k = 0; k < 4; ++k) touches = touches && dot(rel, n[k]) > -R;
    return touches;
}

// Every thread of the 8 x 8 group calls this before any returns: it lists, in group
// memory, the lights whose near field can touch the group's pixels. A tile with more
// than NEAR_TILE_CAPACITY of them stores NEAR_TILE_CAPACITY + 1: each pixel then tests
// every light itself.
void near_tile_lights(uint2 group, uint thread)
{
    if (thread == 0u) near_count = 0u;
    GroupMemoryBarrierWithGroupSync();
    float2 uv_lo = float2(group * 8u) / float2(fog.screen.xy);
    float2 uv_hi = float2(min(group * 8u + 8u, fog.screen.xy)) / float2(fog.screen.xy);
    float3 inside = ray_dir((uv_lo + uv_hi) * 0.5);
    float3 n[4];
    n[0] = normalize(cross(ray_dir(float2(uv_lo.x, 0.0)), ray_dir(float2(uv_lo.x, 1.0))));
    n[1] = normalize(cross(ray_dir(float2(uv_hi.x, 0.0)), ray_dir(float2(uv_hi.x, 1.0))));
    n[2] = normalize(cross(ray_dir(float2(0.0, uv_lo.y)), ray_dir(float2(1.0, uv_lo.y))));
    n[3] = normalize(cross(ray_dir(float2(0.0, uv_hi.y)), ray_dir(float2(1.0, uv_hi.y))));
    [unroll] for (int k = 0; k < 4; ++k)
        if (dot(n[k], inside) < 0.0) n[k] = -n[k];
    for (uint i = thread; i < fog.volume.w; i += 64u)
    {
        LocalLight light = lights[i];
        if (light.pos_range.w < 0.0) continue;  // an empty or unflagged slot
        float R = near_radius(light);
        if (!near_touches(light.pos_range.xyz - fog.cam_pos.xyz, R, n)) continue;
        uint slot;
        InterlockedAdd(near_count, 1u, slot);
        if (slot < NEAR_TILE_CAPACITY) near_list[slot] = i;
    }
    GroupMemoryBarrierWithGroupSync();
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
    float t0 = max(tc - half_chord, 0.0), t1 = min(tc + half_chord, t_end);
    if (!(t1 > t0)) return 0.0;
    // t = tc + h tan(theta): dt / r^2 = dtheta / h. A ray through the light itself is
    // infinitely bright, as the reference's pixel-centre ray is; h is kept off 0.
    float h = max(sqrt(h2), 1e-4 * R);
    float th0 = atan((t0 - tc) / h), th1 = atan((t1 - tc) / h);
    uint mask = volumes_touching(rel, R);
    float3 sum = 0.0;
    [unroll] for (int k = 0; k < 8; ++k)
    {
        float t = tc + h * tan(lerp(th0, th1, NEAR_X[k]));
        float3 r = view * t;
        float3 p = fog.cam_pos.xyz + r;
        float3 to_light = light.pos_range.xyz - p;
        float r2 = dot(to_light, to_light);
        float w = near_weight(r2, R);
        if (w <= 0.0) continue;
        float3 l = to_light * rsqrt(max(r2, 1e-30));
        float3 scatter = scatter_toward_rho(global_density(r, p), r, -l, view, mask);
        float3 camera = exp_depth(-fog_depth_to(tau_vol, s, uv, t / sec, sec));
        sum += NEAR_W[k] * w * scatter * light_factor(light, p) * camera;
    }
    return light.intensity.rgb * sum * ((th1 - th0) / h);
}

// The near field of every listed light along the pixel ray through uv, up to view depth
// z_end (the opaque surface or the fog range).
float3 near_lights_inscatter(float2 uv, float z_end, Texture3D<float4> tau_vol, SamplerState s)
{
    float3 dir = ray_dir(uv);
    float sec = length(dir);
    float3 view = dir / sec;
    float t_end = min(z_end, fog.cam_fwd.w) * sec;
    uint n = near_count;
    bool listed = n <= NEAR_TILE_CAPACITY;
    uint count = listed ? n : fog.volume.w;
    float3 S = 0.0;
    for (uint k = 0; k < count; ++k)
    {
        LocalLight light = lights[listed ? near_list[k] : k];
        if (light.pos_range.w < 0.0) continue;
        S += near_light_along(light, view, sec, uv, t_end, tau_vol, s);
    }
    return S;
}
#endif

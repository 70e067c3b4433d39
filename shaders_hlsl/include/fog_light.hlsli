// A local light's attenuation at a point, shared by density + lighting and the
// per-pixel ray march: range window, spot cone, shadow map, dimming by the medium.
#ifndef BRUME_FOG_LIGHT
#define BRUME_FOG_LIGHT
#include "fog_common.hlsli"
#include "fog_light_shadow.hlsli"
#include "fog_media.hlsli"

// Radiance-per-intensity factor of light `light` at p without 1/r^2: range window, spot
// cone, shadow, and the medium's extinction between the light and p (noise through the
// extinction volume, fog volumes in closed form), per channel.
float3 light_factor(LocalLight light, float3 p)
{
    float3 to_light = light.pos_range.xyz - p;
    float r = length(to_light);
    float att = 1.0;
    if (light.pos_range.w > 0.0)
    {
        float x = r * r / (light.pos_range.w * light.pos_range.w);
        float window = saturate(1.0 - x * x);
        att *= window * window;
    }
    float3 l = to_light / max(r, 1e-20);
    if (HAS(V_SPOT_LIGHTS) && light.intensity.w > 0.5)
        att *= smoothstep(light.spot_dir.w, light.spot_extra.x, dot(light.spot_dir.xyz, -l));
    if (att <= 0.0) return 0.0;
    if (HAS(V_LIGHT_SHADOWS)) att *= light_visibility(light, p);
    float3 transmittance = 1.0;
    if (HAS(V_LIGHT_DIMMING) && light.spot_extra.z > 0.5)
    {
        float3 tau = optical_depth_between(light.pos_range.xyz, p);
        float3 a = light.pos_range.xyz - fog.cam_pos.xyz;
        // What noise adds, from the extinction volume; the fog volumes' chords in closed form.
        if (HAS(V_MEDIA_GRID)) tau = max(tau + grid_depth_between(a, p - fog.cam_pos.xyz), 0.0);
        if (HAS(V_VOLUME_PATHS)) tau += volumes_depth_along(a, p - light.pos_range.xyz, 1.0);
        transmittance = exp_depth(-tau);
    }
    return att * transmittance;
}

// Each light's in-scatter is split by the distance r from it into a near field, weight
// w(r) = (1 - r^2 / R^2)^2 inside the radius R, and a far field, weight 1 - w. The froxels
// integrate the far field, which is smooth at their scale (its 1/r^2 times 1 - w stays
// below 2 / R^2); the near_lights pass integrates the near field along each pixel's own
// ray, where the peak a froxel column cannot resolve is (docs/light-cores.md). The two
// weights sum to 1 at every point, so nothing is counted twice or left out.
// R: near_radius in fog_common.hlsli (the light bins list by it too).

// The near field's weight w at squared distance r2 from a light of near radius R.
float near_weight(float r2, float R)
{
    float u = r2 / max(R * R, 1e-30);
    return u < 1.0 ? (1.0 - u) * (1.0 - u) : 0.0;
}

// The far field's (1 - w) / r^2 at squared distance r2, without a division by r2: inside R
// 1 - w = u (2 - u) with u = r2 / R^2, so (1 - w) / r^2 = (2 - u) / R^2, finite on the light.
float far_over_r2(float r2, float R)
{
    float u = r2 / max(R * R, 1e-30);
    return u < 1.0 ? (2.0 - u) / (R * R) : 1.0 / r2;
}
#endif

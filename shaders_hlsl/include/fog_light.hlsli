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
#endif

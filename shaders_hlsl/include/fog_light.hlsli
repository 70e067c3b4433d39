// A local light's attenuation at a point, shared by density + lighting and the
// per-pixel ray march: range window, spot cone, shadow map, dimming by the medium.
#ifndef BRUME_FOG_LIGHT
#define BRUME_FOG_LIGHT
#include "fog_common.hlsli"
#include "fog_light_shadow.hlsli"
#include "fog_media.hlsli"

// Radiance-per-intensity factor of light `light` at p without 1/r^2: range window, spot
// cone, shadow, and the medium's extinction between the light and p (noise through the
// extinction volume, fog volumes in closed form), per channel. With `given`, the fog
// volumes' optical depth between the light and p is paths_tau (density + lighting finds it
// once per light and segment) instead of their chords, and what density noise adds is
// grid_tau instead of the extinction volume's four fetches.
float3 light_factor_paths(LocalLight light, float3 p, bool given, float3 paths_tau, float3 grid_tau)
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
        if (HAS(V_MEDIA_GRID)) tau = max(tau + (given ? grid_tau : grid_depth_between(a, p - fog.cam_pos.xyz)), 0.0);
        if (HAS(V_VOLUME_PATHS)) tau += given ? paths_tau : volumes_depth_along(a, p - light.pos_range.xyz, 1.0);
        transmittance = exp_depth(-tau);
    }
    return att * transmittance;
}

// light_factor_paths with the fog volumes' chords found here.
float3 light_factor(LocalLight light, float3 p)
{
    return light_factor_paths(light, p, false, 0.0, 0.0);
}

// The part of [t0, t1] of the ray o + v t (v unit) inside a spot light's outer cone, where
// light_factor's cone is not 0: integrating over only that part puts every node where the
// light is, where nodes spread over the whole segment mostly missed a narrow cone near its
// apex (a flashlight seen from behind). A cone is convex, so the part is one interval. Its
// ends are t0, t1 or roots of (d.a)^2 = cos^2 |d|^2, d = o + v t - light; which pieces
// between them are inside is tested at their midpoints, which also tells the cone from its
// mirror image (the squared equation has both). Returned as (start, end): [t0, t1] for a
// point light, end <= start when the ray misses the cone there.
float2 spot_cone_clip(LocalLight light, float3 o, float3 v, float t0, float t1)
{
    if (!HAS(V_SPOT_LIGHTS) || light.intensity.w < 0.5 || !(t1 > t0)) return float2(t0, t1);
    float3 a = light.spot_dir.xyz;
    float c = light.spot_dir.w;
    float3 w = o - light.pos_range.xyz;
    float wa = dot(w, a), va = dot(v, a);
    float A = va * va - c * c, B = 2.0 * (wa * va - c * c * dot(w, v)), C = wa * wa - c * c * dot(w, w);
    float disc = B * B - 4.0 * A * C;
    float r1 = t0, r2 = t0;
    if (abs(A) > 1e-8 && disc > 0.0)
    {
        // The two roots without cancellation: q / A and C / q.
        float q = -0.5 * (B + (B < 0.0 ? -sqrt(disc) : sqrt(disc)));
        r1 = q / A;
        r2 = q != 0.0 ? C / q : r1;
    }
    else if (abs(A) > 1e-8)
    {
        // A ray through the apex has a double root there, which rounding can turn into
        // disc <= 0; a ray that misses has every piece outside either way.
        r1 = -B / (2.0 * A);
        r2 = r1;
    }
    else if (B != 0.0)
    {
        r1 = -C / B;  // the ray parallel to the cone's side: one root
        r2 = r1;
    }
    float e[4] = { t0, clamp(min(r1, r2), t0, t1), clamp(max(r1, r2), t0, t1), t1 };
    float lo = t1, hi = t0;
    [unroll] for (int k = 0; k < 3; ++k)
    {
        float3 d = w + v * (0.5 * (e[k] + e[k + 1]));
        bool inside = e[k + 1] > e[k] && dot(d, a) >= c * length(d);
        lo = inside ? min(lo, e[k]) : lo;
        hi = inside ? max(hi, e[k + 1]) : hi;
    }
    return float2(lo, hi);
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

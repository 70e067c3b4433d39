// Host: plain surface shading, radiance = albedo/pi * E_sun * T_sun * cos * shadow + albedo * L_ambient
// (Lambertian under a sun and a uniform sky). Shadows from the cascade depth atlas.
// The constants as a storage buffer, as the fog's passes (fog_common.hlsli says why).
#define FOG_CONSTANTS_STORAGE
#define FOG_CONSTANTS_IN_PLACE  // a few members per pixel: read where used (fog_common.hlsli)
#include "fog_common.hlsli"

[[vk::binding(1, 0)]] Texture2D<float> cascades;  // D32 atlas, light depth

struct PsIn
{
    [[vk::location(0)]] float3 world : TEXCOORD0;
    [[vk::location(1)]] float3 normal : NORMAL;
    [[vk::location(2)]] float3 albedo : COLOR0;
};

float sun_shadow(float3 p, float3 n)
{
    if ((fog.screen.z & FLAG_SUN_SHADOWS) == 0u) return 1.0;
    float z = dot(p - fog.cam_pos.xyz, fog.cam_fwd.xyz);
    uint w, h;
    cascades.GetDimensions(w, h);
    for (uint i = 0; i < fog.screen.w; ++i)
    {
        if (z > fog.cascade_far[i]) continue;
        float4 p1 = float4(p + n * 0.05, 1.0);
        float3 s = float3(dot(fog.cascade_rows[3 * i], p1), dot(fog.cascade_rows[3 * i + 1], p1),
                          dot(fog.cascade_rows[3 * i + 2], p1));
        if (any(s.xy < 0.0) || any(s.xy > 1.0)) continue;
        int2 texel = int2(min((float(i) + s.x) / float(fog.screen.w) * float(w), float(w - 1)), min(s.y * float(h), float(h - 1)));
        return cascades.Load(int3(texel, 0)) + 1e-3 < s.z ? 0.0 : 1.0;
    }
    return 1.0;
}

float4 main(PsIn i) : SV_Target0
{
    FOG_LOAD_CONSTANTS();
    // Two-sided: the normal that faces the camera.
    float3 n = normalize(i.normal);
    if (dot(n, fog.cam_pos.xyz - i.world) < 0.0) n = -n;
    float3 radiance = i.albedo * fog.ambient.rgb;
    if ((fog.screen.z & FLAG_SUN) != 0u)
    {
        float cos_sun = saturate(dot(n, fog.sun_dir.xyz));
        // The same sun the fog sees: dimmed by the medium on its way in when the scene asks.
        radiance += i.albedo / PI * fog.sun_illum.rgb * cos_sun * sun_shadow(i.world, n) * sun_transmittance(i.world);
    }
    return float4(radiance, 1.0);
}

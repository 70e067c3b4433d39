// Density + lighting: one thread per froxel. Writes the in-scattered source J (radiance
// per metre, before extinction along the view ray) and the extinction sigma_t of the cell.
#include "fog_common.hlsli"

[[vk::binding(1, 0)]] StructuredBuffer<LocalLight> lights;
[[vk::binding(2, 0)]] Texture2D<float> esm_atlas;       // filtered light depth, log space
[[vk::binding(3, 0)]] SamplerState linear_clamp;
[[vk::binding(4, 0)]] RWTexture3D<float4> out_source;   // rgb J (W/(m^3 sr)), a unused
[[vk::binding(5, 0)]] RWTexture3D<float4> out_extinction; // rgb sigma_t (1/m)

// ESM visibility of the sun at p (view depth z); 1 outside every cascade.
float sun_visibility(float3 p, float z)
{
    if ((fog.screen.z & FLAG_SUN_SHADOWS) == 0u) return 1.0;
    for (uint i = 0; i < fog.screen.w; ++i)
    {
        if (z > fog.cascade_far[i]) continue;
        float4 p1 = float4(p, 1.0);
        float3 s = float3(dot(fog.cascade_rows[3 * i], p1), dot(fog.cascade_rows[3 * i + 1], p1),
                          dot(fog.cascade_rows[3 * i + 2], p1));
        if (any(s.xy < 0.0) || any(s.xy > 1.0)) continue;
        // Bilinear filtering in the exponential domain, like the downsample and blur: the
        // four filtered depths o are combined as visibility = sum w e^(c (o - receiver)),
        // evaluated around their maximum so nothing overflows. (Hardware bilinear on the
        // stored log values would be a geometric mean of visibilities: darker, harder.)
        float c = esm_exponent(i);
        uint tiles = fog.screen.w;
        int tile_w = int(fog.shadow_atlas.x) / int(tiles);
        int2 lo = int2(int(i) * tile_w, 0);
        int2 hi = int2(int(i) * tile_w + tile_w - 1, int(fog.shadow_atlas.y) - 1);
        float2 pos = float2((float(i) + s.x) * float(tile_w), s.y * fog.shadow_atlas.y) - 0.5;
        int2 base = int2(floor(pos));
        float2 f = pos - float2(base);
        float o00 = esm_atlas.Load(int3(clamp(base, lo, hi), 0));
        float o10 = esm_atlas.Load(int3(clamp(base + int2(1, 0), lo, hi), 0));
        float o01 = esm_atlas.Load(int3(clamp(base + int2(0, 1), lo, hi), 0));
        float o11 = esm_atlas.Load(int3(clamp(base + int2(1, 1), lo, hi), 0));
        float m = max(max(o00, o10), max(o01, o11));
        float sum = (1.0 - f.x) * (1.0 - f.y) * exp(c * (o00 - m)) + f.x * (1.0 - f.y) * exp(c * (o10 - m))
                  + (1.0 - f.x) * f.y * exp(c * (o01 - m)) + f.x * f.y * exp(c * (o11 - m));
        float receiver = min(s.z, 1.0);
        return saturate(exp(c * (m - receiver)) * sum);
    }
    return 1.0;
}

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    if (any(id >= fog.volume.xyz)) return;
    float2 uv = (float2(id.xy) + 0.5) / float2(fog.volume.xy);
    float3 dir = ray_dir(uv);
    float3 view = normalize(dir);
    float z = slice_boundary_depth(float(id.z) + 0.5);
    float3 p = fog.cam_pos.xyz + dir * z;
    float rel = density_at(p);
    float3 sigma_s = fog.scattering.rgb * rel;
    float3 sigma_t = fog.extinction.rgb * rel;
    float g = fog.scattering.w;
    float3 radiance = fog.ambient.rgb;  // uniform sky: the phase integrates to 1
    if ((fog.screen.z & FLAG_SUN) != 0u && rel > 0.0)
    {
        // light travels along -sun_dir; toward the camera is -view
        float cos_theta = dot(fog.sun_dir.xyz, view);
        radiance += fog.sun_illum.rgb * phase_hg(g, cos_theta) * sun_visibility(p, z) * sun_transmittance(p);
    }
    for (uint i = 0; i < fog.volume.w && rel > 0.0; ++i)
    {
        LocalLight light = lights[i];
        float3 to_light = light.pos_range.xyz - p;
        float r2 = max(dot(to_light, to_light), 1e-4);
        float3 l = to_light * rsqrt(r2);
        float atten = 1.0 / r2;
        if (light.pos_range.w > 0.0)
        {
            float x = r2 / (light.pos_range.w * light.pos_range.w);
            float window = saturate(1.0 - x * x);
            atten *= window * window;
        }
        if (light.intensity.w > 0.5)
            atten *= smoothstep(light.spot_dir.w, light.spot_extra.x, dot(light.spot_dir.xyz, -l));
        radiance += light.intensity.rgb * atten * phase_hg(g, dot(l, view));
    }
    out_source[id] = float4(sigma_s * radiance, 0.0);
    out_extinction[id] = float4(sigma_t, 0.0);
}

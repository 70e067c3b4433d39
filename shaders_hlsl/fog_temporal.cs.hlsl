// Temporal reprojection: one thread per froxel. Density + lighting took one node per cell
// along its segment at this frame's offset (Halton, rotated per cell); here each cell's
// source J and extinction are blended with the history, fetched where this cell's centre
// was in last frame's volume (the previous camera), so over frames a cell averages many
// nodes along its segment.
//
// The history carries, per cell, a coverage (next_source.a: 1 where the cell was computed,
// 0 where the early out skipped it) and the frames it holds (next_extinction.a). The
// trilinear fetch averages both with the values, so the reprojected history is the mean
// over the computed neighbours only (a skipped cell behind a wall never darkens the one in
// front), its weight scales with their coverage, and a cell's weight is the running mean's
// n / (n + 1) until it reaches the set weight. History that falls outside last frame's
// volume, or is not finite, is dropped; nothing non-finite is ever written into it.
//
// Lights that changed since last frame (moved, switched, re-aimed: the plugin compares the
// packed light table, fog.temporal.w pairs of old and new slots in changed_lights) make the
// history of the cells they light wrong. Each pair's change of in-scattering at the cell is
// estimated unshadowed and undimmed (an upper bound, I phase window cone / (r^2 + s^2), times
// the cell's sigma_s), and the history's weight falls as e^(-change / (0.02 J)): a cell whose
// light changed by more than a few percent of its source starts again from this frame.
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_common.hlsli"

[[vk::binding(1, 0)]] RWTexture3D<float4> io_source;      // this frame's J, blended in place
[[vk::binding(2, 0)]] RWTexture3D<float4> io_extinction;  // this frame's sigma_t, blended in place
[[vk::binding(3, 0)]] Texture3D<float4> history_source;
[[vk::binding(4, 0)]] Texture3D<float4> history_extinction;
[[vk::binding(5, 0)]] SamplerState linear_clamp;
[[vk::binding(6, 0)]] RWTexture3D<float4> next_source;    // the history next frame reads
[[vk::binding(7, 0)]] RWTexture3D<float4> next_extinction;
[[vk::binding(8, 0)]] StructuredBuffer<LocalLight> changed_lights;  // (old, new) per changed slot

// Unshadowed, undimmed radiance per unit sigma_s light `l` sends toward the camera from p
// (view direction -to_camera), the lateral softening s as in density + lighting.
float3 light_estimate(LocalLight l, float3 p, float3 to_camera, float s)
{
    if (l.pos_range.w < 0.0) return 0.0;  // an empty slot
    float3 d = l.pos_range.xyz - p;
    float r2 = dot(d, d);
    float att = 1.0;
    if (l.pos_range.w > 0.0)
    {
        float x = r2 / (l.pos_range.w * l.pos_range.w);
        float window = saturate(1.0 - x * x);
        att = window * window;
    }
    float3 dir = d * rsqrt(max(r2, 1e-30));
    if (l.intensity.w > 0.5) att *= smoothstep(l.spot_dir.w, l.spot_extra.x, dot(l.spot_dir.xyz, -dir));
    return l.intensity.rgb * (att * phase_hg_dirs(fog.scattering.w, -dir, to_camera) / (r2 + s * s));
}

float lum(float3 c) { return dot(c, float3(0.2126, 0.7152, 0.0722)); }

bool finite4(float4 v) { return all(v == v) && all(abs(v) < 3.0e38); }

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    if (any(id >= fog.volume.xyz)) return;
    float4 j = io_source[id];
    float3 e = io_extinction[id].rgb;
    bool computed = j.a > 0.5;  // not skipped by the early out
    if (!finite4(j) || !all(e == e && abs(e) < 3.0e38)) { j = float4(0.0, 0.0, 0.0, 1.0); e = 0.0; }
    float weight = 0.0;
    float3 hj = 0.0, he = 0.0;
    if (fog.temporal.x > 0.0 && computed)
    {
        // The cell's centre in the world, then in last frame's froxel coordinates.
        float3 p, c;
        float z;
        bool in_front = previous_coords(id, p, z, c);
        float moved = cells_moved(id, c, in_front);
        if (moved < 1e29)
        {
            float4 hs = history_source.SampleLevel(linear_clamp, c, 0);
            float4 hx = history_extinction.SampleLevel(linear_clamp, c, 0);
            float coverage = hs.a;
            if (finite4(hs) && finite4(hx) && coverage > 1e-3)
            {
                hj = hs.rgb / coverage;
                he = hx.rgb / coverage;
                float n = hx.a / coverage;  // frames the history holds
                // The history moved by this many cells: each resample blurs it by up to
                // half a cell, so a moving view trusts it less (1 / (1 + cells moved)).
                weight = min(fog.temporal.x, n / (n + 1.0)) * coverage / (1.0 + moved);
                uint changed = uint(fog.temporal.w);
                if (changed > 0u && weight > 0.0)
                {
                    // sigma_s of the cell: its sigma_t times the global medium's albedo.
                    float albedo = lum(fog.extinction.rgb) > 0.0 ? lum(fog.scattering.rgb) / lum(fog.extinction.rgb) : 1.0;
                    float sigma_s = lum(max(e, he)) * albedo;
                    float3 to_camera = normalize(fog.cam_pos.xyz - p);
                    float s = 0.5 * z * length(fog.cam_right.xyz) / float(fog.volume.x);
                    float change = 0.0;
                    for (uint k = 0u; k < changed; ++k)
                        change += lum(abs(light_estimate(changed_lights[2u * k + 1u], p, to_camera, s)
                                          - light_estimate(changed_lights[2u * k], p, to_camera, s)));
                    float source = max(max(lum(j.rgb), lum(hj)), 1e-30);
                    weight *= exp(-sigma_s * change / (0.02 * source));
                }
            }
        }
    }
    float3 js = lerp(j.rgb, hj, weight);
    e = lerp(e, he, weight);
    // The frames this cell now holds: the running mean's n + 1 at weight n / (n + 1).
    float frames = computed ? 1.0 / (1.0 - weight) : 0.0;
    float coverage = computed ? 1.0 : 0.0;
    io_source[id] = float4(js, coverage);
    io_extinction[id] = float4(e, 0.0);
    float4 next_j = float4(js * coverage, coverage);
    float4 next_e = float4(e * coverage, frames);
    // The stability suite's test hook: NaN stored in every other texel of the history, so
    // next frame's fetch meets it through the trilinear filter as corrupted memory would.
    if ((fog.screen.z & FLAG_POISON_HISTORY) != 0u && ((id.x + id.y + id.z) & 1u) == 0u)
    {
        next_j = asfloat(0x7fc00000u).xxxx;
        next_e = next_j;
    }
    next_source[id] = next_j;
    next_extinction[id] = next_e;
}

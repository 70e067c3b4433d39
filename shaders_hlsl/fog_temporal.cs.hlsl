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
// A moving view (V_VIEW_MOVED, its own pipeline) lands each cell between last frame's texel centres. Where
// the history moved by more than HISTORY_MOVED cells, it is resampled with a Catmull-Rom
// filter across the slice, which does not blur it the way the trilinear fetch does every
// frame, then clamped to the range of this frame's J and sigma_t over the cell and its six
// neighbours, so nothing carried across a shaft's edge or a wall stays. A heterogeneous
// cell (a fog volume or noise in it; fog_inject.cs marks it with alpha 2) starts again
// instead. The history and this frame's volumes are separate, so the neighbours read are
// this frame's: the blend goes to the history pair this frame writes, which scatter and
// apply read.
//
// Lights that changed since last frame (moved, switched, re-aimed: the plugin compares the
// packed light table, fog.temporal.w pairs of old and new slots in changed_light_table) make the
// history of the cells they light wrong. Each pair's change of in-scattering at the cell is
// estimated unshadowed and undimmed (an upper bound, I phase window cone / (r^2 + s^2), times
// the cell's sigma_s), and the history's weight falls as e^(-change / (0.02 J)): a cell whose
// light changed by more than a few percent of its source starts again from this frame.
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_common.hlsli"
#include "fog_history.hlsli"

[[vk::binding(1, 0)]] Texture3D<float4> this_source;      // this frame's J (density + lighting)
[[vk::binding(2, 0)]] Texture3D<float4> this_extinction;  // this frame's sigma_t
[[vk::binding(3, 0)]] Texture3D<float4> history_source;
[[vk::binding(4, 0)]] Texture3D<float4> history_extinction;
[[vk::binding(5, 0)]] SamplerState linear_clamp;
[[vk::binding(6, 0)]] RWTexture3D<float4> next_source;    // the blend: scatter's input, next frame's history
[[vk::binding(7, 0)]] RWTexture3D<float4> next_extinction;
// (old, new) per changed slot, four texels a light (light_from_table): a loop runs its body
// once even with no changed light on lavapipe, and the storage buffer's lane-by-lane reads
// there cost every still frame (docs/frame-plan.md, "Tables as texel buffers").
[[vk::binding(8, 0)]] Buffer<float4> changed_light_table;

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

// A cell whose history moved trusts it less: its weight is divided by 1 + MOTION_K cells
// moved. 2 since the sharp resample and the clamp (1 before); docs/temporal.md has the
// values measured.
static const float MOTION_K = 2.0;

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    if (any(id >= fog.volume.xyz)) return;
    float4 j = this_source.Load(int4(id, 0));
    float3 e = this_extinction.Load(int4(id, 0)).rgb;
    // The checkerboard (a still view with no changed light, FogSettings::checkerboard): a
    // cell density + lighting left out this frame keeps its history whole, and takes its
    // neighbours' mean as this frame's estimate where it has no history to keep.
    // Behind the frame's flag, which lavapipe skips when off (docs/toolchain.md).
    bool computed_here = true;
    if ((fog.screen.z & FLAG_CHECKERBOARD) != 0u)
    {
        computed_here = column_computed(id.xy);
        float4 mean_j;
        float3 mean_e;
        row_mean(this_source, this_extinction, id, mean_j, mean_e);
        j = computed_here ? j : mean_j;
        e = computed_here ? e : mean_e;
    }
    bool computed = j.a > 0.5;  // not skipped by the early out
    if (!finite4(j) || !finite4(float4(e, 0.0))) { j = float4(0.0, 0.0, 0.0, 1.0); e = 0.0; }
    float weight = 0.0;
    float3 hj = 0.0, he = 0.0;
    // The cell's centre in the world, then in last frame's froxel coordinates.
    float3 p = 0.0, c = 0.0;
    float z = 0.0, moved = 1e30, history_coverage = 0.0, held = 0.0;
    if (fog.temporal.x > 0.0 && computed)
    {
        bool in_front = previous_coords(id, p, z, c);
        moved = cells_moved(id, c, in_front);
        if (moved < 1e29)
        {
            // A still view (the camera rows equal last frame's) takes every cell back to its
            // own texel's centre, where the trilinear fetch returns that texel: it is loaded
            // instead: lavapipe's two trilinear 3D fetches were a third of this pass (default
            // 640x360: 55-63 -> 37.5 ms), and with its 8-bit filter weights a fetch at a texel
            // centre also mixed in a little of the neighbours every frame (docs/temporal.md).
            float4 hs, hx;
            if (HAS(V_VIEW_MOVED))
            {
                hs = history_source.SampleLevel(linear_clamp, c, 0);
                hx = history_extinction.SampleLevel(linear_clamp, c, 0);
            }
            else
            {
                hs = history_source.Load(int4(id, 0));
                hx = history_extinction.Load(int4(id, 0));
            }
            // The stability suite's test hook: every fetch meets NaN, as one from a history
            // with NaN in every other texel does through the trilinear filter.
            if ((fog.screen.z & FLAG_POISON_HISTORY) != 0u) { hs = asfloat(0x7fc00000u).xxxx; hx = hs; }
            float coverage = hs.a;
            if (finite4(hs) && finite4(hx) && coverage > 1e-3)
            {
                hj = hs.rgb / coverage;
                he = hx.rgb / coverage;
                history_coverage = coverage;
                float n = hx.a / coverage;  // frames the history holds
                // The history moved by this many cells: each resample blurs it, so a moving
                // view trusts it less (1 / (1 + MOTION_K cells moved)).
                weight = min(fog.temporal.x, n / (n + 1.0)) * coverage / (1.0 + MOTION_K * moved);
                held = n;
            }
        }
    }
    // The next two blocks sit behind conditions the whole frame shares, outside the per-cell
    // ones, so a GPU skips them in a still frame or one with no changed light. lavapipe
    // does not skip this first one: it costs its 5 taps and 12 loads in every frame, about
    // 10 calibration dispatches (docs/temporal.md).
    // A moving view, in a cell whose history moved as far as density + lighting's centred
    // node takes (fog_inject.cs).
    // A specialization constant, not the frame's flag: lavapipe runs an if's block whatever
    // its condition (docs/toolchain.md), so a still frame gets a pipeline without it.
    if (HAS(V_VIEW_MOVED))
    {
        if (weight > 0.0 && moved > HISTORY_MOVED)
        {
            // A heterogeneous cell (alpha 2: a fog volume or noise in it) starts again: its
            // J is its own segment's, J / w_mean with the segment's optical depth, which a
            // history resampled from other segments does not carry.
            if (j.a > 1.5)
                weight = 0.0;
            else
            {
                if (history_coverage > 0.999)
                {
                    float4 sharp = history_sharp(history_source, linear_clamp, c);
                    if (finite4(sharp) && sharp.a > 0.999) hj = max(sharp.rgb / sharp.a, 0.0);
                }
                float3 lo_j, hi_j, lo_e, hi_e;
                neighbour_range(this_source, this_extinction, id, j.rgb, e, lo_j, hi_j, lo_e, hi_e);
                hj = clamp(hj, lo_j, hi_j);
                he = clamp(he, lo_e, hi_e);
            }
        }
    }
    // A cell the checkerboard left out: its history is its own, from its last computed
    // frame one frame ago, and is kept whole (the neighbours' mean would blur it).
    bool kept = !computed_here && weight > 0.0;
    weight = kept ? 1.0 : weight;
    uint changed = uint(fog.temporal.w);
    if (changed > 0u)
    {
        if (weight > 0.0)
        {
            // sigma_s of the cell: its sigma_t times the global medium's albedo.
            float albedo = lum(fog.extinction.rgb) > 0.0 ? lum(fog.scattering.rgb) / lum(fog.extinction.rgb) : 1.0;
            float sigma_s = lum(max(e, he)) * albedo;
            float3 to_camera = normalize(fog.cam_pos.xyz - p);
            float s = 0.5 * z * length(fog.cam_right.xyz) / float(fog.volume.x);
            float change = 0.0;
            for (uint k = 0u; k < changed; ++k)
                change += lum(abs(light_estimate(light_from_table(changed_light_table, 2u * k + 1u), p, to_camera, s)
                                  - light_estimate(light_from_table(changed_light_table, 2u * k), p, to_camera, s)));
            float source = max(max(lum(j.rgb), lum(hj)), 1e-30);
            weight *= exp(-sigma_s * change / (0.02 * source));
        }
    }
    float3 js = lerp(j.rgb, hj, weight);
    e = lerp(e, he, weight);
    // The frames this cell now holds: the running mean's n + 1 at weight n / (n + 1).
    // A left-out cell with no history to keep holds its neighbours' mean as a stand-in, not
    // a sample of its own: 0 frames, so the next frame (which computes it) replaces it whole
    // instead of averaging the blur in (a history lost to NaN: the stability suite).
    float frames = computed ? (weight >= 1.0 ? held : 1.0 / (1.0 - weight)) : 0.0;
    frames = (!computed_here && weight <= 0.0) ? 0.0 : frames;
    float coverage = computed ? 1.0 : 0.0;
    // Stored with its coverage (a skipped cell holds zeros), as scatter reads it and as the
    // next frame's trilinear fetch averages it.
    next_source[id] = float4(js * coverage, coverage);
    next_extinction[id] = float4(e * coverage, frames);
}

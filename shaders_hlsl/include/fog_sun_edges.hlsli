// Sharp sun shafts in the apply (V_SUN_EDGES, docs/sun-edges.md). The froxels look up the
// sun's shadow along each column's centre ray, and the apply blends four columns, so a
// shadow edge narrower than a column is smeared over two of them: a pillar's shadow seen
// along its length, the sharpest thing in a shafts scene, read as a lit ramp.
// Where the four columns' in-scatter differs, the pixel probes the sun's shadow along its
// own ray, and reads the four column rays' at the same depths from the sun columns' table
// (fog_sun_columns.cs.hlsl, linear between its entries). Each column's share of the
// filter is then cut by how much more (or less) sunlight its ray sees than the pixel's
// does: a joint bilateral filter whose guide is the sun's visibility itself. The result
// stays a blend of the four columns, so it never leaves their range.
#ifndef BRUME_FOG_SUN_EDGES
#define BRUME_FOG_SUN_EDGES
#include "fog_apply.hlsli"
#include "fog_media.hlsli"

// Probes along the pixel's ray, at equal steps over its stretch inside the medium. A
// coarse first look at 4 of them, stopping pixels whose columns agree with them there,
// missed narrow shadows (god_rays 1.13% -> 1.27%).
#define SUN_EDGE_PROBES 16
// A column whose ray sees sunlit in-scatter differing from the pixel's by this share of
// the blend keeps half its weight (w / (1 + x^2), x = difference / (share * blend)).
#define SUN_EDGE_SHARE 0.15
// Columns whose in-scatter differs by less than this share of their blend are left as
// they are: no probe could move the blend by more.
#define SUN_EDGE_SPREAD 0.1

[[vk::binding(23, 0)]] Buffer<float> sun_columns;  // fog_sun_columns.cs's table, as R32F texels

// Column c's sun visibility between table entries k and k + 1 (weight f on k + 1).
float column_sun(int2 c, int k, float f)
{
    uint i = sun_column_index(uint2(c), uint(k));
    float a = sun_columns.Load(int(i)), b = sun_columns.Load(int(i + fog.volume.x * fog.volume.y));
    return a + (b - a) * f;
}

// The four columns the volume's linear filter blends at a pixel: their in-scatter at its
// depth, their filter weights and their entries in the sun columns' table.
struct SunEdgeColumns
{
    float3 sc[4];
    float w[4];
    int2 idx[4];
};

// Whether the sun edges run this frame: compiled in by the plan's variant, and on by the
// frame's flags (a GPU skips on those; lavapipe runs an if's block masked whatever they say).
bool sun_edges_on()
{
    return HAS(V_SUN_EDGES) && (fog.screen.z & FLAG_SUN_SHADOWS) != 0u && (fog.screen.z & FLAG_SUN) != 0u;
}

// The columns at uv and view depth z, read with two texel loads each (the slices either
// side of z), and the plain lookup they make: the volumes' trilinear filter is the
// columns' bilinear blend of q and tau, so fog_lookup's own sample is the same sum. Four
// loads of two texels cost lavapipe less than the five emulated trilinear samples they
// replace.
FogSample sun_edge_columns(Texture3D<float4> q_vol, Texture3D<float4> tau_vol, float2 uv, float view_depth,
                           out SunEdgeColumns cols)
{
    float2 cuv[4];
    filter_columns(uv, cuv, cols.w);
    float sec = length(ray_dir(uv));
    float4 coord = fog_coord(uv, view_depth);  // the depth part is every column's
    int n = int(fog.volume.z);
    float pos = coord.z * float(n) - 0.5;  // between slice centres
    int s0 = clamp(int(floor(pos)), 0, n - 1);
    int s1 = min(s0 + 1, n - 1);
    float f = saturate(pos - float(s0));
    float3 q = 0.0, tau = 0.0;
    [unroll] for (int c = 0; c < 4; ++c)
    {
        int2 xy = int2(cuv[c] * float2(fog.volume.xy));
        cols.idx[c] = xy;
        float4 a = q_vol.Load(int4(xy, s0, 0)), b = q_vol.Load(int4(xy, s1, 0));
        float3 qc = lerp(a.rgb, b.rgb, f);
        float3 tc = HAS(V_CHROMATIC) ? lerp(tau_vol.Load(int4(xy, s0, 0)).rgb, tau_vol.Load(int4(xy, s1, 0)).rgb, f)
                                     : lerp(a.aaa, b.aaa, f);
        tc *= coord.w * sec;
        cols.sc[c] = qc * one_minus_exp(tc);
        q += cols.w[c] * qc;
        tau += cols.w[c] * tc;
    }
    FogSample r;
    r.transmittance = exp_depth(-tau);
    r.inscatter = q * one_minus_exp(tau);
    return r;
}

// The apply's in-scatter s_path at uv and view depth z, rescaled by the re-weighed blend
// of the four columns over their plain blend.
float3 sun_edge_inscatter(SunEdgeColumns cols, float2 uv, float view_depth, float3 s_path)
{
    float3 dir = ray_dir(uv);
    float sec = length(dir);
    float3 blend = 0.0;
    float lo = 1e30, hi = 0.0;
    [unroll] for (int c = 0; c < 4; ++c)
    {
        blend += cols.w[c] * cols.sc[c];
        lo = min(lo, cols.sc[c].g);
        hi = max(hi, cols.sc[c].g);
    }
    // A loop of no probes where the columns agree: lavapipe runs both sides of a branch but
    // leaves a loop no lane is in.
    int probes = hi - lo > SUN_EDGE_SPREAD * blend.g ? SUN_EDGE_PROBES : 0;
    float3 view = dir / sec;
    float z_end = clamp(view_depth, 0.0, fog.cam_fwd.w);
    // The probes cover the stretch of the ray inside the medium's bounds.
    float z_lo = 0.0, z_hi = z_end;
    if (HAS(V_BOUNDED) && (fog.screen.z & FLAG_BOUNDED) != 0u)
    {
        float2 t = ray_box(fog.cam_pos.xyz, dir, fog.bounds_min.xyz, fog.bounds_max.xyz);
        z_lo = clamp(t.x, 0.0, z_end);
        z_hi = clamp(t.y, z_lo, z_end);
    }
    float ds[4] = { 0.0, 0.0, 0.0, 0.0 };  // sunlit in-scatter, the pixel's minus column c's
    float scale = SUN_EDGE_SHARE * max(blend.g, 1e-30);
    float step = (z_hi - z_lo) * sec / float(SUN_EDGE_PROBES);
    float tau_cam = 0.0;  // the camera's optical depth to the probes' stretch start (g)
    for (int k = 0; k < probes; ++k)
    {
        float z = lerp(z_lo, z_hi, (float(k) + 0.5) / float(SUN_EDGE_PROBES));
        float3 r = dir * z;
        float3 p = fog.cam_pos.xyz + r;
        MediumPoint m = medium_at(r, p, view, 0xffffffffu);
        // The camera's transmittance to the probe from the probes' own extinction (midpoint
        // rule): it only weighs the guide, and a froxel lookup a probe (an emulated
        // trilinear sample) was a quarter of god_rays' apply on lavapipe.
        float half_depth = 0.5 * m.sigma_t.g * step;
        float camera = exp(-(tau_cam + half_depth));
        tau_cam += 2.0 * half_depth;
        float u = fog.sun_illum.g * m.scatter_sun.g * sun_transmittance_any(r, p).g * camera * step;
        float own = sun_visibility(p, z);
        float e = slice_of_depth(z) * float(SUN_COLUMN_STEPS);
        int k0 = min(int(e), int(fog.volume.z * SUN_COLUMN_STEPS) - 1);
        [unroll] for (int c = 0; c < 4; ++c) ds[c] += u * (own - column_sun(cols.idx[c], k0, e - float(k0)));
    }
    float3 sum = 0.0;
    float wsum = 0.0;
    [unroll] for (int c2 = 0; c2 < 4; ++c2)
    {
        float x = ds[c2] / scale;
        float wc = cols.w[c2] / (1.0 + x * x);
        sum += wc * cols.sc[c2];
        wsum += wc;
    }
    float3 reweighed = sum / max(wsum, 1e-30);
    return s_path * choose3(blend > 1e-30, reweighed / max(blend, 1e-30), float3(1.0, 1.0, 1.0));
}
#endif

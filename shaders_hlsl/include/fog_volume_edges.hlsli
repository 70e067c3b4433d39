// Sharp fog-volume edges in the apply. The froxels hold a volume's optical depth along
// their column rays, and the apply's bilinear filter mixes four columns, so a volume's
// silhouette is a ramp a froxel column wide. Per pixel, the volumes near its ray add the
// difference between their chords along the pixel's own ray and the same chords along the
// four column rays, mixed with the filter's weights: what the froxels hold of the volumes
// is swapped for the exact value, the rest of the medium is left as it is.
// The in-scatter follows over the depths [za, zb] those chords span (volume_edge_fog).
// With V_VOLUME_SOURCE the pixel's own medium there meets the froxels' local source per
// unit extinction, read in 3D slice by slice (volume_source_inscatter). Without it (async
// compute) the froxels' S and T at za and zb give one mean source per unit opacity, and
// the pixel's exact optical depth over [za, zb] turns it into S. What lies behind zb is
// dimmed by the pixel's own volumes.
#ifndef BRUME_FOG_VOLUME_EDGES
#define BRUME_FOG_VOLUME_EDGES
#include "fog_apply.hlsli"
#include "fog_media.hlsli"

// The largest optical depth by which the pixel's medium over [za, zb] may fall short of the
// columns' and still raise what lies behind zb (e^60 ~ 1e26: finite times any S).
#define MAX_BEHIND_GAIN 60.0

// What the volumes near a pixel ray change along it, against the four columns.
struct VolumeEdge
{
    float3 correction;  // to the optical depth from the camera to view depth z
    float za, zb;       // the view depths the chords span (za >= zb: no chord)
    uint near;          // the volumes near the pixel ray (bits of the first 32)
};

// The volume edge of the pixel ray through uv (secant sec) to view depth z, for the first
// 32 fog volumes in view.
VolumeEdge volume_edge(float2 uv, float z, float sec)
{
    float3 dir = ray_dir(uv);
    float3 view = dir / sec;
    // The four columns the filter mixes.
    float2 cuv[4];
    float w[4];
    filter_columns(uv, cuv, w);
    // Volumes whose bounding sphere comes within two columns of the pixel ray, in front of
    // z: a loop over their bits, which lavapipe leaves at once when no lane has any.
    float column = 2.0 * length(fog.cam_right.xyz) / float(fog.volume.x);  // width per metre of depth
    uint near = 0u;
    for (uint i = 0; i < min(fog.media.x, 32u); ++i)
    {
        float4 c = fog_volume_table.Load(int(8u * i + 0u));
        float radius = fog_volume_table.Load(int(8u * i + 3u)).w;
        float tc = dot(c.xyz, view);
        float3 off = c.xyz - view * tc;
        float reach = radius + 2.0 * column * max(dot(c.xyz, fog.cam_fwd.xyz) + radius, 0.0);
        if (dot(off, off) < reach * reach && tc + radius > 0.0 && tc - radius < z * sec) near |= 1u << i;
    }
    VolumeEdge e;
    e.correction = 0.0;
    float2 range = float2(1.0, 0.0);  // of the chords, as fractions of z
    for (uint m = near; m != 0u; m &= m - 1u)
    {
        uint i = firstbitlow(m);
        float3 d = dir * z;
        float2 span;
        e.correction += volume_depth_span(i, 0.0, d, 1.0, length(d), span);
        range = float2(min(range.x, span.x), max(range.y, span.y));
        [unroll] for (int k = 0; k < 4; ++k)
        {
            // cuv[k] and w[k] by selects: this loop holds loops, so it stays rolled, and
            // lavapipe reads an array at a loop's index with a branch per entry.
            float2 ck = k == 0 ? cuv[0] : (k == 1 ? cuv[1] : (k == 2 ? cuv[2] : cuv[3]));
            float wk = k == 0 ? w[0] : (k == 1 ? w[1] : (k == 2 ? w[2] : w[3]));
            float3 dc = ray_dir(ck) * z;
            float len_c = length(dc);
            // The froxels store depth per metre of view depth; the pixel reads it times its secant.
            e.correction -= wk * (sec * z / max(len_c, 1e-30)) * volume_depth_span(i, 0.0, dc, 1.0, len_c, span);
            range = float2(min(range.x, span.x), max(range.y, span.y));
        }
    }
    e.za = range.x * z;
    e.zb = range.y * z;
    e.near = near;
    return e;
}

// The in-scatter along the pixel ray through uv (direction dir per unit view depth) over the
// view depths [za, zb], seen through transmittance Ta at za, with the pixel's own medium
// (the global one at each step's middle, the near volumes' chords over each step: their
// faces exact) and the froxels' local source per unit extinction, J / sigma_t, read in 3D
// at each step's middle. J / sigma_t is continuous across a volume's face where J and
// sigma_t are not (a light's radiance does not jump there), so the pixel's own faces make
// the edge. tau_ab: the pixel's optical depth over [za, zb].
float3 volume_source_inscatter(Texture3D<float4> src_vol, Texture3D<float4> ext_vol, SamplerState s,
                               float2 uv, float3 dir, float za, float zb, uint near, float3 Ta,
                               out float3 tau_ab)
{
    // One step per slice (up to MAX_STEPS; more and each step takes several), read at the
    // slice's middle: in depth each step then takes its cell's own J / sigma_t, as the
    // scatter pass does, and a light's peak along the ray is not sampled at a varying phase.
    const float MAX_STEPS = 24.0;
    float ka = slice_of_depth(za), kb = slice_of_depth(zb);
    float per = max(ceil((kb - ka) / MAX_STEPS), 1.0);
    uint steps = uint(ceil((kb - ka) / per));
    float3 sum = 0.0;
    tau_ab = 0.0;
    float z0 = za;
    for (uint k = 0u; k < steps; ++k)
    {
        float z1 = min(slice_boundary_depth(ka + per * float(k + 1u)), zb);
        float3 a = dir * z0;
        float3 d = dir * (z1 - z0);
        float len = length(d);
        float zm = 0.5 * (z0 + z1);
        float3 rm = dir * zm;
        float3 tk = fog.extinction.rgb * global_density(rm, fog.cam_pos.xyz + rm) * len;
        for (uint m = near; m != 0u; m &= m - 1u)
            tk += volume_depth_along(firstbitlow(m), a, d, 1.0, len);
        float3 c = float3(uv, slice_of_depth(zm) / float(fog.volume.z));
        float3 j = src_vol.SampleLevel(s, c, 0).rgb;
        float3 e = ext_vol.SampleLevel(s, c, 0).rgb;
        float3 q = choose3(e > 1e-30, j / max(e, 1e-30), 0.0);
        sum += exp_depth(-tau_ab) * q * one_minus_exp(tk);
        tau_ab += tk;
        z0 = z1;
    }
    return Ta * sum;
}

// S and T at view depth z along the pixel ray through uv, with the volumes' part of the
// optical depth exact for the pixel (VolumeEdge) and the in-scatter over the chords' depths
// rebuilt along the pixel's own medium: from the froxels' local source with
// V_VOLUME_SOURCE (volume_source_inscatter), else from their mean source there.
FogSample volume_edge_fog(Texture3D<float4> q_vol, Texture3D<float4> tau_vol,
                          Texture3D<float4> src_vol, Texture3D<float4> ext_vol, SamplerState s,
                          float2 uv, float z)
{
    float sec = length(ray_dir(uv));
    float zf = clamp(z, 0.0, fog.cam_fwd.w);
    VolumeEdge e = volume_edge(uv, zf, sec);
    float3 q, tau;
    fog_q_tau(q_vol, tau_vol, s, uv, zf, sec, q, tau);
    FogSample f;
    float3 tau_pixel = max(tau + e.correction, 0.0);
    f.transmittance = exp_depth(-tau_pixel);
    if (!(e.zb > e.za) || all(abs(e.correction) < 1e-4))
    {
        f.inscatter = q * one_minus_exp(tau_pixel);
        return f;
    }
    // With the froxels' source: from the slice boundaries around the chords. There the
    // froxels hold their columns' own values, where inside a slice they ramp a face's step.
    float za = e.za, zb = e.zb;
    if (HAS(V_VOLUME_SOURCE))
    {
        za = slice_boundary_depth(floor(slice_of_depth(e.za)));
        zb = min(slice_boundary_depth(min(ceil(slice_of_depth(e.zb)), float(fog.volume.z))), zf);
    }
    float3 qa, ta, qb, tb;
    fog_q_tau(q_vol, tau_vol, s, uv, za, sec, qa, ta);
    fog_q_tau(q_vol, tau_vol, s, uv, zb, sec, qb, tb);
    float3 sa = qa * one_minus_exp(ta), sb = qb * one_minus_exp(tb), sz = q * one_minus_exp(tau);
    float3 Ta = exp_depth(-ta);
    float3 dtau = max(tb - ta, 0.0);
    float3 s_ab, dtau_pixel;  // the pixel's in-scatter and optical depth over [za, zb]
    if (HAS(V_VOLUME_SOURCE))
        s_ab = volume_source_inscatter(src_vol, ext_vol, s, uv, ray_dir(uv), za, zb, e.near, Ta, dtau_pixel);
    else
    {
        // Without it (under async compute): the froxels' mean source per unit opacity over
        // [za, zb], where the columns crossing the volumes weigh the most, then the pixel's
        // own optical depth over it.
        float3 opacity = Ta * one_minus_exp(dtau);
        float3 q_ab = choose3(opacity > 1e-6, max(sb - sa, 0.0) / max(opacity, 1e-30), qb);
        dtau_pixel = max(dtau + e.correction, 0.0);
        s_ab = Ta * q_ab * one_minus_exp(dtau_pixel);
    }
    // Behind zb: the froxels' own in-scatter, dimmed by the pixel's own medium instead.
    // The gain is capped: where the columns cross a volume so dense that their S behind it
    // is 0, e^(their depth - the pixel's) would overflow, and inf * 0 is NaN.
    float3 gain = exp_depth(-max(dtau_pixel - dtau, -MAX_BEHIND_GAIN));
    f.inscatter = sa + s_ab + gain * max(sz - sb, 0.0);
    return f;
}
#endif

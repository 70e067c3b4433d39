// The heterogeneous medium: density noise on the global medium, local fog volumes, the
// extinction volume that dims the sun and the lights through the noise, and the volumes'
// chords in closed form that dim them through the volumes. Positions here are
// camera-relative (r = p - camera), so a camera 1e5 m from the origin loses no digits:
// the noise lattice origin and the volume centres are offset on the CPU in f64. The
// function is the one docs/richer-media.md defines; brume-reference evaluates it in f64.
#ifndef BRUME_FOG_MEDIA
#define BRUME_FOG_MEDIA
#include "fog_common.hlsli"
#include "fog_sun_shadow.hlsli"  // linear_clamp

struct FogVolume
{
    float4 center_shape;   // xyz centre, camera-relative (m), w = 0 box, 1 ellipsoid
    float4 row0_fade;      // rows: camera-relative offset from the centre -> local u (|u| <= 1 inside),
    float4 row1_g;         //   w: edge fade (fraction), Henyey-Greenstein g,
    float4 row2_radius;    //   bounding radius (m)
    float4 sigma_s_tex;    // rgb sigma_s (1/m), w = first texel in density_texels (-1: none)
    float4 sigma_t_nx;     // rgb sigma_t (1/m), w = texels along x
    float4 emission_ny;    // rgb emission (W/(m^3 sr)), w = texels along y
    float4 nz;             // x = texels along z
};

// The visible fog volumes this frame, eight RGBA32F texels a volume in FogVolume's order (a
// uniform texel buffer: on lavapipe a storage buffer read inside control flow goes lane by
// lane, docs/frame-plan.md "Tables as texel buffers").
[[vk::binding(17, 0)]] Buffer<float4> fog_volume_table;

FogVolume volume_from_table(uint i)
{
    FogVolume v;
    v.center_shape = fog_volume_table.Load(int(8u * i));
    v.row0_fade = fog_volume_table.Load(int(8u * i + 1u));
    v.row1_g = fog_volume_table.Load(int(8u * i + 2u));
    v.row2_radius = fog_volume_table.Load(int(8u * i + 3u));
    v.sigma_s_tex = fog_volume_table.Load(int(8u * i + 4u));
    v.sigma_t_nx = fog_volume_table.Load(int(8u * i + 5u));
    v.emission_ny = fog_volume_table.Load(int(8u * i + 6u));
    v.nz = fog_volume_table.Load(int(8u * i + 7u));
    return v;
}
[[vk::binding(18, 0)]] Buffer<float> density_texels;    // every volume's texture, R32F texels
[[vk::binding(19, 0)]] Texture3D<float4> grid_sigma;        // rgb: sigma_t density noise adds (1/m)
[[vk::binding(20, 0)]] Texture3D<float4> grid_sun_depth;    // rgb: that sigma_t's optical depth toward the sun

// lowbias32 of a wrapped lattice corner (each coordinate in 0..255).
uint noise_hash(uint3 c)
{
    uint h = c.x | (c.y << 8) | (c.z << 16);
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    return h;
}

// The corner's gradient, dotted with the offset f - d: Perlin's improved-noise set (the 12
// cube edges, four of them twice), picked by the hash's low 4 bits without a table.
float noise_corner(uint3 cell, uint3 d, float3 f)
{
    uint h = noise_hash((cell + d) & 255u) & 15u;
    float3 x = f - float3(d);
    float u = h < 8u ? x.x : x.y;
    float v = h < 4u ? x.y : ((h == 12u || h == 14u) ? x.x : x.z);
    return ((h & 1u) != 0u ? -u : u) + ((h & 2u) != 0u ? -v : v);
}

float3 noise_fade(float3 t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

// One octave at lattice position cell + q (q small: the camera's fraction plus the offset).
float perlin(uint3 cell, float3 q)
{
    float3 i = floor(q);
    float3 f = q - i;
    uint3 c = uint3(int3(cell) + int3(i)) & 255u;
    float3 u = noise_fade(f);
    float x00 = lerp(noise_corner(c, uint3(0, 0, 0), f), noise_corner(c, uint3(1, 0, 0), f), u.x);
    float x10 = lerp(noise_corner(c, uint3(0, 1, 0), f), noise_corner(c, uint3(1, 1, 0), f), u.x);
    float x01 = lerp(noise_corner(c, uint3(0, 0, 1), f), noise_corner(c, uint3(1, 0, 1), f), u.x);
    float x11 = lerp(noise_corner(c, uint3(0, 1, 1), f), noise_corner(c, uint3(1, 1, 1), f), u.x);
    return lerp(lerp(x00, x10, u.y), lerp(x01, x11, u.y), u.z);
}

// max(0, 1 + amplitude * fbm) at camera-relative r.
float noise_factor(float3 r)
{
    if (!HAS(V_NOISE) || fog.media.y == 0u) return 1.0;
    float sum = 0.0, total = 0.0, w = 1.0, f = fog.noise.y;
    for (uint o = 0; o < fog.media.y; ++o)
    {
        // The octave's lattice cell and fraction picked with selects: read at the loop's index,
        // lavapipe ran a branch per octave for each (the frame constants are a local copy).
        uint3 cell = fog.noise_cell[0].xyz;
        float3 frac0 = fog.noise_frac[0].xyz;
        [unroll] for (uint q = 1; q < 8; ++q)
        {
            cell = o == q ? fog.noise_cell[q].xyz : cell;
            frac0 = o == q ? fog.noise_frac[q].xyz : frac0;
        }
        sum += w * perlin(cell, frac0 + r * f);
        total += w;
        w *= 0.5;
        f *= 2.0;
    }
    return max(1.0 + fog.noise.x * sum / total, 0.0);
}

// Relative density of the global medium at camera-relative r (absolute p), noise included,
// 0 outside its bounds.
float global_density(float3 r, float3 p)
{
    if (HAS(V_BOUNDED) && (fog.screen.z & FLAG_BOUNDED) != 0u
        && (any(p < fog.bounds_min.xyz) || any(p > fog.bounds_max.xyz)))
        return 0.0;
    return density_unbounded(p.y) * noise_factor(r);
}

float smooth_fade(float e, float x)
{
    if (e <= 0.0) return x > 0.0 ? 1.0 : 0.0;
    float t = saturate(x / e);
    return t * t * (3.0 - 2.0 * t);
}

float texel(uint first, uint3 n, uint3 i)
{
    return density_texels.Load(int(first + i.x + n.x * (i.y + n.y * i.z)));
}

// Relative density of volume v at its local coordinates u (volume_line): shape, edge fade,
// texture.
float volume_density_u(FogVolume v, float3 u)
{
    float fade = v.row0_fade.w;
    float d;
    if (v.center_shape.w < 0.5)
    {
        float3 a = abs(u);
        if (any(a >= 1.0)) return 0.0;
        d = smooth_fade(fade, 1.0 - a.x) * smooth_fade(fade, 1.0 - a.y) * smooth_fade(fade, 1.0 - a.z);
    }
    else
    {
        float l = length(u);
        if (l >= 1.0) return 0.0;
        d = smooth_fade(fade, 1.0 - l);
    }
    if (HAS(V_VOLUME_TEXTURES) && v.sigma_s_tex.w >= 0.0)
    {
        // Trilinear over texel centres, clamped at the edges (as the reference does).
        uint3 n = uint3(v.sigma_t_nx.w, v.emission_ny.w, v.nz.x);
        float3 x = clamp((u + 1.0) * 0.5 * float3(n) - 0.5, 0.0, float3(n) - 1.0);
        float3 i0 = floor(x);
        float3 f = x - i0;
        uint3 a = uint3(i0);
        uint3 b = min(a + 1u, n - 1u);
        uint first = uint(v.sigma_s_tex.w);
        float c00 = lerp(texel(first, n, a), texel(first, n, uint3(b.x, a.y, a.z)), f.x);
        float c10 = lerp(texel(first, n, uint3(a.x, b.y, a.z)), texel(first, n, uint3(b.x, b.y, a.z)), f.x);
        float c01 = lerp(texel(first, n, uint3(a.x, a.y, b.z)), texel(first, n, uint3(b.x, a.y, b.z)), f.x);
        float c11 = lerp(texel(first, n, uint3(a.x, b.y, b.z)), texel(first, n, b), f.x);
        d *= lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z);
    }
    return d;
}

// Relative density of volume v at camera-relative r.
float volume_density(FogVolume v, float3 r)
{
    float3 o = r - v.center_shape.xyz;
    if (dot(o, o) >= v.row2_radius.w * v.row2_radius.w) return 0.0;
    return volume_density_u(v, float3(dot(v.row0_fade.xyz, o), dot(v.row1_g.xyz, o), dot(v.row2_radius.xyz, o)));
}

// Which of the first 32 visible volumes a sphere (camera-relative centre c, radius s) may
// touch; volumes past the 32nd are always looped over.
uint volumes_touching(float3 c, float s)
{
    uint mask = 0u;
    if (!HAS(V_VOLUMES)) return mask;
    for (uint i = 0; i < min(fog.media.x, 32u); ++i)
    {
        float3 o = fog_volume_table.Load(int(8u * i + 0u)).xyz - c;
        float r = fog_volume_table.Load(int(8u * i + 3u)).w + s;
        if (dot(o, o) < r * r) mask |= 1u << i;
    }
    return mask;
}

bool volume_in_mask(uint mask, uint i)
{
    return i >= 32u || ((mask >> i) & 1u) != 0u;
}

// The medium at a point, with the scattering already weighted by each component's phase:
//   sigma_t, emission;
//   scatter_sun  = sum_k sigma_s,k p_k(sun)            (light travelling along -fog.sun_dir)
//   scatter_sky  = sum_k sigma_s,k (ambient + SH sky through p_k)
// toward the camera along -view.
struct MediumPoint
{
    float rho;             // the global medium's relative density (noise included)
    float3 sigma_t;
    float3 emission;
    float3 scatter_sun;
    float3 scatter_sky;
};

MediumPoint medium_at(float3 r, float3 p, float3 view, uint mask)
{
    MediumPoint m;
    float rho = global_density(r, p);
    m.rho = rho;
    float g = fog.scattering.w;
    float3 ss = fog.scattering.rgb * rho;
    m.sigma_t = fog.extinction.rgb * rho;
    m.emission = 0.0;
    m.scatter_sun = ss * phase_hg_dirs(g, -fog.sun_dir.xyz, -view);
    float3 sky = HAS(V_AMBIENT) ? fog.ambient.rgb : 0.0;
    m.scatter_sky = ss * (HAS(V_SKY_SH) ? sky + sky_in_scatter(view, g) : sky);
    if (HAS(V_VOLUMES))
    {
        for (uint i = 0; i < fog.media.x; ++i)
        {
            if (!volume_in_mask(mask, i)) continue;
            FogVolume v = volume_from_table(i);
            float d = volume_density(v, r);
            if (d <= 0.0) continue;
            float gv = v.row1_g.w;
            float3 s = v.sigma_s_tex.rgb * d;
            m.sigma_t += v.sigma_t_nx.rgb * d;
            m.emission += v.emission_ny.rgb * d;
            m.scatter_sun += s * phase_hg_dirs(gv, -fog.sun_dir.xyz, -view);
            m.scatter_sky += s * (HAS(V_SKY_SH) ? sky + sky_in_scatter(view, gv) : sky);
        }
    }
    return m;
}

// sum_k sigma_s,k p_k for light travelling along light_dir toward the camera (-view), with
// the global medium's relative density rho given.
float3 scatter_toward_rho(float rho, float3 r, float3 light_dir, float3 view, uint mask)
{
    float3 s = fog.scattering.rgb * rho * phase_hg_dirs(fog.scattering.w, light_dir, -view);
    if (HAS(V_VOLUMES))
    {
        for (uint i = 0; i < fog.media.x; ++i)
        {
            if (!volume_in_mask(mask, i)) continue;
            FogVolume v = volume_from_table(i);
            float d = volume_density(v, r);
            if (d > 0.0) s += v.sigma_s_tex.rgb * d * phase_hg_dirs(v.row1_g.w, light_dir, -view);
        }
    }
    return s;
}

float3 scatter_toward(float3 r, float3 p, float3 light_dir, float3 view)
{
    return scatter_toward_rho(global_density(r, p), r, light_dir, view, 0xFFFFFFFFu);
}

// What noise and the first `volumes` fog volumes add to the noise-free global sigma_t at
// camera-relative r (absolute p); negative where the noise thins the medium.
float3 extra_sigma_t(float3 r, float3 p, uint volumes)
{
    float3 e = 0.0;
    if (HAS(V_NOISE) && fog.media.y != 0u)
    {
        bool outside = HAS(V_BOUNDED) && (fog.screen.z & FLAG_BOUNDED) != 0u
                       && (any(p < fog.bounds_min.xyz) || any(p > fog.bounds_max.xyz));
        if (!outside) e = fog.extinction.rgb * density_unbounded(p.y) * (noise_factor(r) - 1.0);
    }
    if (HAS(V_VOLUMES))
        for (uint i = 0; i < volumes; ++i)
        {
            FogVolume v = volume_from_table(i);
            e += v.sigma_t_nx.rgb * volume_density(v, r);
        }
    return e;
}

// Texture coordinate of camera-relative r in the extinction volume.
float3 grid_coord(float3 r)
{
    return float3(dot(fog.grid_rows[0].xyz, r) + fog.grid_rows[0].w,
                  dot(fog.grid_rows[1].xyz, r) + fog.grid_rows[1].w,
                  dot(fog.grid_rows[2].xyz, r) + fog.grid_rows[2].w);
}

// Optical depth toward the sun that density noise adds at camera-relative r.
float3 grid_sun_tau(float3 r)
{
    if (!HAS(V_MEDIA_GRID) || fog.media.z == 0u) return 0.0;
    return grid_sun_depth.SampleLevel(linear_clamp, grid_coord(r), 0.0).rgb;
}

// Optical depth that density noise adds between camera-relative points a and b, from the
// extinction volume at n midpoints (0 outside it).
float3 grid_depth_between_n(float3 a, float3 b, int n)
{
    if (!HAS(V_MEDIA_GRID) || fog.media.z == 0u) return 0.0;
    float3 sum = 0.0;
    [unroll] for (int k = 0; k < n; ++k)
    {
        float3 c = grid_coord(lerp(a, b, (float(k) + 0.5) / float(n)));
        if (all(c >= 0.0) && all(c <= 1.0)) sum += grid_sigma.SampleLevel(linear_clamp, c, 0.0).rgb;
    }
    return sum * (length(b - a) / float(n));
}

// At 4 points: the per-pixel paths (near lights, ray march).
float3 grid_depth_between(float3 a, float3 b)
{
    return grid_depth_between_n(a, b, 4);
}
// Volume v's local coordinates u of a + t d, as u = ua + t ud (the shape is |u| <= 1: the
// unit cube for a box, the unit ball for an ellipsoid).
void volume_line(FogVolume v, float3 a, float3 d, out float3 ua, out float3 ud)
{
    float3 o = a - v.center_shape.xyz;
    ua = float3(dot(v.row0_fade.xyz, o), dot(v.row1_g.xyz, o), dot(v.row2_radius.xyz, o));
    ud = float3(dot(v.row0_fade.xyz, d), dot(v.row1_g.xyz, d), dot(v.row2_radius.xyz, d));
}

// The shape's own norm of u: max |u_k| for a box, |u| for an ellipsoid (1 on its surface).
float volume_norm(FogVolume v, float3 u)
{
    float3 m = abs(u);
    return v.center_shape.w < 0.5 ? max(m.x, max(m.y, m.z)) : length(u);
}

// The stretch [t0, t1] of ua + t ud, t in [0, tmax], inside volume v's shape; false when
// the line misses it.
bool volume_chord(FogVolume v, float3 ua, float3 ud, float tmax, out float t0, out float t1)
{
    t0 = 0.0;
    t1 = tmax;
    if (v.center_shape.w < 0.5)
    {
        // Slabs |u_k| <= 1; an axis the line runs parallel to is inside or out throughout.
        // All three axes as vectors: as a loop over components, whose exits kept spirv-opt
        // from unrolling it, each ud[k] was a branch per component on lavapipe.
        bool3 parallel = abs(ud) < 1e-20;
        if (any(parallel && abs(ua) >= 1.0)) return false;
        float3 inv = 1.0 / choose3(parallel, 1.0, ud);
        float3 ta = (-1.0 - ua) * inv, tb = (1.0 - ua) * inv;
        float3 lo = choose3(parallel, -3.4e38, min(ta, tb)), hi = choose3(parallel, 3.4e38, max(ta, tb));
        t0 = max(t0, max(lo.x, max(lo.y, lo.z)));
        t1 = min(t1, min(hi.x, min(hi.y, hi.z)));
    }
    else
    {
        // |ua + t ud|^2 = 1, in the cancellation-free form of the quadratic's roots.
        float A = dot(ud, ud), B = dot(ua, ud), C = dot(ua, ua) - 1.0;
        float disc = B * B - A * C;
        if (A < 1e-30 || disc <= 0.0) return false;
        float q = -(B + (B >= 0.0 ? 1.0 : -1.0) * sqrt(disc));
        float ra = q / A, rb = C / q;
        t0 = max(t0, min(ra, rb));
        t1 = min(t1, max(ra, rb));
    }
    return t1 > t0;
}

// Optical depth that the uploaded fog volumes (in view and shading it from the sun) add
// along a + t d, t in [0, tmax] (camera-relative a; |d| the metres per unit t). Per volume:
// its bounding sphere against the path, then its chord; sigma_t times the chord's length
// where the density is 1 all along it (no texture, and no edge fade or both chord ends
// inside the fade's inner core, which is convex: a lamp inside its smoke), else 4
// Gauss-Legendre nodes over the chord alone, in panels of about 4 texels where a density
// texture varies along it. Exact for sharp untextured volumes, however dense and wherever
// they sit on the path.
// Volume i's optical depth along a + t d, t in [0, tmax] (camera-relative a): its chord
// in closed form, or Gauss-Legendre panels over a fade band or a texture. span: the chord's
// [t0, t1], or (tmax, 0) where the path misses the volume.
// Volume i's shape (centre and rows; the rest of v zero) and a + t d in its coordinates
// (volume_line), t in [0, tmax], |d| = len; false where the path misses its bounding
// sphere. The sphere is tested from two of the record's eight float4s: storage loads are
// per-lane gathers on lavapipe, and most volumes are nowhere near the path.
bool volume_shape_along(uint i, float3 a, float3 d, float tmax, float len, out FogVolume v,
                        out float3 ua, out float3 ud)
{
    v.center_shape = fog_volume_table.Load(int(8u * i + 0u));
    v.row2_radius = fog_volume_table.Load(int(8u * i + 3u));
    v.row0_fade = 0.0;
    v.row1_g = 0.0;
    v.sigma_s_tex = 0.0;
    v.sigma_t_nx = 0.0;
    v.emission_ny = 0.0;
    v.nz = 0.0;
    ua = 0.0;
    ud = 0.0;
    float3 o = v.center_shape.xyz - a;
    float t = clamp(dot(o, d) / max(len * len, 1e-30), 0.0, tmax);
    float3 m = o - d * t;
    if (dot(m, m) >= v.row2_radius.w * v.row2_radius.w) return false;
    v.row0_fade = fog_volume_table.Load(int(8u * i + 1u));
    v.row1_g = fog_volume_table.Load(int(8u * i + 2u));
    volume_line(v, a, d, ua, ud);
    return true;
}

float3 volume_depth_span(uint i, float3 a, float3 d, float tmax, float len, out float2 span)
{
    span = float2(tmax, 0.0);
    FogVolume v;
    float3 ua, ud;
    if (!volume_shape_along(i, a, d, tmax, len, v, ua, ud)) return 0.0;
    // Then what the optical depth needs; a texture's sizes only for a textured volume.
    v.sigma_t_nx = fog_volume_table.Load(int(8u * i + 5u));
    v.sigma_s_tex = fog_volume_table.Load(int(8u * i + 4u));
    if (HAS(V_VOLUME_TEXTURES) && v.sigma_s_tex.w >= 0.0)
    {
        v.emission_ny = fog_volume_table.Load(int(8u * i + 6u));
        v.nz = fog_volume_table.Load(int(8u * i + 7u));
    }
    float t0, t1;
    if (!volume_chord(v, ua, ud, tmax, t0, t1)) return 0.0;
    span = float2(t0, t1);
    float chord = (t1 - t0) * len;
    float fade = v.row0_fade.w;
    bool textured = HAS(V_VOLUME_TEXTURES) && v.sigma_s_tex.w >= 0.0;
    if (!textured && (fade <= 0.0
        || max(volume_norm(v, ua + ud * t0), volume_norm(v, ua + ud * t1)) <= 1.0 - fade))
    {
        return v.sigma_t_nx.rgb * chord;
    }
    // Gauss-Legendre nodes 1/2 -+ 0.4305682 and 1/2 -+ 0.1699905 per panel.
    const float4 x = float4(0.0694318, 0.3300095, 0.6699905, 0.9305682);
    const float4 w = float4(0.1739274, 0.3260726, 0.3260726, 0.1739274);
    uint panels = 1u;
    if (textured)
    {
        float3 texels = abs(ud * (t1 - t0)) * 0.5 * float3(v.sigma_t_nx.w, v.emission_ny.w, v.nz.x);
        panels = clamp(uint(ceil(max(texels.x, max(texels.y, texels.z)) * 0.25)), 1u, 8u);
    }
    float sum = 0.0;
    float h = (t1 - t0) / float(panels);
    for (uint j = 0u; j < panels; ++j)
    {
        float p0 = t0 + h * float(j);
        [unroll] for (int k = 0; k < 4; ++k)
            sum += w[k] * volume_density_u(v, ua + ud * (p0 + h * x[k]));  // on the chord: in the shape
    }
    return v.sigma_t_nx.rgb * (sum * chord / float(panels));
}

float3 volume_depth_along(uint i, float3 a, float3 d, float tmax, float len)
{
    float2 span;
    return volume_depth_span(i, a, d, tmax, len, span);
}

float3 volumes_depth_along(float3 a, float3 d, float tmax)
{
    float3 tau = 0.0;
    if (!HAS(V_VOLUME_PATHS)) return tau;
    float len = length(d);
    // First the bounding spheres the path comes near (volume_shape_along's own test), then
    // the optical depth of those alone, in one loop over their bits and any volumes past
    // the 32 a mask holds. lavapipe runs a loop's body while any lane is in it (and once
    // masked), where a call per volume ran every volume's whole quadrature masked on every
    // sun and light path: fog_volumes 76 -> 49 dispatches, lamp_volumes 64 -> 58
    // (docs/frame-plan.md, "Reads at a loop's index").
    uint near = 0u;
    for (uint i = 0; i < min(fog.media.w, 32u); ++i)
    {
        float3 o = fog_volume_table.Load(int(8u * i + 0u)).xyz - a;
        float radius = fog_volume_table.Load(int(8u * i + 3u)).w;
        float t = clamp(dot(o, d) / max(len * len, 1e-30), 0.0, tmax);
        float3 m = o - d * t;
        if (dot(m, m) < radius * radius) near |= 1u << i;
    }
    uint next = 32u;  // the next volume past the mask's
    for (;;)
    {
        uint i;
        if (near != 0u)
        {
            i = firstbitlow(near);
            near &= near - 1u;
        }
        else if (next < fog.media.w)
            i = next++;
        else
            break;
        tau += volume_depth_along(i, a, d, tmax, len);
    }
    return tau;
}

// Transmittance toward the sun from p (camera-relative r) through any medium: the closed
// form of the global medium, the fog volumes' chords toward the sun, and what the
// extinction volume adds for density noise.
float3 sun_transmittance_any(float3 r, float3 p)
{
    float3 t = sun_transmittance(p);
    if ((fog.screen.z & FLAG_SUN_DIMMED) != 0u)
    {
        float3 extra = 0.0;
        if (HAS(V_MEDIA_GRID)) extra += grid_sun_tau(r);
        if (HAS(V_VOLUME_PATHS)) extra += volumes_depth_along(r, fog.sun_dir.xyz, 1e7);
        if (HAS(V_MEDIA_GRID) || HAS(V_VOLUME_PATHS)) t = min(t * exp(-extra), 1.0);
    }
    return t;
}
#endif

// Density + lighting: one thread per froxel column, walking its cells front to back (main,
// at the end). Each cell stands for the depth segment
// [z0, z1] of its column ray, and stores the averages over that segment of
//   out_extinction.rgb = sigma_t (1/m): exact overlap with the medium bounds and exact
//                        mean of the height-falloff density (closed forms);
//   out_source.rgb     = J = sigma_s * in-scattered radiance (W/(m^3 sr)), weighted by
//                        the cell's own transmittance (see below): the sun and its shadow
//                        and dimming at 4 points spread over the segment, every local
//                        light integrated over the segment in its equiangular angle (the
//                        1/r^2 peak in closed form), dimmed by the medium between the
//                        light and each node; out_source.a = 1 for a computed cell, 0
//                        for one the early out skipped (the temporal pass's coverage).
// Under temporal reprojection (fog.temporal.y = 1) every integral takes ONE node per cell
// per frame instead: the sun, each light and a heterogeneous medium at the cell's own
// offset along its segment (this frame's Halton point, rotated per cell), and the frames
// average them (docs/temporal.md). A cell that a fog volume touches keeps its 4 strata of
// medium and sun dimming, with one sun shadow lookup at that offset. A heterogeneous cell
// that a sharp volume's face crosses is cut there for the lights (fog_cell_pieces.hlsli),
// so no light node straddles the step.
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_common.hlsli"
#include "fog_light_shadow.hlsli"
#include "fog_sun_shadow.hlsli"
#include "fog_light.hlsli"
#include "fog_media.hlsli"
#include "fog_cell_pieces.hlsli"
#include "fog_light_paths.hlsli"

[[vk::binding(1, 0)]] Buffer<float4> light_table;          // four texels a light (light_from_table)
[[vk::binding(4, 0)]] RWTexture3D<float4> out_source;     // rgb J (W/(m^3 sr)), a unused
[[vk::binding(5, 0)]] RWTexture3D<float4> out_extinction; // rgb sigma_t (1/m)
[[vk::binding(9, 0)]] Buffer<uint> bin_counts;  // per cluster (fog_light_bins), as texels
[[vk::binding(10, 0)]] Buffer<uint> bin_lights;
[[vk::binding(11, 0)]] Texture2D<float> tile_depth;   // farthest visible depth (fog_depth_tiles)

// Gauss-Legendre on [0, 1]: 4 nodes for the sun, 3 per light. Selects, not tables: lavapipe
// turns a table read at a loop's index into a branch per entry, every one run masked
// (LIGHT_X[k] cost 13 of default.toml's 133 ms; docs/toolchain.md).
float sun_node(int k) { return k == 0 ? 0.0694318442 : (k == 1 ? 0.3300094782 : (k == 2 ? 0.6699905218 : 0.9305681558)); }
float sun_weight(int k) { return (k == 0 || k == 3) ? 0.1739274226 : 0.3260725774; }
float light_node(int k) { return k == 0 ? 0.1127016654 : (k == 1 ? 0.5 : 0.8872983346); }
float light_weight(int k) { return k == 1 ? 0.4444444444 : 0.2777777778; }

// The cell's history moved (cell_offset took the centred node): the sun takes 2 nodes, at
// the segment's quarter points, where a still cell's 1 jittered node is averaged over
// frames. A moving cell keeps less history, and its one node showed as banding along the
// shafts (default.toml panning: 2.7% with 2 nodes against 3.1% with 1; docs/temporal.md).
static bool CELL_MOVED = false;

// This frame's node offset in [0, 1) for cell id under temporal reprojection: the frame's
// Halton point (fog.temporal.z), rotated by a per-cell hash once the history has begun
// (fog.temporal.y = 2), so neighbouring cells sample different depths while each cell's own
// sequence over frames stays stratified. A cell whose history moved by more than a tenth of
// a cell since last frame keeps little of it (fog_temporal.cs weighs it by 1 / (1 + 2 cells
// moved)), so its one node goes to the segment's middle instead: a centred sample, like the
// first frame's, where a jittered one showed as froxel-sized speckle in motion
// (docs/temporal.md). Computed once per cell in main (CELL_OFFSET).
float cell_offset(uint3 id)
{
    if (fog.temporal.y < 1.5) return fog.temporal.z;
    float3 p, c;
    float z;
    bool in_front = previous_coords(id, p, z, c);
    if (cells_moved(id, c, in_front) > HISTORY_MOVED)
    {
        CELL_MOVED = true;
        return 0.5;
    }
    uint h = (id.x * 73856093u) ^ (id.y * 19349663u) ^ (id.z * 83492791u);
    h ^= h >> 16; h *= 0x7feb352du; h ^= h >> 15; h *= 0x846ca68bu; h ^= h >> 16;
    return frac(fog.temporal.z + float(h >> 8) * (1.0 / 16777216.0));
}
static float CELL_OFFSET = 0.5;

// Local lights over the cell's segment [a, b] of view depth, each in its equiangular angle.
// Returns the sum over lights of I * factor * w * e^(-tau_camera(z)) averaged over the cell
// (1/dz), where w is the relative density times the phase (homogeneous: sigma_s applied by
// the caller, tau in closed form from a) or, with `het`, the phase-weighted scattering of
// every medium component, tau from the cell's four strata of sigma_t over [a, b].
float3 lights_over_segment(uint3 id, float3 dir, float sec, float3 view, float a, float b, float z0, float dz,
                           float3 ext_a, float k_rho, bool het, float3 strata_sigma[4], float strata_rho[4], uint mask)
{
    bool strata = fog.temporal.y > 0.5;
    float offset = strata ? CELL_OFFSET : 0.5;
    float g = fog.scattering.w;
    float3 lights_rho = 0.0;
    // Local lights over [a, b] in ray distance t = z * sec. With t = tc + h tan(theta),
    // dt / r^2 = dtheta / h, so the 1/r^2 peak is integrated exactly; h is softened by
    // the froxel's lateral half-size s so a light on the column ray stays finite (the
    // cell's mean source is then at most sigma_s I pi / (s dz sec)).
    float ta = a * sec, tb = b * sec;
    uint light_count = HAS(V_LIGHTS) ? fog.volume.w : 0u;
    uint bin = 0;
    bool binned = false;
    if (HAS(V_LIGHT_BINS) && light_count > 0u)
    {
        uint3 clusters = light_clusters();
        uint3 c = id / BIN_SIZE;
        bin = c.x + clusters.x * (c.y + clusters.y * c.z);
        uint n = bin_counts.Load(int(bin));
        binned = n <= BIN_CAPACITY;  // an overflowing cluster loops over every light
        if (binned) light_count = n;
    }
    for (uint li = 0; li < light_count; ++li)
    {
        uint i = binned ? bin_lights.Load(int(bin * BIN_CAPACITY + li)) : li;
        LocalLight light = light_from_table(light_table, i);
        float3 lp = light.pos_range.xyz;
        // An empty or unflagged slot of the host's light table (LightChanges).
        if (light.pos_range.w < 0.0) continue;
        float tc = dot(lp - fog.cam_pos.xyz, view);
        // Outside the light's range sphere the whole segment gets nothing.
        if (light.pos_range.w > 0.0
            && length(fog.cam_pos.xyz + view * clamp(tc, ta, tb) - lp) >= light.pos_range.w)
            continue;
        float h_geo = length(fog.cam_pos.xyz + view * tc - lp);
        float s = 0.5 * max(abs(tc), 1e-3) * length(fog.cam_right.xyz) / float(fog.volume.x);
        // With a near field (near_lights) the cell takes only the far field, whose core is
        // R wide ((1 - w) / r^2 is about 1 / (R^2 / 2 + r^2)): the nodes are spread to match,
        // and each node's true (1 - w) / r^2 replaces the softened 1 / (h^2 + x^2) below.
        float R = near_radius(light);
        float h = sqrt(h_geo * h_geo + max(s * s, 0.5 * R * R));
        // A cell cut at volume faces (fog_cell_pieces.hlsli) integrates each piece on its own.
        uint pieces = (het && HAS(V_VOLUMES) && PIECES > 0u) ? PIECES : 1u;
        for (uint pc = 0u; pc < pieces; ++pc)
        {
            // The piece's bounds and medium, read once (an array read at pc is a branch per
            // entry on lavapipe, docs/toolchain.md).
            float pa = pieces > 1u ? PIECE_Z[pc] : a, pb = pieces > 1u ? PIECE_Z[pc + 1u] : b;
            float3 piece_tau = pieces > 1u ? PIECE_TAU[pc] : 0.0, piece_sigma = pieces > 1u ? PIECE_SIGMA[pc] : 0.0;
            float piece_rho = pieces > 1u ? PIECE_RHO[pc] : 0.0;
            // A spot's nodes go only where its cone is (its part of the piece).
            float2 lit = spot_cone_clip(light, fog.cam_pos.xyz, view, pa * sec, pb * sec);
            float tpa = lit.x, tpb = max(lit.y, lit.x);
            // The segment's angle, as one atan2 so a far segment keeps its digits.
            float th_a = atan((tpa - tc) / h);
            float width = atan2((tpb - tpa) * h, h * h + (tpa - tc) * (tpb - tc));
            // A segment that the light sees under less than 0.1 rad is smooth in the angle:
            // its midpoint is good to about width^2 / 24 relative. Nearer segments get 3 nodes.
            // Under temporal reprojection a light with a shadow map takes its nodes as strata at
            // the cell's offset (frames then average over the shadow's edges); one without keeps
            // these fixed nodes, because its integrand is smooth in the angle and a moving
            // offset only adds noise, which cells whose history a moving light rejects show
            // (docs/temporal.md). One node a frame near a light left dense_layer at 2.2x its
            // exact-frame error after 8 frames, so the node count is the same either way.
            int nodes = (width < 0.1 || z0 > fog.bounds_max.w) ? 1 : 3;
            bool jitter = strata && HAS(V_LIGHT_SHADOWS) && light.spot_extra.y >= 0.0;
            float3 sum = 0.0;
            // The fog volumes' optical depth on the light's path, once per light and piece: at
            // the segment's middle angle (the one node's own point when it takes one), scaled
            // by each node's distance to the light, which is exact in a uniform medium around
            // the light. Per node it was three chord evaluations of every volume where a cell
            // near a light takes three nodes: lamp_volumes 651-654 -> 585 ms, its S error
            // 2.6360% -> 2.6363%, lamp_in_smoke 1.4024% -> 1.4038% (docs/richer-media.md).
            // The same for what density noise adds there, from the extinction volume at 2 points
            // of the path: each fetch is a trilinear sample, 4 a light and cell were a quarter
            // of noise_fog's density + lighting, and 2 moved its S error 0.8665% -> 0.8672%
            // (docs/frame-plan.md). A light's in-scatter comes mostly from short paths.
            float3 paths_mid = 0.0, grid_mid = 0.0;
            float r_mid = 1.0;
            if ((HAS(V_VOLUME_PATHS) || HAS(V_MEDIA_GRID)) && HAS(V_LIGHT_DIMMING))
            {
                float3 pm = fog.cam_pos.xyz + view * (tc + h * tan(th_a + 0.5 * width));
                // From the light paths' table where the plan built one (fog_light_paths.hlsli).
                if (HAS(V_VOLUME_PATHS))
                    paths_mid = HAS(V_LIGHT_PATHS) ? light_path_depth(i, pm - lp)
                                                   : volumes_depth_along(lp - fog.cam_pos.xyz, pm - lp, 1.0);
                if (HAS(V_MEDIA_GRID)) grid_mid = grid_depth_between_n(lp - fog.cam_pos.xyz, pm - fog.cam_pos.xyz, 2);
                r_mid = max(length(pm - lp), 1e-6);
            }
            for (int k = 0; k < nodes; ++k)
            {
                float xk = jitter ? (float(k) + offset) / float(nodes) : (nodes == 1 ? 0.5 : light_node(k));
                float wk = jitter ? 1.0 / float(nodes) : (nodes == 1 ? 1.0 : light_weight(k));
                float th = th_a + width * xk;
                float t = tc + h * tan(th);
                float3 p = fog.cam_pos.xyz + view * t;
                float3 to_light = lp - p;
                float3 l = to_light / max(length(to_light), 1e-20);  // a node on the light: no NaN
                if (R > 0.0) wk *= far_over_r2(dot(to_light, to_light), R) * (h * h + (t - tc) * (t - tc));
                float node_scale = length(to_light) / r_mid;
                float3 node_paths = paths_mid * node_scale, node_grid = grid_mid * node_scale;
                float x = clamp(t / sec, a, b) - a;
                if (het)
                {
                    // The camera's optical depth to the node and the node's global density,
                    // then one scattering and one light factor: lavapipe runs every call site
                    // of a branch, so a call in each of the two cases ran both.
                    float3 camera_tau;
                    float rho_node;
                    if (pieces > 1u)
                    {
                        // Inside one piece the medium is constant: the camera's optical depth
                        // from a is exact, and the node's own scattering is the piece's.
                        camera_tau = (piece_tau + piece_sigma * (clamp(t / sec, pa, pb) - pa)) * sec;
                        rho_node = piece_rho;
                    }
                    else
                    {
                        // Through the strata over [a, b] (sigma_t constant in each).
                        float q = x * 4.0 / max(b - a, 1e-30);
                        float3 tau = 0.0;
                        [unroll] for (int j = 0; j < 4; ++j) tau += strata_sigma[j] * clamp(q - float(j), 0.0, 1.0);
                        camera_tau = tau * (0.25 * (b - a) * sec);
                        // The global density of the node's stratum (noise is not evaluated again).
                        int sq = min(int(q), 3);
                        rho_node = sq == 0 ? strata_rho[0] : (sq == 1 ? strata_rho[1] : (sq == 2 ? strata_rho[2] : strata_rho[3]));
                    }
                    float3 ph = scatter_toward_rho(rho_node, view * t, -l, view, mask);
                    sum += wk * ph * exp(-camera_tau) * light_factor_paths(light, p, true, node_paths, node_grid);
                }
                else
                {
                    float3 w = wk * density_unbounded(p.y) * exp_depth(-ext_a * x * falloff_mean(k_rho * x));
                    sum += w * phase_hg_dirs(g, -l, -view) * light_factor_paths(light, p, true, node_paths, node_grid);
                }
            }
            // (1/dz) * integral over z = (1 / (dz sec)) * integral over t = width / (h dz sec) * mean.
            lights_rho += light.intensity.rgb * sum * (width / (h * dz * sec));
        }
    }
    return lights_rho;
}

// A cell of a heterogeneous medium (noise, fog volumes): the medium at four stratified
// nodes of the segment (midpoints; under temporal reprojection, in a cell no fog volume
// touches, one node at the cell's offset, which stands for the whole segment), sigma_t
// taken constant over each quarter; the source at each node weighted by the camera
// transmittance from the segment's start and divided by the homogeneous cell's mean
// weight, as below.
void heterogeneous_cell(uint3 id, float3 dir, float sec, float3 view, float z0, float z1, uint mask)
{
    float dz = z1 - z0;
    // Where the medium can be: the whole segment, or (noise only, no volume near) its part
    // inside the global medium's bounds.
    float a = z0, b = z1;
    if (mask == 0u && fog.media.x <= 32u && HAS(V_BOUNDED) && (fog.screen.z & FLAG_BOUNDED) != 0u)
    {
        float2 t = ray_box(fog.cam_pos.xyz, dir, fog.bounds_min.xyz, fog.bounds_max.xyz);
        a = max(a, t.x);
        b = min(b, t.y);
        if (!(b > a))
        {
            out_source[id] = float4(0.0, 0.0, 0.0, 1.0);  // computed: nothing here
            out_extinction[id] = 0.0;
            return;
        }
    }
    float len = b - a;
    // Written at constant indices (selects against k): see sun_node.
    float3 sigma[4] = { 0.0, 0.0, 0.0, 0.0 };
    float rho[4] = { 0.0, 0.0, 0.0, 0.0 };
    float3 sum = 0.0;
    float3 tau = 0.0;  // optical depth of the strata before this one, per unit of 0.25 len sec
    bool strata = fog.temporal.y > 0.5;
    bool lod = z0 > fog.bounds_max.w;
    float3 sun_light = 0.0;
    // Strata: 4 quarters, or under temporal reprojection, where only noise varies in the
    // cell, the whole segment as one. Near a fog volume the 4 quarters stay: one node of a
    // dense volume's cell stood for a medium that steps at its faces and a sun dimmed
    // steeply inside it, and a moving camera, which keeps little history, showed that node
    // (lamp_in_smoke in motion 2.4%, its still frames 0.97%; docs/temporal.md). The sun's
    // shadow is still looked up once, at the cell's node.
    bool one_node = strata && mask == 0u && fog.media.x <= 32u;
    int n_strata = one_node ? 1 : 4;
    float frac_k = one_node ? CELL_OFFSET : 0.5;
    float part = 1.0 / float(n_strata);
    for (int k = 0; k < n_strata; ++k)
    {
        float z = a + len * (float(k) + frac_k) * part;
        float3 r = dir * z;
        float3 p = fog.cam_pos.xyz + r;
        MediumPoint m = medium_at(r, p, view, mask);
        float3 src = m.emission + m.scatter_sky;
        // Distance LOD: the sun's shadow and dimming looked up once per cell, at its first node.
        // One shadow lookup and one dimming a stratum, at selected points: lavapipe runs every
        // call site of a branch, and the four here ran at every stratum.
        if (HAS(V_SUN) && (fog.screen.z & FLAG_SUN) != 0u)
        {
            float zv = (strata && !one_node) ? a + len * CELL_OFFSET : z;
            float3 now = sun_visibility(fog.cam_pos.xyz + dir * zv, zv) * sun_transmittance_any(r, p);
            sun_light = (!lod || k == 0) ? now : sun_light;
            src += fog.sun_illum.rgb * m.scatter_sun * sun_light;
        }
        [unroll] for (int q = 0; q < 4; ++q)
        {
            sigma[q] = q == k ? m.sigma_t : sigma[q];
            rho[q] = q == k ? m.rho : rho[q];
        }
        sum += src * exp(-(tau + m.sigma_t * frac_k) * (part * len * sec));
        tau += m.sigma_t;
    }
    if (one_node)
    {
        // The one node's medium stands for every quarter (the lights read them below).
        [unroll] for (int q = 1; q < 4; ++q) { sigma[q] = sigma[0]; rho[q] = rho[0]; }
    }
    // Cell means over [z0, z1]: the medium fills len / dz of it.
    float fill = len / dz;
    float3 sigma_t = 0.25 * fill * (sigma[0] + sigma[1] + sigma[2] + sigma[3]);
    // (Past 32 volumes in view the strata stay: the mask has 32 bits.)
    if (HAS(V_VOLUMES) && mask != 0u && fog.media.x <= 32u)
    {
        // The fog volumes' part of the mean in closed form: each one's chord over the
        // segment (Gauss panels over a fade band), in place of the strata's
        // samples of it, which step across a volume's faces. The apply then swaps the
        // column's chords for the pixel's own (fog_volume_edges.hlsli).
        float3 global = 0.0;
        [unroll] for (int q = 0; q < 4; ++q) global += fog.extinction.rgb * rho[q];
        float3 chords = 0.0;
        bool textured = false;
        for (uint m = mask; m != 0u; m &= m - 1u)
        {
            uint i = firstbitlow(m);
            textured = textured || (HAS(V_VOLUME_TEXTURES) && fog_volume_table.Load(int(8u * i + 4u)).w >= 0.0);
            chords += volume_depth_along(i, dir * a, dir * len, 1.0, len * sec);
        }
        // A density texture keeps the strata: its sigma_t then varies with J's own nodes,
        // and one exact but the other sampled left a textured box's S worse (1.4% -> 2.3%
        // on media_density_texture_written_through_the_api_is_uploaded_again).
        if (!textured) sigma_t = 0.25 * fill * global + chords / (sec * dz);
        // The lights' nodes then keep off the volumes' faces (noise varies inside a piece:
        // its cells keep the strata).
        if (HAS(V_LIGHTS) && !textured && fog.media.y == 0u) cut_at_volumes(dir, a, b, mask);
    }
    float3 w_mean = max(one_minus_exp_over_x(sigma_t * sec * dz), 1e-30);
    float3 J = part * fill * sum;
    if (HAS(V_LIGHTS))
        J += lights_over_segment(id, dir, sec, view, a, b, z0, dz, 0.0, 0.0, true, sigma, rho, mask);
    // Alpha 2 marks a heterogeneous cell: its J is its own segment's (J / w_mean with the
    // segment's optical depth, a medium that varies inside it), which a history resampled
    // from other segments does not carry, so under a moving view it starts again
    // (fog_temporal.cs).
    out_source[id] = float4(J / w_mean, 2.0);
    out_extinction[id] = float4(sigma_t, 0.0);
}

// The per-cell statics start afresh in each cell (the column's thread walks its cells).
void begin_cell(uint3 id)
{
    PIECES = 0u;
    CELL_MOVED = false;
    CELL_OFFSET = fog.temporal.y > 0.5 ? cell_offset(id) : 0.5;
}

// The fog volumes the segment [z0, z1] of column ray dir can touch: a sphere around it (its
// depth half-length and its lateral half-diagonal at the far end).
uint cell_volumes(float3 dir, float sec, float z0, float z1)
{
    if (!HAS(V_VOLUMES)) return 0u;
    float lateral = z1 * length(fog.cam_right.xyz / float(fog.volume.x) + fog.cam_up.xyz / float(fog.volume.y));
    return volumes_touching(dir * (0.5 * (z0 + z1)), 0.5 * (z1 - z0) * sec + lateral);
}

// A cell the closed forms below cannot take: noise (every cell), a fog volume near it, or
// more volumes in view than the mask holds.
bool cell_is_heterogeneous(uint mask)
{
    return !HAS(V_CLOSED_FORM_CELLS) || fog.media.y != 0u || mask != 0u || fog.media.x > 32u;
}

// A cell of the global medium alone, in closed form: the segment [z0, z1] of column ray dir
// (view = dir / sec).
void closed_form_cell(uint3 id, float3 dir, float sec, float3 view, float z0, float z1)
{
    float dz = max(z1 - z0, 1e-30);
    // The part of the segment inside the medium.
    float a = z0, b = z1;
    if (HAS(V_BOUNDED) && (fog.screen.z & FLAG_BOUNDED) != 0u)
    {
        float2 t = ray_box(fog.cam_pos.xyz, dir, fog.bounds_min.xyz, fog.bounds_max.xyz);
        a = max(a, t.x);
        b = min(b, t.y);
    }
    if (!(b > a) || all(fog.extinction.rgb == 0.0))
    {
        out_source[id] = float4(0.0, 0.0, 0.0, 1.0);  // computed: nothing here
        out_extinction[id] = 0.0;
        return;
    }
    float3 pa = fog.cam_pos.xyz + dir * a;
    // Mean relative density over [z0, z1]: the overlap fraction times the exact mean of
    // e^(-b (y - base)) over [a, b] (the exponent changes by falloff * dir.y per unit z).
    // Capped like density_unbounded: a cell of density 1e26 is opaque either way.
    float rho_mean = min((b - a) / dz * density_unbounded(pa.y)
                         * falloff_mean(fog.extinction.w * dir.y * (b - a)), 1.1e26);
    float3 sigma_t = fog.extinction.rgb * rho_mean;
    float g = fog.scattering.w;
    // The scatter pass takes each cell as homogeneous (sigma_t) with a uniform source J.
    // The true cell has the medium on [a, b] only, with optical depth tau(z) from z0, so
    // the camera sees a source at z weighted by e^(-tau(z)). The stored J is the source
    // weighted that way and divided by the mean weight the scatter pass will apply,
    // w_mean = (1 - e^(-tau_cell)) / tau_cell: then the cell's contribution is exact along
    // the column ray for any source shape and any stiffness. For a source proportional to
    // the density (ambient), the weighted mean is exactly the plain mean.
    float3 ext_sec = sigma_t * sec;
    float3 w_mean = max(one_minus_exp_over_x(ext_sec * dz), 1e-30);
    float k_rho = fog.extinction.w * dir.y;   // density exponent change per unit z
    float rho_a = density_unbounded(pa.y);
    float3 ext_a = fog.extinction.rgb * sec * rho_a;  // d tau / dz at a
    // Ambient: uniform sky, the phase integrates to 1.
    float3 radiance_rho = HAS(V_AMBIENT) ? fog.ambient.rgb * rho_mean : 0.0;  // radiance x mean density
    // The sky's SH: constant along the column ray, so it is the ambient's shape too.
    if (HAS(V_SKY_SH)) radiance_rho += sky_in_scatter(view, g) * rho_mean;
    if (HAS(V_SUN) && (fog.screen.z & FLAG_SUN) != 0u)
    {
        // Nodes at equal steps of the channel-mean camera transmittance across [a, b]
        // (importance sampling of rho e^(-tau)); per-channel weights correct the rest.
        float e_avg = (ext_a.x + ext_a.y + ext_a.z) / 3.0;
        float tau_cell = (ext_sec.x + ext_sec.y + ext_sec.z) / 3.0 * dz;
        float absorbed = -expm1_safe1(-tau_cell);
        float3 sum = 0.0;
        float3 wsum = 0.0;
        // Distance LOD: beyond fog.bounds_max.w a cell takes one node at its transmittance
        // midpoint (one shadow lookup instead of four).
        bool lod = z0 > fog.bounds_max.w;
        // With temporal reprojection (fog.temporal.y = 1) one node at the cell's offset,
        // so frames average to many shadow samples along the segment; otherwise
        // Gauss-Legendre.
        bool strata = fog.temporal.y > 0.5;
        // Under the checkerboard a cell takes a node every other frame: two strata at its
        // offset keep the nodes a cell gathers per frame of the history what they were.
        bool checker = (fog.screen.z & FLAG_CHECKERBOARD) != 0u;
        int sun_nodes = lod ? 1 : (strata ? ((CELL_MOVED || checker) ? 2 : 1) : 4);
        for (int k = 0; k < sun_nodes; ++k)
        {
            float xs = checker ? 0.5 * (CELL_OFFSET + float(k)) : CELL_OFFSET;
            float xk = strata ? (CELL_MOVED ? 0.25 + 0.5 * float(k) : xs) : (lod ? 0.5 : sun_node(k));
            float x;  // metres of z past a
            if (tau_cell > 1e-4)
            {
                float tau = -log1p_safe(-xk * absorbed);          // channel mean
                float r = tau * k_rho / e_avg;
                x = (!HAS(V_FALLOFF) || abs(r) < 1e-4) ? tau / e_avg * (1.0 + 0.5 * r) : -log1p_safe(-r) / k_rho;
                x = clamp(x, 0.0, b - a);
            }
            else
                x = (b - a) * xk;
            float z = a + x;
            float3 p = fog.cam_pos.xyz + dir * z;
            float tau_mean = (ext_a.x + ext_a.y + ext_a.z) / 3.0 * x * falloff_mean(k_rho * x);
            float3 tau_c = ext_a * x * falloff_mean(k_rho * x);
            float3 w = (sun_nodes == 4 ? sun_weight(k) : 1.0) * exp_depth(tau_mean - tau_c);
            // Exact at every node: interpolating the sun's optical depth between the
            // segment's ends saves 14 ms here but misses the kinks where the sun's exit
            // face changes (box scene 0.92% -> 1.38%).
            sum += w * sun_visibility(p, z) * sun_transmittance_any(dir * z, p);
            wsum += w;
        }
        float3 mean = sum / max(wsum, 1e-37);
        // light travels along -sun_dir; toward the camera is -view
        radiance_rho += fog.sun_illum.rgb * phase_hg_dirs(g, -fog.sun_dir.xyz, -view) * mean * rho_mean;
    }
    float3 strata_sigma[4] = { 0.0, 0.0, 0.0, 0.0 };  // unused on this path
    float strata_rho[4] = { 0.0, 0.0, 0.0, 0.0 };
    float3 lights_rho = lights_over_segment(id, dir, sec, view, a, b, z0, dz, ext_a, k_rho, false, strata_sigma, strata_rho, 0u);
    out_source[id] = float4(fog.scattering.rgb * (radiance_rho + lights_rho / w_mean), 1.0);
    out_extinction[id] = float4(sigma_t, 0.0);
}

// One thread per column, walking its slices front to back: what a column shares (its ray,
// its farthest depth) is found once, and past the farthest depth the walk stops, so the
// early out's cells cost no more than their two stores. Cells of the global medium alone
// and heterogeneous ones (noise, near a fog volume) are two walks: lavapipe runs both sides
// of a branch, so one walk choosing per cell paid for the heterogeneous path in every cell
// as soon as one fog volume was in view (lamp_volumes 82 dispatches against default's 16.5;
// docs/frame-plan.md). The first walk takes every cell in closed form and finds the
// column's first and last heterogeneous cell; the second walks only that stretch and
// overwrites the heterogeneous cells, and lavapipe leaves a loop once no lane is in it.
[numthreads(8, 8, 1)]
void main(uint3 thread : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    // Under the checkerboard half the columns, one thread each (fog_temporal.cs fills the rest).
    uint3 gid = uint3(column_of_thread(thread.xy), 0u);
    if (any(gid.xy >= fog.volume.xy)) return;
    float2 uv = (float2(gid.xy) + 0.5) / float2(fog.volume.xy);
    float3 dir = ray_dir(uv);  // forward component 1: the ray parameter is view depth
    float sec = length(dir);
    float3 view = dir / sec;
    float far = HAS(V_EARLY_OUT) ? tile_depth.Load(int3(gid.xy, 0)) : 3.4e38;
    // Where the column ray leaves the bounded medium: every cell that starts there or later
    // is vacuum, which both walks would find cell by cell at a cell's whole cost (lavapipe
    // runs a cell's code whatever it finds). Without fog volumes only, which may lie
    // outside the bounds.
    float medium_end = 3.4e38;
    if (HAS(V_BOUNDED) && !HAS(V_VOLUMES) && (fog.screen.z & FLAG_BOUNDED) != 0u)
        medium_end = ray_box(fog.cam_pos.xyz, dir, fog.bounds_min.xyz, fog.bounds_max.xyz).y;
    uint z = 0u;
    // The column's heterogeneous stretch [het_lo, het_hi).
    uint het_lo = 0u, het_hi = 0u;
    float z0 = slice_boundary_depth(0.0);
    if (HAS(V_CLOSED_FORM_CELLS))
    {
        bool any_het = false;
        for (; z < fog.volume.z; ++z)
        {
            // Early out: nothing the camera sees lies beyond this column's farthest opaque
            // depth; nothing scatters past the medium's end.
            if (z0 > far || z0 >= medium_end) break;
            float z1 = slice_boundary_depth(float(z) + 1.0);  // the next cell's z0
            begin_cell(uint3(gid.xy, z));
            closed_form_cell(uint3(gid.xy, z), dir, sec, view, z0, z1);
            if (HAS(V_NOISE) || HAS(V_VOLUMES))
            {
                bool het = cell_is_heterogeneous(cell_volumes(dir, sec, z0, z1));
                het_lo = (het && !any_het) ? z : het_lo;
                het_hi = het ? z + 1u : het_hi;
                any_het = any_het || het;
            }
            z0 = z1;
        }
    }
    else
    {
        // Every cell is heterogeneous (noise): the second walk takes the column up to its
        // farthest depth.
        for (; z < fog.volume.z; ++z)
        {
            float zb = slice_boundary_depth(float(z));
            if (zb > far || zb >= medium_end) break;
        }
        het_hi = z;
    }
    if (HAS(V_NOISE) || HAS(V_VOLUMES))
    {
        float h0 = slice_boundary_depth(float(het_lo));
        for (uint k = het_lo; k < het_hi; ++k)
        {
            float h1 = slice_boundary_depth(float(k) + 1.0);
            uint mask = cell_volumes(dir, sec, h0, h1);
            if (cell_is_heterogeneous(mask))
            {
                begin_cell(uint3(gid.xy, k));
                heterogeneous_cell(uint3(gid.xy, k), dir, sec, view, h0, max(h1, h0 + 1e-30), mask);
            }
            h0 = h1;
        }
    }
    // The rest of the column: vacuum up to the early out's depth (computed, alpha 1: the
    // temporal pass's coverage), then cells the early out skipped (alpha 0).
    for (; z < fog.volume.z; ++z)
    {
        float computed = slice_boundary_depth(float(z)) > far ? 0.0 : 1.0;
        out_source[uint3(gid.xy, z)] = float4(0.0, 0.0, 0.0, computed);
        out_extinction[uint3(gid.xy, z)] = 0.0;
    }
}

// Shared by every fog pass: the frame constants, the froxel <-> world mapping, the depth
// slicing, the phase function and the numerically safe helpers. The Rust side that fills
// FogConstants is crates/brume-fog/src/constants.rs; keep the two in the same order.
#ifndef BRUME_FOG_COMMON
#define BRUME_FOG_COMMON

#define FLAG_SUN            1u
#define FLAG_SUN_SHADOWS    2u
#define FLAG_SUN_DIMMED     4u
#define FLAG_BOUNDED        8u
#define FLAG_SUN_PCF        16u   // sun shadows: PCF of the raw cascades, not the ESM
#define FLAG_DEBUG_OUTPUTS  32u   // apply also writes S and T images
#define FLAG_RIEMANN        64u   // scatter: AC4's Riemann sum instead of the exact slice integral
#define FLAG_POISON_HISTORY 128u  // test hook: temporal meets NaN in every history fetch
#define FLAG_VIEW_MOVED 256u      // the camera moved since the history's frame (fog_temporal.cs)
#define FLAG_CHECKERBOARD   512u  // density + lighting computes half the columns this frame (column_computed)
#define FLAG_CHECKER_PARITY 1024u // which half: the columns whose x + y + parity is even

struct FogConstants
{
    float4 cam_pos;        // xyz camera position (m), w = near plane (m)
    float4 cam_right;      // xyz camera right * tan(fov_x / 2), w = frustum offset x (tan units)
    float4 cam_up;         // xyz camera up * tan(fov_y / 2), w = frustum offset y (tan units)
    float4 cam_fwd;        // xyz camera forward (unit), w = fog range: view depth (m) the volume covers
    uint4  volume;         // xyz froxel counts, w = number of local lights
    uint4  screen;         // xy output size (px), z = flags (FLAG_*), w = cascade count
    float4 slicing;        // x = concentration c, y = expm1(c), z = 1 / c (0 for linear)
    float4 scattering;     // rgb sigma_s (1/m), w = Henyey-Greenstein g
    float4 extinction;     // rgb sigma_t (1/m), w = height falloff (1/m)
    float4 bounds_min;     // xyz medium bounds (m), w = base height (m)
    float4 bounds_max;     // xyz medium bounds (m), w = distance LOD: view depth past which cells take one node
    float4 sun_dir;        // xyz unit vector toward the sun, w = depth encoding a
    float4 sun_illum;      // rgb illuminance (W/m^2), w = depth encoding b (d = a + b / z)
    float4 ambient;        // rgb uniform sky radiance (W/(m^2 sr)), w = ESM exponent
    float4 cascade_rows[12]; // per cascade, 3 rows: world -> (u, v, light depth) in [0,1]
    float4 cascade_far;    // view depth where each cascade ends (m)
    float4 shadow_atlas;   // xy ESM atlas size (texels), zw = 1 / size
    float4 sky_sh[9];      // rgb sky radiance as real SH, band 0..2 (W/(m^2 sr)), world axes
    float4 temporal;       // x = largest history weight this frame (0: none), y = 1 when temporal is on (2: offsets rotated per cell), z = this frame's node offset in [0, 1), w = changed light pairs
    float4 prev_cam_pos;   // last frame's camera, as cam_pos .. cam_fwd (temporal reprojection)
    float4 prev_cam_right;
    float4 prev_cam_up;
    float4 prev_cam_fwd;
    // The heterogeneous medium (fog_media.hlsli).
    uint4  media;          // x = fog volumes in view, y = noise octaves (0: none), z = 1 when the extinction volume is built,
                           // w = fog volumes in the buffer (those in view first, then those shading it from the sun)
    float4 noise;          // x = amplitude, y = frequency of octave 0 (cells per metre)
    float4 noise_frac[8];  // per octave: the camera's lattice position, fraction (xyz)
    uint4  noise_cell[8];  // per octave: the camera's lattice cell, wrapped to the period 256
    float4 grid_origin;    // extinction volume: its corner, camera-relative (m); w = texel length toward the sun (m)
    float4 grid_step[3];   // one texel along each of its axes (m, world axes); [2] points toward the sun
    float4 grid_rows[3];   // camera-relative position -> texture coordinate in [0, 1]^3
};

struct LocalLight
{
    float4 pos_range;      // xyz position (m), w = range (m, 0 = unlimited, < 0 = empty slot)
    float4 intensity;      // rgb intensity (W/sr) times the volumetric scale, w = 1 for spot
    float4 spot_dir;       // xyz unit spot direction, w = cos(outer angle)
    float4 spot_extra;     // x = cos(inner angle), y = first shadow face (-1: none),
                           // z = 1 when dimmed by the medium
};

// Light i of a light table read as four RGBA32F texels a light (a uniform texel buffer over
// the same buffer). lavapipe reads a storage buffer inside control flow one lane at a time,
// each component behind its own bounds check: the light record as a StructuredBuffer cost
// density + lighting 77 of its 212 ms on default.toml (docs/frame-plan.md, "Tables as texel
// buffers"), where a texel fetch gathers every lane at once.
LocalLight light_from_table(Buffer<float4> table, uint i)
{
    LocalLight l;
    l.pos_range = table.Load(int(4u * i));
    l.intensity = table.Load(int(4u * i + 1u));
    l.spot_dir = table.Load(int(4u * i + 2u));
    l.spot_extra = table.Load(int(4u * i + 3u));
    return l;
}

// The frame plan's variant (crates/brume-fog/src/plan.rs, V_* bits), a specialization
// constant: a path whose bit is off is compiled out of the pipeline. Unspecialised, every
// path is in and the runtime flags decide.
[[vk::constant_id(0)]] const uint VARIANT = 0xFFFFFFFFu;
#define V_SUN           1u
#define V_SUN_SHADOWS   2u
#define V_SUN_DIMMED    4u
#define V_LIGHTS        8u
#define V_LIGHT_DIMMING 16u
#define V_LIGHT_SHADOWS 32u
#define V_AMBIENT       64u
#define V_BOUNDED       128u
#define V_FALLOFF       256u
#define V_LIGHT_BINS    512u
#define V_EARLY_OUT     1024u
#define V_SKY_SH        2048u
#define V_NOISE         4096u
#define V_VOLUMES       8192u
#define V_MEDIA_GRID    16384u
#define V_SPOT_LIGHTS   32768u
#define V_CHROMATIC     131072u
#define V_APPLY_FOG     65536u
#define V_VOLUME_PATHS  262144u
#define V_NEAR_LIGHTS   524288u
#define V_SUN_EDGES     1048576u
#define V_VOLUME_SOURCE 2097152u
#define V_CLOSED_FORM_CELLS 4194304u
#define V_VOLUME_TEXTURES 8388608u
#define V_SUN_PCF 33554432u
#define V_SUN_ESM 67108864u
#define V_LIGHT_PATHS 134217728u  // the lights' paths through the fog volumes from a table (fog_light_paths.hlsli)
// Not a plan bit: temporal's switch for a frame whose camera moved (every other bit is on
// in its pipelines, plan.rs V_VIEW_MOVED).
#define V_VIEW_MOVED 16777216u
#define HAS(bit) ((VARIANT & (bit)) != 0u)

// Light clusters (fog_light_bins.cs.hlsl): BIN_SIZE froxels (8 x 8 columns, 4 slices)
// each, BIN_CAPACITY lights. Shallow in depth: the far slices are long.
#define BIN_SIZE uint3(8u, 8u, 4u)
#define BIN_CAPACITY 128u
// After the clusters' lists, one per column of clusters (8 x 8 froxel columns, every
// depth): the lights whose near field (fog_light.hlsli) can touch it, NEAR_BIN_CAPACITY
// at most (more: NEAR_BIN_CAPACITY + 1, "test them all").
#define NEAR_BIN_CAPACITY 16u
// The sun columns' table (fog_sun_columns.cs.hlsl): entries a slice along each column ray
// (slices * SUN_COLUMN_STEPS + 1 in all). 2 was better than 1 and than 4 on god_rays.
#define SUN_COLUMN_STEPS 2u


// Binding 0 of set 0 in every pass that includes this file: the frame constants. The
// fog's own compute passes define FOG_CONSTANTS_STORAGE and read them from a storage
// buffer. Mesa 22.3's lavapipe (Debian 12) folds uniform-buffer values that branches and
// loop counts depend on into a new shader compiled at dispatch time, and never frees the
// old one: a leak of one shader a frame (docs/memory.md). Storage-buffer loads are never
// folded. The host's shaders (surfaces, transparents through fog_apply.hlsli) keep the
// uniform buffer; every member is 16 bytes, so both layouts are the same.
//
// Each entry point begins with FOG_LOAD_CONSTANTS(): the storage buffer is read once into
// private memory. lavapipe bounds-checks every storage-buffer load lane by lane and cannot
// hoist one past the shader's image stores, so reading fog_constants[0] where it is used
// cost density + lighting 4.6x its time with the uniform buffer (docs/temporal.md).
// A pixel shader that reads a few members (host_surface.ps) defines
// FOG_CONSTANTS_IN_PLACE too: copying the whole block per pixel cost it more than it saved.
#if defined(FOG_CONSTANTS_STORAGE) && defined(FOG_CONSTANTS_IN_PLACE)
[[vk::binding(0, 0)]] StructuredBuffer<FogConstants> fog_constants;
#define fog (fog_constants[0])
#define FOG_LOAD_CONSTANTS()
#elif defined(FOG_CONSTANTS_STORAGE)
[[vk::binding(0, 0)]] StructuredBuffer<FogConstants> fog_constants;
static FogConstants fog;
#define FOG_LOAD_CONSTANTS() fog = fog_constants[0]
#else
[[vk::binding(0, 0)]] ConstantBuffer<FogConstants> fog;
#define FOG_LOAD_CONSTANTS()
#endif

static const float PI = 3.14159265358979;

// The radius of a light's near field (fog_light.hlsli: the split into near and far).
// R is NEAR_COLUMNS froxel column widths at the light's view depth (the near plane's for
// a light behind it); 0 without V_NEAR_LIGHTS, where the froxels take the whole light.
// A spot's cone is narrower than a column near its apex, and the froxels blur it there
// (a flashlight 1.5 m ahead: 22% S error outside the light cores with R = 5 columns, 2.6%
// with this): its R reaches to where the cone is NEAR_CONE_ACROSS columns wide, up to
// NEAR_SPOT_COLUMNS (docs/light-cores.md, "Spots near their apex").
#define NEAR_COLUMNS 5.0
#define NEAR_CONE_ACROSS 32.0
#define NEAR_SPOT_COLUMNS 40.0
float near_radius(LocalLight light)
{
    if (!HAS(V_NEAR_LIGHTS)) return 0.0;
    float z = max(dot(light.pos_range.xyz - fog.cam_pos.xyz, fog.cam_fwd.xyz), fog.cam_pos.w);
    float columns = NEAR_COLUMNS;
    if (HAS(V_SPOT_LIGHTS) && light.intensity.w > 0.5)
    {
        float c = clamp(light.spot_dir.w, 1e-3, 1.0 - 1e-6);  // cos(outer angle)
        columns = clamp(0.5 * NEAR_CONE_ACROSS * c / sqrt(1.0 - c * c), NEAR_COLUMNS, NEAR_SPOT_COLUMNS);
    }
    return columns * 2.0 * z * length(fog.cam_right.xyz) / float(fog.volume.x);
}

// Entry k of column (x, y) in the sun columns' table (SUN_COLUMN_STEPS), k-major so that
// neighbouring columns' entries are neighbours.
uint sun_column_index(uint2 column, uint k)
{
    return (k * fog.volume.y + column.y) * fog.volume.x + column.x;
}

// Per-component choice that never mixes the two sides arithmetically (so an inf or NaN on
// the side not taken cannot leak in, as it would through lerp).
float3 choose3(bool3 c, float3 a, float3 b)
{
    return float3(c.x ? a.x : b.x, c.y ? a.y : b.y, c.z ? a.z : b.z);
}

// e^x - 1 to float precision at every x, where exp(x) - 1 would lose all digits as
// x -> 0: a Taylor series to x^9 below |x| = 0.5 (truncation x^10/10! < 3e-10 relative),
// above it exp(x) - 1, whose rounding the subtraction amplifies at most 2.5x there. One
// exp and nine multiply-adds: lavapipe runs both sides of every branch (docs/temporal.md),
// so the Kahan form (u - 1) x / log(u) this replaced cost an exp, a log and a division on
// every call.
float expm1_safe1(float x)
{
    float series = x * (1.0 + x * (1.0 / 2.0 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x * (1.0 / 120.0
                   + x * (1.0 / 720.0 + x * (1.0 / 5040.0 + x * (1.0 / 40320.0 + x * (1.0 / 362880.0)))))))));
    return abs(x) < 0.5 ? series : exp(x) - 1.0;
}
float3 expm1_safe(float3 x)
{
    return float3(expm1_safe1(x.x), expm1_safe1(x.y), expm1_safe1(x.z));
}
// log(1 + x) to float precision: series below |x| = 0.01, Kahan's form above.
float log1p_safe(float x)
{
    if (abs(x) < 0.01) return x * (1.0 - x * (0.5 - x * (1.0 / 3.0 - x * 0.25)));
    float u = 1.0 + x;
    return u == 1.0 ? x : log(u) * x / (u - 1.0);
}

// (1 - e^-x) / x, -> 1 as x -> 0, for any sign of x: the energy-conserving slice integral
// without a division by sigma_t.
float one_minus_exp_over_x1(float x)
{
    return abs(x) < 1e-30 ? 1.0 : -expm1_safe1(-x) / x;
}
// e^x per channel for an optical depth: one exp where every channel's depth is the same
// (a grey medium without noise or volumes: V_CHROMATIC off), else three.
float3 exp_depth(float3 x)
{
    return HAS(V_CHROMATIC) ? exp(x) : exp(x.x).xxx;
}
float3 one_minus_exp_over_x(float3 x)
{
    if (!HAS(V_CHROMATIC)) return one_minus_exp_over_x1(x.x).xxx;
    return float3(one_minus_exp_over_x1(x.x), one_minus_exp_over_x1(x.y), one_minus_exp_over_x1(x.z));
}
// The mean of e^(-k s) over s in [0, x], given kx = k x: one_minus_exp_over_x1 where
// the medium has a height falloff, and exactly 1 in a pipeline without one (V_FALLOFF
// off), where k is 0, so that pipeline does not evaluate it.
float falloff_mean(float kx)
{
    return HAS(V_FALLOFF) ? one_minus_exp_over_x1(kx) : 1.0;
}
// 1 - e^-x, accurate for small x.
float3 one_minus_exp(float3 x) { return HAS(V_CHROMATIC) ? -expm1_safe(-x) : (-expm1_safe1(-x.x)).xxx; }

// View depth of slice boundary b (0 = the camera, volume.z = the fog range).
float slice_boundary_depth(float b)
{
    float w = b / float(fog.volume.z);
    if (fog.slicing.z == 0.0) return fog.cam_fwd.w * w;
    return fog.cam_fwd.w * expm1_safe1(fog.slicing.x * w) / fog.slicing.y;
}

// Continuous slice coordinate of view depth z (inverse of slice_boundary_depth).
float slice_of_depth(float z)
{
    float w = z / fog.cam_fwd.w;
    if (fog.slicing.z != 0.0) w = log1p_safe(w * fog.slicing.y) * fog.slicing.z;
    return w * float(fog.volume.z);
}

// Clusters across, down and in depth.
uint3 light_clusters()
{
    return (fog.volume.xyz + BIN_SIZE - 1u) / BIN_SIZE;
}

// Where column `column`'s near list lives: its count in bin_counts, its k-th light in
// bin_lights (after the clusters' own).
uint near_bin_count_at(uint column)
{
    uint3 c = light_clusters();
    return c.x * c.y * c.z + column;
}
uint near_bin_light_at(uint column, uint k)
{
    uint3 c = light_clusters();
    return c.x * c.y * c.z * BIN_CAPACITY + column * NEAR_BIN_CAPACITY + k;
}

// View depth (m) of a host depth value d: z = b / (d - a); 1e30 where nothing was drawn.
float view_depth_of(float d)
{
    float z = fog.sun_illum.w / (d - fog.sun_dir.w);
    return (z > 0.0 && z < 1e30) ? z : 1e30;
}

// Unnormalised ray direction through screen point uv in [0,1]^2 (v down); its forward
// component is 1, so its length is the secant of the angle to the view axis.
float3 ray_dir(float2 uv)
{
    float2 ndc = float2(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
    float3 right = fog.cam_right.xyz, up = fog.cam_up.xyz;
    // The offset is in tangent units: scale the unit axes (|right| = tan_x).
    return fog.cam_fwd.xyz + right * (ndc.x + fog.cam_right.w / length(right))
                           + up * (ndc.y + fog.cam_up.w / length(up));
}

// Henyey-Greenstein, normalised to 1 over the sphere, between the direction the light
// travels (unit `light_dir`) and the direction toward the camera (unit `to_camera`).
// 1 + g^2 - 2 g cos is formed as (1 - g)^2 + g |a - b|^2 (or (1 + g)^2 - g |a + b|^2 for
// g < 0), with a = light_dir, b = to_camera: near the forward (backward) peak the naive
// form cancels to rounding noise in float32 (|g| = 0.9999 puts the peak at 1e-8).
float phase_hg_dirs(float g, float3 light_dir, float3 to_camera)
{
    float denom;
    if (g >= 0.0)
    {
        float3 d = light_dir - to_camera;
        denom = (1.0 - g) * (1.0 - g) + g * dot(d, d);
    }
    else
    {
        float3 d = light_dir + to_camera;
        denom = (1.0 + g) * (1.0 + g) - g * dot(d, d);
    }
    denom = max(denom, 1e-30);
    return (1.0 - g * g) / (4.0 * PI * denom * sqrt(denom));
}

// Ray / box: (t_enter, t_exit) along origin + t * dir; t_exit < t_enter when missed.
float2 ray_box(float3 origin, float3 dir, float3 bmin, float3 bmax)
{
    // A zero component would give 0 * inf = NaN for an origin on a face (and min/max of
    // NaN is undefined in SPIR-V): use a tiny positive component instead.
    float3 safe = choose3(abs(dir) < 1e-20, 1e-20, dir);
    float3 inv = 1.0 / safe;
    float3 t0 = (bmin - origin) * inv;
    float3 t1 = (bmax - origin) * inv;
    float3 lo = min(t0, t1);
    float3 hi = max(t0, t1);
    return float2(max(max(lo.x, lo.y), lo.z), min(min(hi.x, hi.y), hi.z));
}

// ESM exponent of cascade i in its [0,1] light-depth units: sharpness (1/m) times the
// cascade's depth range (m); the depth row is direction / range.
float esm_exponent(uint i)
{
    return fog.ambient.w / length(fog.cascade_rows[3 * i + 2].xyz);
}

// Cascade tile holding ESM texel x.
uint esm_tile(uint x)
{
    uint tile_width = max(uint(fog.shadow_atlas.x) / max(fog.screen.w, 1u), 1u);
    return min(x / tile_width, max(fog.screen.w, 1u) - 1u);
}

// Relative density at height y ignoring the bounds: e^(-falloff (y - base)). The
// exponent is capped at 60 (density 1e26: opaque either way) so float32 never overflows
// to inf and turns the scatter march into inf * 0 = NaN.
float density_unbounded(float y)
{
    if (!HAS(V_FALLOFF) || fog.extinction.w == 0.0) return 1.0;  // no falloff: no exp
    // Also capped below (1e-35, still a normal float): a 0 here times an overflowing
    // segment integral would be 0 * inf = NaN.
    return exp(clamp(-fog.extinction.w * (y - fog.bounds_min.w), -80.0, 60.0));
}


// In-scattered sky radiance toward the camera along view direction v (unit, camera to
// point): by Funk-Hecke the HG phase scales band l of the sky's SH by g^l, so
// L_s(v) = sum_l g^l sum_m c_lm Y_lm(v) (the uniform ambient is band 0 alone).
float3 sky_in_scatter(float3 v, float g)
{
    float x = v.x, y = v.y, z = v.z;
    float3 r = fog.sky_sh[0].rgb * 0.2820948;
    r += g * 0.4886025 * (fog.sky_sh[1].rgb * y + fog.sky_sh[2].rgb * z + fog.sky_sh[3].rgb * x);
    r += g * g * (fog.sky_sh[4].rgb * (1.0925484 * x * y) + fog.sky_sh[5].rgb * (1.0925484 * y * z)
                + fog.sky_sh[6].rgb * (0.3153916 * (3.0 * z * z - 1.0)) + fog.sky_sh[7].rgb * (1.0925484 * x * z)
                + fog.sky_sh[8].rgb * (0.5462742 * (x * x - y * y)));
    return r;
}

// Optical depth per channel of the straight segment from a to b (either end may lie
// outside the bounds), in closed form: the part inside the bounds, and the exact
// integral of the height falloff along it.
float3 optical_depth_between(float3 a, float3 b)
{
    float len = length(b - a);
    if (!(len > 0.0)) return 0.0;
    float3 d = (b - a) / len;
    float t0 = 0.0, t1 = len;
    if (HAS(V_BOUNDED) && (fog.screen.z & FLAG_BOUNDED) != 0u)
    {
        float2 t = ray_box(a, d, fog.bounds_min.xyz, fog.bounds_max.xyz);
        t0 = max(t.x, 0.0);
        t1 = min(t.y, len);
        if (!(t1 > t0)) return 0.0;
    }
    float x = t1 - t0;
    float rho = density_unbounded(a.y + d.y * t0);
    float depth = min(rho * x * falloff_mean(fog.extinction.w * d.y * x), 1e30);
    return choose3(fog.extinction.rgb > 0.0, fog.extinction.rgb * depth, 0.0);
}

// Transmittance of the medium along the sun's path from p, per channel (1 when the sun
// is not dimmed). For a point outside a bounded medium (a surface below the fog box, say)
// the path starts where the sun ray enters the box.
float3 sun_transmittance(float3 p)
{
    if (!HAS(V_SUN_DIMMED) || (fog.screen.z & FLAG_SUN_DIMMED) == 0u) return 1.0;
    float3 l = fog.sun_dir.xyz;
    float k = fog.extinction.w * l.y;  // density exponent change per metre toward the sun
    float3 sigma_t = fog.extinction.rgb;
    float3 start = p;
    float path;  // metres of medium toward the sun
    if (HAS(V_BOUNDED) && (fog.screen.z & FLAG_BOUNDED) != 0u)
    {
        float2 t = ray_box(p, l, fog.bounds_min.xyz, fog.bounds_max.xyz);
        float enter = max(t.x, 0.0);
        if (t.y <= enter) return 1.0;
        start = p + l * enter;
        path = t.y - enter;
    }
    else
        path = 1e30;
    float rel = density_unbounded(start.y);
    float3 tau;
    if (path >= 1e29)  // unbounded: converges only when the density falls toward the sun
        tau = k > 0.0 ? sigma_t * rel / k : choose3(sigma_t > 0.0, 1e30, 0.0);
    else
        tau = sigma_t * rel * path * falloff_mean(k * path);
    return exp_depth(-tau);
}

// Temporal reprojection: where the centre of cell id (world position p, view depth z)
// was in last frame's volume, in texture coordinates c. False when it was behind the
// previous camera; c outside [0, 1] is outside last frame's volume.
bool previous_coords(uint3 id, out float3 p, out float z, out float3 c)
{
    float2 uv = (float2(id.xy) + 0.5) / float2(fog.volume.xy);
    // The centre in slice coordinates, so a still camera lands on texel centres.
    z = slice_boundary_depth(float(id.z) + 0.5);
    p = fog.cam_pos.xyz + ray_dir(uv) * z;
    c = -1.0;
    float3 d = p - fog.prev_cam_pos.xyz;
    float pz = dot(d, fog.prev_cam_fwd.xyz);
    if (!(pz > 0.0)) return false;
    float3 dir = d / pz;
    float2 ndc = float2(dot(dir, fog.prev_cam_right.xyz) / dot(fog.prev_cam_right.xyz, fog.prev_cam_right.xyz)
                            - fog.prev_cam_right.w / length(fog.prev_cam_right.xyz),
                        dot(dir, fog.prev_cam_up.xyz) / dot(fog.prev_cam_up.xyz, fog.prev_cam_up.xyz)
                            - fog.prev_cam_up.w / length(fog.prev_cam_up.xyz));
    c = float3(0.5 * ndc.x + 0.5, 0.5 - 0.5 * ndc.y, slice_of_depth(pz) / float(fog.volume.z));
    return true;
}

// A cell whose history moved by more than this many cells since last frame takes a centred
// node (fog_inject.cs) and, under a moving view, a sharpened and clamped history
// (fog_temporal.cs).
static const float HISTORY_MOVED = 0.1;

// Cells the history of cell id moved since last frame (1e30 where it has none to move).
float cells_moved(uint3 id, float3 c, bool valid)
{
    if (!valid || any(c < 0.0) || any(c > 1.0)) return 1e30;
    return length(c * float3(fog.volume.xyz) - (float3(id) + 0.5));
}

// The checkerboard (docs/temporal.md): under temporal reprojection with a history, density
// + lighting computes the columns whose x + y + parity is even, half of them, and the
// parity alternates each frame. Every column is computed when the flag is off.
uint checker_parity() { return (fog.screen.z & FLAG_CHECKER_PARITY) != 0u ? 1u : 0u; }
bool column_computed(uint2 xy)
{
    return (fog.screen.z & FLAG_CHECKERBOARD) == 0u || ((xy.x + xy.y + checker_parity()) & 1u) == 0u;
}
// The column density + lighting's thread t computes: t itself, or under the checkerboard
// the t.x-th computed column of row t.y.
uint2 column_of_thread(uint2 t)
{
    if ((fog.screen.z & FLAG_CHECKERBOARD) == 0u) return t;
    return uint2(2u * t.x + ((t.y + checker_parity()) & 1u), t.y);
}

#endif

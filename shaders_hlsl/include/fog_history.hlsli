// Temporal reprojection's history under a moving view (fog_temporal.cs): a sharper resample
// than the trilinear fetch, and the range of this frame's neighbours to clamp it to.
#ifndef FOG_HISTORY_HLSLI
#define FOG_HISTORY_HLSLI
#include "fog_common.hlsli"

// Whether v can enter a blend: no NaN and nothing at or near infinity.
bool finite4(float4 v) { return all(v == v) && all(abs(v) < 3.0e38); }

// The history at c (normalised froxel coordinates) through a Catmull-Rom filter across the
// slice (five trilinear taps, the four corner ones left out) and linear in depth. A moving
// view lands a cell between last frame's texel centres, and the trilinear fetch blurs it by
// up to half a cell each frame; this one keeps it sharp. At a texel centre it is the texel.
// Catmull-Rom in depth too was measured and is worse moving forward (docs/temporal.md).
float4 history_sharp(Texture3D<float4> t, SamplerState s, float3 c)
{
    float2 size = float2(fog.volume.xy);
    float2 pos = c.xy * size;
    float2 base = floor(pos - 0.5) + 0.5;  // the texel centre below pos
    float2 f = pos - base;
    float2 w0 = f * (-0.5 + f * (1.0 - 0.5 * f));
    float2 w1 = 1.0 + f * f * (-2.5 + 1.5 * f);
    float2 w2 = f * (0.5 + f * (2.0 - 1.5 * f));
    float2 w3 = f * f * (-0.5 + 0.5 * f);
    // The middle two texels of each axis in one linear tap.
    float2 w12 = w1 + w2;
    float2 t0 = (base - 1.0) / size, t12 = (base + w2 / w12) / size, t3 = (base + 2.0) / size;
    float4 r = (w12.x * w0.y) * t.SampleLevel(s, float3(t12.x, t0.y, c.z), 0);
    r += (w0.x * w12.y) * t.SampleLevel(s, float3(t0.x, t12.y, c.z), 0);
    r += (w12.x * w12.y) * t.SampleLevel(s, float3(t12.x, t12.y, c.z), 0);
    r += (w3.x * w12.y) * t.SampleLevel(s, float3(t3.x, t12.y, c.z), 0);
    r += (w12.x * w3.y) * t.SampleLevel(s, float3(t12.x, t3.y, c.z), 0);
    float wsum = w12.x * w0.y + w0.x * w12.y + w12.x * w12.y + w3.x * w12.y + w12.x * w3.y;
    return r / wsum;
}

// The per-channel range of this frame's J (lo_j, hi_j) and sigma_t (lo_e, hi_e) over cell id
// and its six face neighbours that density + lighting computed. The history is clamped to
// it: what a resample carries from across a shaft's edge or a wall, the neighbours do not
// have, so it cannot stay.
void neighbour_range(Texture3D<float4> source, Texture3D<float4> extinction, uint3 id, float3 j, float3 e,
                     out float3 lo_j, out float3 hi_j, out float3 lo_e, out float3 hi_e)
{
    lo_j = j; hi_j = j; lo_e = e; hi_e = e;
    const int3 offsets[6] = { int3(1, 0, 0), int3(-1, 0, 0), int3(0, 1, 0), int3(0, -1, 0), int3(0, 0, 1), int3(0, 0, -1) };
    // Unrolled (no early exits, which kept spirv-opt from it): offsets[k] at a loop's index
    // was a branch per entry on lavapipe.
    [unroll] for (uint k = 0u; k < 6u; ++k)
    {
        int3 q = int3(id) + offsets[k];
        if (all(q >= 0) && all(q < int3(fog.volume.xyz)))
        {
            float4 qj = source.Load(int4(q, 0));
            float3 qe = extinction.Load(int4(q, 0)).rgb;
            if (qj.a > 0.5 && finite4(qj) && finite4(float4(qe, 0.0)))
            {
                lo_j = min(lo_j, qj.rgb); hi_j = max(hi_j, qj.rgb);
                lo_e = min(lo_e, qe); hi_e = max(hi_e, qe);
            }
        }
    }
}
// This frame's estimate for a cell the checkerboard left out (column_computed): the mean of
// its two neighbours along the row, which density + lighting computed. Alpha is the
// largest of theirs (2 where one is heterogeneous), 0 where the early out skipped them all.
// Every cell pays for it (lavapipe runs an if's block, and a loop's first pass, for every
// lane), and the eight loads of the four neighbours across the slice were a third of the
// temporal pass (docs/temporal.md); the two along the row are as near.
void row_mean(Texture3D<float4> source, Texture3D<float4> extinction, uint3 id, out float4 j, out float3 e)
{
    float3 sj = 0.0, se = 0.0;
    float n = 0.0, a = 0.0;
    const int3 faces[2] = { int3(1, 0, 0), int3(-1, 0, 0) };
    [unroll] for (uint k = 0u; k < 2u; ++k)
    {
        int3 q = int3(id) + faces[k];
        if (all(q >= 0) && all(q < int3(fog.volume.xyz)))
        {
            float4 qj = source.Load(int4(q, 0));
            float3 qe = extinction.Load(int4(q, 0)).rgb;
            if (qj.a > 0.5 && finite4(qj) && finite4(float4(qe, 0.0)))
            {
                sj += qj.rgb; se += qe; n += 1.0; a = max(a, qj.a);
            }
        }
    }
    j = n > 0.0 ? float4(sj / n, a) : float4(0.0, 0.0, 0.0, 0.0);
    e = n > 0.0 ? se / n : 0.0;
}
#endif

// A heterogeneous cell's segment cut where a sharp fog volume begins or ends along it, so
// the lights' nodes never straddle a volume's face. Sampled across a face, the medium is a
// step that 3 nodes cannot integrate: a dense box's front face inside a slice left the
// lit smoke around lamp_in_smoke's lamp 5-11% dark (docs/richer-media.md, "Pieces").
// Each piece's medium is taken at its midpoint, constant over the piece, so the camera's
// optical depth inside the cell is exact at every node for sharp untextured volumes.
// Used only without noise and density textures, whose medium varies inside a piece too
// (their cells keep the four strata).
#ifndef BRUME_FOG_CELL_PIECES
#define BRUME_FOG_CELL_PIECES
#include "fog_media.hlsli"

#define MAX_PIECE_CUTS 8
// The pieces of the current cell (thread-private; set by cut_at_volumes, reset per cell by
// fog_inject, whose thread walks a column). PIECES = 0: the cell is not cut and keeps its
// strata.
static uint PIECES = 0u;
static float PIECE_Z[MAX_PIECE_CUTS + 2];        // view-depth bounds, PIECES + 1 of them
static float3 PIECE_SIGMA[MAX_PIECE_CUTS + 1];   // sigma_t over the piece (1/m)
static float3 PIECE_TAU[MAX_PIECE_CUTS + 1];     // sigma_t * view depth from a to its start
static float PIECE_RHO[MAX_PIECE_CUTS + 1];      // the global medium's relative density

// Volume i's stretches of a + u d, u in [0, 1] (camera-relative a): u[0..1] inside its
// shape and, with an edge fade, u[2..3] inside the fade's inner core (where the density
// reaches 1). Returns how many of the four ends are set: 0, 2 or 4.
uint volume_spans(uint i, float3 a, float3 d, out float u[4])
{
    u[0] = u[1] = u[2] = u[3] = -1.0;
    FogVolume v;
    float3 ua, ud;
    if (!volume_shape_along(i, a, d, 1.0, length(d), v, ua, ud)) return 0u;
    if (!volume_chord(v, ua, ud, 1.0, u[0], u[1])) return 0u;
    float core = 1.0 - v.row0_fade.w;
    if (v.row0_fade.w <= 0.0 || core <= 0.0) return 2u;
    return volume_chord(v, ua / core, ud / core, 1.0, u[2], u[3]) ? 4u : 2u;
}

// Cuts the view-depth segment [a, b] of column direction dir (forward component 1) at every
// face (and fade core face) of the volumes in mask that falls strictly inside it, and fills the pieces. Leaves
// PIECES = 0 when no face does, or when more than MAX_PIECE_CUTS do.
void cut_at_volumes(float3 dir, float a, float b, uint mask)
{
    PIECES = 0u;
    uint cuts = 0u;
    float len = b - a;
    for (uint m = mask; m != 0u; m &= m - 1u)
    {
        float u[4];
        uint ends = volume_spans(firstbitlow(m), dir * a, dir * len, u);
        for (uint e = 0u; e < ends; ++e)
        {
            if (!(u[e] > 1e-4 && u[e] < 1.0 - 1e-4)) continue;
            if (cuts == MAX_PIECE_CUTS) return;
            // Insertion into the sorted cuts.
            float z = a + len * u[e];
            uint k = cuts;
            for (; k > 0u && PIECE_Z[k] > z; --k) PIECE_Z[k + 1u] = PIECE_Z[k];
            PIECE_Z[k + 1u] = z;
            ++cuts;
        }
    }
    if (cuts == 0u) return;
    PIECES = cuts + 1u;
    PIECE_Z[0] = a;
    PIECE_Z[PIECES] = b;
    float3 tau = 0.0;
    for (uint k = 0u; k < PIECES; ++k)
    {
        float3 r = dir * (0.5 * (PIECE_Z[k] + PIECE_Z[k + 1u]));
        float rho = global_density(r, fog.cam_pos.xyz + r);
        float3 sigma = fog.extinction.rgb * rho;
        for (uint mm = mask; mm != 0u; mm &= mm - 1u)
        {
            uint i = firstbitlow(mm);
            sigma += fog_volume_table.Load(int(8u * i + 5u)).rgb * volume_density(volume_from_table(i), r);
        }
        PIECE_RHO[k] = rho;
        PIECE_SIGMA[k] = sigma;
        PIECE_TAU[k] = tau;
        tau += sigma * (PIECE_Z[k + 1u] - PIECE_Z[k]);
    }
}
#endif

// Light binning: one thread per cluster of 8x8 froxel columns by 4 slices (BIN_SIZE). Each cluster
// lists the local lights whose range sphere touches its frustum, so the density
// + lighting pass loops only over those (lights without a range touch every cluster).
// Empty slots of the light table (range < 0) are never listed.
// A cluster with more than BIN_CAPACITY lights stores BIN_CAPACITY + 1: "use them all".
// The clusters of slice 0 also list, for their whole column, the lights whose near field
// (near_radius) can touch it: the apply's near lights loop over those only.
#define FOG_CONSTANTS_STORAGE  // the frame constants as a storage buffer: docs/memory.md
#include "fog_common.hlsli"

[[vk::binding(1, 0)]] StructuredBuffer<LocalLight> lights;
[[vk::binding(2, 0)]] RWStructuredBuffer<uint> bin_counts;
[[vk::binding(3, 0)]] RWStructuredBuffer<uint> bin_lights;

// Whether a sphere (camera-relative centre p, radius r) can touch the frustum between the
// side planes n (inward normals through the eye) and view depths [z0, z1]: unless it lies
// wholly outside one of them (conservative at the corners, exact on the faces).
bool sphere_touches(float3 p, float r, float3 n[4], float z0, float z1)
{
    float z = dot(p, fog.cam_fwd.xyz);
    bool touches = z > z0 - r && z < z1 + r;
    [unroll] for (int k = 0; k < 4; ++k) touches = touches && dot(p, n[k]) > -r;
    return touches;
}

[numthreads(64, 1, 1)]
void main(uint3 id : SV_DispatchThreadID)
{
    FOG_LOAD_CONSTANTS();
    uint3 clusters = light_clusters();
    uint total = clusters.x * clusters.y * clusters.z;
    if (id.x >= total) return;
    uint3 c = uint3(id.x % clusters.x, (id.x / clusters.x) % clusters.y, id.x / (clusters.x * clusters.y));
    uint3 lo = c * BIN_SIZE;
    uint3 hi = min(lo + BIN_SIZE, fog.volume.xyz);
    float z0 = slice_boundary_depth(float(lo.z));
    float z1 = slice_boundary_depth(float(hi.z));
    // The cluster is a small frustum: four planes through the eye (its column edges) and
    // two view depths.
    float2 uv_lo = float2(lo.xy) / float2(fog.volume.xy);
    float2 uv_hi = float2(hi.xy) / float2(fog.volume.xy);
    float3 inside = ray_dir((uv_lo + uv_hi) * 0.5);  // a direction inside the cluster
    float3 n[4];
    n[0] = normalize(cross(ray_dir(float2(uv_lo.x, 0.0)), ray_dir(float2(uv_lo.x, 1.0))));
    n[1] = normalize(cross(ray_dir(float2(uv_hi.x, 0.0)), ray_dir(float2(uv_hi.x, 1.0))));
    n[2] = normalize(cross(ray_dir(float2(0.0, uv_lo.y)), ray_dir(float2(1.0, uv_lo.y))));
    n[3] = normalize(cross(ray_dir(float2(0.0, uv_hi.y)), ray_dir(float2(1.0, uv_hi.y))));
    [unroll] for (int k = 0; k < 4; ++k)
        if (dot(n[k], inside) < 0.0) n[k] = -n[k];
    uint count = 0;
    for (uint i = 0; i < fog.volume.w; ++i)
    {
        float range = lights[i].pos_range.w;
        if (range < 0.0) continue;  // an empty or unflagged slot
        if (range > 0.0 && !sphere_touches(lights[i].pos_range.xyz - fog.cam_pos.xyz, range, n, z0, z1))
            continue;
        if (count < BIN_CAPACITY) bin_lights[id.x * BIN_CAPACITY + count] = i;
        count += 1;
    }
    uint n_lights = count;
    bin_counts[id.x] = min(n_lights, BIN_CAPACITY + 1);
    if (!HAS(V_NEAR_LIGHTS) || c.z != 0u) return;
    uint column = c.x + clusters.x * c.y;
    uint near = 0;
    for (uint j = 0; j < fog.volume.w; ++j)
    {
        LocalLight light = lights[j];
        if (light.pos_range.w < 0.0) continue;
        // The whole column, camera to fog range.
        if (!sphere_touches(light.pos_range.xyz - fog.cam_pos.xyz, near_radius(light), n, 0.0, fog.cam_fwd.w))
            continue;
        if (near < NEAR_BIN_CAPACITY) bin_lights[near_bin_light_at(column, near)] = j;
        near += 1;
    }
    bin_counts[near_bin_count_at(column)] = min(near, NEAR_BIN_CAPACITY + 1);
}

// One face of a Bevy point or spot light's shadow map (a single layer, depth = near /
// distance along the face's axis, 0 = nothing in the way: the fog's own convention) →
// its tile of the fog's light atlas. Used by brume-bevy (light_shadows.rs).
[[vk::binding(0, 0)]] Texture2D<float> bevy_face;
[[vk::binding(1, 0)]] RWTexture2D<float> light_atlas;

struct Push {
    uint size;     // texels per side of the face and of its tile
    uint origin_x; // the tile's top-left texel in the atlas
    uint origin_y;
};
[[vk::push_constant]] ConstantBuffer<Push> push;

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID) {
    if (id.x >= push.size || id.y >= push.size) {
        return;
    }
    light_atlas[uint2(push.origin_x + id.x, push.origin_y + id.y)] = bevy_face.Load(int3(id.xy, 0));
}

// Bevy's directional shadow map (a 2D array with one layer per cascade, reversed depth:
// 1 nearest the sun) → the fog's sun atlas (the cascades side by side, depth 0 nearest
// the sun). One thread per texel; z is the cascade. Used by brume-bevy (shadows.rs).
[[vk::binding(0, 0)]] Texture2DArray<float> bevy_cascades;
[[vk::binding(1, 0)]] RWTexture2D<float> sun_atlas;

struct Push {
    uint size;       // texels per side of one cascade
    uint base_layer; // the sun's first cascade in Bevy's array
};
[[vk::push_constant]] ConstantBuffer<Push> push;

[numthreads(8, 8, 1)]
void main(uint3 id : SV_DispatchThreadID) {
    if (id.x >= push.size || id.y >= push.size) {
        return;
    }
    float d = bevy_cascades.Load(int4(id.x, id.y, id.z + push.base_layer, 0));
    sun_atlas[uint2(id.x + id.z * push.size, id.y)] = 1.0 - d;
}

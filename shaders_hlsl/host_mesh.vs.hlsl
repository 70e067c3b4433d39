// Host: camera transform for the depth prepass and the surface pass. Rows of a reversed-Z,
// infinite-far projection (depth = near / view depth).
struct CameraParams { float4 rows[4]; };
[[vk::push_constant]] ConstantBuffer<CameraParams> camera;

struct VsIn { [[vk::location(0)]] float3 pos : POSITION; [[vk::location(1)]] float3 normal : NORMAL; [[vk::location(2)]] float3 albedo : COLOR0; };
struct VsOut
{
    float4 pos : SV_Position;
    [[vk::location(0)]] float3 world : TEXCOORD0;
    [[vk::location(1)]] float3 normal : NORMAL;
    [[vk::location(2)]] float3 albedo : COLOR0;
};

VsOut main(VsIn v)
{
    float4 p = float4(v.pos, 1.0);
    VsOut o;
    o.pos = float4(dot(camera.rows[0], p), dot(camera.rows[1], p), dot(camera.rows[2], p), dot(camera.rows[3], p));
    o.world = v.pos;
    o.normal = v.normal;
    o.albedo = v.albedo;
    return o;
}

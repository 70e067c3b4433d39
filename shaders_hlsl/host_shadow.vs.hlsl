// Host: sun cascade depth. World position -> (u, v, light depth) through three rows.
struct ShadowParams { float4 rows[3]; };
[[vk::push_constant]] ConstantBuffer<ShadowParams> params;

struct VsIn { [[vk::location(0)]] float3 pos : POSITION; [[vk::location(1)]] float3 normal : NORMAL; [[vk::location(2)]] float3 albedo : COLOR0; };

float4 main(VsIn v) : SV_Position
{
    float4 p = float4(v.pos, 1.0);
    float3 s = float3(dot(params.rows[0], p), dot(params.rows[1], p), dot(params.rows[2], p));
    return float4(s.xy * 2.0 - 1.0, s.z, 1.0);
}

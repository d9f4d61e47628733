// The gpu filter's pass: one textureSampleGrad per query, with the sampler's wrap modes,
// linear filtering and anisotropy clamp 16, on the project's own pyramid as the mip chain.

struct Query {
    uv: vec2<f32>,
    ddx: vec2<f32>,
    ddy: vec2<f32>,
    pad: vec2<f32>,
}

@group(0) @binding(0) var pyramid: texture_2d<f32>;
@group(0) @binding(1) var trilinear_aniso: sampler;
@group(0) @binding(2) var<storage, read> queries: array<Query>;
@group(0) @binding(3) var<storage, read_write> results: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&results) {
        return;
    }
    let q = queries[i];
    results[i] = textureSampleGrad(pyramid, trilinear_aniso, q.uv, q.ddx, q.ddy);
}

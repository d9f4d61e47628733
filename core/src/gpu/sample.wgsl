// The gpu filter's pass: one textureSampleGrad per query, with the sampler's wrap modes,
// linear filtering and the anisotropy clamp, on the project's own pyramid as the mip chain.
//
// Each query runs on four invocations laid out as a fragment shader's 2 x 2 quad: the query's
// uv, uv + ddx, uv + ddy and uv + ddx + ddy, each with the explicit gradients, and the first
// writes the result. A sampler that follows the specification reads only the gradients; one
// that takes the quad's finite differences (lavapipe's anisotropic path does, as measured,
// see the module doc of core/src/gpu) then finds the same derivatives in them.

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
    let i = id.x / 4u;
    let corner = id.x % 4u;
    // Every invocation of a quad samples (none returns early), as in a fragment quad.
    let q = queries[min(i, arrayLength(&queries) - 1u)];
    let uv = q.uv + f32(corner & 1u) * q.ddx + f32(corner >> 1u) * q.ddy;
    let c = textureSampleGrad(pyramid, trilinear_aniso, uv, q.ddx, q.ddy);
    if corner == 0u && i < arrayLength(&results) {
        results[i] = c;
    }
}

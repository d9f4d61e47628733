// The gpu filter's pass: one textureSampleGrad per query, with the sampler's wrap modes,
// linear filtering and the anisotropy clamp, on the project's own pyramid as the mip chain.
//
// Each query runs on eight invocations: twice a fragment shader's 2 x 2 quad at the query's
// uv, uv + ddx, uv + ddy and uv + ddx + ddy, each with the explicit gradients; the first
// writes the result. A sampler that follows the specification reads only the gradients.
// Lavapipe's anisotropic path also reads the quad's finite differences and shares work over
// its 8-lane SIMD vector (measured; the module doc of core/src/filter/gpu): with this layout it
// finds the query's own derivatives there, and a query's answer depends on nothing else.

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
    let i = id.x / 8u;
    let corner = id.x % 4u;
    // Every invocation samples (none returns early), as in a fragment quad.
    let q = queries[min(i, arrayLength(&queries) - 1u)];
    let uv = q.uv + f32(corner & 1u) * q.ddx + f32(corner >> 1u) * q.ddy;
    let c = textureSampleGrad(pyramid, trilinear_aniso, uv, q.ddx, q.ddy);
    if id.x % 8u == 0u && i < arrayLength(&results) {
        results[i] = c;
    }
}

//! Hostile glTF files: each test hand-builds a broken file and asserts that loading it is an
//! error whose message names the file and the problem, never a panic.
//!
//! The loader catches panics as a second line (`SceneError::Panic`); every test here also
//! asserts that the error is *not* that variant, so it is the loader's checks that stop the
//! file, not the `catch_unwind`. Tests pinning a hole in a crate are named after the bug.

use std::path::{Path, PathBuf};

use footprint_core::scene::{MAX_ACCESSOR_COUNT, Scene, SceneError};
use footprint_core::texture::{
    ColorSpace, MAX_DECODE_SIDE_PX, MAX_TEXTURE_MEMORY_BYTES, MAX_TEXTURE_SIDE_PX, Texture,
    TextureError, srgb_to_linear,
};
use glam::{DVec4, Vec2, Vec3};
use serde_json::{Value, json};

// ---------------------------------------------------------------------------------------
// Building files

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|f| f.to_le_bytes()).collect()
}

/// One triangle in a GLB buffer: positions (view 0, 36 bytes), uvs (view 1, 24 bytes) and
/// u16 indices (view 2, 6 bytes, padded to 8).
fn triangle() -> (Value, Vec<u8>) {
    let mut bin = f32_bytes(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    bin.extend(f32_bytes(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0]));
    bin.extend([0u8, 0, 1, 0, 2, 0, 0, 0]);
    let json = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"name": "tri", "primitives": [{
            "attributes": {"POSITION": 0, "TEXCOORD_0": 1},
            "indices": 2
        }]}],
        "buffers": [{"byteLength": 68}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 24},
            {"buffer": 0, "byteOffset": 60, "byteLength": 6}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"}
        ]
    });
    (json, bin)
}

use footprint_core::testing::glb;

/// Sets the value at a JSON pointer, creating the last key of an object if needed.
fn set(json: &mut Value, pointer: &str, value: Value) {
    let (parent, key) = pointer.rsplit_once('/').unwrap();
    let parent = json
        .pointer_mut(parent)
        .unwrap_or_else(|| panic!("no {parent}"));
    match parent {
        Value::Object(map) => {
            map.insert(key.to_owned(), value);
        }
        Value::Array(items) => {
            let i = key.parse::<usize>().unwrap();
            if i == items.len() {
                items.push(value);
            } else {
                items[i] = value;
            }
        }
        _ => panic!("{pointer}: parent is not a container"),
    }
}

/// The triangle with a base-colour texture from image 0, and `image` as image 0.
fn with_texture(json: &mut Value, image: Value) {
    set(json, "/meshes/0/primitives/0/material", json!(0));
    set(
        json,
        "/materials",
        json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]),
    );
    set(json, "/textures", json!([{"source": 0}]));
    set(json, "/images", json!([image]));
}

fn png_bytes(img: image::DynamicImage) -> Vec<u8> {
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

fn png_chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend((data.len() as u32).to_be_bytes());
    let mut body = kind.to_vec();
    body.extend(data);
    out.extend(&body);
    out.extend(crc32(&body).to_be_bytes());
}

/// A PNG whose header claims `width × height` RGBA8 pixels, followed by a few bytes of
/// image data: enough for a decoder to read the header, nothing like the pixels it claims.
fn png_header_claiming(width: u32, height: u32) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend(width.to_be_bytes());
    ihdr.extend(height.to_be_bytes());
    ihdr.extend([8, 6, 0, 0, 0]);
    png_chunk(&mut out, b"IHDR", &ihdr);
    png_chunk(
        &mut out,
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    );
    png_chunk(&mut out, b"IEND", &[]);
    out
}

fn base64(bytes: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// A fresh, empty folder for one test.
fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "footprint-hostile-gltf-{tag}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

// ---------------------------------------------------------------------------------------
// Loading and asserting

fn load(name: &str, bytes: &[u8]) -> Result<Scene, SceneError> {
    Scene::from_gltf_bytes(Path::new(name), bytes)
}

/// Asserts that loading fails with an error that is not a caught panic and whose message
/// names the file and contains every one of `needles`; returns the error.
#[track_caller]
fn expect_error(name: &str, bytes: &[u8], needles: &[&str]) -> SceneError {
    let err = match load(name, bytes) {
        Ok(scene) => panic!(
            "{name} loaded ({} triangles), expected an error mentioning {needles:?}",
            scene.triangle_count()
        ),
        Err(e) => e,
    };
    assert!(
        !matches!(err, SceneError::Panic { .. }),
        "{name}: the checks missed it and a panic was caught: {err}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains(name),
        "{name}: the message does not name the file: {msg}"
    );
    for needle in needles {
        assert!(
            msg.contains(needle),
            "{name}: {needle:?} missing from: {msg}"
        );
    }
    err
}

#[track_caller]
fn expect_json_error(name: &str, json: &Value, bin: &[u8], needles: &[&str]) -> SceneError {
    expect_error(name, &glb(json, bin), needles)
}

#[test]
fn the_hand_built_triangle_loads() {
    let (json, bin) = triangle();
    let scene = load("ok.glb", &glb(&json, &bin)).unwrap();
    assert_eq!(scene.triangle_count(), 1);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    assert_eq!(scene.meshes[0].positions[1], Vec3::X);
    assert_eq!(scene.meshes[0].tex_coords[0][2], Vec2::Y);
}

// ---------------------------------------------------------------------------------------
// Holes in the crates

#[test]
fn position_accessor_out_of_range_is_an_error_not_a_panic() {
    // gltf 1.4.1's validation indexes `accessors[POSITION]` right after reporting it.
    let (mut json, bin) = triangle();
    set(
        &mut json,
        "/meshes/0/primitives/0/attributes/POSITION",
        json!(7),
    );
    expect_json_error(
        "position-out-of-range.glb",
        &json,
        &bin,
        &["POSITION refers to accessor 7", "3 accessors"],
    );
}

#[test]
fn float_indices_are_an_error_not_a_panic() {
    // The crate's `read_indices` hits `unreachable!()` on FLOAT.
    let (mut json, bin) = triangle();
    set(&mut json, "/accessors/2/bufferView", json!(0));
    set(&mut json, "/accessors/2/componentType", json!(5126));
    expect_json_error(
        "float-indices.glb",
        &json,
        &bin,
        &[
            "accessor 2 (indices of mesh 0 ('tri') primitive 0)",
            "FLOAT SCALAR cannot hold indices",
        ],
    );
}

#[test]
fn byte_stride_smaller_than_the_element_is_an_error_not_a_panic() {
    // The crate's accessor iterator asserts that the stride holds the element.
    let (mut json, bin) = triangle();
    set(&mut json, "/bufferViews/0/byteStride", json!(8));
    expect_json_error(
        "small-stride.glb",
        &json,
        &bin,
        &[
            "POSITION of mesh 0 ('tri')",
            "byteStride 8 is smaller than the 12-byte element",
        ],
    );
    // A stride the spec forbids outright (not a multiple of 4).
    let (mut json, bin) = triangle();
    set(&mut json, "/bufferViews/0/byteStride", json!(13));
    expect_json_error("odd-stride.glb", &json, &bin, &["byteStride 13"]);
}

#[test]
fn accessor_count_zero_is_an_error_not_a_panic() {
    // The crate's iterator computes `count - 1` and underflows.
    let (mut json, bin) = triangle();
    set(&mut json, "/accessors/0/count", json!(0));
    expect_json_error(
        "count-zero.glb",
        &json,
        &bin,
        &["accessor 0 (POSITION of mesh 0 ('tri') primitive 0): count 0"],
    );
}

#[test]
fn image_in_a_buffer_view_without_mime_type_is_an_error_not_a_panic() {
    // `Image::source()` unwraps `mimeType` for images in buffer views.
    let (mut json, bin) = triangle();
    with_texture(&mut json, json!({"bufferView": 0}));
    expect_json_error(
        "no-mime.glb",
        &json,
        &bin,
        &["image 0", "bufferView but has no mimeType"],
    );
}

#[test]
fn image_without_uri_or_buffer_view_is_an_error_not_a_panic() {
    // `Image::source()` unwraps `uri` when there is no buffer view.
    let (mut json, bin) = triangle();
    with_texture(&mut json, json!({"name": "nothing"}));
    expect_json_error(
        "no-source.glb",
        &json,
        &bin,
        &["image 0 ('nothing') has neither a uri nor a bufferView"],
    );
    let (mut json, bin) = triangle();
    with_texture(
        &mut json,
        json!({"uri": "a.png", "bufferView": 0, "mimeType": "image/png"}),
    );
    expect_json_error(
        "two-sources.glb",
        &json,
        &bin,
        &["both a uri and a bufferView"],
    );
}

#[test]
fn sparse_accessor_with_huge_count_is_refused_before_allocating() {
    // Without a buffer view, the crate sizes a sparse accessor's iterator from its JSON
    // count: 2^40 VEC3 floats would be 12 TiB, and a failed allocation aborts.
    let (mut json, bin) = triangle();
    set(
        &mut json,
        "/accessors/0",
        json!({"componentType": 5126, "count": 1u64 << 40, "type": "VEC3",
               "min": [0, 0, 0], "max": [1, 1, 0],
               "sparse": {"count": 1,
                          "indices": {"bufferView": 2, "componentType": 5123},
                          "values": {"bufferView": 0}}}),
    );
    let started = std::time::Instant::now();
    expect_json_error(
        "huge-sparse.glb",
        &json,
        &bin,
        &[
            "count 1099511627776 is above the limit",
            &MAX_ACCESSOR_COUNT.to_string(),
        ],
    );
    assert!(started.elapsed().as_secs_f64() < 1.0);
}

#[test]
fn sparse_accessors_are_read_and_their_counts_and_indices_checked() {
    // Zeros substituted at every vertex from the positions view: the original triangle.
    let sparse_positions = |sparse_count: u64, indices_offset: u64| {
        json!({"componentType": 5126, "count": 3, "type": "VEC3",
               "min": [0, 0, 0], "max": [1, 1, 0],
               "sparse": {"count": sparse_count,
                          "indices": {"bufferView": 2, "byteOffset": indices_offset,
                                      "componentType": 5123},
                          "values": {"bufferView": 0}}})
    };
    let (mut json, bin) = triangle();
    set(&mut json, "/accessors/0", sparse_positions(3, 0));
    let scene = load("sparse.glb", &glb(&json, &bin)).unwrap();
    let (reference, _) = triangle();
    let _ = reference;
    assert_eq!(
        scene.meshes[0].positions,
        vec![Vec3::ZERO, Vec3::X, Vec3::Y]
    );
    // More substitutions than elements.
    set(&mut json, "/accessors/0", sparse_positions(4, 0));
    expect_json_error("sparse-count.glb", &json, &bin, &["sparse count 4"]);
    // Substitutions whose indices run past their view.
    set(&mut json, "/accessors/0", sparse_positions(3, 2));
    expect_json_error(
        "sparse-view.glb",
        &json,
        &bin,
        &["sparse indices", "do not fit"],
    );
    // A substitution index past the accessor's elements: the padding after the indices
    // holds 0, so use a buffer whose index view says 9.
    let (mut json, mut bin) = triangle();
    bin.extend([9u8, 0, 0, 0]);
    set(&mut json, "/buffers/0/byteLength", json!(72));
    set(
        &mut json,
        "/bufferViews/3",
        json!({"buffer": 0, "byteOffset": 68, "byteLength": 2}),
    );
    set(
        &mut json,
        "/accessors/0",
        json!({"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
               "min": [0, 0, 0], "max": [1, 1, 0],
               "sparse": {"count": 1,
                          "indices": {"bufferView": 3, "componentType": 5123},
                          "values": {"bufferView": 0}}}),
    );
    expect_json_error(
        "sparse-index.glb",
        &json,
        &bin,
        &["sparse index 9 is out of range"],
    );
}

#[test]
fn camera_type_without_its_projection_is_an_error_not_a_panic() {
    // `Camera::projection()` unwraps the projection its `type` names.
    let (mut json, bin) = triangle();
    set(
        &mut json,
        "/cameras",
        json!([{"type": "perspective",
                "orthographic": {"xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 10}}]),
    );
    set(&mut json, "/nodes/0/camera", json!(0));
    expect_json_error(
        "camera-type.glb",
        &json,
        &bin,
        &["camera 0", "names a projection it does not define"],
    );
}

#[test]
fn glb_header_length_below_twelve_is_an_error_not_an_overflow() {
    // The crate's splitter computes `length - 12` unchecked: a panic in debug builds.
    let (json, bin) = triangle();
    let mut bytes = glb(&json, &bin);
    bytes[8..12].copy_from_slice(&4u32.to_le_bytes());
    expect_error(
        "short-header.glb",
        &bytes,
        &["GLB container", "declares 4 bytes"],
    );
}

// ---------------------------------------------------------------------------------------
// Byte ranges, counts and references

#[test]
fn huge_declared_count_is_an_error_not_an_allocation() {
    let (mut json, bin) = triangle();
    set(&mut json, "/accessors/0/count", json!(1u64 << 33));
    expect_json_error(
        "huge-count.glb",
        &json,
        &bin,
        &["count 8589934592 is above the limit"],
    );
}

#[test]
fn accessor_past_its_buffer_view_is_an_error() {
    let (mut json, bin) = triangle();
    set(&mut json, "/accessors/0/count", json!(4));
    set(&mut json, "/accessors/1/count", json!(4));
    expect_json_error(
        "accessor-past-view.glb",
        &json,
        &bin,
        &[
            "accessor 0 (POSITION",
            "4 elements of 12 bytes",
            "do not fit buffer view 0 (36 bytes)",
        ],
    );
    let (mut json, bin) = triangle();
    set(&mut json, "/accessors/1/byteOffset", json!(4));
    expect_json_error(
        "accessor-offset.glb",
        &json,
        &bin,
        &["TEXCOORD_0", "do not fit"],
    );
}

#[test]
fn buffer_view_past_its_buffer_is_an_error_even_when_the_sum_overflows() {
    let (mut json, bin) = triangle();
    set(&mut json, "/bufferViews/0/byteLength", json!(1000));
    expect_json_error(
        "view-past-buffer.glb",
        &json,
        &bin,
        &["buffer view 0", "run past the end of buffer 0 (68 bytes)"],
    );
    let (mut json, bin) = triangle();
    set(&mut json, "/bufferViews/0/byteOffset", json!(u64::MAX - 10));
    expect_json_error(
        "view-overflow.glb",
        &json,
        &bin,
        &["run past the end of buffer 0"],
    );
    // A buffer that declares more bytes than the binary chunk holds.
    let (mut json, bin) = triangle();
    set(&mut json, "/buffers/0/byteLength", json!(1 << 20));
    set(&mut json, "/bufferViews/0/byteLength", json!(1 << 19));
    expect_json_error(
        "short-buffer.glb",
        &json,
        &bin,
        &["buffer 0", "declares 1048576 bytes"],
    );
}

#[test]
fn index_value_past_the_vertex_count_is_an_error() {
    let (json, mut bin) = triangle();
    bin[64] = 9;
    expect_json_error(
        "index-value.glb",
        &json,
        &bin,
        &["mesh \"tri\"", "index 9 out of range (3 vertices)"],
    );
}

#[test]
fn out_of_range_references_into_arrays_are_errors() {
    for (n, (pointer, value)) in [
        ("/meshes/0/primitives/0/material", json!(5)),
        ("/meshes/0/primitives/0/indices", json!(12)),
        ("/meshes/0/primitives/0/attributes/TEXCOORD_0", json!(12)),
        ("/nodes/0/mesh", json!(3)),
        ("/nodes/0/children", json!([4])),
        ("/nodes/0/camera", json!(0)),
        ("/scenes/0/nodes", json!([2])),
        ("/scene", json!(4)),
        ("/bufferViews/0/buffer", json!(2)),
        ("/accessors/0/bufferView", json!(9)),
    ]
    .into_iter()
    .enumerate()
    {
        let (mut json, bin) = triangle();
        set(&mut json, pointer, value);
        expect_json_error(&format!("reference-{n}.glb"), &json, &bin, &[]);
    }
}

#[test]
fn unequal_attribute_counts_are_an_error() {
    let (mut json, bin) = triangle();
    set(&mut json, "/accessors/1/count", json!(2));
    expect_json_error(
        "unequal-counts.glb",
        &json,
        &bin,
        &["mesh 0 ('tri') primitive 0: TEXCOORD_0 has 2 entries but POSITION has 3"],
    );
}

#[test]
fn attributes_of_a_forbidden_type_are_an_error_not_a_panic() {
    // The crate's `read_tex_coords` and `read_colors` hit `unreachable!()` on these.
    let (mut json, bin) = triangle();
    set(&mut json, "/accessors/1/componentType", json!(5121));
    expect_json_error(
        "uv-u8.glb",
        &json,
        &bin,
        &["UNSIGNED_BYTE VEC2 is not allowed for TEXCOORD_0"],
    );
    let (mut json, bin) = triangle();
    set(&mut json, "/accessors/1/componentType", json!(5125));
    expect_json_error(
        "uv-u32.glb",
        &json,
        &bin,
        &["UNSIGNED_INT VEC2 is not allowed"],
    );
    let (mut json, bin) = triangle();
    set(
        &mut json,
        "/meshes/0/primitives/0/attributes/COLOR_0",
        json!(1),
    );
    expect_json_error(
        "color-vec2.glb",
        &json,
        &bin,
        &["FLOAT VEC2 is not allowed for COLOR_0"],
    );
    let (mut json, bin) = triangle();
    set(&mut json, "/accessors/0/type", json!("VEC2"));
    expect_json_error(
        "position-vec2.glb",
        &json,
        &bin,
        &["not allowed for POSITION"],
    );
    // Normalized 8-bit uvs are allowed.
    let (mut json, mut bin) = triangle();
    bin[36..42].copy_from_slice(&[0, 0, 255, 0, 0, 255]);
    set(&mut json, "/accessors/1/componentType", json!(5121));
    set(&mut json, "/accessors/1/normalized", json!(true));
    let scene = load("uv-unorm8.glb", &glb(&json, &bin)).unwrap();
    assert_eq!(
        scene.meshes[0].tex_coords[0],
        vec![Vec2::ZERO, Vec2::X, Vec2::Y]
    );
}

#[test]
fn node_cycles_are_errors_naming_the_node() {
    let (mut json, bin) = triangle();
    set(
        &mut json,
        "/nodes",
        json!([{"mesh": 0}, {"name": "a", "children": [2]}, {"name": "b", "children": [1]}]),
    );
    expect_json_error(
        "cycle.glb",
        &json,
        &bin,
        &["('a') is part of a cycle of nodes"],
    );
    let (mut json, bin) = triangle();
    set(&mut json, "/nodes/0/children", json!([0]));
    expect_json_error("self-child.glb", &json, &bin, &["node 0 is its own child"]);
    let (mut json, bin) = triangle();
    set(
        &mut json,
        "/nodes",
        json!([{"children": [2]}, {"children": [2]}, {"mesh": 0}]),
    );
    set(&mut json, "/scenes/0/nodes", json!([0, 1]));
    expect_json_error(
        "two-parents.glb",
        &json,
        &bin,
        &["node 2 is a child of both node 0 and node 1"],
    );
    let (mut json, bin) = triangle();
    set(&mut json, "/scenes/0/nodes", json!([0, 0]));
    expect_json_error("root-twice.glb", &json, &bin, &["node 0 is reached twice"]);
}

#[test]
fn a_deep_node_chain_loads_without_recursion() {
    let (mut json, bin) = triangle();
    let depth = 100_000;
    let nodes: Vec<Value> = (0..depth)
        .map(|i| {
            if i + 1 < depth {
                json!({"children": [i + 1], "translation": [0.0, 0.0, 1e-3]})
            } else {
                json!({"mesh": 0})
            }
        })
        .collect();
    set(&mut json, "/nodes", Value::Array(nodes));
    let scene = load("deep.glb", &glb(&json, &bin)).unwrap();
    assert_eq!(scene.triangle_count(), 1);
    assert!((scene.meshes[0].positions[0].z - 99.999).abs() < 0.1);
}

// ---------------------------------------------------------------------------------------
// Values

/// Four separate triangles (no indices), with the given positions and uvs.
fn soup(positions: &[[f32; 3]], uvs: &[[f32; 2]]) -> (Value, Vec<u8>) {
    let n = positions.len();
    let mut bin = f32_bytes(&positions.concat());
    let uv_offset = bin.len();
    bin.extend(f32_bytes(&uvs.concat()));
    let json = json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}}]}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": uv_offset},
            {"buffer": 0, "byteOffset": uv_offset, "byteLength": n * 8}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC2"}
        ]
    });
    (json, bin)
}

#[test]
fn nan_and_infinite_positions_and_uvs_drop_their_triangles_with_a_warning() {
    let ok = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    for (k, bad) in [None, Some(f32::NAN), Some(f32::INFINITY), None, None]
        .into_iter()
        .enumerate()
    {
        let mut tri = ok;
        if let Some(x) = bad {
            tri[1][0] = x;
        }
        positions.extend(tri);
        let mut uv = [[0.0f32, 0.0], [1.0, 0.0], [0.0, 1.0]];
        match k {
            3 => uv[2][1] = f32::NAN,
            4 => uv[0][0] = f32::NEG_INFINITY,
            _ => {}
        }
        uvs.extend(uv);
    }
    let (json, bin) = soup(&positions, &uvs);
    let scene = load("non-finite.glb", &glb(&json, &bin)).unwrap();
    assert_eq!(scene.triangle_count(), 1);
    assert_eq!(scene.warnings.len(), 1, "{:?}", scene.warnings);
    let w = &scene.warnings[0];
    assert!(
        w.contains("non-finite.glb") && w.contains("dropped 4 triangles with non-finite"),
        "{w}"
    );
    let (lo, hi) = scene.bounds().unwrap();
    assert!(lo.is_finite() && hi.is_finite());
    // A node scale that overflows f32 makes finite positions infinite: dropped too.
    let (mut json, bin) = triangle();
    set(&mut json, "/nodes/0/scale", json!([1e30, 1e30, 1e30]));
    set(
        &mut json,
        "/nodes",
        json!([{"children": [1], "scale": [1e30, 1e30, 1e30]}, {"mesh": 0, "scale": [1e30, 1e30, 1e30]}]),
    );
    let scene = load("overflow.glb", &glb(&json, &bin)).unwrap();
    assert_eq!(scene.triangle_count(), 0);
    assert!(
        scene.warnings[0].contains("dropped 1 triangles"),
        "{:?}",
        scene.warnings
    );
}

#[test]
fn degenerate_triangles_are_dropped_with_a_warning() {
    let (mut json, mut bin) = triangle();
    // Vertex 3 on the line through vertices 0 and 1; triangles 0-1-2 (kept), 0-0-1 and
    // 0-1-3 (dropped).
    let mut positions = f32_bytes(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 2.0, 0.0, 0.0]);
    let uvs = f32_bytes(&[0.0; 8]);
    positions.extend(&uvs);
    let indices: Vec<u8> = [0u16, 1, 2, 0, 0, 1, 0, 1, 3]
        .iter()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    positions.extend(&indices);
    bin.clear();
    bin.extend(positions);
    set(&mut json, "/buffers/0/byteLength", json!(bin.len()));
    set(&mut json, "/bufferViews/0/byteLength", json!(48));
    set(
        &mut json,
        "/bufferViews/1",
        json!({"buffer": 0, "byteOffset": 48, "byteLength": 32}),
    );
    set(
        &mut json,
        "/bufferViews/2",
        json!({"buffer": 0, "byteOffset": 80, "byteLength": 18}),
    );
    set(&mut json, "/accessors/0/count", json!(4));
    set(&mut json, "/accessors/1/count", json!(4));
    set(&mut json, "/accessors/2/count", json!(9));
    let scene = load("degenerate.glb", &glb(&json, &bin)).unwrap();
    assert_eq!(scene.meshes[0].triangles, vec![[0, 1, 2]]);
    assert!(
        scene
            .warnings
            .iter()
            .any(|w| w.contains("degenerate.glb") && w.contains("dropped 2 degenerate triangles")),
        "{:?}",
        scene.warnings
    );
}

#[test]
fn empty_scenes_load_with_no_triangles() {
    for (name, json) in [
        ("bare.gltf", json!({"asset": {"version": "2.0"}})),
        (
            "no-nodes.gltf",
            json!({"asset": {"version": "2.0"}, "scenes": [{"nodes": []}]}),
        ),
        (
            "empty-scene.gltf",
            json!({"asset": {"version": "2.0"}, "scenes": [{"nodes": []}], "scene": 0}),
        ),
        (
            "empty-node.gltf",
            json!({"asset": {"version": "2.0"}, "nodes": [{}]}),
        ),
    ] {
        let scene = load(name, &serde_json::to_vec(&json).unwrap()).unwrap();
        assert_eq!(scene.triangle_count(), 0, "{name}");
        assert!(scene.bounds().is_none());
        assert!(
            scene
                .warnings
                .iter()
                .any(|w| w.contains(name) && w.contains("no triangles")),
            "{name}: {:?}",
            scene.warnings
        );
    }
    expect_error("empty.gltf", b"", &[]);
    expect_error("whitespace.gltf", b"   \n", &[]);
    expect_error("no-asset.gltf", b"{}", &[]);
    expect_error(
        "scene-without-nodes.gltf",
        br#"{"asset": {"version": "2.0"}, "scenes": [{}]}"#,
        &["missing field `nodes`"],
    );
    let (json, _) = triangle();
    expect_error(
        "no-bin.glb",
        &glb(&json, &[]),
        &["GLB binary chunk, but the file has none"],
    );
}

// ---------------------------------------------------------------------------------------
// Containers and URIs

#[test]
fn glb_chunk_lengths_that_lie_are_errors_not_panics() {
    let (json, bin) = triangle();
    let good = glb(&json, &bin);
    let json_len = u32::from_le_bytes(good[12..16].try_into().unwrap()) as usize;
    let bin_header = 20 + json_len;
    let patch = |at: usize, value: u32| {
        let mut b = good.clone();
        b[at..at + 4].copy_from_slice(&value.to_le_bytes());
        b
    };
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "json-too-long.glb",
            patch(12, json_len as u32 + 1000),
            "chunk 0 at byte 12 declares",
        ),
        (
            "json-huge.glb",
            patch(12, u32::MAX),
            "chunk 0 at byte 12 declares 4294967295 bytes",
        ),
        ("json-short.glb", patch(12, json_len as u32 - 8), ""),
        ("bin-too-long.glb", patch(bin_header, 1000), "chunk 1"),
        ("bin-huge.glb", patch(bin_header, u32::MAX), "4294967295"),
        ("bin-short.glb", patch(bin_header, 60), ""),
        (
            "total-too-long.glb",
            patch(8, good.len() as u32 + 1),
            "the file has",
        ),
        (
            "total-huge.glb",
            patch(8, u32::MAX),
            "declares 4294967295 bytes",
        ),
        ("version-1.glb", patch(4, 1), "version 1"),
        (
            "bin-first.glb",
            {
                let mut b = good.clone();
                b[16..20].copy_from_slice(b"BIN\0");
                b
            },
            "the first chunk must be JSON",
        ),
        (
            "tiny.glb",
            b"glTF\x02\x00\x00".to_vec(),
            "shorter than the 12-byte header",
        ),
        (
            "cut-chunk-header.glb",
            {
                let mut b = good[..bin_header + 4].to_vec();
                let n = b.len() as u32;
                b[8..12].copy_from_slice(&n.to_le_bytes());
                b
            },
            "truncated chunk header",
        ),
    ];
    for (name, bytes, needle) in cases {
        let needles: Vec<&str> = [needle].into_iter().filter(|n| !n.is_empty()).collect();
        expect_error(name, &bytes, &needles);
    }
}

#[test]
fn bad_base64_is_an_error() {
    let (mut json, bin) = triangle();
    set(
        &mut json,
        "/buffers/0",
        json!({"uri": "data:application/octet-stream;base64,@@not base64@@", "byteLength": 68}),
    );
    expect_error(
        "bad-base64.gltf",
        &serde_json::to_vec(&json).unwrap(),
        &["bad data URI", "data:application/octet-stream;base64,@@"],
    );
    set(
        &mut json,
        "/buffers/0",
        json!({"uri": format!("data:application/octet-stream;base64,{}", base64(&bin)),
               "byteLength": 68}),
    );
    assert_eq!(
        load("good-base64.gltf", &serde_json::to_vec(&json).unwrap())
            .unwrap()
            .triangle_count(),
        1
    );
    with_texture(&mut json, json!({"uri": "data:image/png;base64,!!!!"}));
    expect_error(
        "bad-image-base64.gltf",
        &serde_json::to_vec(&json).unwrap(),
        &["bad data URI"],
    );
    with_texture(&mut json, json!({"uri": "data:image/png,rawbytes"}));
    expect_error(
        "not-base64.gltf",
        &serde_json::to_vec(&json).unwrap(),
        &["only base64 data URIs"],
    );
}

#[test]
fn missing_and_undecodable_images_load_with_a_placeholder_and_a_warning_naming_them() {
    // A missing or broken texture is what real files have (an absent PNG beside a model);
    // it is not a hostile file, so the model loads and the warning names the image.
    let dir = scratch("images");
    let (mut json, bin) = triangle();
    let path = dir.join("img.glb");
    let placeholder = footprint_core::scene::missing_texture_placeholder("p");
    let expect_placeholder = |json: &Value, needles: &[&str]| {
        let scene = Scene::from_gltf_bytes(&path, &glb(json, &bin)).unwrap();
        assert_eq!(scene.textures[0].texels(), placeholder.texels());
        assert_eq!(scene.warnings.len(), 1, "{:?}", scene.warnings);
        for needle in needles.iter().chain(&["img.glb", "placeholder"]) {
            assert!(
                scene.warnings[0].contains(needle),
                "{needle:?}: {:?}",
                scene.warnings
            );
        }
    };

    with_texture(&mut json, json!({"uri": "nothere.png"}));
    expect_placeholder(&json, &["nothere.png"]);

    std::fs::write(dir.join("garbage.png"), b"this is not a png at all").unwrap();
    with_texture(&mut json, json!({"uri": "garbage.png"}));
    expect_placeholder(&json, &["image 0", "garbage.png"]);

    // A real PNG cut short in its pixel data.
    let img = image::RgbaImage::from_fn(64, 64, |x, y| image::Rgba([x as u8, y as u8, 7, 255]));
    let png = png_bytes(image::DynamicImage::ImageRgba8(img));
    std::fs::write(dir.join("cut.png"), &png[..png.len() / 2]).unwrap();
    with_texture(&mut json, json!({"uri": "cut.png"}));
    expect_placeholder(&json, &["cut.png"]);

    let data = format!("data:image/png;base64,{}", base64(b"GIF89a nonsense"));
    with_texture(&mut json, json!({"uri": data}));
    expect_placeholder(&json, &["image 0", "cannot decode"]);

    // The whole PNG loads.
    std::fs::write(dir.join("whole.png"), &png).unwrap();
    with_texture(&mut json, json!({"uri": "whole.png"}));
    let scene = Scene::from_gltf_bytes(&path, &glb(&json, &bin)).unwrap();
    assert_eq!(scene.textures[0].width_px(), 64);
    assert!(scene.warnings.is_empty());
}

#[test]
fn absolute_parent_and_url_uris_are_refused() {
    for uri in [
        "/etc/passwd",
        "../outside.bin",
        "a/../../outside.bin",
        "%2e%2e/outside.bin",
        "https://example.com/x.bin",
        "file:///etc/passwd",
        "C:/x.bin",
        "\\\\server\\share\\x.bin",
    ] {
        let (mut json, _) = triangle();
        set(&mut json, "/buffers/0/uri", json!(uri));
        // The message quotes the URI as Rust does, escapes and all.
        let quoted = format!("{uri:?}");
        let err = expect_error("uris.gltf", &serde_json::to_vec(&json).unwrap(), &[&quoted]);
        assert!(matches!(err, SceneError::RefusedUri { .. }), "{uri}: {err}");
        let (mut json, bin) = triangle();
        with_texture(&mut json, json!({"uri": uri}));
        let err = expect_json_error("image-uris.glb", &json, &bin, &[&quoted]);
        assert!(matches!(err, SceneError::RefusedUri { .. }), "{uri}: {err}");
    }
}

// ---------------------------------------------------------------------------------------
// Bounded resources

#[test]
fn a_png_header_claiming_100000_square_is_refused_without_allocating() {
    let png = png_header_claiming(100_000, 100_000);
    let started = std::time::Instant::now();
    let err = Texture::decode_fitted("huge.png", &png, ColorSpace::Srgb).unwrap_err();
    assert!(
        matches!(err, TextureError::TooLarge { width_px: 100_000, height_px: 100_000, limit_px, .. }
            if limit_px == MAX_DECODE_SIDE_PX),
        "{err}"
    );
    let (mut json, bin) = triangle();
    let data = format!("data:image/png;base64,{}", base64(&png));
    with_texture(&mut json, json!({"uri": data}));
    expect_json_error(
        "huge-image.glb",
        &json,
        &bin,
        &["image 0", "100000x100000", "65536 per side"],
    );
    // The header is read and nothing else: no 40 GB of pixels was asked for.
    assert!(started.elapsed().as_secs_f64() < 1.0);
    // `Texture::decode`, which the CLI uses for single textures, still refuses images
    // above the texture cap outright.
    let err = Texture::decode(
        "big.png",
        &png_header_claiming(20_000, 10),
        ColorSpace::Srgb,
    )
    .unwrap_err();
    assert!(
        matches!(err, TextureError::TooLarge { limit_px, .. } if limit_px == MAX_TEXTURE_SIDE_PX)
    );
}

#[test]
fn the_texture_budget_is_checked_from_the_headers_before_decoding() {
    // Two 16384² RGBA8 images keep their bytes (2.33 GiB each with its pyramid); a third,
    // above the cap, is reduced to 16384² in f32 (5.33 GiB): over 8 GiB together
    // (docs/benchmarks.md, *Memory*).
    let (mut json, bin) = triangle();
    let image = |side: u32| json!({"uri": format!("data:image/png;base64,{}", base64(&png_header_claiming(side, side)))});
    set(&mut json, "/meshes/0/primitives/0/material", json!(0));
    set(
        &mut json,
        "/materials",
        json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
               {"pbrMetallicRoughness": {"baseColorTexture": {"index": 1}}},
               {"pbrMetallicRoughness": {"baseColorTexture": {"index": 2}}}]),
    );
    set(
        &mut json,
        "/textures",
        json!([{"source": 0}, {"source": 1}, {"source": 2}]),
    );
    set(
        &mut json,
        "/images",
        json!([image(16384), image(16384), image(30000)]),
    );
    let started = std::time::Instant::now();
    let err = expect_json_error(
        "budget.glb",
        &json,
        &bin,
        &[
            "image 2",
            "texture-memory budget",
            &MAX_TEXTURE_MEMORY_BYTES.to_string(),
        ],
    );
    assert!(
        matches!(err, SceneError::TextureBudget { image: 2, total_bytes, .. }
        if total_bytes > MAX_TEXTURE_MEMORY_BYTES)
    );
    assert!(started.elapsed().as_secs_f64() < 1.0);
}

#[test]
fn an_image_above_the_cap_is_reduced_area_exactly_with_a_warning() {
    let (w, h) = (20_000u32, 300u32);
    // Stripes and gradients with varying alpha, so the mean depends on every texel and on
    // doing the reduction in linear light on premultiplied values.
    let pixel = |x: u32, y: u32| {
        image::Rgba([
            ((x * 7 + y * 3) % 256) as u8,
            ((x / 13) % 256) as u8,
            if (x / 3).is_multiple_of(2) {
                255
            } else {
                (y % 256) as u8
            },
            (128 + (x * 31 + y) % 128) as u8,
        ])
    };
    let img = image::RgbaImage::from_fn(w, h, pixel);
    let mut reference = DVec4::ZERO;
    for p in img.pixels() {
        let a = p[3] as f64 / 255.0;
        let c = |i: usize| srgb_to_linear(p[i] as f32 / 255.0) as f64 * a;
        reference += DVec4::new(c(0), c(1), c(2), a);
    }
    reference /= (w as f64) * (h as f64);
    let png = png_bytes(image::DynamicImage::ImageRgba8(img));

    let (mut json, mut bin) = triangle();
    let offset = bin.len();
    bin.extend(&png);
    set(&mut json, "/buffers/0/byteLength", json!(bin.len()));
    set(
        &mut json,
        "/bufferViews/3",
        json!({"buffer": 0, "byteOffset": offset, "byteLength": png.len()}),
    );
    with_texture(&mut json, json!({"bufferView": 3, "mimeType": "image/png"}));
    let started = std::time::Instant::now();
    let scene = load("wide.glb", &glb(&json, &bin)).unwrap();
    let seconds = started.elapsed().as_secs_f64();
    let t = &scene.textures[0];
    assert_eq!((t.width_px(), t.height_px()), (MAX_TEXTURE_SIDE_PX, h));
    assert_eq!(scene.warnings.len(), 1, "{:?}", scene.warnings);
    let warning = &scene.warnings[0];
    assert!(
        warning.contains("wide.glb")
            && warning.contains("20000x300")
            && warning.contains("16384x300"),
        "{warning}"
    );
    let error = (t.mean() - reference).abs().max_element();
    use std::io::Write as _;
    let _ = writeln!(
        std::io::stderr(),
        "20000x300 PNG: loaded as {}x{} in {seconds:.2} s; mean {:?} vs {:?}, error {error:.2e}",
        t.width_px(),
        t.height_px(),
        t.mean(),
        reference
    );
    assert!(error < 1e-4, "mean {} vs {reference}: {error}", t.mean());
}

#[test]
fn the_release_profile_keeps_panic_unwind_for_the_loaders_catch_unwind() {
    let manifest = std::fs::read_to_string(workspace_root().join("Cargo.toml")).unwrap();
    let mut section = String::new();
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            section = line.to_owned();
        } else if line.replace(' ', "").starts_with("panic=") {
            assert!(
                !line.contains("abort"),
                "{section} sets {line}: the loader's catch_unwind needs unwinding"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// Sample models

/// This crate's folder, read at run time first (a shared build cache may hold a test
/// compiled in another checkout).
fn crate_dir() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map(PathBuf::from)
        .filter(|p| p.join("Cargo.toml").exists())
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

fn workspace_root() -> PathBuf {
    crate_dir().parent().expect("workspace root").to_owned()
}

/// The sample models, or a visible "skipped" line (core's one helper for this).
fn sample_models(test_name: &str) -> Option<PathBuf> {
    footprint_core::testing::sample_models_at(&workspace_root().join("../shared/assets"), test_name)
}

/// Every `.gltf` and `.glb` under `dir`, sorted.
fn model_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap().flatten() {
            let p = entry.path();
            if p.is_dir() {
                stack.push(p);
            } else if matches!(p.extension().and_then(|e| e.to_str()), Some("gltf" | "glb")) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// Offsets to cut a file of `len` bytes at: every one of the first 64, 97 spread over the
/// rest, and the last few.
fn cut_offsets(len: usize) -> Vec<usize> {
    let mut cuts: Vec<usize> = (0..len.min(64)).collect();
    cuts.extend((0..97).map(|k| len * k / 97));
    cuts.extend([
        len.saturating_sub(1),
        len.saturating_sub(2),
        len.saturating_sub(4),
    ]);
    cuts.sort_unstable();
    cuts.dedup();
    cuts.retain(|&c| c < len);
    cuts
}

#[test]
fn truncations_of_every_sample_model_are_errors_not_panics() {
    let Some(dir) = sample_models("truncations_of_every_sample_model_are_errors_not_panics") else {
        return;
    };
    let files = model_files(&dir);
    assert!(!files.is_empty(), "no models in {}", dir.display());
    let (mut loads, mut errors) = (0usize, 0usize);
    let mut check = |name: &Path, result: Result<Scene, SceneError>| match result {
        Ok(_) => loads += 1,
        Err(err) => {
            assert!(
                !matches!(err, SceneError::Panic { .. }),
                "{}: {err}",
                name.display()
            );
            let file = name.file_name().unwrap().to_string_lossy().into_owned();
            assert!(err.to_string().contains(&file), "{err}");
            errors += 1;
        }
    };
    let started = std::time::Instant::now();
    for path in &files {
        let bytes = std::fs::read(path).unwrap();
        let whole = Scene::from_gltf_bytes(path, &bytes)
            .unwrap_or_else(|e| panic!("{}: the whole file must load: {e}", path.display()));
        assert!(whole.triangle_count() > 0, "{}", path.display());
        let is_glb = bytes.starts_with(b"glTF");
        for cut in cut_offsets(bytes.len()) {
            let mut cut_bytes = bytes[..cut].to_vec();
            check(path, Scene::from_gltf_bytes(path, &cut_bytes));
            if is_glb && cut >= 12 {
                // The header's length made to agree, so the chunks are what is wrong.
                cut_bytes[8..12].copy_from_slice(&(cut as u32).to_le_bytes());
                check(path, Scene::from_gltf_bytes(path, &cut_bytes));
                // And every chunk's length clipped to what is left, so the buffers and
                // images are what is short.
                let mut at = 12;
                while at + 8 <= cut {
                    let len = u32::from_le_bytes(cut_bytes[at..at + 4].try_into().unwrap());
                    let left = (cut - at - 8) as u32;
                    let clipped = len.min(left);
                    cut_bytes[at..at + 4].copy_from_slice(&clipped.to_le_bytes());
                    at += 8 + clipped as usize;
                }
                check(path, Scene::from_gltf_bytes(path, &cut_bytes));
            }
        }
        if !is_glb {
            // Side files cut short: each .bin and .png of the model, in a copy of its folder.
            let folder = path.parent().unwrap();
            let copy = scratch(&format!(
                "cut-{}",
                path.file_stem().unwrap().to_string_lossy()
            ));
            for entry in std::fs::read_dir(folder).unwrap().flatten() {
                std::fs::copy(entry.path(), copy.join(entry.file_name())).unwrap();
            }
            let copied = copy.join(path.file_name().unwrap());
            for entry in std::fs::read_dir(folder).unwrap().flatten() {
                let side = entry.path();
                let ext = side.extension().and_then(|e| e.to_str()).unwrap_or("");
                if !matches!(ext, "bin" | "png" | "jpg" | "jpeg") {
                    continue;
                }
                let side_bytes = std::fs::read(&side).unwrap();
                let target = copy.join(entry.file_name());
                for k in 0..12 {
                    let cut = side_bytes.len() * k / 12;
                    std::fs::write(&target, &side_bytes[..cut]).unwrap();
                    check(&copied, Scene::from_gltf_bytes(&copied, &bytes));
                }
                std::fs::write(&target, &side_bytes).unwrap();
            }
        }
    }
    use std::io::Write as _;
    let _ = writeln!(
        std::io::stderr(),
        "{} sample models: {errors} truncations refused with an error, {loads} loaded \
         (cuts in trailing padding or whitespace, or in unused images), in {:.1} s",
        files.len(),
        started.elapsed().as_secs_f64()
    );
    assert!(errors > 1000, "{errors}");
}

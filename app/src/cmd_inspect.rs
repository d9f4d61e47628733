//! `footprint inspect`: everything about one pixel's texture lookup, as one JSON object.

use std::sync::Arc;

use anyhow::{Context, bail};
use footprint_core::bvh::Bvh;
use footprint_core::filter::{FootprintFilter, Method, request_footprint};
use footprint_core::fragments::total_area;
use footprint_core::render::{FilterKind, FilterSample, SampleRequest};
use footprint_core::scene::Scene;
use glam::Vec2;
use serde_json::{Value, json};

use crate::cmd_render::{Size, filter_parser, parse_size};

/// Arguments of `footprint inspect`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Output: one JSON object with
  pixel       [x, y]
  hit         mesh (index and name), triangle, barycentric, uv (after KHR_texture_transform),
              t; null when the pixel's centre ray misses
  texture     index, name, width_px, height_px, finest_level (N), wrap_u, wrap_v; null for
              an untextured material
  footprint   kind (exact, differentials, point), uv and texels (corners top-left,
              top-right, bottom-right, bottom-left), area_uv, area_texels
  k           the final level the quadtree walk used
  fragments   of the pixel's own square (also with --pixel-filter gauss), per fragment: rect [u_min, v_min, u_max, v_max], area, weighted_rgba,
              cells_read, case, and trace (per in-range piece: the strips of whole cells per
              level and the partial level-k cells with their overlap areas)
  fragments_area, quad_area  Σ fragment area and the footprint quad's area (unit uv)
  filter      the --filter name
  rgba        the texture value (linear premultiplied) from --filter, bilinear and reference
  stats       the filter's k, fragments, cells_read and cells_by_level (pyramid cells read
              on each level, index = level; empty for filters that read the texture itself)
Exit codes: 0 success, 2 unknown scene, bad argument or a pixel outside the image.")]
pub struct Args {
    /// The scene: builtin:checker (default), builtin:sweep, builtin:room, or a .gltf/.glb file.
    #[arg(default_value = "builtin:checker")]
    scene: String,
    /// The pixel to inspect, X,Y from the top-left (0-based).
    #[arg(long, value_name = "X,Y")]
    pixel: String,
    /// Texture filter.
    #[arg(long, default_value = "quadtree", value_parser = filter_parser())]
    filter: FilterKind,
    /// Image size in pixels, WIDTHxHEIGHT (as for render).
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    size: Size,
    /// Which of the scene's cameras to use.
    #[arg(long, default_value_t = 0)]
    camera: usize,
    /// The footprint filters' options, as for `footprint render`.
    #[command(flatten)]
    filter_options: crate::cmd_render::FilterArgs,
}

fn parse_pixel(text: &str, size: Size) -> anyhow::Result<(u32, u32)> {
    let (x, y) = text
        .split_once(',')
        .with_context(|| format!("--pixel {text:?} is not X,Y"))?;
    let coord = |v: &str| -> anyhow::Result<u32> {
        v.trim()
            .parse()
            .with_context(|| format!("--pixel {text:?}: {v:?} is not a whole number"))
    };
    let (x, y) = (coord(x)?, coord(y)?);
    if x >= size.width_px || y >= size.height_px {
        bail!(
            "--pixel {text:?} is outside the {}x{} image",
            size.width_px,
            size.height_px
        );
    }
    Ok((x, y))
}

fn rgba(s: &FilterSample) -> Value {
    json!(s.color.to_array())
}

/// Runs the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let (x, y) = parse_pixel(&args.pixel, args.size)?;
    let scene = Arc::new(Scene::load(&args.scene)?);
    let bvh = Bvh::build(&scene);
    let Size {
        width_px,
        height_px,
    } = args.size;
    let Some(camera) = scene.camera(args.camera, width_px as f32 / height_px as f32) else {
        bail!(
            "scene {} has no camera {} (it has {}; cameras are numbered from 0)",
            args.scene,
            args.camera,
            scene.cameras.len().max(1)
        );
    };
    let ray = camera.ray_through(x as f32 + 0.5, y as f32 + 0.5, width_px, height_px);
    let mut out = json!({ "pixel": [x, y], "filter": args.filter.name() });
    let Some(hit) = bvh.closest_hit(&scene, &ray) else {
        out["hit"] = Value::Null;
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    };
    let mesh = &scene.meshes[hit.triangle.mesh as usize];
    let material = &scene.materials[mesh.material];
    out["hit"] = json!({
        "mesh": hit.triangle.mesh,
        "mesh_name": mesh.name,
        "triangle": hit.triangle.triangle,
        "barycentric": hit.barycentric.to_array(),
        "t": hit.t,
    });
    let Some(binding) = &material.base_color_texture else {
        out["texture"] = Value::Null;
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    };
    let texture = &scene.textures[binding.texture];
    let uv = binding.transform.apply(mesh.uv_at(
        hit.triangle.triangle,
        binding.tex_coord,
        hit.barycentric,
    ));
    out["hit"]["uv"] = json!(uv.to_array());
    let request = SampleRequest {
        scene: &scene,
        bvh: &bvh,
        camera: &camera,
        rays: camera.rays(width_px, height_px),
        hit: &hit,
        ray,
        material,
        binding,
        texture,
        uv,
        region_origin_px: Vec2::new(x as f32, y as f32),
        block_px: 1,
        region_side_px: 1.0,
        width_px,
        height_px,
    };
    let options = args.filter_options.options();
    let chosen = args.filter.build_with(&options).sample(&request);
    let bilinear = FilterKind::Bilinear.build().sample(&request);
    let reference = FilterKind::Reference.build_with(&options).sample(&request);

    let footprint = request_footprint(&request);
    let quadtree = FootprintFilter::new(Method::Quadtree, options);
    let prepared = quadtree.cache().get(texture);
    let (k, details) =
        quadtree.quadtree_details(&prepared, &footprint, binding.wrap_u, binding.wrap_v);
    let rects: Vec<_> = details.iter().map(|d| d.rect).collect();
    out["texture"] = json!({
        "index": binding.texture,
        "name": texture.name(),
        "width_px": texture.width_px(),
        "height_px": texture.height_px(),
        "finest_level": prepared.pyramid().finest_level(),
        "wrap_u": format!("{:?}", binding.wrap_u),
        "wrap_v": format!("{:?}", binding.wrap_v),
    });
    let texels = footprint.texels(texture.width_px(), texture.height_px());
    out["footprint"] = json!({
        "kind": footprint.kind,
        "uv": footprint.uv.map(|p| p.to_array()),
        "texels": texels.map(|p| p.to_array()),
        "area_uv": footprint.area_uv(),
        "area_texels": footprint.area_uv() * texture.width_px() as f64 * texture.height_px() as f64,
    });
    out["k"] = json!(k);
    out["fragments"] = details
        .iter()
        .map(|d| {
            json!({
                "rect": [d.rect.u_min, d.rect.v_min, d.rect.u_max, d.rect.v_max],
                "area": d.integral.area,
                "weighted_rgba": d.integral.weighted.to_array(),
                "cells_read": d.integral.cells_read,
                "case": d.integral.case.label(),
                "trace": d.trace,
            })
        })
        .collect();
    out["fragments_area"] = json!(total_area(&rects));
    out["quad_area"] = json!(footprint.area_uv());
    out["rgba"] = json!({
        args.filter.name(): rgba(&chosen),
        "bilinear": rgba(&bilinear),
        "reference": rgba(&reference),
    });
    out["stats"] = json!(chosen.stats);
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

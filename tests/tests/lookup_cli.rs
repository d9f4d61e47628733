//! `footprint lookup` run as a real binary: known answers for every filter, the CSV formats,
//! and errors that name the file and line.

use std::path::{Path, PathBuf};

use footprint_tests::{checker_png, run, scratch_dir};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs a lookup and returns the output rows (r, g, b, a, cells_read) and stdout.
fn lookup(texture: &Path, queries: &Path, filter: &str, extra: &[&str]) -> (Vec<[f64; 5]>, String) {
    let out_path = queries.with_file_name(format!("out-{filter}.csv"));
    let mut args = vec![
        "lookup",
        "--texture",
        texture.to_str().unwrap(),
        "--queries",
        queries.to_str().unwrap(),
        "--filter",
        filter,
        "-o",
        out_path.to_str().unwrap(),
        "--force",
    ];
    args.extend_from_slice(extra);
    let out = run(&args);
    assert!(
        out.status.success(),
        "{filter}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&out_path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("r,g,b,a,cells_read"));
    let rows = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 5, "{l}");
            [v[0], v[1], v[2], v[3], v[4]]
        })
        .collect();
    (rows, String::from_utf8_lossy(&out.stdout).into_owned())
}

const FILTERS: [&str; 7] = [
    "nearest",
    "bilinear",
    "quadtree",
    "trilinear",
    "ewa",
    "sat",
    "reference",
];

#[test]
fn whole_texture_footprint_gives_the_mean_and_texel_centres_give_texels() {
    let dir = scratch_dir("lookup-known");
    let png = checker_png(&dir, 8);
    // A header, a comment, a blank row; then the whole texture (mean 0.5), and a tiny
    // footprint at the centre of texel (3, 2), which is white ((3 + 2) is odd).
    let q = write(
        &dir,
        "q.csv",
        "s,t,dsdx,dtdx,dsdy,dtdy\n# comment\n\n0.5,0.5,1,0,0,1\n0.4375,0.3125,0.001,0,0,0.001\n",
    );
    for filter in FILTERS {
        let (rows, stdout) = lookup(&png, &q, filter, &[]);
        assert_eq!(rows.len(), 2, "{filter}");
        assert!(
            stdout.contains("2 lookups") && stdout.contains("ns per lookup"),
            "{stdout}"
        );
        let [r, g, b, a, cells] = rows[1];
        // EWA's Gaussian has a one-texel reconstruction radius (the neighbours get a weight
        // of ~1e-4 even for a vanishing footprint), and the reference's bilinear samples
        // 0.004 texel off the centre blend in 0.4 % of the neighbours.
        // Sat widens the 0.008-texel footprint to a box of √(1 + 0.008²) texels (bilinear
        // reconstruction): 6e-5 of neighbour. Quadtree (fragments exact) integrates the
        // bilinear texels exactly over the quad at k = N: the tents fall to 1 − 0.002 per
        // axis over ±0.004 texel, so (0.998)² ≈ 0.996 of the centre texel, as the reference.
        let tol = match filter {
            "ewa" => 1e-3,
            "quadtree" => 5e-3,
            "sat" => 1e-4,
            "reference" => 1e-2,
            _ => 1e-6,
        };
        assert!(
            (r - 1.0).abs() < tol && g == r && b == r && a == 1.0,
            "{filter}: {:?}",
            rows[1]
        );
        assert!(cells >= 1.0 && cells.fract() == 0.0);
        if filter == "nearest" || filter == "bilinear" {
            continue; // point lookups ignore the footprint
        }
        let [r, _, _, a, _] = rows[0];
        // Reference: 256 jittered bilinear samples of a one-texel checker average to 0.5
        // only statistically.
        let tol = if filter == "reference" { 0.05 } else { 1e-5 };
        assert!(
            (r - 0.5).abs() <= tol && a == 1.0,
            "{filter}: {:?}",
            rows[0]
        );
    }
}

#[test]
fn quadtree_and_sat_agree_and_k_changes_the_answer() {
    let dir = scratch_dir("lookup-agree");
    let png = checker_png(&dir, 8);
    let mut text = String::from("s,t,dsdx,dtdx,dsdy,dtdy\n");
    for i in 0..50 {
        let f = i as f64;
        text += &format!(
            "{},{},{},{},{},{}\n",
            (f * 0.137) % 1.3 - 0.1,
            (f * 0.291) % 1.1,
            0.05 + (f * 0.013) % 0.2,
            (f * 0.007) % 0.05,
            -(f * 0.011) % 0.04,
            0.03 + (f * 0.017) % 0.1
        );
    }
    let q = write(&dir, "q.csv", &text);
    for fragments in ["bbox", "slabs:3", "cells"] {
        for wrap in ["repeat", "mirror", "clamp"] {
            let extra = ["--fragments", fragments, "--wrap", wrap];
            let (a, _) = lookup(&png, &q, "quadtree", &extra);
            let (b, _) = lookup(&png, &q, "sat", &extra);
            for (x, y) in a.iter().zip(&b) {
                for c in 0..4 {
                    assert!(
                        (x[c] - y[c]).abs() <= 1e-5,
                        "{fragments} {wrap}: {x:?} vs {y:?}"
                    );
                }
            }
        }
    }
    // k = 0 integrates the one-cell level: every footprint gets the mean.
    let (coarse, _) = lookup(&png, &q, "quadtree", &["--k", "0"]);
    assert!(coarse.iter().all(|r| (r[0] - 0.5).abs() < 1e-6));
    let (fine, _) = lookup(&png, &q, "quadtree", &["--k", "3"]);
    assert!(fine.iter().any(|r| (r[0] - 0.5).abs() > 0.01));
}

#[test]
fn bad_input_names_the_file_and_exits_2() {
    let dir = scratch_dir("lookup-errors");
    let png = checker_png(&dir, 8);
    let good = write(&dir, "good.csv", "0.5,0.5,0.1,0,0,0.1\n");
    let bad = write(
        &dir,
        "bad.csv",
        "s,t,dsdx,dtdx,dsdy,dtdy\n0.5,0.5,0.1,0,0,0.1\n0.5,oops,1,0,0,1\n",
    );
    let short = write(&dir, "short.csv", "0.5,0.5,0.1\n");
    let out_csv = dir.join("out.csv");
    let o = out_csv.to_str().unwrap();
    let p = png.to_str().unwrap();
    let case = |args: &[&str], needle: &str| {
        let out = run(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    let bad_s = bad.to_str().unwrap();
    case(
        &[
            "lookup",
            "--texture",
            p,
            "--queries",
            bad_s,
            "--filter",
            "quadtree",
            "-o",
            o,
        ],
        "bad.csv line 3",
    );
    let short_s = short.to_str().unwrap();
    case(
        &[
            "lookup",
            "--texture",
            p,
            "--queries",
            short_s,
            "--filter",
            "ewa",
            "-o",
            o,
        ],
        "short.csv line 1",
    );
    let good_s = good.to_str().unwrap();
    case(
        &[
            "lookup",
            "--texture",
            "missing.png",
            "--queries",
            good_s,
            "--filter",
            "sat",
            "-o",
            o,
        ],
        "missing.png",
    );
    case(
        &[
            "lookup",
            "--texture",
            p,
            "--queries",
            "nope.csv",
            "--filter",
            "sat",
            "-o",
            o,
        ],
        "nope.csv",
    );
    case(
        &[
            "lookup",
            "--texture",
            p,
            "--queries",
            good_s,
            "--filter",
            "sinc",
            "-o",
            o,
        ],
        "sinc",
    );
    case(
        &[
            "lookup",
            "--texture",
            p,
            "--queries",
            good_s,
            "--filter",
            "quadtree",
            "--k",
            "bias:x",
            "-o",
            o,
        ],
        "bias:x",
    );
    case(
        &[
            "lookup",
            "--texture",
            p,
            "--queries",
            good_s,
            "--filter",
            "quadtree",
            "--fragments",
            "slabs:0",
            "-o",
            o,
        ],
        "slabs:0",
    );
    std::fs::write(&out_csv, "keep").unwrap();
    case(
        &[
            "lookup",
            "--texture",
            p,
            "--queries",
            good_s,
            "--filter",
            "quadtree",
            "-o",
            o,
        ],
        "already exists",
    );
    assert_eq!(std::fs::read_to_string(&out_csv).unwrap(), "keep");
}

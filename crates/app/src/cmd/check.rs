//! `bubble check FILE`: is this a sound foam (or bubble)? Reports its size, regions,
//! edge histogram, the foam invariants ([`LabelledSoup::validate`]), how far it is
//! from Plateau's laws ([`FoamMetrics`]) and whether any two triangles intersect
//! ([`find_intersections`], exact). Exits non-zero with a one-line error when the
//! invariants fail or triangles intersect, so scripts and CI can gate on it.

use anyhow::{anyhow, Result};
use bubble_sim::foam::intersect::find_intersections;
use bubble_sim::foam::measure::FoamMetrics;
use bubble_sim::foam::shapes::parse_foam_builtin;
use bubble_sim::foam::LabelledSoup;
use bubble_sim::io::load_foam;
use bubble_sim::shapes;
use std::path::Path;
use std::time::Instant;

/// Intersecting pairs listed in the report (all are counted).
const LISTED_PAIRS: usize = 10;

#[derive(clap::Args, Clone, Debug)]
pub struct CheckArgs {
    /// Mesh file (.obj, with NAME_flabel.txt beside it for a foam; .glb/.gltf/.dae) or a
    /// built-in shape. Without labels the mesh is checked as one bubble.
    pub input: String,
    /// Print the report as one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &CheckArgs) -> Result<()> {
    let name = &args.input;
    let (foam, labelled) = load(name).map_err(|e| anyhow!("check: {e}"))?;
    let soup = &foam.soup;
    let histogram = foam.edge_face_histogram();
    let validation = foam.validate();
    let metrics = FoamMetrics::measure(&soup.positions, &soup.triangles);
    let start = Instant::now();
    let pairs = find_intersections(&soup.positions, &soup.triangles);
    let intersect_ms = start.elapsed().as_secs_f64() * 1e3;

    let mut used = vec![false; foam.regions as usize];
    for &[a, b] in &foam.labels {
        used[a as usize] = true;
        used[b as usize] = true;
    }
    // Volumes are only meaningful once the regions close.
    let volumes: Vec<(usize, f64)> = if validation.is_ok() {
        let v = foam.region_volumes();
        (0..v.len())
            .filter(|&r| used[r])
            .map(|r| (r, v[r]))
            .collect()
    } else {
        Vec::new()
    };
    let bucket = |k: usize| histogram.get(k).copied().unwrap_or(0);
    let edges4: usize = histogram.iter().skip(4).sum();

    if args.json {
        let json = serde_json::json!({
            "file": name,
            "vertices": soup.positions.len(),
            "faces": soup.triangles.len(),
            "labelled": labelled,
            "regions": foam.regions,
            "regions_used": used.iter().filter(|&&u| u).count(),
            "region_volumes": volumes
                .iter()
                .map(|&(r, v)| serde_json::json!({"region": r, "volume": v}))
                .collect::<Vec<_>>(),
            "edges_1": bucket(1),
            "edges_2": bucket(2),
            "edges_3": bucket(3),
            "edges_4plus": edges4,
            "valid": validation.is_ok(),
            "validation_error": validation.as_ref().err().map(|e| e.to_string()),
            "metrics": metrics.to_json(),
            "intersections": pairs.len(),
            "intersecting_pairs": pairs.iter().take(LISTED_PAIRS).collect::<Vec<_>>(),
            "intersect_ms": intersect_ms,
        });
        println!("{json}");
    } else {
        let m = &metrics;
        println!(
            "{name}: {} vertices, {} faces, {}",
            soup.positions.len(),
            soup.triangles.len(),
            if labelled {
                format!(
                    "labelled: {} regions ({} bound faces)",
                    foam.regions,
                    used.iter().filter(|&&u| u).count()
                )
            } else {
                "no labels (one bubble against the outside)".to_string()
            }
        );
        if !volumes.is_empty() {
            let list: Vec<String> = volumes
                .iter()
                .map(|(r, v)| format!("{r}: {v:.6e}"))
                .collect();
            println!("region volumes: {}", list.join(", "));
        }
        println!(
            "edges by faces: 1: {}, 2: {}, 3: {}, 4+: {}",
            bucket(1),
            bucket(2),
            bucket(3),
            edges4
        );
        match &validation {
            Ok(()) => println!("validate: ok"),
            Err(e) => println!("validate: {e}"),
        }
        println!(
            "border edges: {} ({} with 4+ faces); angle deviation from 120° over {} angles: mean {:.3}°, rms {:.3}°, max {:.3}°",
            m.border_edges,
            m.border_edges_4plus,
            m.border_angles,
            m.border_angle_mean_dev_deg,
            m.border_angle_rms_dev_deg,
            m.border_angle_max_dev_deg
        );
        println!(
            "border vertices: {} ({} with 4 borders); angle deviation from 109.47°: mean {:.3}°, max {:.3}°",
            m.border_vertices,
            m.border_vertices_4,
            m.corner_angle_mean_dev_deg,
            m.corner_angle_max_dev_deg
        );
        if pairs.is_empty() {
            println!("intersections: none ({intersect_ms:.1} ms)");
        } else {
            let list: Vec<String> = pairs
                .iter()
                .take(LISTED_PAIRS)
                .map(|[f, g]| format!("{f}–{g}"))
                .collect();
            println!(
                "intersections: {} triangle pairs ({intersect_ms:.1} ms): {}{}",
                pairs.len(),
                list.join(", "),
                if pairs.len() > LISTED_PAIRS {
                    ", …"
                } else {
                    ""
                }
            );
        }
    }

    let mut problems = Vec::new();
    if let Err(e) = &validation {
        problems.push(e.to_string());
    }
    if let Some([f, g]) = pairs.first() {
        problems.push(if pairs.len() == 1 {
            format!("1 triangle pair intersects ({f} and {g})")
        } else {
            format!(
                "{} triangle pairs intersect (first: {f} and {g})",
                pairs.len()
            )
        });
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(anyhow!("check: {name}: {}", problems.join("; ")))
    }
}

/// The foam and whether it came with labels. Built-in shapes and unlabelled meshes
/// are one bubble ([`LabelledSoup::single_bubble`]).
fn load(source: &str) -> Result<(LabelledSoup, bool)> {
    let path = Path::new(source);
    if !path.exists() {
        if let Some(parsed) = parse_foam_builtin(source) {
            return Ok((parsed.map_err(|e| anyhow!(e))?, true));
        }
        if let Some(parsed) = shapes::parse_builtin(source) {
            let soup = parsed.map_err(|e| anyhow!(e))?;
            return Ok((LabelledSoup::single_bubble(soup), false));
        }
    }
    Ok(load_foam(path)?)
}

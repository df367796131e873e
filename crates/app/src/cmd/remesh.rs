//! `bubble remesh IN OUT`: isotropic remeshing of a mesh file.

use anyhow::{anyhow, Result};
use bubble_sim::mesh::{BuildOptions, HalfedgeMesh, VertexAttributes};
use bubble_sim::remesh::{remesh, MeshQuality, RemeshParams};
use std::path::PathBuf;

#[derive(clap::Args, Clone, Debug)]
pub struct RemeshArgs {
    /// Input mesh (.glb/.gltf/.dae/.obj) or built-in shape.
    pub input: String,
    /// Output mesh (.obj or .glb, by extension).
    pub output: PathBuf,
    /// Outer iterations of split / collapse / flip / smooth.
    #[arg(long, default_value_t = 5)]
    pub iterations: usize,
    /// Target edge length (default: the input's mean edge length).
    #[arg(long = "target-edge")]
    pub target_edge: Option<f64>,
    /// Tangential smoothing passes per iteration.
    #[arg(long = "smoothing-passes", default_value_t = 5)]
    pub smoothing_passes: usize,
    /// Curvature-adaptive edge lengths.
    #[arg(long)]
    pub adaptive: bool,
    /// Write a JSON object with the result's quality figures to FILE (`-` for stdout).
    #[arg(long)]
    pub stats: Option<String>,
}

pub fn run(args: &RemeshArgs) -> Result<()> {
    let ext = bubble_sim::io::extension_lower(&args.output);
    if ext != "obj" && ext != "glb" {
        return Err(anyhow!(
            "{}: output must be .obj or .glb",
            args.output.display()
        ));
    }
    if let Some(t) = args.target_edge {
        if !(t.is_finite() && t > 0.0) {
            return Err(anyhow!("--target-edge must be a positive number, got {t}"));
        }
    }
    if bubble_scene::world::is_foam_source(&args.input) {
        return remesh_foam(args);
    }
    let soup = bubble_scene::world::load_soup(&args.input)?;
    // Open films are fine here (their boundary is kept); only manifoldness is required.
    let built = HalfedgeMesh::from_soup(&soup, &BuildOptions::default())
        .map_err(|e| anyhow!("{}: {e}", args.input))?;
    let mut mesh = built.mesh;
    let volume_before = total_volume(&mesh);
    let mut attrs = VertexAttributes::new();
    let params = RemeshParams {
        iterations: args.iterations,
        target_edge: args.target_edge,
        smoothing_passes: args.smoothing_passes,
        adaptive: args.adaptive,
        ..RemeshParams::default()
    };
    let report = remesh(&mut mesh, &mut attrs, &params)
        .map_err(|e| anyhow!("{}: remeshing failed: {e}", args.input))?;
    let (out, _) = mesh.to_compact();
    bubble_sim::io::save_mesh(&args.output, &out, None)?;
    let volume_after = total_volume(&mesh);
    let volume_change = if volume_before.abs() > 0.0 {
        (volume_after - volume_before) / volume_before
    } else {
        0.0
    };
    if let Some(spec) = &args.stats {
        let counts = [report.splits, report.collapses, report.flips];
        write_stats(
            spec,
            &out.positions,
            &out.triangles,
            counts,
            report.target_edge,
            report.ms,
            volume_change,
        )?;
    }
    Ok(())
}

/// The `--stats` object of a remesh, bubbles and foams alike: the result's quality, the
/// volume change, and the operations (`[splits, collapses, flips]`, target edge, time).
fn write_stats(
    spec: &str,
    positions: &[glam::DVec3],
    triangles: &[[u32; 3]],
    counts: [usize; 3],
    target_edge: f64,
    ms: f64,
    volume_change: f64,
) -> Result<()> {
    let q = MeshQuality::measure(positions, triangles);
    let json = serde_json::json!({
        "vertices": positions.len(),
        "faces": triangles.len(),
        "edge_length_mean": q.edge_length_mean,
        "edge_length_cv": q.edge_length_cv,
        "valence6_fraction": q.valence6_fraction,
        "min_angle_deg": q.min_angle_deg,
        "max_angle_deg": q.max_angle_deg,
        "volume_change": volume_change,
        "target_edge": target_edge,
        "splits": counts[0],
        "collapses": counts[1],
        "flips": counts[2],
        "ms": ms,
    });
    super::render::write_json(spec, &json)
}

/// Enclosed volume summed over components (meaningful for closed ones).
fn total_volume(mesh: &HalfedgeMesh) -> f64 {
    (0..mesh.n_components())
        .map(|c| mesh.signed_volume(c))
        .sum()
}

/// A foam (labelled OBJ or glTF, or a foam built-in) through the feature-preserving foam
/// remesher, written back with its labels (`OUT_flabel.txt` beside an OBJ, or a
/// labelled glTF). `volume_change` is then the largest relative change of a bubble.
fn remesh_foam(args: &RemeshArgs) -> Result<()> {
    use bubble_sim::foam::remesh::{remesh_foam, FoamRemeshParams};
    if args.adaptive {
        return Err(anyhow!(
            "{}: --adaptive is not available for foams yet",
            args.input
        ));
    }
    let mut foam = bubble_scene::world::load_foam(&args.input, [1.0; 3], [0.0; 3])?;
    let params = FoamRemeshParams {
        iterations: args.iterations,
        target_edge: args.target_edge,
        smoothing_passes: args.smoothing_passes,
        ..FoamRemeshParams::default()
    };
    let report = remesh_foam(&mut foam, &mut VertexAttributes::new(), &params)
        .map_err(|e| anyhow!("{}: remeshing failed: {e}", args.input))?;
    let is_glb = args
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if is_glb {
        bubble_sim::io::save_labelled_glb(&args.output, &foam, &[])?;
    } else {
        bubble_sim::io::save_labelled_obj(&args.output, &foam)?;
    }
    if let Some(spec) = &args.stats {
        let counts = [report.splits, report.collapses, report.flips];
        write_stats(
            spec,
            &foam.soup.positions,
            &foam.soup.triangles,
            counts,
            report.target_edge,
            report.ms,
            report.max_region_volume_change,
        )?;
    }
    Ok(())
}

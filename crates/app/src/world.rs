//! Turns a scene's bubble list into the simulation's compact arrays: each bubble is loaded
//! (file or built-in shape), transformed, built into a validated closed halfedge mesh and
//! appended as its own component(s).

use crate::scene::{BubbleSection, Scene};
use anyhow::{anyhow, Result};
use bubble_sim::mesh::{BuildOptions, HalfedgeMesh};
use bubble_sim::{shapes, TriangleSoup};
use glam::DVec3;
use std::path::Path;

/// All bubbles of a scene, concatenated. Vertex `i` belongs to bubble component
/// `component[i]`; each closed component keeps its own target volume in the simulation.
#[derive(Debug, Clone)]
pub struct Bubbles {
    pub soup: TriangleSoup,
    pub component: Vec<u32>,
    /// Per-vertex initial film thickness in nm.
    pub thickness_nm: Vec<f64>,
    /// Film refractive index per component.
    pub ior: Vec<f64>,
}

/// Loads a mesh file or built-in shape as raw triangles; errors name the source.
pub fn load_soup(source: &str) -> Result<TriangleSoup> {
    if let Some(parsed) = shapes::parse_builtin(source) {
        return parsed.map_err(|e| anyhow!(e));
    }
    Ok(bubble_sim::io::load_mesh(Path::new(source))?)
}

/// Loads and validates one closed surface (a bubble, or a prop): welded, manifold,
/// outward. Returns the compact soup and per-vertex component ids (from 0).
pub fn load_closed(
    source: &str,
    scale: [f64; 3],
    translate: [f64; 3],
) -> Result<(TriangleSoup, Vec<u32>)> {
    let mut soup = load_soup(source)?;
    let s = DVec3::from(scale);
    let t = DVec3::from(translate);
    for p in &mut soup.positions {
        *p = *p * s + t;
    }
    let built = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed())
        .map_err(|e| anyhow!("{source}: {e}"))?;
    Ok(built.mesh.to_compact())
}

pub fn load_bubbles(scene: &Scene) -> Result<Bubbles> {
    if scene.file.bubbles.is_empty() {
        return Err(anyhow!("{}: the scene has no [[bubble]]", scene.name));
    }
    let mut out = Bubbles {
        soup: TriangleSoup::default(),
        component: Vec::new(),
        thickness_nm: Vec::new(),
        ior: Vec::new(),
    };
    for b in &scene.file.bubbles {
        append_bubble(&mut out, scene, b)?;
    }
    Ok(out)
}

fn append_bubble(out: &mut Bubbles, scene: &Scene, b: &BubbleSection) -> Result<()> {
    let source = scene.resolve(&b.mesh);
    let (soup, comp) = load_closed(&source, b.scale.axes(), b.translate)?;
    let base_comp = out.ior.len() as u32;
    let n_comp = comp.iter().copied().max().map_or(0, |m| m + 1);
    // A smooth, deterministic variation so films show bands from the first frame;
    // the living-film issue replaces this with an evolving thickness field.
    let (lo, hi) = soup
        .bounds()
        .map(|(lo, hi)| (lo.y, hi.y))
        .unwrap_or((0.0, 1.0));
    let span = (hi - lo).max(1e-12);
    out.thickness_nm.extend(soup.positions.iter().map(|p| {
        let h = (p.y - lo) / span; // 0 at the bottom, 1 at the top
        (b.thickness_nm + b.thickness_variation_nm * (0.5 - h)).max(0.0)
    }));
    out.component.extend(comp.iter().map(|c| c + base_comp));
    out.ior.extend(std::iter::repeat_n(b.ior, n_comp as usize));
    out.soup.append(&soup);
    Ok(())
}

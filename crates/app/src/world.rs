//! Turns a scene's bubble list into the simulation's compact arrays: each bubble is loaded
//! (file or built-in shape), transformed, built into a validated closed halfedge mesh and
//! appended as its own component(s); then each wire film (an open mesh) with the wires
//! its boundary spans.

use crate::scene::{is_wire_shape, BubbleSection, Scene};
use anyhow::{anyhow, Result};
use bubble_sim::mesh::{BuildOptions, HalfedgeMesh};
use bubble_sim::thickness::gradient_noise;
use bubble_sim::wire::Wire;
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
    /// The wires the open films span, in world space (what the remesher keeps their
    /// boundary vertices on).
    pub wires: Vec<Wire>,
}

/// Loads a mesh file or built-in shape as raw triangles; errors name the source.
pub fn load_soup(source: &str) -> Result<TriangleSoup> {
    if let Some(parsed) = shapes::parse_builtin(source) {
        return parsed.map_err(|e| anyhow!(e));
    }
    Ok(bubble_sim::io::load_mesh(Path::new(source))?)
}

/// Loads a mesh or built-in shape and applies a scene entry's scale and translation.
fn load_placed(source: &str, scale: [f64; 3], translate: [f64; 3]) -> Result<TriangleSoup> {
    let mut soup = load_soup(source)?;
    let s = DVec3::from(scale);
    let t = DVec3::from(translate);
    for p in &mut soup.positions {
        *p = *p * s + t;
    }
    Ok(soup)
}

/// Loads and validates one closed surface (a bubble, or a prop): welded, manifold,
/// outward. Returns the compact soup and per-vertex component ids (from 0).
pub fn load_closed(
    source: &str,
    scale: [f64; 3],
    translate: [f64; 3],
) -> Result<(TriangleSoup, Vec<u32>)> {
    let soup = load_placed(source, scale, translate)?;
    let built = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed())
        .map_err(|e| anyhow!("{source}: {e}"))?;
    Ok(built.mesh.to_compact())
}

pub fn load_bubbles(scene: &Scene) -> Result<Bubbles> {
    if scene.file.bubbles.is_empty() && scene.file.wire_films.is_empty() {
        return Err(anyhow!(
            "{}: the scene has no [[bubble]] or [[wire_film]]",
            scene.name
        ));
    }
    let mut out = Bubbles {
        soup: TriangleSoup::default(),
        component: Vec::new(),
        thickness_nm: Vec::new(),
        ior: Vec::new(),
        wires: Vec::new(),
    };
    for b in &scene.file.bubbles {
        let source = scene.resolve(&b.mesh);
        let (soup, comp) = load_closed(&source, b.scale.axes(), b.translate)?;
        append(&mut out, b, soup, comp);
    }
    for f in &scene.file.wire_films {
        let source = scene.resolve(&f.mesh);
        let (soup, comp, wires) = load_wire_film(&source, f.scale.axes(), f.translate)?;
        append(&mut out, f, soup, comp);
        out.wires.extend(wires);
    }
    Ok(out)
}

/// Loads an open film: welded, manifold, every component with a boundary. Its wires are
/// the built-in shape's exact circles, or for a mesh file the boundary loops themselves
/// (a polyline: new boundary vertices land on the original rim).
pub fn load_wire_film(
    source: &str,
    scale: [f64; 3],
    translate: [f64; 3],
) -> Result<(TriangleSoup, Vec<u32>, Vec<Wire>)> {
    let soup = load_placed(source, scale, translate)?;
    let (s, t) = (DVec3::from(scale), DVec3::from(translate));
    let built = HalfedgeMesh::from_soup(&soup, &BuildOptions::default())
        .map_err(|e| anyhow!("{source}: {e}"))?;
    if let Some(c) = built.report.components.iter().position(|c| c.closed) {
        return Err(anyhow!(
            "{source}: component {c} of a wire film is closed (it has no rim to span a wire; use [[bubble]] for closed surfaces)"
        ));
    }
    let mesh = &built.mesh;
    let wires: Vec<Wire> = if is_wire_shape(source) {
        shapes::builtin_wires(source)
            .iter()
            .map(|w| w.transformed(|p| p * s + t))
            .collect()
    } else {
        mesh.boundary_loops()
            .iter()
            .map(|l| Wire::Polyline {
                points: l.iter().map(|&h| mesh.position(mesh.tail(h))).collect(),
            })
            .collect()
    };
    for w in &wires {
        w.validate().map_err(|e| anyhow!("{source}: wire: {e}"))?;
    }
    let (soup, comp) = mesh.to_compact();
    Ok((soup, comp, wires))
}

fn append(out: &mut Bubbles, b: &BubbleSection, soup: TriangleSoup, comp: Vec<u32>) {
    let base_comp = out.ior.len() as u32;
    let n_comp = comp.iter().copied().max().map_or(0, |m| m + 1);
    // A smooth, deterministic variation so films show bands from the first frame;
    // the living-film issue replaces this with an evolving thickness field.
    let (lo, hi) = soup
        .bounds()
        .map(|(lo, hi)| (lo.y, hi.y))
        .unwrap_or((0.0, 1.0));
    let span = (hi - lo).max(1e-12);
    out.thickness_nm.extend(soup.positions.iter().map(|&p| {
        let h = (p.y - lo) / span; // 0 at the bottom, 1 at the top
        let noise = if b.thickness_noise_nm > 0.0 {
            b.thickness_noise_nm
                * gradient_noise(b.thickness_noise_seed, p / b.thickness_noise_scale)
        } else {
            0.0
        };
        (b.thickness_nm + b.thickness_variation_nm * (0.5 - h) + noise).max(0.0)
    }));
    out.component.extend(comp.iter().map(|c| c + base_comp));
    out.ior.extend(std::iter::repeat_n(b.ior, n_comp as usize));
    out.soup.append(&soup);
}

#[cfg(test)]
mod noise_tests {
    use crate::scene::{parse_scene_text, Scene};

    fn thickness(text: &str) -> Vec<f64> {
        let scene = Scene {
            file: parse_scene_text(text, "t.toml").unwrap(),
            base_dir: ".".into(),
            name: "t.toml".into(),
        };
        super::load_bubbles(&scene).unwrap().thickness_nm
    }

    #[test]
    fn noise_init_varies_the_film_around_its_mean_reproducibly() {
        let plain = thickness("[[bubble]]\nmesh = \"icosphere:4\"\nthickness_nm = 500\n");
        assert!(plain.iter().all(|&h| h == 500.0));
        let text = "[[bubble]]\nmesh = \"icosphere:4\"\nthickness_nm = 500\nthickness_noise_nm = 200\nthickness_noise_scale = 0.3\n";
        let h = thickness(text);
        let n = h.len() as f64;
        let mean = h.iter().sum::<f64>() / n;
        let sd = (h.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!((mean - 500.0).abs() < 30.0, "mean {mean}");
        assert!(sd > 20.0 && sd < 200.0, "spread {sd}");
        assert!(h.iter().all(|&x| (0.0..=700.0).contains(&x)));
        assert_eq!(h, thickness(text), "the same seed gives the same film");
        let bad = "[[bubble]]\nmesh = \"icosphere:1\"\nthickness_noise_scale = 0\n";
        let e = parse_scene_text(bad, "t.toml").unwrap_err().to_string();
        assert!(e.contains("thickness_noise_scale"), "{e}");
    }
}

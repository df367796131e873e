//! What a scene's files hold, loaded once for every front end. Its bubble list becomes
//! the run's compact arrays ([`RunInput`]): each bubble is loaded (file or built-in
//! shape), transformed, built into a validated closed halfedge mesh and appended as its
//! own component(s); then each wire film (an open mesh) with the wires its boundary
//! spans. Its props, ground and the wires' tubes become the tracer's opaque geometry.

use crate::scene::{is_wire_shape, BubbleSection, MaterialKind, MaterialSection, Scene};
use anyhow::{anyhow, Result};
use bubble_render::tracer::{GroundPlane, Material, PropMesh};
use bubble_sim::foam::shapes as foam_shapes;
use bubble_sim::foam::{FaceLabels, LabelledSoup};
use bubble_sim::mesh::{BuildOptions, HalfedgeMesh};
use bubble_sim::run::{RunInput, SimRun};
use bubble_sim::thickness::gradient_noise;
use bubble_sim::wire::Wire;
use bubble_sim::{shapes, TriangleSoup};
use glam::DVec3;
use std::path::Path;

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

/// All bubbles and wire films of a scene, concatenated (vertex `i` belongs to component
/// `component[i]`; each closed component keeps its own target volume in the run).
pub fn load_bubbles(scene: &Scene) -> Result<RunInput> {
    let f = &scene.file;
    if f.bubbles.is_empty() && f.wire_films.is_empty() && f.clusters.is_empty() {
        return Err(anyhow!(
            "{}: the scene has no [[bubble]], [[cluster]] or [[wire_film]]",
            scene.name
        ));
    }
    let mut out = RunInput::default();
    let mut regions = Regions::default();
    for b in &scene.file.bubbles {
        let source = scene.resolve(&b.mesh);
        if is_foam_source(&source) {
            let foam = load_foam(&source, b.scale.axes(), b.translate)?;
            append_foam(scene, &mut out, &mut regions, b, foam)?;
        } else {
            let (soup, comp) = load_closed(&source, b.scale.axes(), b.translate)?;
            regions.add_bubbles(&soup, &comp);
            append(scene, &mut out, b, soup, comp)?;
        }
    }
    for c in &scene.file.clusters {
        let source = scene.resolve(&c.mesh);
        let foam = load_foam(&source, c.scale.axes(), c.translate)?;
        append_foam(scene, &mut out, &mut regions, c, foam)?;
    }
    if regions.foam && !scene.file.wire_films.is_empty() {
        return Err(anyhow!(
            "{}: a scene with foams ([[cluster]] or labelled meshes) cannot have [[wire_film]] entries yet",
            scene.name
        ));
    }
    out.labels = regions.finish();
    for (i, f) in scene.file.wire_films.iter().enumerate() {
        let source = scene.resolve(&f.mesh);
        let (soup, comp, wires) = load_wire_film(&source, f.scale.axes(), f.translate)?;
        append(scene, &mut out, f, soup, comp)?;
        if f.wire_velocity.len() > 1 && f.wire_velocity.len() != wires.len() {
            return Err(anyhow!(
                "{}: wire_film {i}: wire_velocity has {} entries but the film has {} wire{} (give one per wire, or one for all)",
                scene.name,
                f.wire_velocity.len(),
                wires.len(),
                if wires.len() == 1 { "" } else { "s" }
            ));
        }
        out.wire_film.extend(std::iter::repeat_n(i, wires.len()));
        out.wires.extend(wires);
    }
    Ok(out)
}

/// Thickness samples (positions placed like the mesh, values in nm) from a
/// `thickness_file`: a glTF with a `_THICKNESS` attribute or an `x,y,z,thickness_nm`
/// CSV.
pub fn load_thickness_samples(
    source: &str,
    scale: [f64; 3],
    translate: [f64; 3],
) -> Result<(Vec<DVec3>, Vec<f64>)> {
    let path = Path::new(source);
    let ext = bubble_sim::io::extension_lower(path);
    let (mut points, values) = match ext.as_str() {
        "glb" | "gltf" => {
            let (soup, values) = bubble_sim::io::load_mesh_with_attribute(path, "thickness")?;
            (soup.positions, values)
        }
        "csv" | "txt" => read_thickness_csv(path)?,
        _ => {
            return Err(anyhow!(
                "{source}: a thickness_file is a .glb/.gltf with a _THICKNESS vertex attribute or a .csv of x,y,z,thickness_nm rows"
            ))
        }
    };
    if let Some((i, v)) = values
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
    {
        return Err(anyhow!(
            "{source}: sample {i} has thickness {v} nm (must be finite and >= 0)"
        ));
    }
    if points.is_empty() {
        return Err(anyhow!("{source}: no thickness samples"));
    }
    let (s, t) = (DVec3::from(scale), DVec3::from(translate));
    for p in &mut points {
        *p = *p * s + t;
    }
    Ok((points, values))
}

/// `x,y,z,thickness_nm` per line; blank lines, `#` comments and a header line (the
/// first line, when it is not numbers) are skipped.
fn read_thickness_csv(path: &Path) -> Result<(Vec<DVec3>, Vec<f64>)> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let (mut points, mut values) = (Vec::new(), Vec::new());
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let nums: Result<Vec<f64>, _> = line
            .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
            .filter(|f| !f.is_empty())
            .map(str::parse::<f64>)
            .collect();
        match nums {
            Ok(v) if v.len() == 4 => {
                points.push(DVec3::new(v[0], v[1], v[2]));
                values.push(v[3]);
            }
            Err(_) if points.is_empty() && n == 0 => {} // a header
            _ => {
                return Err(anyhow!(
                    "{}: line {}: expected x,y,z,thickness_nm",
                    path.display(),
                    n + 1
                ))
            }
        }
    }
    Ok((points, values))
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

/// Region labels of the faces appended so far. Plain bubbles get one region per
/// component, so that a scene mixing them with foams has one label pair per face;
/// without any foam the labels are dropped and the run keeps per-component volumes.
#[derive(Default)]
struct Regions {
    labels: Vec<[u32; 2]>,
    /// Next free region id (0 is the outside air).
    next: u32,
    foam: bool,
}

impl Regions {
    fn add_bubbles(&mut self, soup: &TriangleSoup, comp: &[u32]) {
        let base = self.next.max(1);
        let n_comp = comp.iter().copied().max().map_or(0, |m| m + 1);
        self.labels.extend(
            soup.triangles
                .iter()
                .map(|t| [base + comp[t[0] as usize], 0]),
        );
        self.next = base + n_comp;
    }

    fn add_foam(&mut self, foam: &LabelledSoup) {
        let base = self.next.max(1);
        // Region r ≥ 1 of the file becomes base + r − 1; the outside stays 0.
        let map = |r: u32| if r == 0 { 0 } else { base + r - 1 };
        self.labels
            .extend(foam.labels.iter().map(|&[a, b]| [map(a), map(b)]));
        self.next = base + foam.regions.saturating_sub(1);
        self.foam = true;
    }

    fn finish(self) -> Option<FaceLabels> {
        self.foam.then(|| FaceLabels {
            labels: self.labels,
            regions: self.next.max(1),
        })
    }
}

/// A run's input from a mesh given in memory rather than named by the scene (the
/// Python package's `Scene.from_mesh`): with `labels` a foam, checked by the foam
/// invariants; without, one or more closed bubbles, welded and checked as a file's
/// would be. The film (thickness, IOR) comes from the scene's first `[[bubble]]` entry,
/// or the entry defaults; its scale, translation and thickness file do not apply, since
/// the caller's coordinates are final. `name` is what errors call the mesh.
pub fn input_from_mesh(
    scene: &Scene,
    name: &str,
    soup: TriangleSoup,
    labels: Option<Vec<[u32; 2]>>,
) -> Result<RunInput> {
    let mut entry = match scene.file.bubbles.first() {
        Some(b) => b.clone(),
        None => toml::from_str::<BubbleSection>("mesh = \"memory\"")
            .map_err(|e| anyhow!("{name}: {e}"))?,
    };
    entry.thickness_file = None;
    let mut out = RunInput::default();
    let mut regions = Regions::default();
    match labels {
        Some(labels) => {
            let regions_count = labels.iter().flatten().copied().max().map_or(1, |m| m + 1);
            let foam = LabelledSoup {
                soup,
                labels,
                regions: regions_count,
            };
            foam.validate().map_err(|e| anyhow!("{name}: {e}"))?;
            append_foam(scene, &mut out, &mut regions, &entry, foam)?;
        }
        None => {
            let built = HalfedgeMesh::from_soup(&soup, &BuildOptions::closed())
                .map_err(|e| anyhow!("{name}: {e}"))?;
            let (soup, comp) = built.mesh.to_compact();
            regions.add_bubbles(&soup, &comp);
            append(scene, &mut out, &entry, soup, comp)?;
        }
    }
    out.labels = regions.finish();
    Ok(out)
}

/// True for a foam built-in (`double:…`, `triple:…`, `cluster:…`), an OBJ file with
/// HGF's region labels (`NAME_flabel.txt`) beside it and a labelled glTF.
pub fn is_foam_source(source: &str) -> bool {
    let path = Path::new(source);
    if !path.exists() {
        return foam_shapes::is_foam_builtin(source);
    }
    let ext = bubble_sim::io::extension_lower(path);
    match ext.as_str() {
        "obj" => bubble_sim::io::label_path(path).exists(),
        "glb" | "gltf" => matches!(bubble_sim::io::load_labelled_gltf(path), Ok(Some(_))),
        _ => false,
    }
}

/// Loads a foam (a foam built-in, an OBJ with or without its label file, or any other
/// closed mesh as a one-bubble foam), placed by the entry's scale and translation, and
/// checks the foam invariants; errors name the source.
pub fn load_foam(source: &str, scale: [f64; 3], translate: [f64; 3]) -> Result<LabelledSoup> {
    let path = Path::new(source);
    let mut foam = if !path.exists() {
        match foam_shapes::parse_foam_builtin(source) {
            Some(parsed) => parsed.map_err(|e| anyhow!(e))?,
            None => {
                let (soup, _) = load_closed(source, [1.0; 3], [0.0; 3])?;
                LabelledSoup::single_bubble(soup)
            }
        }
    } else {
        match bubble_sim::io::load_foam(path)? {
            (foam, true) => foam,
            // Unlabelled: welded and checked as one closed bubble.
            (_, false) => LabelledSoup::single_bubble(load_closed(source, [1.0; 3], [0.0; 3])?.0),
        }
    };
    let (s, t) = (DVec3::from(scale), DVec3::from(translate));
    for p in &mut foam.soup.positions {
        *p = *p * s + t;
    }
    foam.validate().map_err(|e| anyhow!("{source}: {e}"))?;
    Ok(foam)
}

fn append_foam(
    scene: &Scene,
    out: &mut RunInput,
    regions: &mut Regions,
    entry: &BubbleSection,
    foam: LabelledSoup,
) -> Result<()> {
    let comp = foam.soup.vertex_components();
    regions.add_foam(&foam);
    append(scene, out, entry, foam.soup, comp)
}

fn append(
    scene: &Scene,
    out: &mut RunInput,
    b: &BubbleSection,
    soup: TriangleSoup,
    comp: Vec<u32>,
) -> Result<()> {
    let base_comp = out.ior.len() as u32;
    let n_comp = comp.iter().copied().max().map_or(0, |m| m + 1);
    let h = match &b.thickness_file {
        Some(file) => {
            let source = scene.resolve(file);
            let (points, values) = load_thickness_samples(&source, b.scale.axes(), b.translate)?;
            bubble_sim::thickness::nearest_values(&points, &values, &soup.positions)
                .ok_or_else(|| anyhow!("{source}: no thickness samples"))?
        }
        None => initial_thickness(b, &soup.positions),
    };
    out.thickness_nm.extend(h);
    out.component.extend(comp.iter().map(|c| c + base_comp));
    out.ior.extend(std::iter::repeat_n(b.ior, n_comp as usize));
    let v = DVec3::from(b.velocity.unwrap_or_default());
    out.velocities
        .extend(std::iter::repeat_n(v, soup.positions.len()));
    out.soup.append(&soup);
    Ok(())
}

/// The entry's analytic film: mean, a vertical gradient (thinner at the top, as a
/// drained film is) and smooth noise, so films show colour from the first frame.
fn initial_thickness(b: &BubbleSection, positions: &[DVec3]) -> Vec<f64> {
    let (lo, hi) = positions
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    let span = (hi - lo).max(1e-12);
    positions
        .iter()
        .map(|&p| {
            let h = (p.y - lo) / span; // 0 at the bottom, 1 at the top
            let noise = if b.thickness_noise_nm > 0.0 {
                b.thickness_noise_nm
                    * gradient_noise(b.thickness_noise_seed, p / b.thickness_noise_scale)
            } else {
                0.0
            };
            (b.thickness_nm + b.thickness_variation_nm * (0.5 - h) + noise).max(0.0)
        })
        .collect()
}

/// Opaque props and the ground plane of a scene, loaded once.
pub fn load_props(scene: &Scene) -> Result<(Vec<PropMesh>, Option<GroundPlane>)> {
    let mut props = Vec::new();
    for p in &scene.file.props {
        let source = scene.resolve(&p.mesh);
        let mut soup = load_soup(&source)?;
        let s = DVec3::from(p.scale.axes());
        let t = DVec3::from(p.translate);
        for v in &mut soup.positions {
            *v = *v * s + t;
        }
        props.push(PropMesh {
            positions: soup.positions.iter().map(|p| p.as_vec3()).collect(),
            triangles: soup.triangles,
            material: material(&p.material),
        });
    }
    let ground = scene.file.ground.as_ref().map(|g| GroundPlane {
        height: g.height as f32,
        material: material(&g.material),
    });
    Ok((props, ground))
}

/// The wires of the scene's films as tube props, where the run has them now.
pub fn wire_props(scene: &Scene, sim: &SimRun) -> Result<Vec<PropMesh>> {
    let mut props = Vec::new();
    for (wire, &f) in sim.wires().iter().zip(sim.wire_films()) {
        let film = &scene.file.wire_films[f];
        let radius = film.wire_radius.unwrap_or_else(|| 0.015 * wire.frame().2);
        let soup = bubble_sim::wire_tube::tube(wire, radius, 12);
        if soup.triangles.is_empty() {
            continue;
        }
        let m = film
            .wire_material
            .clone()
            .unwrap_or_else(BubbleSection::default_wire_material);
        props.push(PropMesh {
            positions: soup.positions.iter().map(|p| p.as_vec3()).collect(),
            triangles: soup.triangles,
            material: material(&m),
        });
    }
    Ok(props)
}

/// The props that follow the simulation: the wires' tubes and the foams' Plateau
/// borders. Rebuilt whenever a wire moved, and every step while a foam with visible
/// borders is running ([`props_move_every_step`]).
pub fn dynamic_props(scene: &Scene, sim: &SimRun) -> Result<Vec<PropMesh>> {
    let mut props = wire_props(scene, sim)?;
    props.extend(border_props(scene, sim));
    Ok(props)
}

/// The run's moving props for export beside a frame (`frame_NNNNN_borders.glb`, `_wires.glb`),
/// so a tool that imports the frames (the Blender add-on) gets them as their own objects:
/// the Plateau-border tubes and the wire tubes, each merged into one mesh, as the renderer
/// draws them; a part with nothing in it is left out.
pub fn prop_exports(scene: &Scene, sim: &SimRun) -> Result<Vec<(&'static str, TriangleSoup)>> {
    fn merge(props: Vec<PropMesh>) -> Option<TriangleSoup> {
        let mut soup = TriangleSoup::new(Vec::new(), Vec::new());
        for p in props {
            let part = TriangleSoup::new(
                p.positions.iter().map(|v| v.as_dvec3()).collect(),
                p.triangles,
            );
            soup.append(&part);
        }
        (!soup.triangles.is_empty()).then_some(soup)
    }
    let mut out = Vec::new();
    if let Some(s) = merge(border_props(scene, sim)) {
        out.push(("borders", s));
    }
    if let Some(s) = merge(wire_props(scene, sim)?) {
        out.push(("wires", s));
    }
    Ok(out)
}

/// Whether [`dynamic_props`] changes with every step (a foam whose borders are drawn).
pub fn props_move_every_step(scene: &Scene, sim: &SimRun) -> bool {
    scene.file.render.plateau_borders && sim.face_labels().is_some()
}

/// Water (IOR 1.33), clear: what the liquid of a Plateau border is.
const BORDER_WATER: Material = Material::Dielectric {
    ior: 1.33,
    tint: glam::Vec3::ONE,
};

/// Largest radius a border tube is drawn with, in initial border radii: a border
/// that has gathered much liquid would otherwise swallow the films beside it.
const BORDER_RADIUS_CAP: f64 = 4.0;
/// Thinnest, in initial radii: a drained border stays a visible (thin) thread.
const BORDER_RADIUS_FLOOR: f64 = 0.05;

/// Each Plateau border of the run's foams as a thin tube of water: bright liquid
/// threads along the lines where three films meet, as real foams show them. The
/// radius follows the border's liquid ([`SimRun::border_tubes`]), smoothed once
/// along the border and kept between [`BORDER_RADIUS_FLOOR`] and
/// [`BORDER_RADIUS_CAP`] times the initial radius (`[render] plateau_border_radius`,
/// by default a fifth of the remeshing target edge).
pub fn border_props(scene: &Scene, sim: &SimRun) -> Vec<PropMesh> {
    use bubble_sim::wire_tube::{closed_tube_with_radii, open_tube_with_radii};
    if !scene.file.render.plateau_borders {
        return Vec::new();
    }
    let r0 = sim.initial_border_radius();
    let mut all = TriangleSoup::default();
    for t in sim.border_tubes() {
        let radii = drawn_radii(&t.radii, t.closed, r0);
        let soup = if t.closed {
            closed_tube_with_radii(&t.points, &radii, 8)
        } else {
            open_tube_with_radii(&t.points, &radii, 8)
        };
        all.append(&soup);
    }
    if all.triangles.is_empty() {
        return Vec::new();
    }
    vec![PropMesh {
        positions: all.positions.iter().map(|p| p.as_vec3()).collect(),
        triangles: all.triangles,
        material: BORDER_WATER,
    }]
}

/// One pass of `[1, 2, 1]/4` along the border (an open one's ends count their own
/// value for the missing neighbour), then capped: the liquid per vertex jumps where
/// the remesher split an edge, which a tube should not show.
fn drawn_radii(radii: &[f64], closed: bool, r0: f64) -> Vec<f64> {
    let n = radii.len();
    (0..n)
        .map(|i| {
            let (prev, next) = if closed {
                (radii[(i + n - 1) % n], radii[(i + 1) % n])
            } else {
                (radii[i.saturating_sub(1)], radii[(i + 1).min(n - 1)])
            };
            (0.25 * (prev + 2.0 * radii[i] + next))
                .clamp(BORDER_RADIUS_FLOOR * r0, BORDER_RADIUS_CAP * r0)
        })
        .collect()
}

fn material(m: &MaterialSection) -> Material {
    let albedo = glam::Vec3::from(m.albedo);
    match m.kind {
        MaterialKind::Diffuse => Material::Diffuse { albedo },
        MaterialKind::Ggx => Material::Ggx {
            albedo,
            roughness: m.roughness,
            metallic: m.metallic,
        },
        MaterialKind::Dielectric => Material::Dielectric {
            ior: m.ior,
            tint: albedo,
        },
    }
}

#[cfg(test)]
mod props_tests {
    use super::*;
    use crate::scene::parse_scene_text;

    fn scene(text: &str) -> Scene {
        Scene {
            file: parse_scene_text(text, "t.toml").unwrap(),
            base_dir: ".".into(),
            name: "t.toml".into(),
        }
    }

    /// Each wire of a film is drawn as a steel tube around it, of the default or the
    /// given radius; radius 0 hides it.
    #[test]
    fn wires_are_drawn_as_tubes_around_them() {
        let s = scene("[simulation]\nremesh_every = 0\n[[wire_film]]\nmesh = \"rings:1,0.8,24\"\n");
        let sim = crate::scene_run::build_run(&s).unwrap();
        let props = wire_props(&s, &sim).unwrap();
        assert_eq!(props.len(), 2);
        for (prop, wire) in props.iter().zip(sim.wires()) {
            assert!(matches!(prop.material, Material::Ggx { .. }));
            for p in &prop.positions {
                let d = wire.distance(p.as_dvec3());
                assert!((d - 0.015).abs() < 1e-3 * 0.015 + 1e-6, "{d}");
            }
        }
        let thick = scene("[simulation]\nremesh_every = 0\n[[wire_film]]\nmesh = \"wand:2,24\"\nwire_radius = 0.1\nwire_material = { kind = \"diffuse\", albedo = [1, 0, 0] }\n");
        let sim = crate::scene_run::build_run(&thick).unwrap();
        let props = wire_props(&thick, &sim).unwrap();
        assert_eq!(props.len(), 1);
        assert!(matches!(props[0].material, Material::Diffuse { .. }));
        let d = sim.wires()[0].distance(props[0].positions[0].as_dvec3());
        assert!((d - 0.1).abs() < 1e-5, "{d}");
        let hidden = scene(
            "[simulation]\nremesh_every = 0\n[[wire_film]]\nmesh = \"wand:1\"\nwire_radius = 0\n",
        );
        let sim = crate::scene_run::build_run(&hidden).unwrap();
        assert!(wire_props(&hidden, &sim).unwrap().is_empty());
        // Only films have wires to draw.
        let e = parse_scene_text(
            "[[bubble]]\nmesh = \"icosphere:1\"\nwire_radius = 0.1\n",
            "t.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("belong to [[wire_film]]"), "{e}");
    }
}

#[cfg(test)]
mod border_tests {
    use super::*;
    use crate::scene::parse_scene_text;

    fn run_of(text: &str) -> (Scene, SimRun) {
        let scene = Scene {
            file: parse_scene_text(text, "t.toml").unwrap(),
            base_dir: ".".into(),
            name: "t.toml".into(),
        };
        let sim = crate::scene_run::build_run(&scene).unwrap();
        (scene, sim)
    }

    /// At the first frame the border of `double:1,2` is drawn as one closed tube of
    /// water of `plateau_border_radius` around it; `plateau_borders = false` draws
    /// none.
    #[test]
    fn borders_start_as_tubes_of_their_initial_radius_and_can_be_hidden() {
        let text = "[simulation]\nremesh_every = 0\n[[cluster]]\nmesh = \"double:1,2\"\n\
                    [render]\nplateau_border_radius = 0.05\n";
        let (scene, sim) = run_of(text);
        assert_eq!(sim.initial_border_radius(), 0.05);
        let props = border_props(&scene, &sim);
        assert_eq!(props.len(), 1);
        assert!(matches!(props[0].material, Material::Dielectric { ior, .. } if ior == 1.33));
        let centres = &sim.border_tubes()[0].points;
        for p in &props[0].positions {
            let d = centres
                .iter()
                .map(|c| c.distance(p.as_dvec3()))
                .fold(f64::INFINITY, f64::min);
            assert!((d - 0.05).abs() < 1e-5, "{d}");
        }
        let (hidden, sim) = run_of(&format!("{text}plateau_borders = false\n"));
        assert!(border_props(&hidden, &sim).is_empty());
        assert!(!props_move_every_step(&hidden, &sim));
    }

    #[test]
    fn drawn_radii_are_smoothed_and_capped() {
        // Open: the ends count themselves for the missing neighbour.
        let r = drawn_radii(&[1.0, 1.0, 5.0, 1.0, 0.0, 0.0], false, 1.0);
        assert_eq!(r, [1.0, 2.0, 3.0, 1.75, 0.25, BORDER_RADIUS_FLOOR]);
        // Closed: the first and last are neighbours; capped at 4 initial radii.
        let (cap, floor) = (BORDER_RADIUS_CAP, BORDER_RADIUS_FLOOR);
        let r = drawn_radii(&[40.0, 0.0, 0.0, 0.0], true, 0.5);
        assert_eq!(r, [cap * 0.5, cap * 0.5, floor * 0.5, cap * 0.5]);
    }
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

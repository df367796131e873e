//! COLLADA 1.4.1 reader (`.dae`).
//!
//! Limits: geometry is taken from the main visual scene, following `<node>` transforms
//! (matrix, translate, rotate, scale, lookat) and `<instance_node>` references; if the
//! scene instances no geometry at all (for example only skinned controllers), every
//! `<geometry>` in the libraries is read untransformed instead. Triangles, polylists,
//! polygons without holes, trifans and tristrips are read (polygons are
//! fan-triangulated, exact only when convex); lines, splines and convex hulls are
//! skipped. `<skew>` transforms, polygons with holes and external URLs are rejected.
//! The asset's `<unit meter>` and `<up_axis>` are applied so that results are in
//! metres with +Y up, the glTF convention, making a `.dae` and a `.glb` export of the
//! same scene coincide.

use std::collections::HashMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use dae_parser::{
    Document, Geometry, GeometryElement, LibraryElement, Node, Primitive, Semantic, Transform,
    UpAxis, Url,
};
use glam::{DMat4, DVec3, DVec4};

use super::error::one_line;
use super::MeshIoError;
use crate::TriangleSoup;

/// Bounds recursion (ours over nodes, the parser's over XML elements): a stack
/// overflow aborts the process instead of returning an error, and `<instance_node>`
/// may form cycles. Real scenes are nowhere near this deep.
const MAX_DEPTH: usize = 256;

pub(crate) fn read(path: &Path, bytes: &[u8]) -> Result<TriangleSoup, MeshIoError> {
    let err = |detail: String| MeshIoError::Collada {
        path: path.to_path_buf(),
        detail,
    };
    check_counts(bytes).map_err(err)?;
    let depth = xml_depth(bytes);
    if depth > MAX_DEPTH {
        return Err(err(format!(
            "elements nest {depth} deep, more than the {MAX_DEPTH} supported"
        )));
    }
    if !ends_with_root_close(bytes) {
        return Err(err("file ends before </COLLADA> (truncated?)".into()));
    }
    // The parser is third-party; a panic inside it must still surface as an error.
    let parsed = catch_unwind(AssertUnwindSafe(|| Document::try_from(bytes)))
        .map_err(|_| err("the COLLADA parser failed on this input".into()))?;
    let doc = parsed.map_err(|e| err(parser_message(&e)))?;

    let mut reader = Reader {
        path,
        geometries: HashMap::new(),
        nodes: HashMap::new(),
        soup: TriangleSoup::default(),
        instances: 0,
    };
    for lib in &doc.library {
        match lib {
            LibraryElement::Geometries(lib) => {
                for g in &lib.items {
                    if let Some(id) = &g.id {
                        reader.geometries.insert(id.as_str(), g);
                    }
                }
            }
            LibraryElement::Nodes(lib) => {
                for n in &lib.items {
                    collect_nodes(n, &mut reader.nodes);
                }
            }
            _ => {}
        }
    }
    let root = root_matrix(&doc);
    let scene = doc.get_visual_scene().or_else(|| {
        doc.library.iter().find_map(|lib| match lib {
            LibraryElement::VisualScenes(lib) => lib.items.first(),
            _ => None,
        })
    });
    if let Some(scene) = scene {
        for node in &scene.nodes {
            reader.node(node, root, 0)?;
        }
    }
    if reader.instances == 0 {
        let mut all: Vec<&Geometry> = doc
            .library
            .iter()
            .filter_map(|lib| match lib {
                LibraryElement::Geometries(lib) => Some(lib.items.iter()),
                _ => None,
            })
            .flatten()
            .collect();
        all.retain(|g| matches!(g.element, GeometryElement::Mesh(_)));
        for g in all {
            reader.geometry(g, &root)?;
        }
    }
    Ok(reader.soup)
}

/// dae-parser preallocates arrays from their `count` attribute; a forged count could
/// exhaust memory and abort the process. Any honest count is at most the file size,
/// since every counted item takes at least one byte of text.
fn check_counts(bytes: &[u8]) -> Result<(), String> {
    let needle = b"count=";
    let mut i = 0;
    while let Some(pos) = bytes[i..].windows(needle.len()).position(|w| w == needle) {
        let start = i + pos + needle.len();
        let digits: Vec<u8> = bytes[start..]
            .iter()
            .skip(1)
            .skip_while(|b| b.is_ascii_whitespace())
            .take_while(|b| b.is_ascii_digit())
            .take(21)
            .copied()
            .collect();
        let value = std::str::from_utf8(&digits)
            .ok()
            .and_then(|s| s.parse::<u128>().ok())
            .unwrap_or(0);
        if value > bytes.len() as u128 {
            return Err(format!(
                "count=\"{value}\" is larger than the file could hold"
            ));
        }
        i = start;
    }
    Ok(())
}

/// Upper estimate of element nesting, cheap enough to run before parsing. Quoted
/// `>` and comment contents may skew it, which only matters for pathological files.
fn xml_depth(bytes: &[u8]) -> usize {
    let (mut depth, mut max) = (0usize, 0usize);
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'<' {
            match bytes.get(i + 1) {
                Some(b'/') => depth = depth.saturating_sub(1),
                Some(b'?') | Some(b'!') => {}
                _ => {
                    let end = bytes[i..].iter().position(|&b| b == b'>').map(|p| i + p);
                    let self_closing = end.is_some_and(|e| e > 0 && bytes[e - 1] == b'/');
                    if !self_closing {
                        depth += 1;
                        max = max.max(depth);
                    }
                    if let Some(e) = end {
                        i = e;
                    }
                }
            }
        }
        i += 1;
    }
    max
}

/// The XML parser accepts a document cut off after a complete `<geometry>`, which
/// would silently load part of a scene; a complete file ends with the root's end tag.
fn ends_with_root_close(bytes: &[u8]) -> bool {
    let text = String::from_utf8_lossy(bytes);
    let text = text.trim_end();
    let Some(start) = text.rfind("</") else {
        return false;
    };
    let tag = text[start + 2..].trim_end_matches('>').trim_end();
    text.ends_with('>') && (tag == "COLLADA" || tag.ends_with(":COLLADA"))
}

fn parser_message(e: &dae_parser::Error) -> String {
    match e {
        dae_parser::Error::Minidom(m) => one_line(m),
        dae_parser::Error::Other(s) => one_line(s),
        dae_parser::Error::Str(s) => one_line(s),
    }
}

fn collect_nodes<'a>(node: &'a Node, map: &mut HashMap<&'a str, &'a Node>) {
    if let Some(id) = &node.id {
        map.insert(id.as_str(), node);
    }
    for child in &node.children {
        collect_nodes(child, map);
    }
}

/// Converts the document's units and up axis to metres, +Y up.
fn root_matrix(doc: &Document) -> DMat4 {
    let meter = doc.asset.unit.meter as f64;
    let meter = if meter.is_finite() && meter > 0.0 {
        meter
    } else {
        1.0
    };
    let axes = match doc.asset.up_axis {
        // (x, y, z) -> (x, z, -y): Z-up right-handed to Y-up right-handed.
        UpAxis::ZUp => DMat4::from_cols(
            DVec4::X,
            DVec4::new(0.0, 0.0, -1.0, 0.0),
            DVec4::Y,
            DVec4::W,
        ),
        // (x, y, z) -> (-y, x, z).
        UpAxis::XUp => DMat4::from_cols(
            DVec4::Y,
            DVec4::new(-1.0, 0.0, 0.0, 0.0),
            DVec4::Z,
            DVec4::W,
        ),
        UpAxis::YUp => DMat4::IDENTITY,
    };
    axes * DMat4::from_scale(DVec3::splat(meter))
}

struct Reader<'a> {
    path: &'a Path,
    geometries: HashMap<&'a str, &'a Geometry>,
    nodes: HashMap<&'a str, &'a Node>,
    soup: TriangleSoup,
    instances: usize,
}

impl<'a> Reader<'a> {
    fn err(&self, detail: String) -> MeshIoError {
        MeshIoError::Collada {
            path: self.path.to_path_buf(),
            detail,
        }
    }

    fn node(&mut self, node: &'a Node, parent: DMat4, depth: usize) -> Result<(), MeshIoError> {
        let name = node.id.as_deref().or(node.name.as_deref()).unwrap_or("?");
        if depth > MAX_DEPTH {
            return Err(self.err(format!(
                "node {name} nests deeper than {MAX_DEPTH} levels (instance_node cycle?)"
            )));
        }
        let mut world = parent;
        for t in &node.transforms {
            world *= self.transform(t, name)?;
        }
        for inst in &node.instance_geometry {
            let geometry = self.lookup(&inst.url.val, &self.geometries, "geometry")?;
            self.instances += 1;
            self.geometry(geometry, &world)?;
        }
        for inst in &node.instance_node {
            let child = self.lookup(&inst.url.val, &self.nodes, "node")?;
            self.node(child, world, depth + 1)?;
        }
        for child in &node.children {
            self.node(child, world, depth + 1)?;
        }
        Ok(())
    }

    fn lookup<T>(
        &self,
        url: &Url,
        map: &HashMap<&'a str, &'a T>,
        kind: &str,
    ) -> Result<&'a T, MeshIoError> {
        match url {
            Url::Fragment(id) => map
                .get(id.as_str())
                .copied()
                .ok_or_else(|| self.err(format!("{kind} #{id} is referenced but not defined"))),
            Url::Other(u) => Err(MeshIoError::Unsupported {
                path: self.path.to_path_buf(),
                detail: format!("external COLLADA reference {u}"),
            }),
        }
    }

    /// COLLADA transforms post-multiply in document order; matrices are row-major.
    fn transform(&self, t: &Transform, node: &str) -> Result<DMat4, MeshIoError> {
        let d = |x: &[f32]| x.iter().map(|&v| v as f64).collect::<Vec<f64>>();
        Ok(match t {
            Transform::Matrix(m) => DMat4::from_cols_slice(&d(&m.0[..])).transpose(),
            Transform::Translate(v) => DMat4::from_translation(DVec3::from_slice(&d(&v.0[..]))),
            Transform::Scale(v) => DMat4::from_scale(DVec3::from_slice(&d(&v.0[..]))),
            Transform::Rotate(r) => {
                let v = d(&r.0[..]);
                let axis = DVec3::new(v[0], v[1], v[2]);
                if axis.length_squared() == 0.0 {
                    DMat4::IDENTITY
                } else {
                    DMat4::from_axis_angle(axis.normalize(), v[3].to_radians())
                }
            }
            Transform::LookAt(l) => {
                let v = d(&l.0[..]);
                let eye = DVec3::new(v[0], v[1], v[2]);
                let target = DVec3::new(v[3], v[4], v[5]);
                let up = DVec3::new(v[6], v[7], v[8]);
                // lookat places the node like a camera: local -Z towards the target,
                // +Y towards `up` (the inverse of a right-handed view matrix).
                let f = (target - eye).normalize_or_zero();
                let x = f.cross(up).normalize_or_zero();
                let y = x.cross(f);
                DMat4::from_cols(
                    x.extend(0.0),
                    y.extend(0.0),
                    (-f).extend(0.0),
                    eye.extend(1.0),
                )
            }
            Transform::Skew(_) => {
                return Err(MeshIoError::Unsupported {
                    path: self.path.to_path_buf(),
                    detail: format!("<skew> transform on node {node}"),
                })
            }
        })
    }

    fn geometry(&mut self, geometry: &Geometry, world: &DMat4) -> Result<(), MeshIoError> {
        let gid = geometry.id.as_deref().unwrap_or("?");
        let GeometryElement::Mesh(mesh) = &geometry.element else {
            log::warn!(
                "{}: geometry {gid} is not a mesh; skipped",
                self.path.display()
            );
            return Ok(());
        };
        let Some(vertices) = &mesh.vertices else {
            return Err(self.err(format!("geometry {gid} has no <vertices>")));
        };
        let input = vertices
            .inputs
            .get(vertices.position)
            .ok_or_else(|| self.err(format!("geometry {gid} has no POSITION input")))?;
        let Url::Fragment(source_id) = &input.source else {
            return Err(self.err(format!("geometry {gid}: external position source")));
        };
        let source = mesh
            .sources
            .iter()
            .find(|s| s.id.as_deref() == Some(source_id.as_str()))
            .ok_or_else(|| self.err(format!("geometry {gid}: source #{source_id} not found")))?;
        let Some(dae_parser::ArrayElement::Float(array)) = &source.array else {
            return Err(self.err(format!("source #{source_id} has no float_array")));
        };
        let acc = &source.accessor;
        let count = acc.count;
        if acc.stride < 3 {
            return Err(self.err(format!(
                "source #{source_id}: stride {} is too small for positions",
                acc.stride
            )));
        }
        let needed = count
            .checked_sub(1)
            .map(|c| c.saturating_mul(acc.stride).saturating_add(acc.offset + 3))
            .unwrap_or(0);
        if needed > array.len() {
            return Err(self.err(format!(
                "source #{source_id}: {count} positions need {needed} floats but the array has {}",
                array.len()
            )));
        }
        let base = self.soup.positions.len();
        if base + count > u32::MAX as usize {
            return Err(self.err("more vertices than 32-bit indices can address".into()));
        }
        for i in 0..count {
            let k = acc.offset + i * acc.stride;
            let p = DVec3::new(array[k] as f64, array[k + 1] as f64, array[k + 2] as f64);
            self.soup.positions.push(world.transform_point3(p));
        }
        let flip = world.determinant() < 0.0;
        let base = base as u32;
        for (pi, prim) in mesh.elements.iter().enumerate() {
            let what = format!("geometry {gid} primitive {pi}");
            let mut polygons: Vec<Vec<u32>> = Vec::new();
            let mut strips: Vec<Vec<u32>> = Vec::new();
            let mut fans: Vec<Vec<u32>> = Vec::new();
            let inputs = match prim {
                Primitive::Triangles(g) => {
                    let data = g.data.prim.as_deref().unwrap_or(&[]);
                    let corners = self.corners(&what, &g.inputs, data)?;
                    if !corners.len().is_multiple_of(3) {
                        return Err(self.err(format!(
                            "{what}: {} corners do not make whole triangles",
                            corners.len()
                        )));
                    }
                    polygons.extend(corners.chunks_exact(3).map(<[u32]>::to_vec));
                    None
                }
                Primitive::PolyList(g) => {
                    let corners = self.corners(&what, &g.inputs, &g.data.prim)?;
                    let mut at = 0usize;
                    for &n in g.data.vcount.iter() {
                        let n = n as usize;
                        let Some(poly) = corners.get(at..at.saturating_add(n)) else {
                            return Err(self.err(format!("{what}: vcount exceeds <p> data")));
                        };
                        polygons.push(poly.to_vec());
                        at += n;
                    }
                    None
                }
                Primitive::Polygons(g) => {
                    for (k, ph) in g.data.0.iter().enumerate() {
                        if !ph.hole.is_empty() {
                            return Err(MeshIoError::Unsupported {
                                path: self.path.to_path_buf(),
                                detail: format!("{what}: polygon {k} has holes"),
                            });
                        }
                        polygons.push(self.corners(&what, &g.inputs, &ph.verts)?);
                    }
                    None
                }
                Primitive::TriFans(g) => Some((&g.inputs, &g.data.prim, &mut fans)),
                Primitive::TriStrips(g) => Some((&g.inputs, &g.data.prim, &mut strips)),
                Primitive::Lines(_) | Primitive::LineStrips(_) => None,
            };
            if let Some((inputs, prims, out)) = inputs {
                for p in prims {
                    out.push(self.corners(&what, inputs, p)?);
                }
            }
            for c in polygons.iter().chain(&fans) {
                if c.len() < 3 {
                    return Err(self.err(format!("{what}: polygon with {} corners", c.len())));
                }
            }
            let mut push = |t: [u32; 3]| -> Result<(), MeshIoError> {
                if let Some(&v) = t.iter().find(|&&v| v as usize >= count) {
                    return Err(MeshIoError::Collada {
                        path: self.path.to_path_buf(),
                        detail: format!(
                            "{what}: vertex index {v} out of range ({count} positions)"
                        ),
                    });
                }
                let [a, b, c] = t.map(|v| v + base);
                self.soup
                    .triangles
                    .push(if flip { [a, c, b] } else { [a, b, c] });
                Ok(())
            };
            for c in polygons.iter().chain(&fans) {
                for i in 1..c.len() - 1 {
                    push([c[0], c[i], c[i + 1]])?;
                }
            }
            for c in &strips {
                for i in 0..c.len().saturating_sub(2) {
                    if i.is_multiple_of(2) {
                        push([c[i], c[i + 1], c[i + 2]])?;
                    } else {
                        push([c[i + 1], c[i], c[i + 2]])?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Extracts the VERTEX index of every corner from interleaved `<p>` data.
    fn corners(
        &self,
        what: &str,
        inputs: &dae_parser::InputList,
        data: &[u32],
    ) -> Result<Vec<u32>, MeshIoError> {
        let vertex = inputs
            .inputs
            .iter()
            .find(|i| i.input.semantic == Semantic::Vertex)
            .ok_or_else(|| self.err(format!("{what} has no VERTEX input")))?;
        let stride = inputs.stride.max(1);
        let offset = vertex.offset as usize;
        if offset >= stride {
            return Err(self.err(format!(
                "{what}: VERTEX offset {offset} beyond stride {stride}"
            )));
        }
        if !data.len().is_multiple_of(stride) {
            return Err(self.err(format!(
                "{what}: {} indices is not a multiple of the {stride} inputs",
                data.len()
            )));
        }
        Ok(data.chunks_exact(stride).map(|c| c[offset]).collect())
    }
}

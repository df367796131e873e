//! glTF 2.0 reader (`.gltf` with external or embedded buffers, and `.glb`).
//!
//! Limits: every triangle primitive of every mesh instanced by the default scene (or
//! by all scenes when there is no default) is read, with node transforms composed
//! down the hierarchy. Strips and fans are converted to triangles; points and lines
//! are skipped. Positions may be float or (KHR_mesh_quantization) integer, normalised
//! or not. Sparse accessors, skinning and morph targets are not applied (sparse
//! positions are rejected; skins and morph targets are ignored, giving the bind/rest
//! pose). Draco and meshopt compression are rejected with a clear message. Vertices
//! are not shared between primitives or instances.
//!
//! The GLB container and all accessor reads are bounds-checked here rather than
//! through the `gltf` crate's readers, which assume well-formed input and can panic.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use glam::{DMat4, DQuat, DVec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

use super::error::one_line;
use super::MeshIoError;
use crate::TriangleSoup;

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;
const DRACO: &str = "KHR_draco_mesh_compression";
const MESHOPT: [&str; 2] = ["EXT_meshopt_compression", "KHR_meshopt_compression"];
/// Accessors without a buffer view are all zeros; a count this large can only be an
/// attack or corruption, and allocating it would abort the process.
const MAX_ZERO_ACCESSOR: usize = 1 << 24;
/// Node recursion bound: a stack overflow would abort rather than return an error.
const MAX_DEPTH: usize = 256;

#[derive(serde::Deserialize)]
struct ExtensionLists {
    #[serde(default, rename = "extensionsUsed")]
    used: Vec<String>,
    #[serde(default, rename = "extensionsRequired")]
    required: Vec<String>,
}

pub(crate) fn read(path: &Path, bytes: &[u8]) -> Result<TriangleSoup, MeshIoError> {
    Ok(read_with(path, bytes, None)?.0)
}

/// Like [`read`], also returning the per-vertex scalar attribute `attribute` (its
/// glTF name, e.g. `_THICKNESS`), which every triangle primitive must have.
pub(crate) fn read_with(
    path: &Path,
    bytes: &[u8],
    attribute: Option<&str>,
) -> Result<(TriangleSoup, Vec<f64>), MeshIoError> {
    let is_glb_ext = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    let (json, bin) = if bytes.starts_with(GLB_MAGIC) || is_glb_ext {
        split_glb(bytes).map_err(|detail| MeshIoError::CorruptGlb {
            path: path.to_path_buf(),
            detail,
        })?
    } else {
        (bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes), None)
    };
    let gltf_err = |detail: String| MeshIoError::Gltf {
        path: path.to_path_buf(),
        detail,
    };

    // Checked on raw JSON first: a Draco file may not even pass full validation.
    let lists: ExtensionLists = serde_json::from_slice(json).map_err(|e| gltf_err(one_line(e)))?;
    if lists.used.iter().chain(&lists.required).any(|e| e == DRACO) {
        return Err(MeshIoError::Draco {
            path: path.to_path_buf(),
        });
    }
    if let Some(e) = lists
        .required
        .iter()
        .find(|e| MESHOPT.contains(&e.as_str()))
    {
        return Err(MeshIoError::Unsupported {
            path: path.to_path_buf(),
            detail: format!("glTF extension {e} (meshopt compression); re-export without it"),
        });
    }

    let mut root = gltf::json::Root::from_slice(json).map_err(|e| gltf_err(one_line(e)))?;
    // Required material/lighting extensions do not change geometry; the crate would
    // otherwise refuse the whole file for an extension we do not care about.
    root.extensions_required.clear();
    // gltf-json's validation indexes `accessors` with the POSITION index before
    // checking it (found by the fuzz test); check first, and still turn any other
    // panic in validation into an ordinary error.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let position = gltf::json::validation::Checked::Valid(gltf::Semantic::Positions);
            if let Some(index) = primitive.attributes.get(&position) {
                if index.value() >= root.accessors.len() {
                    return Err(gltf_err(format!(
                        "meshes[{m}].primitives[{p}] POSITION refers to missing accessor {}",
                        index.value()
                    )));
                }
            }
        }
    }
    let document = catch_unwind(AssertUnwindSafe(|| gltf::Document::from_json(root)))
        .map_err(|_| gltf_err("dangling index in the JSON (validation failed)".into()))?
        .map_err(|e| gltf_err(validation_message(e)))?;

    let mut blob = bin.map(<[u8]>::to_vec);
    let base = path.parent();
    let mut buffers = Vec::new();
    for buffer in document.buffers() {
        let data = gltf::buffer::Data::from_source_and_blob(buffer.source(), base, &mut blob)
            .map_err(|e| gltf_err(format!("buffer {}: {}", buffer.index(), one_line(e))))?;
        if data.len() < buffer.length() {
            return Err(MeshIoError::CorruptGlb {
                path: path.to_path_buf(),
                detail: format!(
                    "buffer {} has {} bytes but declares {}",
                    buffer.index(),
                    data.len(),
                    buffer.length()
                ),
            });
        }
        buffers.push(data.0);
    }

    let mut reader = SceneReader {
        path,
        buffers: &buffers,
        soup: TriangleSoup::default(),
        visited: vec![false; document.nodes().len()],
        attribute,
        values: Vec::new(),
    };
    let scenes: Vec<gltf::Scene> = match document.default_scene() {
        Some(scene) => vec![scene],
        None => document.scenes().collect(),
    };
    for scene in scenes {
        reader.visited.iter_mut().for_each(|v| *v = false);
        for node in scene.nodes() {
            reader.node(&node, DMat4::IDENTITY, 0)?;
        }
    }
    Ok((reader.soup, reader.values))
}

fn validation_message(e: gltf::Error) -> String {
    match e {
        gltf::Error::Validation(list) => {
            let shown: Vec<String> = list
                .iter()
                .take(3)
                .map(|(p, err)| format!("{p}: {err}"))
                .collect();
            let more = list.len().saturating_sub(3);
            let mut s = shown.join("; ");
            if more > 0 {
                s.push_str(&format!("; and {more} more"));
            }
            one_line(s)
        }
        other => one_line(other),
    }
}

/// Splits a GLB container into its JSON and optional BIN chunk.
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), String> {
    if bytes.len() < 12 {
        return Err(format!(
            "{} bytes, shorter than the 12-byte header",
            bytes.len()
        ));
    }
    if &bytes[0..4] != GLB_MAGIC {
        return Err("missing 'glTF' magic".into());
    }
    let version = le_u32(bytes, 4);
    if version != 2 {
        return Err(format!("container version {version}, expected 2"));
    }
    let length = le_u32(bytes, 8) as usize;
    if length > bytes.len() {
        return Err(format!(
            "header says {length} bytes but the file has {}",
            bytes.len()
        ));
    }
    if length < 12 {
        return Err(format!("header length {length} is below the header size"));
    }
    let mut rest = &bytes[12..length];
    let mut json = None;
    let mut bin = None;
    let mut index = 0;
    while !rest.is_empty() {
        if rest.len() < 8 {
            return Err(format!("chunk {index} header cut short"));
        }
        let chunk_len = le_u32(rest, 0) as usize;
        let chunk_type = le_u32(rest, 4);
        let body = rest
            .get(8..8usize.saturating_add(chunk_len))
            .ok_or_else(|| {
                format!(
                    "chunk {index} declares {chunk_len} bytes but only {} remain",
                    rest.len() - 8
                )
            })?;
        match (index, chunk_type) {
            (0, CHUNK_JSON) => json = Some(body),
            (0, _) => return Err("first chunk is not JSON".into()),
            (_, CHUNK_BIN) if bin.is_none() => bin = Some(body),
            _ => {} // Unknown chunks must be ignored per the spec.
        }
        rest = &rest[8 + chunk_len..];
        index += 1;
    }
    let json = json.ok_or("no JSON chunk")?;
    Ok((json, bin))
}

fn le_u32(bytes: &[u8], at: usize) -> u32 {
    let mut word = [0u8; 4];
    word.copy_from_slice(&bytes[at..at + 4]);
    u32::from_le_bytes(word)
}

struct SceneReader<'a> {
    path: &'a Path,
    buffers: &'a [Vec<u8>],
    soup: TriangleSoup,
    /// The spec makes the node graph a forest; a node seen twice means a cycle or a
    /// shared child, either of which could make traversal unbounded.
    visited: Vec<bool>,
    /// The extra per-vertex attribute to read alongside the positions, if any...
    attribute: Option<&'a str>,
    /// ...and its values, one per soup vertex.
    values: Vec<f64>,
}

impl SceneReader<'_> {
    fn err(&self, detail: String) -> MeshIoError {
        MeshIoError::Gltf {
            path: self.path.to_path_buf(),
            detail,
        }
    }

    fn node(&mut self, node: &gltf::Node, parent: DMat4, depth: usize) -> Result<(), MeshIoError> {
        if depth > MAX_DEPTH {
            return Err(self.err(format!(
                "node {} is nested deeper than {MAX_DEPTH} levels",
                node.index()
            )));
        }
        let seen = self
            .visited
            .get_mut(node.index())
            .ok_or_else(|| MeshIoError::Gltf {
                path: self.path.to_path_buf(),
                detail: format!("node {} does not exist", node.index()),
            })?;
        if *seen {
            return Err(self.err(format!(
                "node {} appears twice in the scene hierarchy (cycle or shared child)",
                node.index()
            )));
        }
        *seen = true;
        let world = parent * local_matrix(node.transform());
        if let Some(mesh) = node.mesh() {
            for primitive in mesh.primitives() {
                self.primitive(&mesh, &primitive, &world)?;
            }
        }
        for child in node.children() {
            self.node(&child, world, depth + 1)?;
        }
        Ok(())
    }

    fn primitive(
        &mut self,
        mesh: &gltf::Mesh,
        primitive: &gltf::Primitive,
        world: &DMat4,
    ) -> Result<(), MeshIoError> {
        let what = format!("mesh {} primitive {}", mesh.index(), primitive.index());
        let mode = primitive.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            log::warn!(
                "{}: {what}: skipping non-triangle primitive ({mode:?})",
                self.path.display()
            );
            return Ok(());
        }
        let Some(positions) = primitive.get(&gltf::Semantic::Positions) else {
            return Err(self.err(format!("{what} has no POSITION attribute")));
        };
        let local = self
            .read_positions(&positions)
            .map_err(|d| self.err(format!("{what} POSITION: {d}")))?;
        let vertex_count = local.len();
        if let Some(name) = self.attribute {
            let Some((_, accessor)) = primitive.attributes().find(|(s, _)| s.to_string() == name)
            else {
                return Err(self.err(format!("{what} has no {name} vertex attribute")));
            };
            let values = self
                .read_scalars(&accessor)
                .map_err(|d| self.err(format!("{what} {name}: {d}")))?;
            if values.len() != vertex_count {
                return Err(self.err(format!(
                    "{what} {name}: {} values for {vertex_count} vertices",
                    values.len()
                )));
            }
            self.values.extend(values);
        }
        let corners: Vec<u32> = match primitive.indices() {
            Some(indices) => self
                .read_indices(&indices)
                .map_err(|d| self.err(format!("{what} indices: {d}")))?,
            None => (0..vertex_count as u32).collect(),
        };
        if let Some((i, &c)) = corners
            .iter()
            .enumerate()
            .find(|&(_, &c)| c as usize >= vertex_count)
        {
            return Err(self.err(format!(
                "{what}: index {i} is {c} but there are only {vertex_count} vertices"
            )));
        }
        let base = self.soup.positions.len();
        if base + vertex_count > u32::MAX as usize {
            return Err(self.err("more vertices than 32-bit indices can address".into()));
        }
        let base = base as u32;
        self.soup
            .positions
            .extend(local.iter().map(|&p| world.transform_point3(p)));
        // A mirroring transform flips winding; undo it so outward stays outward.
        let flip = world.determinant() < 0.0;
        let mut push = |a: u32, b: u32, c: u32| {
            let t = if flip { [a, c, b] } else { [a, b, c] };
            self.soup.triangles.push(t.map(|i| i + base));
        };
        match mode {
            Mode::Triangles => {
                for t in corners.chunks_exact(3) {
                    push(t[0], t[1], t[2]);
                }
            }
            // glTF 2.0 spec, section 3.7.2.1 (topology types).
            Mode::TriangleStrip => {
                for i in 0..corners.len().saturating_sub(2) {
                    let (b, c) = if i.is_multiple_of(2) {
                        (i + 1, i + 2)
                    } else {
                        (i + 2, i + 1)
                    };
                    push(corners[i], corners[b], corners[c]);
                }
            }
            Mode::TriangleFan => {
                for i in 1..corners.len().saturating_sub(1) {
                    push(corners[i], corners[i + 1], corners[0]);
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// Returns the accessor's element bytes (one slice per element), bounds-checked.
    fn elements<'b>(
        &'b self,
        accessor: &gltf::Accessor,
        element_size: usize,
    ) -> Result<Option<Vec<&'b [u8]>>, String> {
        if accessor.sparse().is_some() {
            return Err("sparse accessors are not supported".into());
        }
        let count = accessor.count();
        let Some(view) = accessor.view() else {
            if count > MAX_ZERO_ACCESSOR {
                return Err(format!("{count} elements without a buffer view"));
            }
            return Ok(None);
        };
        let data = self
            .buffers
            .get(view.buffer().index())
            .ok_or("buffer missing")?;
        let view_start = view.offset();
        let view_end = view_start
            .checked_add(view.length())
            .filter(|&e| e <= data.len())
            .ok_or("buffer view extends past its buffer")?;
        let view_bytes = &data[view_start..view_end];
        let stride = view.stride().unwrap_or(element_size);
        if stride < element_size {
            return Err(format!(
                "byte stride {stride} is smaller than the element size {element_size}"
            ));
        }
        let start = accessor.offset();
        if count > 0 {
            let end = (count - 1)
                .checked_mul(stride)
                .and_then(|x| x.checked_add(start))
                .and_then(|x| x.checked_add(element_size));
            if end.is_none_or(|e| e > view_bytes.len()) {
                return Err(format!(
                    "{count} elements of {element_size} bytes do not fit the {}-byte buffer view",
                    view_bytes.len()
                ));
            }
        }
        Ok(Some(
            (0..count)
                .map(|i| &view_bytes[start + i * stride..start + i * stride + element_size])
                .collect(),
        ))
    }

    fn read_positions(&self, accessor: &gltf::Accessor) -> Result<Vec<DVec3>, String> {
        if accessor.dimensions() != Dimensions::Vec3 {
            return Err(format!("expected VEC3, found {:?}", accessor.dimensions()));
        }
        let ty = accessor.data_type();
        let size = ty.size();
        let normalized = accessor.normalized();
        let Some(elements) = self.elements(accessor, 3 * size)? else {
            return Ok(vec![DVec3::ZERO; accessor.count()]);
        };
        Ok(elements
            .iter()
            .map(|e| {
                DVec3::new(
                    component(ty, normalized, &e[0..size]),
                    component(ty, normalized, &e[size..2 * size]),
                    component(ty, normalized, &e[2 * size..3 * size]),
                )
            })
            .collect())
    }

    fn read_scalars(&self, accessor: &gltf::Accessor) -> Result<Vec<f64>, String> {
        if accessor.dimensions() != Dimensions::Scalar {
            return Err(format!(
                "expected SCALAR, found {:?}",
                accessor.dimensions()
            ));
        }
        let ty = accessor.data_type();
        let normalized = accessor.normalized();
        let Some(elements) = self.elements(accessor, ty.size())? else {
            return Ok(vec![0.0; accessor.count()]);
        };
        Ok(elements
            .iter()
            .map(|e| component(ty, normalized, e))
            .collect())
    }

    fn read_indices(&self, accessor: &gltf::Accessor) -> Result<Vec<u32>, String> {
        if accessor.dimensions() != Dimensions::Scalar {
            return Err(format!(
                "expected SCALAR, found {:?}",
                accessor.dimensions()
            ));
        }
        let ty = accessor.data_type();
        if !matches!(ty, DataType::U8 | DataType::U16 | DataType::U32) {
            return Err(format!("index type {ty:?} is not an unsigned integer"));
        }
        let Some(elements) = self.elements(accessor, ty.size())? else {
            return Ok(vec![0; accessor.count()]);
        };
        Ok(elements
            .iter()
            .map(|e| match ty {
                DataType::U8 => e[0] as u32,
                DataType::U16 => u16::from_le_bytes([e[0], e[1]]) as u32,
                _ => u32::from_le_bytes([e[0], e[1], e[2], e[3]]),
            })
            .collect())
    }
}

/// Decodes one component; normalised integers map to [0,1] or [-1,1] as the spec says.
fn component(ty: DataType, normalized: bool, b: &[u8]) -> f64 {
    match ty {
        DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        DataType::I8 => {
            let v = b[0] as i8 as f64;
            if normalized {
                (v / 127.0).max(-1.0)
            } else {
                v
            }
        }
        DataType::U8 => {
            let v = b[0] as f64;
            if normalized {
                v / 255.0
            } else {
                v
            }
        }
        DataType::I16 => {
            let v = i16::from_le_bytes([b[0], b[1]]) as f64;
            if normalized {
                (v / 32767.0).max(-1.0)
            } else {
                v
            }
        }
        DataType::U16 => {
            let v = u16::from_le_bytes([b[0], b[1]]) as f64;
            if normalized {
                v / 65535.0
            } else {
                v
            }
        }
        DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
    }
}

/// Built in f64 from the stored f32 values so deep hierarchies do not accumulate f32
/// rounding.
fn local_matrix(transform: gltf::scene::Transform) -> DMat4 {
    match transform {
        gltf::scene::Transform::Matrix { matrix } => {
            DMat4::from_cols_array_2d(&matrix.map(|c| c.map(|x| x as f64)))
        }
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => {
            let [x, y, z, w] = rotation.map(|x| x as f64);
            let q = DQuat::from_xyzw(x, y, z, w);
            // Unnormalised quaternions are common in hand-written files.
            let q = if q.length_squared() > 0.0 && q.is_finite() {
                q.normalize()
            } else {
                q
            };
            DMat4::from_scale_rotation_translation(
                DVec3::from_array(scale.map(|x| x as f64)),
                q,
                DVec3::from_array(translation.map(|x| x as f64)),
            )
        }
    }
}

/// Reads a labelled foam written by `gltf_write::write_labelled_glb` (one mesh, one
/// primitive per region pair with `extras.bubble_regions = [a, b]`): `None` when no
/// primitive carries labels, so unlabelled files keep their meaning. Vertices that
/// the primitives share (bit-equal positions) are welded again, then the foam is
/// validated.
pub(crate) fn read_labelled(
    path: &Path,
    bytes: &[u8],
) -> Result<Option<crate::foam::LabelledSoup>, MeshIoError> {
    use super::gltf_write::{REGIONS_EXTRA, REGION_COUNT_EXTRA};
    let is_glb = bytes.starts_with(GLB_MAGIC);
    let json = if is_glb {
        split_glb(bytes)
            .map_err(|detail| MeshIoError::CorruptGlb {
                path: path.to_path_buf(),
                detail,
            })?
            .0
    } else {
        bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes)
    };
    let gltf_err = |detail: String| MeshIoError::Gltf {
        path: path.to_path_buf(),
        detail,
    };
    let root: serde_json::Value =
        serde_json::from_slice(json).map_err(|e| gltf_err(one_line(e)))?;
    let meshes = root["meshes"].as_array().cloned().unwrap_or_default();
    let labelled = |p: &serde_json::Value| !p["extras"][REGIONS_EXTRA].is_null();
    if !meshes
        .iter()
        .flat_map(|m| m["primitives"].as_array().cloned().unwrap_or_default())
        .any(|p| labelled(&p))
    {
        return Ok(None);
    }
    if meshes.len() != 1 {
        return Err(gltf_err(format!(
            "a labelled foam must be one mesh, found {}",
            meshes.len()
        )));
    }
    let mesh = &meshes[0];
    let accessors = root["accessors"].as_array().cloned().unwrap_or_default();
    let mut labels = Vec::new();
    let mut highest = 0;
    for (p, primitive) in mesh["primitives"]
        .as_array()
        .cloned()
        .unwrap_or_default()
        .iter()
        .enumerate()
    {
        let what = format!("mesh 0 primitive {p}");
        let pair = primitive["extras"][REGIONS_EXTRA]
            .as_array()
            .and_then(|a| {
                let v: Option<Vec<u32>> = a
                    .iter()
                    .map(|x| x.as_u64().and_then(|x| u32::try_from(x).ok()))
                    .collect();
                v.filter(|v| v.len() == 2)
            })
            .ok_or_else(|| {
                gltf_err(format!(
                    "{what}: extras.{REGIONS_EXTRA} must be two non-negative integers [a, b]"
                ))
            })?;
        if primitive["mode"].as_u64().unwrap_or(4) != 4 {
            return Err(gltf_err(format!(
                "{what}: a labelled primitive must be TRIANGLES"
            )));
        }
        let count = primitive["indices"]
            .as_u64()
            .and_then(|i| accessors.get(i as usize))
            .and_then(|a| a["count"].as_u64())
            .ok_or_else(|| gltf_err(format!("{what}: a labelled primitive needs indices")))?;
        highest = highest.max(pair[0]).max(pair[1]);
        labels.extend(std::iter::repeat_n(
            [pair[0], pair[1]],
            (count / 3) as usize,
        ));
    }
    let regions = match mesh["extras"][REGION_COUNT_EXTRA].as_u64() {
        Some(n) => u32::try_from(n)
            .map_err(|_| gltf_err(format!("{REGION_COUNT_EXTRA} {n} is too large")))?,
        None => highest + 1,
    };
    let (soup, _) = read_with(path, bytes, None)?;
    if soup.triangles.len() != labels.len() {
        return Err(gltf_err(format!(
            "{} triangles in the scene but {} labelled (is the mesh instanced more than once?)",
            soup.triangles.len(),
            labels.len()
        )));
    }
    let mut index: std::collections::HashMap<[u64; 3], u32> = std::collections::HashMap::new();
    let mut positions = Vec::new();
    let remap: Vec<u32> = soup
        .positions
        .iter()
        .map(|p| {
            *index
                .entry(p.to_array().map(f64::to_bits))
                .or_insert_with(|| {
                    positions.push(*p);
                    (positions.len() - 1) as u32
                })
        })
        .collect();
    let triangles = soup
        .triangles
        .iter()
        .map(|t| t.map(|v| remap[v as usize]))
        .collect();
    let foam = crate::foam::LabelledSoup {
        soup: TriangleSoup::new(positions, triangles),
        labels,
        regions,
    };
    foam.validate().map_err(|source| MeshIoError::Foam {
        path: path.to_path_buf(),
        line: None,
        source,
    })?;
    Ok(Some(foam))
}

#[cfg(test)]
mod labelled_tests {
    use super::super::gltf_write::{write_glb, write_labelled_glb};
    use super::*;
    use crate::foam::shapes::{double_bubble, double_edge};
    const REGIONS: &str = super::super::gltf_write::REGIONS_EXTRA;

    #[test]
    fn labelled_glb_round_trips_a_double_bubble() {
        let path = Path::new("double.glb");
        let foam = double_bubble(1.0, 2.0, double_edge(1.0, 2.0));
        let bytes = write_labelled_glb(path, &foam, &[]).unwrap();
        let back = read_labelled(path, &bytes).unwrap().unwrap();
        back.validate().unwrap();
        assert_eq!(back.regions, foam.regions);
        assert_eq!(back.soup.positions.len(), foam.soup.positions.len());
        // Faces come back grouped by pair, in order within a pair.
        let mut expected: Vec<([u32; 2], [u32; 3])> = Vec::new();
        for pair in [[1, 0], [2, 0], [1, 2]] {
            for (t, l) in foam.soup.triangles.iter().zip(&foam.labels) {
                if *l == pair {
                    expected.push((pair, *t));
                }
            }
        }
        assert_eq!(
            back.labels,
            expected.iter().map(|e| e.0).collect::<Vec<_>>()
        );
        for ((_, t), u) in expected.iter().zip(&back.soup.triangles) {
            for k in 0..3 {
                let (p, q) = (
                    foam.soup.positions[t[k] as usize],
                    back.soup.positions[u[k] as usize],
                );
                assert!(p.distance(q) < 1e-6, "{p} vs {q}");
            }
        }
        let (v, w) = (foam.region_volumes(), back.region_volumes());
        assert!((v[1] - w[1]).abs() < 1e-5 && (v[2] - w[2]).abs() < 1e-5);
        // The geometry alone still reads as a plain mesh.
        let (plain, _) = read_with(path, &bytes, None).unwrap();
        assert_eq!(plain.triangles.len(), foam.soup.triangles.len());
    }

    #[test]
    fn labelled_glb_has_per_sheet_normals_and_the_thickness() {
        let path = Path::new("double.glb");
        let (r1, r2) = (1.0, 2.0);
        let foam = double_bubble(r1, r2, double_edge(r1, r2));
        // Thickness = 100 + 10·x, so each written vertex can be checked by position.
        let h: Vec<f32> = foam
            .soup
            .positions
            .iter()
            .map(|p| (100.0 + 10.0 * p.x) as f32)
            .collect();
        let bytes = write_labelled_glb(path, &foam, &[("thickness", &h)]).unwrap();
        let doc = gltf::Gltf::from_slice(&bytes).unwrap();
        let blob = doc.blob.clone().unwrap();
        let mesh = doc.meshes().next().unwrap();
        let mut border_normals: std::collections::HashMap<[u32; 3], Vec<glam::Vec3>> =
            Default::default();
        let mut written = 0;
        for primitive in mesh.primitives() {
            let pair: Vec<u32> = serde_json::from_str::<serde_json::Value>(
                primitive.extras().as_ref().unwrap().get(),
            )
            .unwrap()[REGIONS]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_u64().unwrap() as u32)
                .collect();
            let reader = primitive.reader(|_| Some(&blob[..]));
            let positions: Vec<glam::Vec3> = reader
                .read_positions()
                .unwrap()
                .map(glam::Vec3::from)
                .collect();
            let normals: Vec<glam::Vec3> = reader
                .read_normals()
                .unwrap()
                .map(glam::Vec3::from)
                .collect();
            assert_eq!(positions.len(), normals.len());
            let thickness = primitive
                .attributes()
                .find(|(s, _)| *s == gltf::Semantic::Extras("THICKNESS".into()))
                .map(|(_, a)| a)
                .expect("a _THICKNESS attribute per primitive");
            assert_eq!(thickness.count(), positions.len());
            let view = thickness.view().unwrap();
            let start = view.offset() + thickness.offset();
            for (k, (p, n)) in positions.iter().zip(&normals).enumerate() {
                let at = start + 4 * k;
                let t = f32::from_le_bytes(blob[at..at + 4].try_into().unwrap());
                assert!(
                    (t - (100.0 + 10.0 * p.x)).abs() < 1e-3,
                    "thickness {t} at {p}"
                );
                assert!((n.length() - 1.0).abs() < 1e-5);
                // The wall [1, 2] points out of the small bubble into the large one,
                // which the builder puts above (z > 0).
                let key = p.to_array().map(f32::to_bits);
                border_normals.entry(key).or_default().push(*n);
                if pair == [1, 2] {
                    assert!(n.z > 0.0, "wall normal {n} at {p}");
                }
            }
            written += positions.len();
        }
        // Each border vertex is written once per sheet (three), with three normals
        // about 120° apart in the plane across the border.
        let borders: Vec<&Vec<glam::Vec3>> =
            border_normals.values().filter(|n| n.len() == 3).collect();
        assert!(!borders.is_empty());
        assert_eq!(
            written,
            foam.soup.positions.len() + 2 * borders.len(),
            "only border vertices repeat"
        );
        for n in borders {
            for (a, b) in [(0, 1), (1, 2), (0, 2)] {
                assert!(n[a].dot(n[b]) < 0.9, "distinct sheet normals {n:?}");
            }
        }
    }

    #[test]
    fn unlabelled_glb_is_not_a_foam_and_bad_labels_are_one_line_errors() {
        let path = Path::new("plain.glb");
        let soup = crate::shapes::icosphere(1);
        let bytes = write_glb(path, &soup, None, &[]).unwrap();
        assert!(read_labelled(path, &bytes).unwrap().is_none());
        // A foam whose labels do not close: flip one pair.
        let mut foam = double_bubble(1.0, 1.0, 0.5);
        let f = foam.labels.iter().position(|l| *l == [1, 2]).unwrap();
        foam.labels[f] = [2, 1];
        let bytes = write_labelled_glb(path, &foam, &[]).unwrap();
        let e = read_labelled(path, &bytes).unwrap_err().to_string();
        assert!(e.contains("does not close") && !e.contains('\n'), "{e}");
    }
}

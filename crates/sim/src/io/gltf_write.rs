//! Minimal binary glTF 2.0 writer: one buffer, one mesh, one node, one default scene.
//!
//! Kept to the core spec (no extensions) so Blender, three.js and the Khronos
//! validator all accept it. Custom per-vertex scalars use the spec's
//! application-specific attribute convention (leading underscore).

use std::path::Path;

use glam::DVec3;
use serde_json::{json, Value};

use super::{custom_attribute_name, MeshIoError};
use crate::foam::LabelledSoup;
use crate::TriangleSoup;

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const TRIANGLES: u32 = 4;

struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    /// Appends a tightly packed view; every element type here is 4-byte aligned, so
    /// offsets stay aligned as the spec requires.
    fn view(&mut self, bytes: &[u8], target: u32) -> usize {
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views.push(json!({
            "buffer": 0,
            "byteOffset": offset,
            "byteLength": bytes.len(),
            "target": target,
        }));
        self.views.len() - 1
    }

    fn accessor(&mut self, mut accessor: Value) -> usize {
        accessor["byteOffset"] = json!(0);
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// A float SCALAR accessor: a custom per-vertex attribute such as `_THICKNESS`.
    fn scalars(&mut self, values: &[f32]) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes, ARRAY_BUFFER);
        self.accessor(json!({
            "bufferView": view,
            "componentType": FLOAT,
            "count": values.len(),
            "type": "SCALAR",
        }))
    }

    fn vec3(&mut self, values: &[[f32; 3]], bounds: bool) -> usize {
        let bytes: Vec<u8> = values
            .iter()
            .flatten()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let view = self.view(&bytes, ARRAY_BUFFER);
        let mut accessor = json!({
            "bufferView": view,
            "componentType": FLOAT,
            "count": values.len(),
            "type": "VEC3",
        });
        if bounds {
            let mut lo = [f32::INFINITY; 3];
            let mut hi = [f32::NEG_INFINITY; 3];
            for v in values {
                for k in 0..3 {
                    lo[k] = lo[k].min(v[k]);
                    hi[k] = hi[k].max(v[k]);
                }
            }
            accessor["min"] = json!(lo);
            accessor["max"] = json!(hi);
        }
        self.accessor(accessor)
    }
}

pub(crate) fn write_glb(
    path: &Path,
    soup: &TriangleSoup,
    normals: Option<&[DVec3]>,
    extra: &[(&str, &[f32])],
) -> Result<Vec<u8>, MeshIoError> {
    let to_f32 = |v: &DVec3| v.as_vec3().to_array();
    let positions: Vec<[f32; 3]> = soup.positions.iter().map(to_f32).collect();
    if let Some(i) = positions
        .iter()
        .position(|p| p.iter().any(|x| !x.is_finite()))
    {
        return Err(MeshIoError::InvalidOutput {
            path: path.to_path_buf(),
            detail: format!("vertex {i} does not fit in f32"),
        });
    }
    let mut b = Builder {
        bin: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let mut attributes = serde_json::Map::new();
    attributes.insert("POSITION".into(), json!(b.vec3(&positions, true)));
    if let Some(normals) = normals {
        let normals: Vec<[f32; 3]> = normals.iter().map(to_f32).collect();
        attributes.insert("NORMAL".into(), json!(b.vec3(&normals, false)));
    }
    for (name, values) in extra {
        attributes.insert(custom_attribute_name(name), json!(b.scalars(values)));
    }
    let index_bytes: Vec<u8> = soup
        .triangles
        .iter()
        .flatten()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    let index_view = b.view(&index_bytes, ELEMENT_ARRAY_BUFFER);
    let max_index = soup.triangles.iter().flatten().copied().max().unwrap_or(0);
    let min_index = soup.triangles.iter().flatten().copied().min().unwrap_or(0);
    let indices = b.accessor(json!({
        "bufferView": index_view,
        "componentType": UNSIGNED_INT,
        "count": soup.triangles.len() * 3,
        "type": "SCALAR",
        "min": [min_index],
        "max": [max_index],
    }));

    let document = json!({
        "asset": { "version": "2.0", "generator": "Bubble soap-film simulator" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "name": "film", "mesh": 0 }],
        "meshes": [{
            "name": "film",
            "primitives": [{ "attributes": attributes, "indices": indices, "mode": TRIANGLES }],
        }],
        "buffers": [{ "byteLength": b.bin.len() }],
        "bufferViews": b.views,
        "accessors": b.accessors,
    });
    glb_container(path, &document, b.bin)
}

/// Wraps a document and its binary buffer into a GLB container.
fn glb_container(path: &Path, document: &Value, bin: Vec<u8>) -> Result<Vec<u8>, MeshIoError> {
    let mut json_bytes = serde_json::to_vec(document).map_err(|e| MeshIoError::InvalidOutput {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })?;
    // Chunks must be 4-byte aligned: JSON pads with spaces, BIN with zeros.
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    let mut bin = bin;
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let too_big = || MeshIoError::InvalidOutput {
        path: path.to_path_buf(),
        detail: format!("{total} bytes exceed the 4 GiB GLB limit"),
    };
    let total32 = u32::try_from(total).map_err(|_| too_big())?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    Ok(out)
}

/// Name of the primitive extra holding its region pair, and of the mesh extra holding
/// the region count.
pub(crate) const REGIONS_EXTRA: &str = "bubble_regions";
pub(crate) const REGION_COUNT_EXTRA: &str = "bubble_region_count";

/// A labelled foam as binary glTF: one mesh whose primitives are the region pairs,
/// each primitive's `extras` holding `{"bubble_regions": [a, b]}` (its faces'
/// normals point from region `a` into region `b`, as in HGF's label files), and the
/// mesh's `extras` `{"bubble_region_count": N}`.
///
/// Each primitive carries its own vertices (POSITION, NORMAL and the `extra`
/// scalars, e.g. `_THICKNESS`), because a vertex on a Plateau border belongs to
/// three or more sheets and has a different normal in each: one shared NORMAL
/// accessor would smear the crease that makes a border visible. The normals are
/// area-weighted over the sheet's own faces, so they point from `a` into `b`. A
/// border vertex is therefore written once per sheet, at bit-identical positions,
/// which is how a reader welds the foam back (as [`super::load_labelled_gltf`]
/// does); viewers that ignore `extras` still show every film with the right
/// shading. Pairs appear in the order of their first face, faces in their order
/// within a pair.
pub(crate) fn write_labelled_glb(
    path: &Path,
    foam: &LabelledSoup,
    extra: &[(&str, &[f32])],
) -> Result<Vec<u8>, MeshIoError> {
    let soup = &foam.soup;
    let positions: Vec<[f32; 3]> = soup
        .positions
        .iter()
        .map(|v| v.as_vec3().to_array())
        .collect();
    if let Some(i) = positions
        .iter()
        .position(|p| p.iter().any(|x| !x.is_finite()))
    {
        return Err(MeshIoError::InvalidOutput {
            path: path.to_path_buf(),
            detail: format!("vertex {i} does not fit in f32"),
        });
    }
    if foam.labels.len() != soup.triangles.len() {
        return Err(MeshIoError::InvalidOutput {
            path: path.to_path_buf(),
            detail: format!(
                "{} label pairs for {} faces",
                foam.labels.len(),
                soup.triangles.len()
            ),
        });
    }
    let mut b = Builder {
        bin: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let mut pairs: Vec<[u32; 2]> = Vec::new();
    let mut faces_of: Vec<Vec<[u32; 3]>> = Vec::new();
    for (t, l) in soup.triangles.iter().zip(&foam.labels) {
        let k = match pairs.iter().position(|p| p == l) {
            Some(k) => k,
            None => {
                pairs.push(*l);
                faces_of.push(Vec::new());
                pairs.len() - 1
            }
        };
        faces_of[k].push(*t);
    }
    // Per primitive: the soup's vertex -> the primitive's, reset between sheets.
    let mut local = vec![u32::MAX; soup.positions.len()];
    let mut primitives = Vec::new();
    for (pair, faces) in pairs.iter().zip(&faces_of) {
        let mut used: Vec<u32> = Vec::new();
        let mut normals: Vec<DVec3> = Vec::new();
        let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(faces.len());
        for t in faces {
            let [p, q, r] = t.map(|v| soup.positions[v as usize]);
            let n = (q - p).cross(r - p);
            triangles.push(t.map(|v| {
                let v = v as usize;
                if local[v] == u32::MAX {
                    local[v] = used.len() as u32;
                    used.push(v as u32);
                    normals.push(DVec3::ZERO);
                }
                normals[local[v] as usize] += n;
                local[v]
            }));
        }
        let normals: Vec<[f32; 3]> = normals
            .iter()
            .map(|n| n.try_normalize().unwrap_or(DVec3::Z).as_vec3().to_array())
            .collect();
        let sheet_positions: Vec<[f32; 3]> = used.iter().map(|&v| positions[v as usize]).collect();
        let mut attributes = serde_json::Map::new();
        attributes.insert("POSITION".into(), json!(b.vec3(&sheet_positions, true)));
        attributes.insert("NORMAL".into(), json!(b.vec3(&normals, false)));
        for (name, values) in extra {
            let sheet: Vec<f32> = used.iter().map(|&v| values[v as usize]).collect();
            attributes.insert(custom_attribute_name(name), json!(b.scalars(&sheet)));
        }
        for &v in &used {
            local[v as usize] = u32::MAX;
        }
        let bytes: Vec<u8> = triangles
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let view = b.view(&bytes, ELEMENT_ARRAY_BUFFER);
        let indices = b.accessor(json!({
            "bufferView": view,
            "componentType": UNSIGNED_INT,
            "count": triangles.len() * 3,
            "type": "SCALAR",
            "min": [0],
            "max": [used.len().saturating_sub(1)],
        }));
        primitives.push(json!({
            "attributes": attributes,
            "indices": indices,
            "mode": TRIANGLES,
            "extras": { REGIONS_EXTRA: pair },
        }));
    }
    let document = json!({
        "asset": { "version": "2.0", "generator": "Bubble soap-film simulator" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "name": "foam", "mesh": 0 }],
        "meshes": [{
            "name": "foam",
            "primitives": primitives,
            "extras": { REGION_COUNT_EXTRA: foam.regions },
        }],
        "buffers": [{ "byteLength": b.bin.len() }],
        "bufferViews": b.views,
        "accessors": b.accessors,
    });
    glb_container(path, &document, b.bin)
}

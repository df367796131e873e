//! Reader semantics on small hand-made files (transforms, units, topology types,
//! OBJ syntax) and writer round trips.

use std::path::{Path, PathBuf};

use bubble_sim::io::{load_mesh, save_glb, save_mesh, save_obj, MeshIoError};
use bubble_sim::TriangleSoup;
use glam::DVec3;

fn write(dir: &Path, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

fn normal(soup: &TriangleSoup, t: usize) -> DVec3 {
    let [a, b, c] = soup.triangles[t].map(|i| soup.positions[i as usize]);
    (b - a).cross(c - a).normalize()
}

fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
    a.distance(b) < tol
}

// ---------------------------------------------------------------- OBJ reader

#[test]
fn obj_polygons_negative_indices_and_w() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        dir.path(),
        "quad.obj",
        "# a unit quad and a triangle\n\
         o thing\n\
         v 0 0 0\n\
         v 1 0 0 1.0\n\
         v 1 1 0\n\
         v 0 1 0\n\
         vt 0 0\n\
         vn 0 0 1\n\
         usemtl none\n\
         f 1/1/1 2/1/1 3//1 4\n\
         v 0 0 1\n\
         f -1 -4 -5\n",
    );
    let soup = load_mesh(&path).unwrap();
    assert_eq!(soup.positions.len(), 5);
    assert_eq!(soup.triangles, vec![[0, 1, 2], [0, 2, 3], [4, 1, 0]]);
}

#[test]
fn obj_line_continuation_and_crlf() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        dir.path(),
        "c.obj",
        "v 0 0 0\r\nv 1 0 0\r\nv 0 \\\r\n1 0\r\nf 1 2 3\r\n",
    );
    let soup = load_mesh(&path).unwrap();
    assert_eq!(soup.positions[2], DVec3::new(0.0, 1.0, 0.0));
    assert_eq!(soup.triangles.len(), 1);
}

#[test]
fn obj_malformed_lines_report_the_line_number() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("v 0 0 0\nv 1 0\n", 2, "3 coordinates"),
        ("v 0 0 0\n\nv 1 zero 0\n", 3, "not a number"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", 4, "at least 3"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", 4, "index 0"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "out of range"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", 4, "out of range"),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x/1\n",
            4,
            "no vertex index",
        ),
    ];
    for (text, line, needle) in cases {
        let path = write(dir.path(), "bad.obj", text);
        let err = load_mesh(&path).unwrap_err();
        assert!(
            matches!(err, MeshIoError::Obj { line: l, .. } if l == line),
            "{text:?}: {err}"
        );
        let msg = err.to_string();
        assert!(
            msg.starts_with(&format!("{}: line {line}: ", path.display())),
            "{msg}"
        );
        assert!(msg.contains(needle), "{msg}");
    }
}

#[test]
fn obj_non_finite_vertex_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::new();
    for i in 0..20 {
        if i == 17 {
            text.push_str("v 0 nan 0\n");
        } else {
            text.push_str(&format!("v {i} 0 0\n"));
        }
    }
    text.push_str("f 1 2 3\n");
    let path = write(dir.path(), "nan.obj", &text);
    let err = load_mesh(&path).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!("{}: vertex 17 has a non-finite coordinate", path.display())
    );
    let path = write(dir.path(), "inf.obj", text.replace("nan", "1e999"));
    assert!(matches!(
        load_mesh(&path).unwrap_err(),
        MeshIoError::NonFinite { vertex: 17, .. }
    ));
}

#[test]
fn obj_without_faces_has_no_triangles() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "pts.obj", "v 0 0 0\nv 1 0 0\nl 1 2\n");
    let err = load_mesh(&path).unwrap_err();
    assert_eq!(err.to_string(), format!("{}: no triangles", path.display()));
}

// ---------------------------------------------------------------- glTF reader

/// A `.gltf` with an external `.bin`: 4 positions (f32) and u16 indices, plus the
/// given nodes/scenes/meshes JSON.
fn gltf_file(dir: &Path, positions: &[[f32; 3]], indices: &[u16], rest: &str) -> PathBuf {
    let mut bin: Vec<u8> = positions
        .iter()
        .flatten()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let pos_len = bin.len();
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    let idx_len = bin.len() - pos_len;
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    std::fs::write(dir.join("data.bin"), &bin).unwrap();
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "buffers": [{{"uri": "data.bin", "byteLength": {len}}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": {pos_len}}},
    {{"buffer": 0, "byteOffset": {pos_len}, "byteLength": {idx_len}}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": {n}, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}},
    {{"bufferView": 1, "componentType": 5123, "count": {m}, "type": "SCALAR"}}
  ],
  {rest}
}}"#,
        len = bin.len(),
        n = positions.len(),
        m = indices.len(),
    );
    write(dir, "scene.gltf", json)
}

const TRI: [[f32; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 1.0, 0.0],
];

#[test]
fn gltf_node_transforms_compose_down_the_hierarchy() {
    let dir = tempfile::tempdir().unwrap();
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let path = gltf_file(
        dir.path(),
        &TRI,
        &[0, 1, 2],
        &format!(
            r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1}}]}}],
  "nodes": [
    {{"translation": [1, 2, 3], "scale": [2, 2, 2], "children": [1]}},
    {{"rotation": [0, 0, {s}, {s}], "mesh": 0}},
    {{"matrix": [-1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "mesh": 0}},
    {{"mesh": 0, "translation": [100, 0, 0]}}
  ],
  "scenes": [{{"nodes": [0, 2]}}, {{"nodes": [3]}}],
  "scene": 0"#
        ),
    );
    let soup = load_mesh(&path).unwrap();
    // Node 3 lives only in the non-default scene.
    assert_eq!(soup.triangles.len(), 2);
    assert_eq!(soup.positions.len(), 8);
    // T * S * R applied to (1,0,0): R -> (0,1,0), S -> (0,2,0), T -> (1,4,3).
    assert!(
        close(soup.positions[1], DVec3::new(1.0, 4.0, 3.0), 1e-6),
        "{}",
        soup.positions[1]
    );
    assert!(
        close(soup.positions[2], DVec3::new(-1.0, 2.0, 3.0), 1e-6),
        "{}",
        soup.positions[2]
    );
    // The mirrored instance keeps the outward (+Z) side outward.
    assert!(close(soup.positions[5], DVec3::new(-1.0, 0.0, 0.0), 1e-12));
    assert!(close(normal(&soup, 1), DVec3::Z, 1e-12));
    assert!(close(normal(&soup, 0), DVec3::Z, 1e-6));
}

#[test]
fn gltf_without_default_scene_reads_all_scenes() {
    let dir = tempfile::tempdir().unwrap();
    let path = gltf_file(
        dir.path(),
        &TRI,
        &[0, 1, 2],
        r#""meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
  "nodes": [{"mesh": 0}, {"mesh": 0, "translation": [0, 0, 5]}],
  "scenes": [{"nodes": [0]}, {"nodes": [1]}]"#,
    );
    let soup = load_mesh(&path).unwrap();
    assert_eq!(soup.triangles.len(), 2);
    assert_eq!(soup.positions[4].z, 5.0);
}

#[test]
fn gltf_strips_fans_and_non_indexed_primitives() {
    let dir = tempfile::tempdir().unwrap();
    let path = gltf_file(
        dir.path(),
        &TRI,
        &[0, 1, 2, 3],
        r#""meshes": [{"primitives": [
      {"attributes": {"POSITION": 0}, "indices": 1, "mode": 5},
      {"attributes": {"POSITION": 0}, "indices": 1, "mode": 6},
      {"attributes": {"POSITION": 0}, "mode": 4},
      {"attributes": {"POSITION": 0}, "mode": 1}
  ]}],
  "nodes": [{"mesh": 0}],
  "scenes": [{"nodes": [0]}],
  "scene": 0"#,
    );
    let soup = load_mesh(&path).unwrap();
    // Strip: 2 triangles, fan: 2, non-indexed list of 4 vertices: 1, lines: none.
    assert_eq!(soup.triangles.len(), 5);
    assert_eq!(soup.triangles[0], [0, 1, 2]);
    // Odd strip triangles swap their last two corners (glTF spec 3.7.2.1), which
    // keeps the strip consistently oriented.
    assert_eq!(soup.triangles[1], [1, 3, 2]);
    assert_eq!(soup.triangles[2], [5, 6, 4]);
    assert_eq!(soup.triangles[3], [6, 7, 4]);
    assert_eq!(soup.triangles[4], [8, 9, 10]);
}

#[test]
fn gltf_bad_indices_and_nan_positions_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let rest = r#""meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
  "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0"#;
    let path = gltf_file(dir.path(), &TRI, &[0, 1, 7], rest);
    let err = load_mesh(&path).unwrap_err();
    assert!(matches!(err, MeshIoError::Gltf { .. }), "{err}");
    assert!(err.to_string().contains("index 2 is 7"), "{err}");

    let mut nan = TRI;
    nan[1][1] = f32::NAN;
    let path = gltf_file(dir.path(), &nan, &[0, 1, 2], rest);
    let err = load_mesh(&path).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!("{}: vertex 1 has a non-finite coordinate", path.display())
    );
}

#[test]
fn gltf_cyclic_nodes_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let path = gltf_file(
        dir.path(),
        &TRI,
        &[0, 1, 2],
        r#""meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
  "nodes": [{"mesh": 0, "children": [1]}, {"children": [0]}],
  "scenes": [{"nodes": [0]}], "scene": 0"#,
    );
    let err = load_mesh(&path).unwrap_err();
    assert!(err.to_string().contains("appears twice"), "{err}");
}

// ---------------------------------------------------------------- COLLADA reader

fn dae(asset_extra: &str, scene_nodes: &str) -> String {
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset>
    <created>2026-01-01T00:00:00Z</created>
    <modified>2026-01-01T00:00:00Z</modified>
    {asset_extra}
  </asset>
  <library_geometries>
    <geometry id="tri">
      <mesh>
        <source id="tri-pos">
          <float_array id="tri-pos-array" count="12">0 0 0 1 0 0 0 1 0 1 1 0</float_array>
          <technique_common>
            <accessor source="#tri-pos-array" count="4" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="tri-vtx"><input semantic="POSITION" source="#tri-pos"/></vertices>
        <triangles count="1"><input semantic="VERTEX" source="#tri-vtx" offset="0"/><p>0 1 2</p></triangles>
        <polylist count="1"><input semantic="VERTEX" source="#tri-vtx" offset="0"/><vcount>4</vcount><p>0 1 3 2</p></polylist>
      </mesh>
    </geometry>
  </library_geometries>
  <library_nodes>
    <node id="lib-node"><scale>-1 1 1</scale><instance_geometry url="#tri"/></node>
  </library_nodes>
  <library_visual_scenes>
    <visual_scene id="scene">{scene_nodes}</visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"##
    )
}

#[test]
fn dae_units_up_axis_and_node_transforms() {
    let dir = tempfile::tempdir().unwrap();
    let text = dae(
        r#"<unit meter="0.01" name="centimeter"/><up_axis>Z_UP</up_axis>"#,
        r##"<node id="a"><translate>1 2 3</translate><rotate>0 0 1 90</rotate><instance_geometry url="#tri"/></node>
           <node id="b"><instance_node url="#lib-node"/></node>"##,
    );
    let path = write(dir.path(), "t.dae", text);
    let soup = load_mesh(&path).unwrap();
    // Triangle + quad (2 triangles) per instance, two instances.
    assert_eq!(soup.triangles.len(), 6);
    assert_eq!(soup.positions.len(), 8);
    // (1,0,0): rotate -> (0,1,0), translate -> (1,3,3), cm -> (0.01,0.03,0.03),
    // Z-up to Y-up (x, z, -y) -> (0.01, 0.03, -0.03).
    assert!(
        close(soup.positions[1], DVec3::new(0.01, 0.03, -0.03), 1e-8),
        "{}",
        soup.positions[1]
    );
    // Local +Z (the triangle's normal) is world +Y after the up-axis change.
    assert!(close(normal(&soup, 0), DVec3::Y, 1e-6));
    // The polylist quad is fan-triangulated.
    assert_eq!(soup.triangles[1], [0, 1, 3]);
    assert_eq!(soup.triangles[2], [0, 3, 2]);
    // The mirrored library node keeps outward outward.
    assert!(close(normal(&soup, 3), DVec3::Y, 1e-6));
    assert!(close(soup.positions[5], DVec3::new(-0.01, 0.0, 0.0), 1e-8));
}

#[test]
fn dae_without_scene_instances_reads_library_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "lib.dae", dae("", r#"<node id="empty"/>"#));
    let soup = load_mesh(&path).unwrap();
    assert_eq!(soup.triangles.len(), 3);
}

#[test]
fn dae_dangling_references_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        dir.path(),
        "bad.dae",
        dae(
            "",
            r##"<node id="x"><instance_geometry url="#nope"/></node>"##,
        ),
    );
    let err = load_mesh(&path).unwrap_err();
    assert!(err.to_string().contains("#nope"), "{err}");
    let text = dae(
        "",
        r##"<node id="x"><instance_geometry url="#tri"/></node>"##,
    )
    .replace("0 1 3 2", "0 1 3 9");
    let path = write(dir.path(), "bad.dae", text);
    let err = load_mesh(&path).unwrap_err();
    assert!(
        err.to_string().contains("vertex index 9 out of range"),
        "{err}"
    );
}

// ---------------------------------------------------------------- writers

/// Positions that are not exactly representable in f32, so "within f32" is tested.
fn sample_soup() -> TriangleSoup {
    let model = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/assets/models/bunny.glb"
    );
    let mut soup = load_mesh(Path::new(model)).unwrap();
    soup.transform(1.0 / 3.0, DVec3::new(0.1, -0.2, 0.3));
    soup
}

#[test]
fn glb_round_trip_is_exact_to_f32() {
    let dir = tempfile::tempdir().unwrap();
    let soup = sample_soup();
    let normals: Vec<DVec3> = soup.positions.iter().map(|p| p.normalize()).collect();
    let thickness: Vec<f32> = (0..soup.positions.len()).map(|i| 1e-7 * i as f32).collect();
    let path = dir.path().join("out.glb");
    save_glb(&path, &soup, Some(&normals), &[("thickness", &thickness)]).unwrap();
    let back = load_mesh(&path).unwrap();
    assert_eq!(back.triangles, soup.triangles);
    assert_eq!(back.positions.len(), soup.positions.len());
    for (a, b) in soup.positions.iter().zip(&back.positions) {
        assert_eq!(a.as_vec3(), b.as_vec3());
        assert!((*a - *b).abs().max_element() <= 1e-7 * a.abs().max_element().max(1.0));
    }

    // Independent check with the gltf crate's own importer (which validates).
    let (doc, buffers, _) = gltf::import(&path).unwrap();
    assert!(doc.default_scene().is_some());
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    let n: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
    assert_eq!(n[5], normals[5].as_vec3().to_array());
    let (_, acc) = prim
        .attributes()
        .find(|(s, _)| s.to_string() == "_THICKNESS")
        .expect("custom attribute present");
    let values: Vec<f32> = gltf::accessor::Iter::<f32>::new(acc, |b| Some(&buffers[b.index()]))
        .unwrap()
        .collect();
    assert_eq!(values, thickness);
    let pos = prim.get(&gltf::Semantic::Positions).unwrap();
    let max: Vec<f32> = serde_json::from_value(pos.max().unwrap()).unwrap();
    let hi = soup.bounds().unwrap().1.as_vec3();
    assert_eq!(max, hi.to_array().to_vec());
}

#[test]
fn obj_round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let soup = sample_soup();
    let path = dir.path().join("out.obj");
    save_obj(&path, &soup, None).unwrap();
    assert_eq!(load_mesh(&path).unwrap(), soup);
    let normals: Vec<DVec3> = soup.positions.iter().map(|p| p.normalize()).collect();
    save_mesh(&path, &soup, Some(&normals)).unwrap();
    assert_eq!(load_mesh(&path).unwrap(), soup);
    assert!(std::fs::read_to_string(&path).unwrap().contains("vn "));
}

#[test]
fn writers_refuse_bad_input_and_leave_no_partial_files() {
    let dir = tempfile::tempdir().unwrap();
    let soup = sample_soup();
    let path = dir.path().join("keep.glb");
    save_glb(&path, &soup, None, &[]).unwrap();
    let before = std::fs::read(&path).unwrap();

    let short = vec![DVec3::Z; 3];
    assert!(matches!(
        save_glb(&path, &soup, Some(&short), &[]),
        Err(MeshIoError::InvalidOutput { .. })
    ));
    assert!(save_glb(&path, &soup, None, &[("bad name", &[0.0])]).is_err());
    let mut broken = soup.clone();
    broken.triangles.push([0, 1, u32::MAX]);
    assert!(matches!(
        save_obj(&path, &broken, None),
        Err(MeshIoError::IndexOutOfRange { .. })
    ));
    assert!(matches!(
        save_mesh(&dir.path().join("x.dae"), &soup, None),
        Err(MeshIoError::UnknownExtension { .. })
    ));
    assert!(matches!(
        save_obj(&path, &TriangleSoup::default(), None),
        Err(MeshIoError::NoTriangles { .. })
    ));
    assert!(save_obj(&dir.path().join("no/such/dir/x.obj"), &soup, None).is_err());

    assert_eq!(
        std::fs::read(&path).unwrap(),
        before,
        "failed writes must not touch the file"
    );
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        vec!["keep.glb".to_string()],
        "temporary files left behind"
    );
}

#[test]
fn obj_frame_sequence_round_trips() {
    // A simulation writes one OBJ per frame; each must reload as written, and
    // rewriting a frame replaces it whole.
    let dir = tempfile::tempdir().unwrap();
    let base = sample_soup();
    let frames: Vec<TriangleSoup> = (0..5)
        .map(|f| {
            let mut s = base.clone();
            s.transform(1.0 + 0.1 * f as f64, DVec3::new(0.0, f as f64 * 0.01, 0.0));
            s
        })
        .collect();
    for (f, soup) in frames.iter().enumerate() {
        save_obj(&dir.path().join(format!("frame_{f:04}.obj")), soup, None).unwrap();
    }
    save_obj(&dir.path().join("frame_0002.obj"), &frames[2], None).unwrap();
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    names.sort();
    assert_eq!(names.len(), 5);
    for (f, path) in names.iter().enumerate() {
        assert_eq!(load_mesh(path).unwrap(), frames[f], "frame {f}");
    }
}

/// The `f32` values of the custom attribute `name` of each triangle primitive, with
/// the primitive's `extras`, read with the gltf crate's importer (which validates).
fn primitive_fields(path: &Path, name: &str) -> Vec<(Vec<f32>, String)> {
    let (doc, buffers, _) = gltf::import(path).unwrap();
    let mut out = Vec::new();
    for mesh in doc.meshes() {
        for prim in mesh.primitives() {
            let (_, acc) = prim
                .attributes()
                .find(|(s, _)| s.to_string() == name)
                .unwrap_or_else(|| panic!("no {name}"));
            let values = gltf::accessor::Iter::<f32>::new(acc, |b| Some(&buffers[b.index()]))
                .unwrap()
                .collect();
            let extras = prim
                .extras()
                .as_ref()
                .map_or(String::new(), |e| e.get().to_string());
            out.push((values, extras));
        }
    }
    out
}

/// Two tetrahedra on two films of index 1.33 and 1.45: the plain layout holds each
/// vertex's film index beside its thickness; the foam layout (one primitive per
/// region pair) holds the same per sheet and still reads back as the foam; a vertex
/// on a film without an index is a one-line error that leaves no file.
#[test]
fn film_glb_holds_each_vertexs_film_index_in_both_layouts() {
    use bubble_sim::foam::FaceLabels;
    use bubble_sim::io::{load_labelled_gltf, save_film_glb, FilmFields};
    let dir = tempfile::tempdir().unwrap();
    // Outward faces, so each is region k against the air (0).
    let tet = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let corners = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
    let soup = TriangleSoup::new(
        corners
            .iter()
            .chain(&corners.map(|p| p + DVec3::new(3.0, 0.0, 0.0)))
            .copied()
            .collect(),
        tet.iter()
            .copied()
            .chain(tet.map(|t| t.map(|v| v + 4)))
            .collect(),
    );
    let thickness: Vec<f32> = (1..=8).map(|k| 100.0 * k as f32).collect();
    let film = FilmFields {
        thickness_nm: &thickness,
        film_of_vertex: &[0, 0, 0, 0, 1, 1, 1, 1],
        ior: &[1.33, 1.45],
    };
    let (a, b) = (1.33_f64 as f32, 1.45_f64 as f32);

    let plain = dir.path().join("plain.glb");
    save_film_glb(&plain, &soup, None, None, &film).unwrap();
    let ior = primitive_fields(&plain, "_FILM_IOR");
    assert_eq!(ior.len(), 1);
    assert_eq!(ior[0].0, [a, a, a, a, b, b, b, b]);
    assert_eq!(primitive_fields(&plain, "_THICKNESS")[0].0, thickness);

    let labels = FaceLabels {
        labels: [vec![[1, 0]; 4], vec![[2, 0]; 4]].concat(),
        regions: 3,
    };
    let foam = dir.path().join("foam.glb");
    save_film_glb(&foam, &soup, Some(&labels), None, &film).unwrap();
    let sheets = primitive_fields(&foam, "_FILM_IOR");
    assert_eq!(sheets.len(), 2);
    assert_eq!(sheets[0].0, [a; 4]);
    assert_eq!(sheets[1].0, [b; 4]);
    assert!(
        sheets[1].1.contains("\"bubble_regions\":[2,0]"),
        "{}",
        sheets[1].1
    );
    let back = load_labelled_gltf(&foam).unwrap().expect("labelled");
    assert_eq!(back.labels, labels.labels);

    let bad = dir.path().join("bad.glb");
    let stray = FilmFields {
        film_of_vertex: &[0, 0, 0, 0, 2, 2, 2, 2],
        ..film
    };
    let e = save_film_glb(&bad, &soup, None, None, &stray).unwrap_err();
    assert!(matches!(e, MeshIoError::InvalidOutput { .. }));
    assert!(!e.to_string().contains('\n'), "{e}");
    assert!(!bad.exists());
}

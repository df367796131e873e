//! Bad input of every kind yields a one-line error naming the file, never a panic.

use std::panic::catch_unwind;
use std::path::{Path, PathBuf};

use bubble_sim::io::{load_mesh, MeshIoError};

fn model(name: &str) -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/assets/models"
    ))
    .join(name)
}

/// Loads `path` under `catch_unwind`, failing the test on a panic or on success.
fn must_fail(path: &Path) -> MeshIoError {
    let result = catch_unwind(|| load_mesh(path));
    let err = match result {
        Ok(Ok(soup)) => panic!(
            "{} loaded ({} triangles) but should fail",
            path.display(),
            soup.triangles.len()
        ),
        Ok(Err(e)) => e,
        Err(_) => panic!("{} made the reader panic", path.display()),
    };
    let msg = err.to_string();
    assert!(!msg.contains('\n'), "multi-line message: {msg}");
    assert!(
        msg.starts_with(&path.display().to_string()),
        "message does not name the file: {msg}"
    );
    err
}

#[test]
fn missing_file_says_no_such_file() {
    let path = Path::new("/nonexistent/dir/bunny.glb");
    let err = must_fail(path);
    assert!(matches!(err, MeshIoError::NotFound { .. }), "{err:?}");
    assert_eq!(err.to_string(), "/nonexistent/dir/bunny.glb: no such file");
    assert_eq!(err.path(), path);
}

#[test]
fn empty_files_are_rejected_for_every_format() {
    let dir = tempfile::tempdir().unwrap();
    for ext in ["obj", "glb", "gltf", "dae", "OBJ"] {
        let path = dir.path().join(format!("empty.{ext}"));
        std::fs::write(&path, b"").unwrap();
        let err = must_fail(&path);
        assert!(matches!(err, MeshIoError::Empty { .. }), "{ext}: {err:?}");
    }
}

#[test]
fn unknown_extension_is_rejected_before_reading() {
    let err = must_fail(Path::new("/nonexistent/mesh.stl"));
    assert!(
        matches!(err, MeshIoError::UnknownExtension { ref ext, .. } if ext == "stl"),
        "{err:?}"
    );
    let err = must_fail(Path::new("/nonexistent/mesh"));
    assert!(
        matches!(err, MeshIoError::UnknownExtension { .. }),
        "{err:?}"
    );
}

#[test]
fn uppercase_extensions_dispatch() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("BUNNY.GLB");
    std::fs::copy(model("bunny.glb"), &path).unwrap();
    assert_eq!(load_mesh(&path).unwrap().triangles.len(), 5648);
    let path = dir.path().join("Bunny.Dae");
    std::fs::copy(model("bunny.dae"), &path).unwrap();
    assert_eq!(load_mesh(&path).unwrap().triangles.len(), 5648);
}

#[test]
fn truncated_glb_never_loads_and_never_panics() {
    let bytes = std::fs::read(model("bunny.glb")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.glb");
    let mut lengths: Vec<usize> = (1..64).collect();
    lengths.extend((64..bytes.len()).step_by(997));
    lengths.push(bytes.len() - 1);
    for len in lengths {
        std::fs::write(&path, &bytes[..len]).unwrap();
        let err = must_fail(&path);
        assert!(
            matches!(err, MeshIoError::CorruptGlb { .. }),
            "length {len}: expected a corrupt-GLB error, got {err}"
        );
    }
}

#[test]
fn truncated_dae_and_gltf_json_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let dae = std::fs::read(model("cube.dae")).unwrap();
    let path = dir.path().join("cut.dae");
    for len in (1..dae.len()).step_by(1013) {
        std::fs::write(&path, &dae[..len]).unwrap();
        must_fail(&path);
    }
    // The JSON chunk of a GLB, cut short, as a .gltf file.
    let glb = std::fs::read(model("cube.glb")).unwrap();
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let json = &glb[20..20 + json_len];
    let path = dir.path().join("cut.gltf");
    for len in (1..json.len()).step_by(37) {
        std::fs::write(&path, &json[..len]).unwrap();
        must_fail(&path);
    }
}

/// A tiny deterministic generator, so failures are reproducible without a crate.
fn garbage(seed: u64, len: usize) -> Vec<u8> {
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..len)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect()
}

#[test]
fn garbage_bytes_never_load_and_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    for ext in ["glb", "gltf", "dae", "obj"] {
        let path = dir.path().join(format!("junk.{ext}"));
        for seed in 0..40u64 {
            let mut bytes = garbage(seed, 1 + (seed as usize * 131) % 4000);
            if ext == "glb" && seed % 2 == 0 {
                // Valid magic and version so the chunk parser itself is exercised.
                bytes.splice(0..0, b"glTF\x02\0\0\0".iter().copied());
            }
            std::fs::write(&path, &bytes).unwrap();
            must_fail(&path);
        }
    }
}

#[test]
fn flipped_bytes_in_glb_structure_never_panic() {
    let bytes = std::fs::read(model("bunny.glb")).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flipped.glb");
    // Every byte of the header and JSON, where structure lives, plus the BIN chunk
    // header; a flipped bit in the float data would legitimately still load.
    for at in (0..20 + json_len + 8).chain([bytes.len() - 1]) {
        for mask in [0x01u8, 0xFF] {
            let mut b = bytes.clone();
            b[at] ^= mask;
            std::fs::write(&path, &b).unwrap();
            let r = catch_unwind(|| load_mesh(&path));
            assert!(r.is_ok(), "panic with byte {at} xor {mask:#x}");
        }
    }
}

#[test]
fn flipped_bytes_in_dae_structure_never_panic() {
    let bytes = std::fs::read(model("icosphere.dae")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flipped.dae");
    let tail = bytes.len() - 1800;
    for at in (0..2600).step_by(7).chain((tail..bytes.len()).step_by(3)) {
        let mut b = bytes.clone();
        b[at] ^= 0x21;
        std::fs::write(&path, &b).unwrap();
        let r = catch_unwind(|| load_mesh(&path));
        assert!(r.is_ok(), "panic with byte {at} flipped");
    }
}

#[test]
fn deeply_nested_files_are_refused_not_stack_overflows() {
    let dir = tempfile::tempdir().unwrap();
    let depth = 200_000;
    let text = std::fs::read_to_string(model("cube.dae")).unwrap().replace(
        "<node id=\"node0\" name=\"node0\">",
        &format!(
            "{}<node id=\"node0\" name=\"node0\">",
            "<node>".repeat(depth)
        ),
    );
    let text = text.replacen("</node>", &"</node>".repeat(depth + 1), 1);
    let path = dir.path().join("deep.dae");
    std::fs::write(&path, text).unwrap();
    let err = must_fail(&path);
    assert!(err.to_string().contains("nest"), "{err}");

    // A glTF node chain: each node the only child of the previous one.
    let n = 5000;
    let nodes: Vec<String> = (0..n)
        .map(|i| {
            if i + 1 < n {
                format!("{{\"children\":[{}]}}", i + 1)
            } else {
                "{}".into()
            }
        })
        .collect();
    let json = format!(
        "{{\"asset\":{{\"version\":\"2.0\"}},\"nodes\":[{}],\"scenes\":[{{\"nodes\":[0]}}],\"scene\":0}}",
        nodes.join(",")
    );
    let path = dir.path().join("deep.gltf");
    std::fs::write(&path, json).unwrap();
    let err = must_fail(&path);
    assert!(err.to_string().contains("deeper"), "{err}");
}

#[test]
fn forged_collada_counts_are_refused_without_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("forged.dae");
    let text = std::fs::read_to_string(model("cube.dae"))
        .unwrap()
        .replace("count=\"1158\"", "count=\"999999999999999\"");
    std::fs::write(&path, text).unwrap();
    let err = must_fail(&path);
    assert!(err.to_string().contains("999999999999999"), "{err}");
}

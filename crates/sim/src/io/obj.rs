//! Wavefront OBJ, the lowest common denominator of mesh exchange.
//!
//! Reader limits: only `v` and `f` matter. `v x y z [w]` (and the common
//! `v x y z r g b` colour extension) keeps x, y, z and ignores the rest, so rational
//! weights are not applied. Faces of any size are fan-triangulated from their first
//! corner, which is exact for convex planar polygons only. Texture coordinates,
//! normals, groups, materials, lines, points and free-form geometry are skipped.
//! Indices may be negative (relative) but must refer to vertices defined earlier.
//! `\` line continuations are honoured.

use std::fmt::Write as _;
use std::path::Path;

use glam::DVec3;

use super::MeshIoError;
use crate::TriangleSoup;

pub(crate) fn read(path: &Path, bytes: &[u8]) -> Result<TriangleSoup, MeshIoError> {
    let text = String::from_utf8_lossy(bytes);
    let mut soup = TriangleSoup::default();
    let mut corners: Vec<u32> = Vec::new();
    let mut pending = String::new();
    let mut pending_start = 0;
    for (number, raw) in text.lines().enumerate() {
        let line_no = number + 1;
        if pending.is_empty() {
            pending_start = line_no;
        }
        if let Some(head) = raw.strip_suffix('\\') {
            pending.push_str(head);
            pending.push(' ');
            continue;
        }
        pending.push_str(raw);
        let line = std::mem::take(&mut pending);
        parse_line(path, pending_start, &line, &mut soup, &mut corners)?;
    }
    if !pending.is_empty() {
        let line = std::mem::take(&mut pending);
        parse_line(path, pending_start, &line, &mut soup, &mut corners)?;
    }
    Ok(soup)
}

fn parse_line(
    path: &Path,
    line_no: usize,
    line: &str,
    soup: &mut TriangleSoup,
    corners: &mut Vec<u32>,
) -> Result<(), MeshIoError> {
    let bad = |detail: String| MeshIoError::Obj {
        path: path.to_path_buf(),
        line: line_no,
        detail,
    };
    let content = line.split('#').next().unwrap_or("");
    let mut tokens = content.split_whitespace();
    let Some(keyword) = tokens.next() else {
        return Ok(());
    };
    match keyword {
        "v" => {
            let values: Vec<&str> = tokens.collect();
            soup.positions.push(parse_vertex(&values).map_err(bad)?);
        }
        "f" | "fo" => {
            corners.clear();
            let count = soup.positions.len();
            for token in tokens {
                corners.push(parse_corner(token, count).map_err(bad)?);
            }
            if corners.len() < 3 {
                return Err(bad(format!(
                    "face needs at least 3 vertices, found {}",
                    corners.len()
                )));
            }
            for i in 1..corners.len() - 1 {
                soup.triangles
                    .push([corners[0], corners[i], corners[i + 1]]);
            }
        }
        _ => {}
    }
    Ok(())
}

/// The coordinates of a `v` line (after the keyword): x y z, then optionally w or
/// r g b, which must be numbers too but are not kept.
pub(super) fn parse_vertex(values: &[&str]) -> Result<DVec3, String> {
    if !(3..=7).contains(&values.len()) {
        return Err(format!(
            "vertex needs 3 coordinates (optionally w or r g b), found {}",
            values.len()
        ));
    }
    let mut xyz = [0.0; 3];
    for (slot, token) in xyz.iter_mut().zip(values) {
        *slot = token
            .parse::<f64>()
            .map_err(|_| format!("vertex coordinate {token:?} is not a number"))?;
    }
    for token in &values[3..] {
        token
            .parse::<f64>()
            .map_err(|_| format!("vertex value {token:?} is not a number"))?;
    }
    Ok(DVec3::from_array(xyz))
}

/// The 0-based vertex of a face corner (`i`, `i/t`, `i//n`, `i/t/n`): OBJ counts from 1,
/// and negative indices count back from the last vertex read so far (`count`).
pub(super) fn parse_corner(token: &str, count: usize) -> Result<u32, String> {
    let first = token.split('/').next().unwrap_or("");
    let index: i64 = first
        .parse()
        .map_err(|_| format!("face corner {token:?} has no vertex index"))?;
    let resolved = if index > 0 {
        index - 1
    } else if index < 0 {
        count as i64 + index
    } else {
        return Err("face vertex index 0 (OBJ indices start at 1)".into());
    };
    if resolved < 0 || resolved >= count as i64 || resolved > u32::MAX as i64 {
        return Err(format!(
            "face vertex index {index} out of range ({count} vertices so far)"
        ));
    }
    Ok(resolved as u32)
}

pub(crate) fn write(soup: &TriangleSoup, normals: Option<&[DVec3]>) -> String {
    let mut out = String::with_capacity(soup.positions.len() * 40 + soup.triangles.len() * 24);
    out.push_str("# Bubble soap-film mesh\n");
    // `{}` on f64 prints the shortest string that parses back to the same value.
    for p in &soup.positions {
        let _ = writeln!(out, "v {} {} {}", p.x, p.y, p.z);
    }
    if let Some(normals) = normals {
        for n in normals {
            let _ = writeln!(out, "vn {} {} {}", n.x, n.y, n.z);
        }
    }
    for t in &soup.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        if normals.is_some() {
            let _ = writeln!(out, "f {a}//{a} {b}//{b} {c}//{c}");
        } else {
            let _ = writeln!(out, "f {a} {b} {c}");
        }
    }
    out
}

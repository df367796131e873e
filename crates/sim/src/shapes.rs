//! Built-in shapes for scenes and tests, addressed by name (`icosphere:N`, `cube:N`).

use crate::soup::TriangleSoup;
use glam::DVec3;
use std::collections::HashMap;

/// Unit-radius icosphere centred at the origin after `subdivisions` loop-style
/// midpoint subdivisions (20·4^N triangles, 10·4^N + 2 vertices).
pub fn icosphere(subdivisions: u32) -> TriangleSoup {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut positions: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut midpoints: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 2);
        let mut next = Vec::with_capacity(triangles.len() * 4);
        let mut mid = |a: u32, b: u32, positions: &mut Vec<DVec3>| -> u32 {
            let key = (a.min(b), a.max(b));
            *midpoints.entry(key).or_insert_with(|| {
                let p = ((positions[a as usize] + positions[b as usize]) * 0.5).normalize();
                positions.push(p);
                (positions.len() - 1) as u32
            })
        };
        for &[a, b, c] in &triangles {
            let ab = mid(a, b, &mut positions);
            let bc = mid(b, c, &mut positions);
            let ca = mid(c, a, &mut positions);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    TriangleSoup::new(positions, triangles)
}

/// Cube `[-1, 1]^3` whose faces are each split into an `n × n` grid of quads
/// (two triangles each), sharing vertices along cube edges. `n >= 1`.
pub fn cube(n: u32) -> TriangleSoup {
    let n = n.max(1);
    let mut index: HashMap<[i64; 3], u32> = HashMap::new();
    let mut soup = TriangleSoup::default();
    // Each face: origin corner, two in-plane axes chosen so that u × v points outward.
    let faces: [(DVec3, DVec3, DVec3); 6] = [
        (DVec3::new(1.0, -1.0, -1.0), DVec3::Y, DVec3::Z),
        (DVec3::new(-1.0, -1.0, -1.0), DVec3::Z, DVec3::Y),
        (DVec3::new(-1.0, 1.0, -1.0), DVec3::Z, DVec3::X),
        (DVec3::new(-1.0, -1.0, -1.0), DVec3::X, DVec3::Z),
        (DVec3::new(-1.0, -1.0, 1.0), DVec3::X, DVec3::Y),
        (DVec3::new(-1.0, -1.0, -1.0), DVec3::Y, DVec3::X),
    ];
    let step = 2.0 / n as f64;
    for (origin, u, v) in faces {
        let mut id = |i: u32, j: u32, soup: &mut TriangleSoup| -> u32 {
            let p = origin + u * (i as f64 * step) + v * (j as f64 * step);
            // Integer key on the 2n lattice so shared edge vertices weld exactly.
            let key = [
                ((p.x + 1.0) / step).round() as i64,
                ((p.y + 1.0) / step).round() as i64,
                ((p.z + 1.0) / step).round() as i64,
            ];
            *index.entry(key).or_insert_with(|| {
                soup.positions.push(p);
                (soup.positions.len() - 1) as u32
            })
        };
        for i in 0..n {
            for j in 0..n {
                let a = id(i, j, &mut soup);
                let b = id(i + 1, j, &mut soup);
                let c = id(i + 1, j + 1, &mut soup);
                let d = id(i, j + 1, &mut soup);
                soup.triangles.push([a, b, c]);
                soup.triangles.push([a, c, d]);
            }
        }
    }
    soup
}

/// Parses a built-in shape name: `icosphere:N` or `cube:N` (`N` optional,
/// defaults 3 and 8). Returns `None` if `name` is not a built-in shape.
pub fn parse_builtin(name: &str) -> Option<Result<TriangleSoup, String>> {
    let (kind, arg) = match name.split_once(':') {
        Some((k, a)) => (k, Some(a)),
        None => (name, None),
    };
    let (default, max, make): (u32, u32, fn(u32) -> TriangleSoup) = match kind {
        "icosphere" => (3, 9, icosphere),
        "cube" => (8, 1000, cube),
        _ => return None,
    };
    let n = match arg {
        None => default,
        Some(a) => match a.parse::<u32>() {
            Ok(n) if n <= max && (kind != "cube" || n >= 1) => n,
            _ => {
                return Some(Err(format!(
                    "{name}: bad shape size '{a}' (expected an integer {}..={max})",
                    if kind == "cube" { 1 } else { 0 }
                )))
            }
        },
    };
    Some(Ok(make(n)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signed_volume(s: &TriangleSoup) -> f64 {
        s.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| s.positions[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn icosphere_counts_and_orientation() {
        for n in 0..4 {
            let s = icosphere(n);
            assert_eq!(s.triangles.len(), 20 * 4usize.pow(n));
            assert_eq!(s.positions.len(), 10 * 4usize.pow(n) + 2);
            assert!(signed_volume(&s) > 0.0);
        }
        let v = signed_volume(&icosphere(5));
        assert!((v - 4.0 / 3.0 * std::f64::consts::PI).abs() < 0.01);
    }

    #[test]
    fn cube_is_closed_and_outward() {
        for n in 1..5 {
            let s = cube(n);
            let n = n as usize;
            assert_eq!(s.triangles.len(), 12 * n * n);
            assert_eq!(s.positions.len(), 6 * n * n + 2);
            assert!((signed_volume(&s) - 8.0).abs() < 1e-9);
        }
    }

    #[test]
    fn builtin_names() {
        assert!(parse_builtin("bunny.glb").is_none());
        assert!(parse_builtin("icosphere:2").unwrap().is_ok());
        assert!(parse_builtin("cube:0").unwrap().is_err());
        assert!(parse_builtin("icosphere:x").unwrap().is_err());
    }
}

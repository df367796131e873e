//! Built-in shapes for scenes and tests, addressed by name.
//!
//! Closed bubbles:
//! - `icosphere:N` — unit sphere, `N` subdivisions (0..=9, default 3);
//! - `cube:N` — the cube `[-1, 1]³`, `N × N` quads per face (1..=1000, default 8).
//!
//! Open films spanning wires (see [`builtin_wires`] for the wires):
//! - `rings:R,S[,N]` — two coaxial rings of radius `R` on the Y axis (the scenes'
//!   up axis) at `y = ±S/2`, spanned by an open cylinder that relaxes to a
//!   catenoid when `S/(2R)` is below ≈ 0.6627 (beyond, the film pinches off).
//!   `N` vertices around each ring (3..=4096, default 64). Bare `rings` is
//!   `rings:1,1`.
//! - `wand:R[,N]` — a flat disc film of radius `R` in the XY plane (facing a camera
//!   on the Z axis, as a bubble wand held up to the viewer), `N` vertices on its
//!   ring (6..=4096, default 64). Bare `wand` is `wand:1`.
//!
//! Both are near-equilateral: edges about `2πR/N` long.

use crate::soup::TriangleSoup;
use crate::wire::Wire;
use glam::DVec3;
use std::collections::HashMap;
use std::f64::consts::TAU;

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

/// Reverses `t` unless its normal has a positive component along `dir`.
fn orient(positions: &[DVec3], t: [u32; 3], dir: DVec3) -> [u32; 3] {
    let [a, b, c] = t.map(|i| positions[i as usize]);
    if (b - a).cross(c - a).dot(dir) >= 0.0 {
        t
    } else {
        [t[0], t[2], t[1]]
    }
}

/// The open cylinder of radius `radius` around the Y axis between `y = ±height/2`,
/// `n` vertices per row, rows staggered by half a step so the triangles are
/// near-equilateral; normals point away from the axis. The end rows lie exactly
/// on the circles [`rings_wires`] returns.
pub fn rings(radius: f64, height: f64, n: u32) -> TriangleSoup {
    let n = n.max(3);
    let chord = 2.0 * radius * (std::f64::consts::PI / n as f64).sin();
    // Row spacing of an equilateral strip is √3/2 of the edge.
    let rows = ((height / (chord * 0.75f64.sqrt())).round() as u32).max(1);
    let mut soup = TriangleSoup::default();
    for k in 0..=rows {
        let y = -0.5 * height + height * k as f64 / rows as f64;
        let shift = 0.5 * (k % 2) as f64;
        for j in 0..n {
            let t = TAU * (j as f64 + shift) / n as f64;
            soup.positions
                .push(DVec3::new(radius * t.cos(), y, radius * t.sin()));
        }
    }
    let id = |k: u32, j: u32| k * n + j % n;
    for k in 0..rows {
        for j in 0..n {
            // Lower row k, upper row k + 1; the staggered one sits half a step ahead.
            let tris = if k % 2 == 0 {
                [
                    [id(k, j), id(k, j + 1), id(k + 1, j)],
                    [id(k + 1, j), id(k, j + 1), id(k + 1, j + 1)],
                ]
            } else {
                [
                    [id(k, j), id(k, j + 1), id(k + 1, j + 1)],
                    [id(k, j), id(k + 1, j + 1), id(k + 1, j)],
                ]
            };
            for t in tris {
                let c = t.iter().map(|&i| soup.positions[i as usize]).sum::<DVec3>();
                soup.triangles
                    .push(orient(&soup.positions, t, DVec3::new(c.x, 0.0, c.z)));
            }
        }
    }
    soup
}

/// The two circles [`rings`] spans.
pub fn rings_wires(radius: f64, height: f64) -> Vec<Wire> {
    [-0.5, 0.5]
        .map(|s| Wire::circle(DVec3::new(0.0, s * height, 0.0), DVec3::Y, radius))
        .to_vec()
}

/// A flat disc of radius `radius` in the XY plane with `n` vertices on its rim:
/// concentric rings about one edge apart, ring `k` with `≈ n k / m` vertices,
/// neighbouring rings zipped together by always taking the shorter diagonal (the
/// usual way to stitch two polygons into near-equilateral triangles). Normals
/// point along +Z.
pub fn wand(radius: f64, n: u32) -> TriangleSoup {
    let n = n.max(6);
    // Radial spacing R/m matches the rim spacing 2πR/n.
    let m = ((n as f64 / TAU).round() as u32).max(1);
    let mut soup = TriangleSoup::default();
    soup.positions.push(DVec3::ZERO);
    let mut rings: Vec<(u32, u32)> = vec![(0, 1)]; // (first vertex, count)
    for k in 1..=m {
        let count = if k == m {
            n
        } else {
            ((n as f64 * k as f64 / m as f64).round() as u32).max(3)
        };
        let r = radius * k as f64 / m as f64;
        rings.push((soup.positions.len() as u32, count));
        for j in 0..count {
            let t = TAU * j as f64 / count as f64;
            soup.positions
                .push(DVec3::new(r * t.cos(), r * t.sin(), 0.0));
        }
    }
    for k in 0..m as usize {
        let ((a0, na), (b0, nb)) = (rings[k], rings[k + 1]);
        let a = |i: u32| a0 + i % na;
        let b = |j: u32| b0 + j % nb;
        let p = |v: u32| soup.positions[v as usize];
        let (mut i, mut j) = (0, 0);
        let mut tris = Vec::with_capacity((na + nb) as usize);
        while i < na || j < nb {
            // Advancing on ring a adds the edge a(i+1)–b(j), on ring b a(i)–b(j+1).
            let via_a = if na == 1 || i == na {
                f64::INFINITY
            } else {
                p(a(i + 1)).distance_squared(p(b(j)))
            };
            let via_b = if j == nb {
                f64::INFINITY
            } else {
                p(a(i)).distance_squared(p(b(j + 1)))
            };
            let t = if via_a < via_b {
                i += 1;
                [a(i - 1), b(j), a(i)]
            } else {
                j += 1;
                [a(i), b(j - 1), b(j)]
            };
            tris.push(orient(&soup.positions, t, DVec3::Z));
            if na == 1 && j == nb {
                break;
            }
        }
        soup.triangles.extend(tris);
    }
    soup
}

/// The circle [`wand`] spans.
pub fn wand_wires(radius: f64) -> Vec<Wire> {
    vec![Wire::circle(DVec3::ZERO, DVec3::Z, radius)]
}

/// A parsed open-film shape name.
enum Film {
    Rings { radius: f64, height: f64, n: u32 },
    Wand { radius: f64, n: u32 },
}

/// `None` when `name` is not `rings…`/`wand…`; `Err` for bad arguments.
fn parse_film(name: &str) -> Option<Result<Film, String>> {
    let (kind, arg) = match name.split_once(':') {
        Some((k, a)) => (k, Some(a)),
        None => (name, None),
    };
    let (lengths, min_n) = match kind {
        "rings" => (2, 3),
        "wand" => (1, 6),
        _ => return None,
    };
    let usage = if kind == "rings" {
        "rings:R,S[,N]"
    } else {
        "wand:R[,N]"
    };
    let parts: Vec<&str> = match arg {
        None => Vec::new(),
        Some(a) => a.split(',').map(str::trim).collect(),
    };
    let bad = |what: String| Some(Err(format!("{name}: {what} (expected {usage})")));
    if !(parts.is_empty() || parts.len() == lengths || parts.len() == lengths + 1) {
        return bad(format!("{} arguments", parts.len()));
    }
    let mut values = [1.0; 2];
    for (i, p) in parts.iter().take(lengths).enumerate() {
        match p.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => values[i] = v,
            _ => return bad(format!("bad length '{p}' (must be a positive number)")),
        }
    }
    let n = match parts.get(lengths) {
        None => 64,
        Some(p) => match p.parse::<u32>() {
            Ok(n) if (min_n..=4096).contains(&n) => n,
            _ => return bad(format!("bad resolution '{p}' (an integer {min_n}..=4096)")),
        },
    };
    Some(Ok(match kind {
        "rings" => Film::Rings {
            radius: values[0],
            height: values[1],
            n,
        },
        _ => Film::Wand {
            radius: values[0],
            n,
        },
    }))
}

/// The wires of a built-in open-film shape (`rings:…` two circles, `wand:…` one),
/// analytic so remeshing keeps the boundary exactly on them; empty for closed
/// shapes, other names and malformed arguments (which [`parse_builtin`] reports).
pub fn builtin_wires(name: &str) -> Vec<Wire> {
    match parse_film(name) {
        Some(Ok(Film::Rings { radius, height, .. })) => rings_wires(radius, height),
        Some(Ok(Film::Wand { radius, .. })) => wand_wires(radius),
        _ => Vec::new(),
    }
}

/// Parses a built-in shape name (see the module docs for the list and defaults).
/// Returns `None` if `name` is not a built-in shape.
pub fn parse_builtin(name: &str) -> Option<Result<TriangleSoup, String>> {
    if let Some(film) = parse_film(name) {
        return Some(film.map(|f| match f {
            Film::Rings { radius, height, n } => rings(radius, height, n),
            Film::Wand { radius, n } => wand(radius, n),
        }));
    }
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

    /// Edges used by one triangle, each as (low, high).
    fn boundary_edges(s: &TriangleSoup) -> Vec<(u32, u32)> {
        let mut count: HashMap<(u32, u32), u32> = HashMap::new();
        for t in &s.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        assert!(count.values().all(|&c| c <= 2), "non-manifold edge");
        let mut b: Vec<_> = count
            .into_iter()
            .filter(|e| e.1 == 1)
            .map(|e| e.0)
            .collect();
        b.sort_unstable();
        b
    }

    fn edge_lengths(s: &TriangleSoup) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi: f64 = 0.0;
        for t in &s.triangles {
            for k in 0..3 {
                let l = s.positions[t[k] as usize].distance(s.positions[t[(k + 1) % 3] as usize]);
                lo = lo.min(l);
                hi = hi.max(l);
            }
        }
        (lo, hi)
    }

    #[test]
    fn rings_is_an_open_cylinder_on_its_wires() {
        let (r, h, n) = (1.5, 1.2, 40);
        let s = rings(r, h, n);
        let wires = rings_wires(r, h);
        let boundary = boundary_edges(&s);
        assert_eq!(boundary.len(), 2 * n as usize);
        for &(a, b) in &boundary {
            for v in [a, b] {
                let p = s.positions[v as usize];
                let d = wires
                    .iter()
                    .map(|w| w.distance(p))
                    .fold(f64::INFINITY, f64::min);
                assert!(d < 1e-12 * r, "boundary vertex {v} is {d} off the rings");
            }
        }
        // Euler characteristic of an annulus is 0.
        let edges = (3 * s.triangles.len() + boundary.len()) / 2;
        assert_eq!(s.positions.len() + s.triangles.len(), edges);
        // Outward normals, near-equilateral triangles.
        for t in &s.triangles {
            let [a, b, c] = t.map(|i| s.positions[i as usize]);
            let m = (a + b + c) / 3.0;
            assert!((b - a).cross(c - a).dot(DVec3::new(m.x, 0.0, m.z)) > 0.0);
        }
        let (lo, hi) = edge_lengths(&s);
        assert!(hi / lo < 1.3, "edge lengths {lo}..{hi}");
    }

    #[test]
    fn wand_is_a_flat_disc_on_its_wire() {
        for n in [6, 7, 40, 64, 100] {
            let s = wand(2.0, n);
            let wire = &wand_wires(2.0)[0];
            let boundary = boundary_edges(&s);
            assert_eq!(boundary.len(), n as usize);
            for &(a, b) in &boundary {
                assert!(wire.distance(s.positions[a as usize]) < 1e-12);
                assert!(wire.distance(s.positions[b as usize]) < 1e-12);
            }
            // A disc: χ = 1.
            let edges = (3 * s.triangles.len() + boundary.len()) / 2;
            assert_eq!(s.positions.len() + s.triangles.len(), edges + 1, "n {n}");
            let area: f64 = s
                .triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| s.positions[i as usize]);
                    let nrm = (b - a).cross(c - a);
                    assert!(nrm.z > 0.0 && nrm.x == 0.0 && nrm.y == 0.0);
                    0.5 * nrm.z
                })
                .sum();
            // The inscribed n-gon.
            let polygon = 0.5 * n as f64 * 4.0 * (TAU / n as f64).sin();
            assert!(
                (area - polygon).abs() < 1e-9,
                "n {n}: area {area} vs {polygon}"
            );
            if n >= 40 {
                let (lo, hi) = edge_lengths(&s);
                assert!(hi / lo < 1.8, "n {n}: edge lengths {lo}..{hi}");
            }
        }
    }

    #[test]
    fn film_names() {
        let s = parse_builtin("rings:1,0.8,32").unwrap().unwrap();
        assert_eq!(boundary_edges(&s).len(), 64);
        assert_eq!(builtin_wires("rings:1,0.8,32"), rings_wires(1.0, 0.8));
        assert_eq!(builtin_wires("rings"), rings_wires(1.0, 1.0));
        assert_eq!(builtin_wires("wand:0.5"), wand_wires(0.5));
        assert!(parse_builtin("wand").unwrap().is_ok());
        assert!(builtin_wires("icosphere:2").is_empty());
        for bad in [
            "rings:1",
            "rings:1,0,8",
            "rings:1,1,2",
            "rings:-1,1",
            "rings:1,1,8,9",
            "wand:x",
            "wand:1,5",
            "wand:inf",
        ] {
            let e = parse_builtin(bad).unwrap().unwrap_err();
            assert!(e.starts_with(bad), "{e}");
            assert!(builtin_wires(bad).is_empty());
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

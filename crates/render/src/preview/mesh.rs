//! CPU-side mesh data for the raster preview: shading normals and the wireframe's edges.

use glam::Vec3;

/// Area-weighted vertex normals (the unnormalised face normal is twice the area times the
/// unit normal, so summing it weights by area). Isolated or degenerate vertices get +Y,
/// so the shader never normalises a zero vector.
pub fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let f = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += f;
        }
    }
    n.into_iter()
        .map(|v| {
            let v = v.normalize_or_zero();
            if v == Vec3::ZERO {
                Vec3::Y
            } else {
                v
            }
        })
        .collect()
}

/// Each undirected edge once, as a line list: a closed manifold's 3F/2 edges, not 3F.
pub fn unique_edges(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut e: Vec<[u32; 2]> = triangles
        .iter()
        .flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]])
        .map(|[a, b]| if a < b { [a, b] } else { [b, a] })
        .collect();
    e.sort_unstable();
    e.dedup();
    e
}

/// Interleaved position + normal, the preview's vertex layout (24 bytes a vertex).
pub(crate) fn interleave(positions: &[Vec3], normals: &[Vec3]) -> Vec<[f32; 6]> {
    positions
        .iter()
        .zip(normals)
        .map(|(p, n)| [p.x, p.y, p.z, n.x, n.y, n.z])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn octahedron() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
        // Counter-clockwise seen from outside.
        let t = vec![
            [0, 2, 4],
            [4, 2, 1],
            [1, 2, 5],
            [5, 2, 0],
            [4, 3, 0],
            [1, 3, 4],
            [5, 3, 1],
            [0, 3, 5],
        ];
        (p, t)
    }

    #[test]
    fn octahedron_normals_point_outward_along_the_vertices() {
        let (p, t) = octahedron();
        let n = vertex_normals(&p, &t);
        for (pi, ni) in p.iter().zip(&n) {
            assert!((*ni - *pi).length() < 1e-6, "{pi} has normal {ni}");
        }
    }

    #[test]
    fn closed_mesh_has_three_halves_f_edges() {
        let (_, t) = octahedron();
        assert_eq!(unique_edges(&t).len(), 12);
        assert_eq!(unique_edges(&t).len(), 3 * t.len() / 2);
    }

    #[test]
    fn unused_vertex_gets_a_unit_normal() {
        let (mut p, t) = octahedron();
        p.push(Vec3::new(5.0, 5.0, 5.0));
        let n = vertex_normals(&p, &t);
        assert!((n[6].length() - 1.0).abs() < 1e-6);
    }
}

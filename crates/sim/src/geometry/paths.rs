//! Shortest edge paths over a triangle mesh: Dijkstra's algorithm with edge lengths as
//! weights, an upper bound on the geodesic distance that converges to it as the mesh
//! is refined. The rupture hole of a popped bubble ([`crate::run`]) grows along it.

use glam::DVec3;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Edge-path distance of every vertex from `seed` (`INFINITY` for vertices it cannot
/// reach, and for all of them when `seed` is out of range).
pub fn edge_path_distances(positions: &[DVec3], triangles: &[[u32; 3]], seed: usize) -> Vec<f64> {
    let n = positions.len();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            adj[a as usize].push(b);
            adj[b as usize].push(a);
        }
    }
    // Non-negative f64 distances order like their bit patterns.
    let mut dist = vec![f64::INFINITY; n];
    let mut heap = BinaryHeap::new();
    if seed < n {
        dist[seed] = 0.0;
        heap.push(Reverse((0u64, seed as u32)));
    }
    while let Some(Reverse((d, v))) = heap.pop() {
        let d = f64::from_bits(d);
        if d > dist[v as usize] {
            continue;
        }
        for &w in &adj[v as usize] {
            let nd = d + positions[v as usize].distance(positions[w as usize]);
            if nd < dist[w as usize] {
                dist[w as usize] = nd;
                heap.push(Reverse((nd.to_bits(), w)));
            }
        }
    }
    dist
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_follow_the_edges() {
        // Two triangles sharing edge 1–2: vertex 3 is reached through 1 or 2.
        let p = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)];
        let d = edge_path_distances(&p, &[[0, 1, 2], [1, 3, 2]], 0);
        assert_eq!(d[..3], [0.0, 1.0, 1.0]);
        assert_eq!(d[3], 2.0);
        assert!(edge_path_distances(&p, &[[0, 1, 2]], 0)[3].is_infinite());
        assert!(edge_path_distances(&p, &[[0, 1, 2]], 9)
            .iter()
            .all(|d| d.is_infinite()));
    }
}

//! Renumbering for memory locality.
//!
//! The gathers read the positions of each vertex's neighbours; when neighbours are
//! far apart in memory every read is a cache miss. Sorting vertices along a Morton
//! (Z-order) curve and faces by their first vertex puts neighbours next to each
//! other, which is what the step's speed depends on for large meshes.

use crate::renumber::Renumbering;
use glam::DVec3;

/// Spreads the low 21 bits of `v` to every third bit.
fn spread_bits(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x1f_0000_0000_ffff;
    x = (x | x << 16) & 0x1f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// `new_of_old` vertex permutation along the Morton curve of the bounding box.
pub fn morton_order(positions: &[DVec3]) -> Vec<u32> {
    let Some(first) = positions.first() else {
        return Vec::new();
    };
    let (lo, hi) = positions
        .iter()
        .fold((*first, *first), |(a, b), &p| (a.min(p), b.max(p)));
    let scale = ((1u64 << 21) - 1) as f64 / (hi - lo).max_element().max(f64::MIN_POSITIVE);
    let mut keyed: Vec<(u64, u32)> = positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let q = ((*p - lo) * scale).max(DVec3::ZERO);
            let code = spread_bits(q.x as u64)
                | spread_bits(q.y as u64) << 1
                | spread_bits(q.z as u64) << 2;
            (code, i as u32)
        })
        .collect();
    keyed.sort_unstable();
    let mut new_of_old = vec![0u32; positions.len()];
    for (new, &(_, old)) in keyed.iter().enumerate() {
        new_of_old[old as usize] = new as u32;
    }
    new_of_old
}

/// Renumbers vertices by [`morton_order`] and sorts faces by their smallest new
/// vertex id, permuting every per-vertex array given in `per_vertex` alongside.
/// Triangle orientation is preserved. Returns `new_of_old`.
pub fn reorder_for_locality(
    positions: &mut Vec<DVec3>,
    triangles: &mut [[u32; 3]],
    per_vertex_u32: &mut [&mut Vec<u32>],
) -> Vec<u32> {
    let order = Renumbering::from_old_to_new(morton_order(positions));
    order.apply_in_place(positions);
    for a in per_vertex_u32.iter_mut() {
        if a.len() == order.len() {
            order.apply_in_place(a);
        }
    }
    let new_of_old = order.old_to_new();
    for t in triangles.iter_mut() {
        *t = t.map(|v| new_of_old.get(v as usize).copied().unwrap_or(v));
    }
    triangles.sort_unstable_by_key(|t| *t.iter().min().unwrap_or(&0));
    new_of_old.to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::icosphere;

    #[test]
    fn reorder_keeps_the_mesh() {
        let s = icosphere(3);
        let mut p = s.positions.clone();
        let mut t = s.triangles.clone();
        let mut comp = vec![7u32; p.len()];
        let new_of_old = reorder_for_locality(&mut p, &mut t, &mut [&mut comp]);
        for (old, &new) in new_of_old.iter().enumerate() {
            assert_eq!(p[new as usize], s.positions[old]);
        }
        let canon = |mut v: Vec<[u32; 3]>| {
            // Rotate each triangle to start at its smallest id, keeping orientation.
            for t in &mut v {
                let k = (0..3).min_by_key(|&k| t[k]).unwrap();
                t.rotate_left(k);
            }
            v.sort_unstable();
            v
        };
        let mapped: Vec<[u32; 3]> = s
            .triangles
            .iter()
            .map(|t| t.map(|v| new_of_old[v as usize]))
            .collect();
        assert_eq!(canon(mapped), canon(t));
        assert!(comp.iter().all(|&c| c == 7));
    }
}

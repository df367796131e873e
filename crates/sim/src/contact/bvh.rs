//! A bounding-volume hierarchy over axis-aligned boxes, in f64, built by median
//! split on the longest axis of the boxes' centres.
//!
//! Why not the workspace's `obvhs` (what the renderer uses): it is f32, so every box
//! would have to be rounded outwards and every query inflated by the rounding of
//! coordinates far from the origin, for a structure that is rebuilt from scratch
//! whenever it is used (the contact clearances are rare; the remeshers' checks are
//! one pass). A median split in f64 is forty lines, exact in its comparisons (box
//! bounds are minima and maxima of the input coordinates, no arithmetic), and
//! builds in O(n log n) with `select_nth_unstable`.

use glam::DVec3;

/// Boxes per leaf.
const LEAF_SIZE: usize = 4;

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: first item in `items`; inner node: index of the right child (the left
    /// child follows the node).
    first: u32,
    /// Items of a leaf; 0 for an inner node.
    count: u32,
}

/// The hierarchy; item `i` is the `i`-th box it was built from.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    items: Vec<u32>,
    /// The items' boxes, in the order of `items`.
    boxes: Vec<Aabb>,
}

/// An axis-aligned box as `(min corner, max corner)`.
pub type Aabb = (DVec3, DVec3);

/// The box of a triangle.
pub fn triangle_box(positions: &[DVec3], t: [u32; 3]) -> Aabb {
    let [a, b, c] = t.map(|i| positions[i as usize]);
    (a.min(b).min(c), a.max(b).max(c))
}

/// Squared distance between two boxes (0 where they overlap): a lower bound of the
/// distance between anything inside them.
pub fn box_distance_sq(a: Aabb, b: Aabb) -> f64 {
    let gap = (b.0 - a.1).max(a.0 - b.1).max(DVec3::ZERO);
    gap.length_squared()
}

impl Bvh {
    pub fn build(boxes: &[Aabb]) -> Self {
        let mut items: Vec<u32> = (0..boxes.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * boxes.len() / LEAF_SIZE + 1);
        if !boxes.is_empty() {
            build_node(boxes, &mut items, 0, &mut nodes);
        }
        let boxes = items.iter().map(|&i| boxes[i as usize]).collect();
        Self {
            nodes,
            items,
            boxes,
        }
    }

    /// Calls `f` with every item whose box overlaps the closed box `[lo, hi]`.
    pub fn query(&self, lo: DVec3, hi: DVec3, mut f: impl FnMut(u32)) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = self.nodes[stack[top] as usize];
            if node.lo.cmpgt(hi).any() || node.hi.cmplt(lo).any() {
                continue;
            }
            if node.count > 0 {
                let s = node.first as usize;
                let e = s + node.count as usize;
                for (&i, b) in self.items[s..e].iter().zip(&self.boxes[s..e]) {
                    if !(b.0.cmpgt(hi).any() || b.1.cmplt(lo).any()) {
                        f(i);
                    }
                }
            } else {
                stack[top] += 1;
                stack[top + 1] = node.first;
                top += 2;
            }
        }
    }
}

/// Builds the subtree of `items` (which `offset` places in the full list) and
/// returns its root's index. Median splits keep the depth at ⌈log₂(n/4)⌉ + 1,
/// far inside the query's stack of 64.
fn build_node(boxes: &[Aabb], items: &mut [u32], offset: usize, nodes: &mut Vec<Node>) -> u32 {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let (mut clo, mut chi) = (lo, hi);
    for &i in items.iter() {
        let (a, b) = boxes[i as usize];
        lo = lo.min(a);
        hi = hi.max(b);
        let c = (a + b) * 0.5;
        clo = clo.min(c);
        chi = chi.max(c);
    }
    let index = nodes.len() as u32;
    if items.len() <= LEAF_SIZE {
        nodes.push(Node {
            lo,
            hi,
            first: offset as u32,
            count: items.len() as u32,
        });
        return index;
    }
    nodes.push(Node {
        lo,
        hi,
        first: 0,
        count: 0,
    });
    let extent = chi - clo;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = items.len() / 2;
    let centre = |i: &u32| {
        let (a, b) = boxes[*i as usize];
        a[axis] + b[axis]
    };
    items.select_nth_unstable_by(mid, |x, y| centre(x).total_cmp(&centre(y)));
    let (left, right) = items.split_at_mut(mid);
    build_node(boxes, left, offset, nodes);
    let r = build_node(boxes, right, offset + mid, nodes);
    nodes[index as usize].first = r;
    index
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::distance::tests::Rng;

    #[test]
    fn query_equals_brute_force_on_random_boxes() {
        let mut rng = Rng(11);
        for n in [0usize, 1, 3, 4, 5, 17, 200, 1000] {
            let boxes: Vec<Aabb> = (0..n)
                .map(|_| {
                    let c = rng.vec(5.0);
                    let h = DVec3::new(rng.next(), rng.next(), rng.next()) * 0.4;
                    (c - h, c + h)
                })
                .collect();
            let bvh = Bvh::build(&boxes);
            for _ in 0..50 {
                let c = rng.vec(6.0);
                let h = DVec3::splat(rng.next());
                let (lo, hi) = (c - h, c + h);
                let mut got = Vec::new();
                bvh.query(lo, hi, |i| got.push(i));
                got.sort_unstable();
                let want: Vec<u32> = (0..n as u32)
                    .filter(|&i| box_distance_sq(boxes[i as usize], (lo, hi)) == 0.0)
                    .collect();
                assert_eq!(got, want, "n = {n}");
            }
        }
    }
}

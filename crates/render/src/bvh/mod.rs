//! The scene's bounding volume hierarchy: built on the CPU with obvhs, flattened into the
//! compact layout that `shaders/bvh.wgsl` traverses, and kept up to date when only vertex
//! positions move.
//!
//! The GPU layout is a BVH2 whose nodes hold *both* children's boxes (64 bytes), so one
//! node fetch tests two boxes and the traversal keeps a single short stack. BVH2 rather
//! than CWBVH because the simulator moves vertices every frame: a BVH2 can be refitted in
//! place in O(n) without a rebuild, which the compressed wide format cannot, and on
//! lavapipe (SIMD across invocations) the 8-wide node decode buys little.

mod layout;

pub use layout::{GpuBvhNode, GpuTriangle, LEAF_COUNT_SHIFT, LEAF_FLAG, LEAF_INDEX_MASK};

use glam::{Vec3, Vec3A};
use obvhs::{
    aabb::Aabb,
    bvh2::{builder::build_bvh2_from_tris, Bvh2},
    ray::{Ray, RayHit},
    triangle::Triangle,
    BvhBuildParams,
};
use std::time::Duration;
use thiserror::Error;

/// Largest number of triangles in one leaf: the GPU child reference stores the count in 4 bits.
pub const MAX_LEAF_TRIANGLES: u32 = 8;

#[derive(Debug, Error, PartialEq)]
pub enum BvhError {
    #[error("bvh: triangle {triangle} has a non-finite vertex position")]
    NonFinite { triangle: usize },
    #[error("bvh: {count} triangles exceed the GPU index range of {max}")]
    TooManyTriangles { count: usize, max: usize },
    #[error("bvh: refit got {got} triangles but the hierarchy was built for {expected}")]
    CountMismatch { got: usize, expected: usize },
}

/// A closest hit: `triangle` is the index in the caller's original triangle list and
/// `(u, v)` the barycentric weights of its second and third vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhHit {
    pub t: f32,
    pub triangle: u32,
    pub u: f32,
    pub v: f32,
}

/// The hierarchy plus the GPU arrays derived from it.
///
/// `triangles` is in BVH leaf order (so leaves index it directly, no indirection on the
/// GPU); `order[i]` is the original index of the triangle stored at slot `i`.
pub struct SceneBvh {
    bvh: Bvh2,
    /// Original triangle index for each BVH slot.
    pub order: Vec<u32>,
    /// Compact triangles in BVH slot order.
    pub triangles: Vec<GpuTriangle>,
    /// Two-child nodes, root first.
    pub nodes: Vec<GpuBvhNode>,
    /// Longest root-to-leaf path, in GPU nodes: the traversal stack never needs more.
    pub depth: u32,
}

/// Build quality: obvhs's `medium_build` without spatial splits (a split primitive would be
/// stored twice, which breaks refitting) and with leaves small enough for the GPU encoding.
fn build_params() -> BvhBuildParams {
    let mut p = BvhBuildParams::medium_build();
    p.pre_split = false;
    p.max_prims_per_leaf = 4;
    p
}

fn to_obvhs(tris: &[[Vec3; 3]]) -> Result<Vec<Triangle>, BvhError> {
    tris.iter()
        .enumerate()
        .map(|(i, t)| {
            if t.iter().all(|p| p.is_finite()) {
                Ok(Triangle {
                    v0: Vec3A::from(t[0]),
                    v1: Vec3A::from(t[1]),
                    v2: Vec3A::from(t[2]),
                })
            } else {
                Err(BvhError::NonFinite { triangle: i })
            }
        })
        .collect()
}

impl SceneBvh {
    /// Full build; needed whenever the triangle list's topology (count or connectivity) changed.
    pub fn build(tris: &[[Vec3; 3]]) -> Result<Self, BvhError> {
        let max = LEAF_INDEX_MASK as usize;
        if tris.len() > max {
            return Err(BvhError::TooManyTriangles {
                count: tris.len(),
                max,
            });
        }
        let obvhs_tris = to_obvhs(tris)?;
        let bvh = if obvhs_tris.is_empty() {
            Bvh2::default()
        } else {
            build_bvh2_from_tris(&obvhs_tris, build_params(), &mut Duration::default())
        };
        let order = bvh.primitive_indices.clone();
        let mut s = Self {
            bvh,
            order,
            triangles: Vec::new(),
            nodes: Vec::new(),
            depth: 0,
        };
        s.triangles = s
            .order
            .iter()
            .map(|&o| GpuTriangle::new(&tris[o as usize]))
            .collect();
        s.flatten();
        Ok(s)
    }

    /// Moves the boxes to new vertex positions without changing the tree (O(n)); the tree
    /// quality degrades only if the motion is large relative to the triangles.
    pub fn refit(&mut self, tris: &[[Vec3; 3]]) -> Result<(), BvhError> {
        if tris.len() != self.order.len() {
            return Err(BvhError::CountMismatch {
                got: tris.len(),
                expected: self.order.len(),
            });
        }
        if let Some(i) = tris.iter().position(|t| !t.iter().all(|p| p.is_finite())) {
            return Err(BvhError::NonFinite { triangle: i });
        }
        for (slot, &o) in self.order.iter().enumerate() {
            let meta = self.triangles[slot].meta;
            self.triangles[slot] = GpuTriangle::new(&tris[o as usize]);
            self.triangles[slot].meta = meta;
        }
        for node in self.bvh.nodes.iter_mut() {
            if node.is_leaf() {
                let mut aabb = Aabb::INVALID;
                for slot in node.first_index..node.first_index + node.prim_count {
                    for p in &tris[self.order[slot as usize] as usize] {
                        aabb.extend(Vec3A::from(*p));
                    }
                }
                node.set_aabb(aabb);
            }
        }
        self.bvh.refit_all();
        self.flatten();
        Ok(())
    }

    pub fn triangle_count(&self) -> usize {
        self.order.len()
    }

    /// Converts obvhs nodes (one box per node) into two-child GPU nodes, breadth first.
    fn flatten(&mut self) {
        self.nodes.clear();
        self.depth = 0;
        let nodes = &self.bvh.nodes;
        if nodes.is_empty() {
            return;
        }
        let root = &nodes[0];
        if root.is_leaf() {
            // A single leaf: pair it with an empty box so the traversal has no special case.
            self.nodes.push(GpuBvhNode::new(
                root.aabb(),
                layout::leaf_ref(root.first_index, root.prim_count),
                // a point box with no triangles: finite, so the slab test stays NaN-free
                &Aabb::new(Vec3A::ZERO, Vec3A::ZERO),
                layout::leaf_ref(0, 0),
            ));
            self.depth = 1;
            return;
        }
        // queue of (obvhs inner node, depth); GPU index = position in queue.
        let mut queue: Vec<(u32, u32)> = vec![(0, 1)];
        let mut head = 0;
        while head < queue.len() {
            let (idx, depth) = queue[head];
            head += 1;
            self.depth = self.depth.max(depth);
            let first = nodes[idx as usize].first_index;
            let mut refs = [0u32; 2];
            for (k, r) in refs.iter_mut().enumerate() {
                let c = first + k as u32;
                let child = &nodes[c as usize];
                *r = if child.is_leaf() {
                    layout::leaf_ref(child.first_index, child.prim_count)
                } else {
                    queue.push((c, depth + 1));
                    (queue.len() - 1) as u32
                };
            }
            self.nodes.push(GpuBvhNode::new(
                nodes[first as usize].aabb(),
                refs[0],
                nodes[first as usize + 1].aabb(),
                refs[1],
            ));
        }
    }

    /// Closest hit by obvhs's own CPU traversal and triangle test: the reference the GPU
    /// traversal is checked against.
    pub fn intersect(&self, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> Option<BvhHit> {
        if self.bvh.nodes.is_empty() {
            return None;
        }
        let ray = Ray::new(Vec3A::from(origin), Vec3A::from(dir), tmin, tmax);
        let mut hit = RayHit::none();
        let found = self.bvh.ray_traverse(ray, &mut hit, |r, slot| {
            self.triangles[slot].intersect_ray(r)
        });
        if !found {
            return None;
        }
        let slot = hit.primitive_id as usize;
        let (u, v) = self.triangles[slot].barycentrics(origin, dir);
        Some(BvhHit {
            t: hit.t,
            triangle: self.order[slot],
            u,
            v,
        })
    }

    /// Whether anything lies on the segment (for shadow rays).
    pub fn occluded(&self, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> bool {
        if self.bvh.nodes.is_empty() {
            return false;
        }
        let ray = Ray::new(Vec3A::from(origin), Vec3A::from(dir), tmin, tmax);
        !self
            .bvh
            .ray_traverse_miss(ray, |r, slot| self.triangles[slot].intersect_ray(r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Vec<[Vec3; 3]> {
        let mut t = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f32, j as f32);
                t.push([
                    Vec3::new(x, y, 0.0),
                    Vec3::new(x + 1.0, y, 0.0),
                    Vec3::new(x, y + 1.0, 0.0),
                ]);
            }
        }
        t
    }

    #[test]
    fn hits_the_right_triangle_with_barycentrics() {
        let tris = grid(8);
        let bvh = SceneBvh::build(&tris).unwrap();
        let h = bvh
            .intersect(Vec3::new(3.2, 5.3, 1.0), Vec3::NEG_Z, 0.0, f32::INFINITY)
            .unwrap();
        assert_eq!(h.triangle, 3 * 8 + 5);
        assert!((h.t - 1.0).abs() < 1e-6);
        let t = tris[h.triangle as usize];
        let p = t[0] * (1.0 - h.u - h.v) + t[1] * h.u + t[2] * h.v;
        assert!((p - Vec3::new(3.2, 5.3, 0.0)).length() < 1e-5, "{p}");
    }

    #[test]
    fn refit_follows_moved_vertices() {
        let mut tris = grid(6);
        let mut bvh = SceneBvh::build(&tris).unwrap();
        for t in tris.iter_mut() {
            for p in t.iter_mut() {
                p.z += 5.0;
            }
        }
        bvh.refit(&tris).unwrap();
        let h = bvh
            .intersect(Vec3::new(2.2, 2.3, 10.0), Vec3::NEG_Z, 0.0, f32::INFINITY)
            .unwrap();
        assert!((h.t - 5.0).abs() < 1e-5);
        assert_eq!(
            bvh.refit(&tris[1..]),
            Err(BvhError::CountMismatch {
                got: 35,
                expected: 36
            })
        );
    }

    #[test]
    fn rejects_nan_and_handles_empty_and_single() {
        let mut tris = grid(1);
        assert!(SceneBvh::build(&[]).unwrap().nodes.is_empty());
        let one = SceneBvh::build(&tris).unwrap();
        assert_eq!(one.nodes.len(), 1);
        assert!(one
            .intersect(Vec3::new(0.2, 0.2, 1.0), Vec3::NEG_Z, 0.0, 9.0)
            .is_some());
        tris[0][1].x = f32::NAN;
        assert_eq!(
            SceneBvh::build(&tris).err(),
            Some(BvhError::NonFinite { triangle: 0 })
        );
    }
}

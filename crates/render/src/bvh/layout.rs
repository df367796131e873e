//! Byte layouts shared with `shaders/bvh.wgsl`; any change here must be mirrored there.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use obvhs::{aabb::Aabb, ray::Ray};

/// Set in a child reference when the child is a leaf.
pub const LEAF_FLAG: u32 = 1 << 31;
/// Leaf triangle count sits in bits 27..31.
pub const LEAF_COUNT_SHIFT: u32 = 27;
/// Leaf first-slot (or inner node index) bits.
pub const LEAF_INDEX_MASK: u32 = (1 << LEAF_COUNT_SHIFT) - 1;

pub(crate) fn leaf_ref(first: u32, count: u32) -> u32 {
    debug_assert!(count <= super::MAX_LEAF_TRIANGLES && first <= LEAF_INDEX_MASK);
    LEAF_FLAG | (count << LEAF_COUNT_SHIFT) | first
}

/// Both children of an inner node: one fetch, two slab tests.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct GpuBvhNode {
    pub a_min: [f32; 3],
    pub a_ref: u32,
    pub a_max: [f32; 3],
    pub _pad0: u32,
    pub b_min: [f32; 3],
    pub b_ref: u32,
    pub b_max: [f32; 3],
    pub _pad1: u32,
}

impl GpuBvhNode {
    /// Two empty leaves: the root of an empty scene.
    pub fn zeroed_leaves() -> Self {
        let mut n = Self::zeroed();
        n.a_ref = leaf_ref(0, 0);
        n.b_ref = leaf_ref(0, 0);
        n
    }

    pub(crate) fn new(a: &Aabb, a_ref: u32, b: &Aabb, b_ref: u32) -> Self {
        Self {
            a_min: a.min.into(),
            a_ref,
            a_max: a.max.into(),
            _pad0: 0,
            b_min: b.min.into(),
            b_ref,
            b_max: b.max.into(),
            _pad1: 0,
        }
    }
}

/// Precomputed Möller–Trumbore form (obvhs's convention `e1 = v0 - v1`, `e2 = v2 - v0`),
/// so the GPU test needs no vertex fetch. `meta` is free for the tracer (material id).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct GpuTriangle {
    pub v0: [f32; 3],
    pub meta: u32,
    pub e1: [f32; 3],
    pub _pad0: u32,
    pub e2: [f32; 3],
    pub _pad1: u32,
}

impl GpuTriangle {
    pub fn new(p: &[Vec3; 3]) -> Self {
        Self {
            v0: p[0].into(),
            meta: 0,
            e1: (p[0] - p[1]).into(),
            _pad0: 0,
            e2: (p[2] - p[0]).into(),
            _pad1: 0,
        }
    }

    pub fn vertices(&self) -> [Vec3; 3] {
        let v0 = Vec3::from(self.v0);
        let v1 = v0 - Vec3::from(self.e1);
        let v2 = v0 + Vec3::from(self.e2);
        [v0, v1, v2]
    }

    /// Weights of the second and third vertex at the ray's hit point (same algebra as the
    /// intersection test, so they agree with the GPU's).
    pub fn barycentrics(&self, origin: Vec3, dir: Vec3) -> (f32, f32) {
        let (v0, e1, e2) = (
            Vec3::from(self.v0),
            Vec3::from(self.e1),
            Vec3::from(self.e2),
        );
        let n = e1.cross(e2);
        let r = dir.cross(v0 - origin);
        let inv = 1.0 / n.dot(dir);
        (r.dot(e2) * inv, r.dot(e1) * inv)
    }

    /// obvhs's `Triangle::intersect` on the stored edges (infinity on a miss); the WGSL
    /// `bvh_triangle_t` is a line-by-line copy, so CPU and GPU agree to the last bit.
    pub fn intersect(&self, origin: Vec3, dir: Vec3, tmin: f32, tmax: f32) -> f32 {
        let (v0, e1, e2) = (
            Vec3::from(self.v0),
            Vec3::from(self.e1),
            Vec3::from(self.e2),
        );
        let n = e1.cross(e2);
        let c = v0 - origin;
        let r = dir.cross(c);
        let inv_det = 1.0 / n.dot(dir);
        let u = r.dot(e2) * inv_det;
        let v = r.dot(e1) * inv_det;
        let w = 1.0 - u - v;
        let signs = u.to_bits() | v.to_bits() | w.to_bits();
        if inv_det != 0.0 && signs & 0x8000_0000 == 0 {
            let t = n.dot(c) * inv_det;
            if t >= tmin && t <= tmax {
                return t;
            }
        }
        f32::INFINITY
    }

    pub(crate) fn intersect_ray(&self, ray: &Ray) -> f32 {
        self.intersect(ray.origin.into(), ray.direction.into(), ray.tmin, ray.tmax)
    }
}

//! The CPU tracer's hierarchy: the GPU's BVH2 (same tree, same leaves, same triangle slots)
//! collapsed into a four-wide BVH whose child boxes are stored axis by axis, so one node
//! visit tests four boxes in a handful of SIMD instructions, and whose leaves are packets
//! of up to four triangles that one SIMD triangle test covers.
//!
//! Why not obvhs's own CPU traversals: its BVH2 tests one box per node visit and its CWBVH
//! decodes quantised boxes on every visit, and both test one triangle at a time. On the
//! bench's camera and inside-the-bubble rays this layout traces about 1.8× as many rays per
//! second as obvhs's BVH2 and 1.5× its CWBVH (2.1 against 1.2 and 1.4 Mrays/s on one
//! core; `BUBBLE_BENCH_ONLY=cpu-traversal cargo bench -p bubble-render --bench tracer`).
//! Collapsing the GPU tree rather than building another keeps `refit` O(n) and the hits
//! identical to the GPU's: the triangle test is the same arithmetic, in the same slots.

use crate::bvh::{GpuBvhNode, SceneBvh, LEAF_COUNT_SHIFT, LEAF_FLAG, LEAF_INDEX_MASK};
use glam::{Vec3, Vec4};

/// A child slot that holds nothing: an inverted box (never hit) and a leaf of no packets.
const EMPTY_REF: u32 = LEAF_FLAG;

/// Four children: boxes axis by axis (lane k is child k), then the child references:
/// an inner child by node index, a leaf as `LEAF_FLAG | packet count << 27 | first packet`.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
struct Node4 {
    lo: [Vec4; 3],
    hi: [Vec4; 3],
    child: [u32; 4],
}

/// Up to four triangles of a leaf (or of a small subtree) in Möller–Trumbore form, axis by
/// axis, with the unnormalised normal `e1 × e2` precomputed, and the slot of each lane.
/// Unused lanes hold NaN and never hit.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
struct Packet {
    v0: [Vec4; 3],
    e1: [Vec4; 3],
    e2: [Vec4; 3],
    n: [Vec4; 3],
    slot: [u32; 4],
}

/// A closest hit: `slot` indexes the GPU's slot order (`SceneBvh::order` maps it back).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpuHit {
    pub t: f32,
    pub slot: u32,
    pub u: f32,
    pub v: f32,
}

/// The four-wide hierarchy (see the module documentation).
#[derive(Clone, Debug, Default)]
pub struct CpuBvh {
    nodes: Vec<Node4>,
    packets: Vec<Packet>,
    /// Traversal stack entries the deepest path can need: 3 per level.
    stack_need: usize,
}

fn area(lo: Vec3, hi: Vec3) -> f32 {
    let d = (hi - lo).max(Vec3::ZERO);
    d.x * d.y + d.y * d.z + d.z * d.x
}

/// `bvh.wgsl`'s `bvh_safe_inv` (obvhs's `safe_inverse`): components within f32::EPSILON of
/// zero become ±1/EPSILON, so the slab test never multiplies 0 by infinity.
fn safe_inv(x: f32) -> f32 {
    if x.abs() <= f32::EPSILON {
        (if x.is_sign_negative() { -1.0 } else { 1.0 }) / f32::EPSILON
    } else {
        1.0 / x
    }
}

struct Collapser<'a> {
    gpu: &'a [GpuBvhNode],
    tris: &'a [crate::bvh::GpuTriangle],
    /// Triangles under each GPU node.
    counts: Vec<u32>,
    nodes: Vec<Node4>,
    packets: Vec<Packet>,
    depth: usize,
}

/// One child of a GPU node: its box and reference.
type Child = (Vec3, Vec3, u32);

fn gpu_children(n: &GpuBvhNode) -> [Child; 2] {
    [
        (n.a_min.into(), n.a_max.into(), n.a_ref),
        (n.b_min.into(), n.b_max.into(), n.b_ref),
    ]
}

impl Collapser<'_> {
    /// Emits the node for a GPU node's two children, opened up to four, and returns its index.
    fn node(&mut self, children: [Child; 2], depth: usize) -> u32 {
        self.depth = self.depth.max(depth);
        let mut c: Vec<Child> = children.to_vec();
        // Open the largest inner child until there are four (surface-area order keeps the
        // big boxes, which most rays enter, near the top). A subtree of at most four
        // triangles stays closed: it becomes one packet, one SIMD test instead of a node
        // visit and two half-empty packets.
        while c.len() < 4 {
            let Some((k, _)) = c
                .iter()
                .enumerate()
                .filter(|(_, ch)| ch.2 & LEAF_FLAG == 0 && self.count(ch.2) > 4)
                .map(|(k, ch)| (k, area(ch.0, ch.1)))
                .max_by(|a, b| a.1.total_cmp(&b.1))
            else {
                break;
            };
            let opened = gpu_children(&self.gpu[c[k].2 as usize]);
            c[k] = opened[0];
            c.insert(k + 1, opened[1]);
        }
        let idx = self.nodes.len();
        self.nodes.push(Node4 {
            lo: [Vec4::INFINITY; 3],
            hi: [Vec4::NEG_INFINITY; 3],
            child: [EMPTY_REF; 4],
        });
        for (k, &(lo, hi, r)) in c.iter().enumerate() {
            let child = if r & LEAF_FLAG != 0 || self.count(r) <= 4 {
                self.leaf(r)
            } else {
                self.node(gpu_children(&self.gpu[r as usize]), depth + 1)
            };
            let n = &mut self.nodes[idx];
            for a in 0..3 {
                n.lo[a][k] = lo[a];
                n.hi[a][k] = hi[a];
            }
            n.child[k] = child;
        }
        idx as u32
    }

    /// Triangles under a GPU child reference.
    fn count(&self, r: u32) -> u32 {
        if r & LEAF_FLAG != 0 {
            (r >> LEAF_COUNT_SHIFT) & 0xf
        } else {
            self.counts[r as usize]
        }
    }

    /// The slots under a GPU child reference, in the GPU's visiting order (a before b).
    fn slots(&self, r: u32, out: &mut Vec<u32>) {
        if r & LEAF_FLAG != 0 {
            let first = r & LEAF_INDEX_MASK;
            out.extend(first..first + ((r >> LEAF_COUNT_SHIFT) & 0xf));
        } else {
            let n = &self.gpu[r as usize];
            self.slots(n.a_ref, out);
            self.slots(n.b_ref, out);
        }
    }

    /// The packets of a leaf, or of a subtree small enough to test as one (more than one
    /// packet only for a GPU leaf of more than four triangles); returns the child
    /// reference to them: `LEAF_FLAG | packets << 27 | first packet`.
    fn leaf(&mut self, r: u32) -> u32 {
        let mut slots = Vec::with_capacity(8);
        self.slots(r, &mut slots);
        let start = self.packets.len() as u32;
        for chunk in slots.chunks(4) {
            let mut p = Packet {
                v0: [Vec4::NAN; 3],
                e1: [Vec4::ZERO; 3],
                e2: [Vec4::ZERO; 3],
                n: [Vec4::ZERO; 3],
                slot: [u32::MAX; 4],
            };
            for (k, &slot) in chunk.iter().enumerate() {
                let t = &self.tris[slot as usize];
                let (e1, e2) = (Vec3::from(t.e1), Vec3::from(t.e2));
                let n = e1.cross(e2);
                for a in 0..3 {
                    p.v0[a][k] = t.v0[a];
                    p.e1[a][k] = e1[a];
                    p.e2[a][k] = e2[a];
                    p.n[a][k] = n[a];
                }
                p.slot[k] = slot;
            }
            self.packets.push(p);
        }
        let n = self.packets.len() as u32 - start;
        LEAF_FLAG | (n << LEAF_COUNT_SHIFT) | start
    }
}

impl CpuBvh {
    /// The GPU hierarchy, four-wide. O(n); call again after `SceneBvh::refit`.
    pub fn from_scene_bvh(bvh: &SceneBvh) -> Self {
        if bvh.nodes.is_empty() {
            return CpuBvh::default();
        }
        // GPU nodes are breadth first: children come after their parent.
        let mut counts = vec![0u32; bvh.nodes.len()];
        for i in (0..bvh.nodes.len()).rev() {
            let n = &bvh.nodes[i];
            let of = |r: u32, counts: &[u32]| {
                if r & LEAF_FLAG != 0 {
                    (r >> LEAF_COUNT_SHIFT) & 0xf
                } else {
                    counts[r as usize]
                }
            };
            counts[i] = of(n.a_ref, &counts) + of(n.b_ref, &counts);
        }
        let mut c = Collapser {
            gpu: &bvh.nodes,
            tris: &bvh.triangles,
            counts,
            nodes: Vec::with_capacity(bvh.nodes.len() / 2 + 1),
            packets: Vec::with_capacity(bvh.nodes.len() + 1),
            depth: 1,
        };
        c.node(gpu_children(&bvh.nodes[0]), 1);
        CpuBvh {
            stack_need: 3 * c.depth + 1,
            nodes: c.nodes,
            packets: c.packets,
        }
    }

    /// Closest hit with `tmin <= t < tmax` (the GPU's `bvh_trace`).
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<CpuHit> {
        let h = self.traverse::<false>(o, d, tmin, tmax);
        (h.slot != u32::MAX).then_some(h)
    }

    /// Whether anything lies on the segment (shadow rays): stops at the first hit.
    #[inline]
    pub fn occluded(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> bool {
        self.traverse::<true>(o, d, tmin, tmax).slot != u32::MAX
    }

    fn traverse<const ANY: bool>(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> CpuHit {
        if self.nodes.is_empty() {
            return CpuHit {
                t: tmax,
                slot: u32::MAX,
                u: 0.0,
                v: 0.0,
            };
        }
        // A stack no deeper than the tree needs: zeroing it is part of every ray's cost.
        if self.stack_need <= 32 {
            self.traverse_with::<ANY>(o, d, tmin, tmax, &mut [(0u32, 0.0f32); 32])
        } else if self.stack_need <= 96 {
            self.traverse_with::<ANY>(o, d, tmin, tmax, &mut [(0u32, 0.0f32); 96])
        } else {
            self.traverse_with::<ANY>(o, d, tmin, tmax, &mut vec![(0u32, 0.0f32); self.stack_need])
        }
    }

    #[inline(always)]
    fn traverse_with<const ANY: bool>(
        &self,
        o: Vec3,
        d: Vec3,
        tmin: f32,
        tmax_in: f32,
        stack: &mut [(u32, f32)],
    ) -> CpuHit {
        let inv = [safe_inv(d.x), safe_inv(d.y), safe_inv(d.z)];
        let inv4 = inv.map(Vec4::splat);
        let org4 = [o.x, o.y, o.z].map(Vec4::splat);
        let neg = inv.map(|x| x < 0.0);
        let mut hit = CpuHit {
            t: tmax_in,
            slot: u32::MAX,
            u: 0.0,
            v: 0.0,
        };
        // `r` is the child being visited; the stack holds the ones waiting, with the
        // distance at which the ray enters them.
        let mut r = 0u32;
        let mut sp = 0usize;
        loop {
            if r & LEAF_FLAG != 0 {
                let first = (r & LEAF_INDEX_MASK) as usize;
                let count = ((r >> LEAF_COUNT_SHIFT) & 0xf) as usize;
                for p in &self.packets[first..first + count] {
                    if packet_hit(p, o, d, tmin, &mut hit) && ANY {
                        return hit;
                    }
                }
            } else {
                let n = &self.nodes[r as usize];
                // Slab test with the near and far planes chosen by the ray's direction
                // signs: the same values as the GPU's min/max form for real boxes, and an
                // empty (inverted) box comes out with near > far.
                let mut tn = Vec4::NEG_INFINITY;
                let mut tf = Vec4::INFINITY;
                for a in 0..3 {
                    let (l, h) = if neg[a] {
                        (n.hi[a], n.lo[a])
                    } else {
                        (n.lo[a], n.hi[a])
                    };
                    tn = tn.max((l - org4[a]) * inv4[a]);
                    tf = tf.min((h - org4[a]) * inv4[a]);
                }
                let mask =
                    (tf.cmpge(tn) & tf.cmpge(Vec4::ZERO) & tn.cmplt(Vec4::splat(hit.t))).bitmask();
                if mask != 0 {
                    let tn: [f32; 4] = tn.into();
                    if mask.is_power_of_two() {
                        // one child hit (the common case deep in the tree): straight in
                        r = n.child[mask.trailing_zeros() as usize];
                        continue;
                    }
                    // Push the children that were hit, farthest first, and visit the
                    // nearest. Sorted in place: a sorted temporary copied over in one
                    // 16-byte move would stall on store forwarding from its 8-byte writes.
                    let base = sp;
                    for (k, &t) in tn.iter().enumerate() {
                        if mask & (1 << k) != 0 {
                            let mut j = sp;
                            while j > base && stack[j - 1].1 < t {
                                stack[j] = stack[j - 1];
                                j -= 1;
                            }
                            stack[j] = (n.child[k], t);
                            sp += 1;
                        }
                    }
                    sp -= 1;
                    r = stack[sp].0;
                    continue;
                }
            }
            // Next waiting child the ray still reaches before its closest hit so far.
            loop {
                if sp == 0 {
                    return hit;
                }
                sp -= 1;
                let (next, t_enter) = stack[sp];
                if t_enter < hit.t {
                    r = next;
                    break;
                }
            }
        }
    }
}

#[inline(always)]
fn dot4(a: &[Vec4; 3], b: &[Vec4; 3]) -> Vec4 {
    (a[0] * b[0]) + (a[1] * b[1]) + (a[2] * b[2])
}

/// `GpuTriangle::intersect` (obvhs's Möller–Trumbore) on four triangles at once, lane by
/// lane the same operations in the same order (so the same bits), with `n = e1 × e2`
/// precomputed. Updates `hit` with the nearest lane below `hit.t` (the first lane on a
/// tie, as the GPU's in-order loop picks the first triangle) and says whether it did.
#[inline(always)]
fn packet_hit(p: &Packet, o: Vec3, d: Vec3, tmin: f32, hit: &mut CpuHit) -> bool {
    let o4 = [o.x, o.y, o.z].map(Vec4::splat);
    let d4 = [d.x, d.y, d.z].map(Vec4::splat);
    let c = [p.v0[0] - o4[0], p.v0[1] - o4[1], p.v0[2] - o4[2]];
    // r = d × c, as glam's Vec3::cross orders it
    let r = [
        d4[1] * c[2] - c[1] * d4[2],
        d4[2] * c[0] - c[2] * d4[0],
        d4[0] * c[1] - c[0] * d4[1],
    ];
    let inv_det = Vec4::ONE / dot4(&p.n, &d4);
    let u = dot4(&r, &p.e2) * inv_det;
    let v = dot4(&r, &p.e1) * inv_det;
    let w = Vec4::ONE - u - v;
    let negative = u.is_negative_bitmask() | v.is_negative_bitmask() | w.is_negative_bitmask();
    let t = dot4(&p.n, &c) * inv_det;
    let ok = (inv_det.cmpne(Vec4::ZERO) & t.cmpge(Vec4::splat(tmin)) & t.cmplt(Vec4::splat(hit.t)))
        .bitmask()
        & !negative;
    if ok == 0 {
        return false;
    }
    let (t, u, v): ([f32; 4], [f32; 4], [f32; 4]) = (t.into(), u.into(), v.into());
    for k in 0..4 {
        if ok & (1 << k) != 0 && t[k] < hit.t {
            *hit = CpuHit {
                t: t[k],
                slot: p.slot[k],
                u: u[k],
                v: v[k],
            };
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pseudo-random triangles in a box: a soup with many overlapping boxes.
    fn soup(n: usize, seed: u64) -> Vec<[Vec3; 3]> {
        let mut s = seed;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        (0..n)
            .map(|_| {
                let c = Vec3::new(rnd(), rnd(), rnd()) * 2.0;
                let a = Vec3::new(rnd(), rnd(), rnd()) * 0.2;
                let b = Vec3::new(rnd(), rnd(), rnd()) * 0.2;
                [c, c + a, c + b]
            })
            .collect()
    }

    /// Brute force over all slots with the GPU's scalar triangle test: the independent
    /// reference.
    fn brute(s: &SceneBvh, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<(f32, u32)> {
        let mut best: Option<(f32, u32)> = None;
        for (slot, tri) in s.triangles.iter().enumerate() {
            let limit = best.map_or(tmax, |h| h.0);
            let t = tri.intersect(o, d, tmin, limit);
            if t < limit {
                best = Some((t, slot as u32));
            }
        }
        best
    }

    #[test]
    fn closest_hits_and_occlusion_match_brute_force_and_obvhs() {
        let tris = soup(3000, 7);
        let scene = SceneBvh::build(&tris).unwrap();
        let b = CpuBvh::from_scene_bvh(&scene);
        let mut s = 99u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            (s >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let mut hits = 0;
        for i in 0..2000 {
            let o = Vec3::new(rnd(), rnd(), rnd()) * 3.0;
            // every 10th ray axis-aligned, to exercise the safe inverse
            let d = if i % 10 == 0 {
                Vec3::X
            } else {
                Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Y)
            };
            let (tmin, tmax) = (1e-3, if i % 3 == 0 { 1.5 } else { 1e30 });
            let got = b.intersect(o, d, tmin, tmax);
            let want = brute(&scene, o, d, tmin, tmax);
            assert_eq!(got.map(|h| h.t), want.map(|h| h.0), "ray {i}");
            assert_eq!(b.occluded(o, d, tmin, tmax), want.is_some(), "ray {i}");
            let ob = scene.intersect(o, d, tmin, tmax);
            assert_eq!(got.map(|h| h.t), ob.map(|h| h.t), "ray {i} vs obvhs");
            if let (Some(g), Some(h)) = (got, ob) {
                assert_eq!(scene.order[g.slot as usize], h.triangle);
                assert_eq!((g.u, g.v), (h.u, h.v));
                hits += 1;
            }
        }
        assert!(hits > 300, "only {hits} hits: the test rays miss too often");
    }

    /// Triangles at geometrically growing distances: a lopsided tree, deep enough for the
    /// larger traversal stacks.
    #[test]
    fn deep_trees_use_deeper_stacks() {
        let tris: Vec<[Vec3; 3]> = (0..180)
            .map(|i| {
                let x = 1.1f32.powi(i);
                let s = 0.1 * x;
                [
                    Vec3::new(x, -s, -s),
                    Vec3::new(x, s, -s),
                    Vec3::new(x, 0.0, s),
                ]
            })
            .collect();
        let scene = SceneBvh::build(&tris).unwrap();
        let b = CpuBvh::from_scene_bvh(&scene);
        assert!(b.stack_need > 32, "stack_need {}: not deep", b.stack_need);
        for (o, d) in [
            (Vec3::new(-1.0, 0.0, 0.0), Vec3::X),
            (Vec3::new(2.0 * 1.1f32.powi(180), 0.0, 0.0), -Vec3::X),
            (Vec3::new(1.1f32.powi(90) * 1.01, 0.0, 0.0), Vec3::X),
        ] {
            let got = b.intersect(o, d, 0.0, f32::INFINITY).map(|h| h.t);
            assert_eq!(got, brute(&scene, o, d, 0.0, f32::INFINITY).map(|h| h.0));
            assert!(got.is_some());
            assert!(b.occluded(o, d, 0.0, f32::INFINITY));
        }
    }

    #[test]
    fn empty_single_and_refitted_trees() {
        let empty = CpuBvh::from_scene_bvh(&SceneBvh::build(&[]).unwrap());
        assert!(empty.intersect(Vec3::ZERO, Vec3::X, 0.0, 1e30).is_none());
        let one = [[Vec3::ZERO, Vec3::X, Vec3::Y]];
        let mut scene = SceneBvh::build(&one).unwrap();
        let b = CpuBvh::from_scene_bvh(&scene);
        let h = b
            .intersect(Vec3::new(0.2, 0.2, 1.0), Vec3::NEG_Z, 0.0, 1e30)
            .unwrap();
        assert!((h.t - 1.0).abs() < 1e-6 && h.slot == 0);
        assert!(!b.occluded(Vec3::new(0.2, 0.2, 1.0), Vec3::NEG_Z, 0.0, 0.5));
        let moved = [one[0].map(|p| p + Vec3::new(0.0, 0.0, -2.0))];
        scene.refit(&moved).unwrap();
        let b = CpuBvh::from_scene_bvh(&scene);
        let h = b
            .intersect(Vec3::new(0.2, 0.2, 1.0), Vec3::NEG_Z, 0.0, 1e30)
            .unwrap();
        assert!((h.t - 3.0).abs() < 1e-6);
    }
}

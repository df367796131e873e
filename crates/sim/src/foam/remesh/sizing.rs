//! The foam remesher's sizing field: shorter target edges near the Plateau borders.
//!
//! Why: the faces next to a border are flat, so the angle between two films' conormals
//! at the border is off the smooth surfaces' 120° by about the chord angle `h/(2R)` of
//! the first row of faces (`h` their extent across the border, `R` the film's radius of
//! curvature). Plateau's angles converge only with `h` at the border, so that is where
//! the resolution is spent: the target is `f·L` on every border vertex and grows back
//! linearly to `L` over `g·L` of distance,
//!
//! `s(v) = L · min(1, f + (1 − f) · d(v) / (g·L))`,
//!
//! with `d(v)` the shortest path along the mesh's edges to a vertex of a border edge
//! (multi-source Dijkstra; on a well-shaped triangulation within ~15% of the Euclidean
//! distance across the film, which is what the grading needs). The size changes by at
//! most `(1 − f)/g` per unit length, which is what keeps neighbouring triangles of
//! similar size (Dunyach, Vanderhaeghe, Barthe & Botsch 2013, "Adaptive remeshing for
//! real-time mesh deformation", use the same Lipschitz bound on their sizing field).
//! An edge's target is the mean of its two ends' sizes, as in Dunyach et al.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::work::Work;

/// A sheet edge between two border vertices shorter than this fraction of the border
/// target marks two borders that nearly touch (a strip of film awaiting a T1). Measured
/// on HGF's six-bubble sample at refinement 0.55 (1000 steps, damping 2): without the
/// guard the step is set by caps of 178° in such strips (sheet edges of 0.01–0.08 L
/// between two borders), Gershgorin's largest row 4.1e5 against a median of 1.2e3,
/// dt 1.2e-3 at the end (t = 1.47, border angles 1.51°); with it 1.3e5, dt 3.0e-3
/// (t = 2.65, 1.22°). A wider rule (every face with all three corners on borders
/// and an angle under 10°) reached 1.09° there but moved the triple bubble's corners
/// (refinement 0.7) from 0.51° to 1.16° worst; with it 0.5 came out worse (1.92°) and
/// 0.45 tangled (76 intersecting pairs).
pub(super) const STRIP_WIDTH: f64 = 0.25;

/// How the sizing field is shaped: the factor `f` at the borders and the width `g` of
/// the band (in units of the target edge `L`) over which it grows back to 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct BorderSizing {
    pub refinement: f64,
    pub grading: f64,
}

impl BorderSizing {
    /// No refinement: every size is `L` (the remesher's uniform behaviour).
    pub fn is_uniform(&self) -> bool {
        self.refinement == 1.0
    }

    /// Per-vertex target edge lengths (dead vertices get `L`).
    pub fn sizes(&self, w: &Work, target: f64) -> Vec<f64> {
        let nv = w.pos.len();
        if self.is_uniform() {
            return vec![target; nv];
        }
        let distance = border_distance(w);
        let (f, band) = (self.refinement, self.grading * target);
        let mut sizes: Vec<f64> = distance
            .iter()
            .map(|&d| target * (f + (1.0 - f) * (d / band)).min(1.0))
            .collect();
        // The sliver guard: where two borders nearly touch (a sheet edge between two
        // of their vertices far shorter than the border target), the strip of film
        // between them can only be meshed by needles and caps across it, whose
        // cotangents set the automatic step (Gershgorin's bound in `Simulation::
        // stable_dt`); refining the borders there shortens the strip's faces and
        // shrinks its triangles further. Those vertices keep the uniform target.
        let lim = STRIP_WIDTH * f * target;
        for e in w.edges() {
            let (a, b) = (e.a as usize, e.b as usize);
            if e.degree == 2
                && distance[a] == 0.0
                && distance[b] == 0.0
                && w.pos[a].distance_squared(w.pos[b]) < lim * lim
            {
                sizes[a] = target;
                sizes[b] = target;
            }
        }
        sizes
    }
}

/// Edge-path distance from every vertex to the nearest vertex on an edge of three or
/// more faces (infinite where a component has no border).
pub(super) fn border_distance(w: &Work) -> Vec<f64> {
    let nv = w.pos.len();
    let edges = w.edges();
    // CSR adjacency of the live edges.
    let mut start = vec![0usize; nv + 1];
    for e in &edges {
        start[e.a as usize + 1] += 1;
        start[e.b as usize + 1] += 1;
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut nb = vec![0u32; start[nv]];
    for e in &edges {
        for (v, u) in [(e.a, e.b), (e.b, e.a)] {
            nb[fill[v as usize]] = u;
            fill[v as usize] += 1;
        }
    }
    let mut dist = vec![f64::INFINITY; nv];
    // Non-negative f64s order like their bit patterns.
    let mut heap: BinaryHeap<Reverse<(u64, u32)>> = BinaryHeap::new();
    for e in edges.iter().filter(|e| e.degree >= 3) {
        for v in [e.a, e.b] {
            if dist[v as usize] != 0.0 {
                dist[v as usize] = 0.0;
                heap.push(Reverse((0f64.to_bits(), v)));
            }
        }
    }
    while let Some(Reverse((bits, v))) = heap.pop() {
        let d = f64::from_bits(bits);
        if d > dist[v as usize] {
            continue;
        }
        let p = w.pos[v as usize];
        for &u in &nb[start[v as usize]..start[v as usize + 1]] {
            let du = d + p.distance(w.pos[u as usize]);
            if du < dist[u as usize] {
                dist[u as usize] = du;
                heap.push(Reverse((du.to_bits(), u)));
            }
        }
    }
    dist
}

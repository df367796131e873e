//! Isotropic remeshing (Botsch & Kobbelt 2004): keeps the film's
//! triangles near-equilateral while the simulation stretches and squeezes it.
//!
//! Each outer iteration splits edges longer than 4/3·L, collapses edges shorter
//! than 4/5·L, flips edges toward valence 6 and relaxes vertices tangentially.
//! Every operation is guarded so the result is always a valid, manifold mesh with
//! the same genus, orientation and component membership; an operation that would
//! fold a triangle, create a too-long edge or break the link condition is simply
//! skipped (remeshing is a best-effort improvement, never a failure).
//!
//! Per-vertex data (velocity, film thickness, ...) travels through the single
//! blending mechanism of [`VertexAttributes`].

mod locality;
pub mod quality;
mod sizing;

pub use crate::mesh::{Attribute, Channel, TransferRule, VertexAttributes, VertexChannel};
pub use quality::MeshQuality;

use crate::mesh::{
    restoring_scales, EdgeId, FaceId, HalfedgeId, HalfedgeMesh, MeshError, VertexId,
};
use crate::renumber::Renumbering;
use crate::wire::{nearest_wire, Wire};
use glam::DVec3;
use std::time::Instant;

/// Remeshing controls; `Default` is Botsch & Kobbelt's pipeline: 5 rounds of 4/3·L splits,
/// 4/5·L collapses, valence flips and 5 tangential smoothing passes.
#[derive(Clone, Debug, PartialEq)]
pub struct RemeshParams {
    /// Outer iterations of split / collapse / flip / smooth.
    pub iterations: usize,
    /// Target edge length `L`; `None` uses the mesh's mean edge length on entry.
    pub target_edge: Option<f64>,
    /// Tangential relaxation passes per outer iteration.
    pub smoothing_passes: usize,
    /// Fraction of the step toward the area-weighted centroid taken per pass.
    pub smoothing_step: f64,
    /// Curvature-adaptive sizing: edges shrink where the surface bends.
    pub adaptive: bool,
    /// Allowed chord deviation from the surface, as a fraction of `L`, for
    /// adaptive sizing (`L_v = sqrt(6ε/κ − 3ε²)`).
    pub adaptive_error: f64,
    /// Adaptive sizes are clamped to `[min, max] · L`.
    pub adaptive_range: (f64, f64),
    /// Open films on wires: boundary vertices stay put in smoothing (when false
    /// they slide along the boundary). Collapses never pull a boundary vertex
    /// inward either way, and boundary edges are split along the boundary.
    pub pin_boundary: bool,
    /// The wires open films span. A split boundary edge puts its new vertex on the
    /// nearest wire rather than on the chord, so refining never pulls the boundary
    /// off a curved ring; with `pin_boundary` false, sliding boundary vertices are
    /// projected back onto it too. A wire is used only where both ends of the edge
    /// lie within [`WIRE_SNAP`] edge lengths of it (a boundary with no wire near it
    /// keeps chord midpoints). Empty: chord midpoints everywhere.
    pub wires: Vec<Wire>,
    /// Largest change of a triangle's normal a collapse, flip or smoothing move
    /// may cause (degrees); also the largest crease a flip may act across.
    pub max_normal_change_deg: f64,
}

impl Default for RemeshParams {
    fn default() -> Self {
        Self {
            iterations: 5,
            target_edge: None,
            smoothing_passes: 5,
            smoothing_step: 1.0,
            adaptive: false,
            adaptive_error: 0.05,
            adaptive_range: (0.5, 2.0),
            pin_boundary: true,
            wires: Vec::new(),
            max_normal_change_deg: 40.0,
        }
    }
}

/// How far (in lengths of the edge being split) both ends of a boundary edge may
/// be from a wire for the split to snap onto it: generous enough for a wire that
/// moved a little since the vertices were placed, tight enough that a boundary
/// far from every wire is never dragged across the film.
pub const WIRE_SNAP: f64 = 0.25;

/// What remeshing did; the two flags are the `topologyUpdated` /
/// `verticesUpdated` (rebuild connectivity-dependent data vs refresh positions).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RemeshReport {
    pub topology_changed: bool,
    pub positions_changed: bool,
    pub splits: usize,
    pub collapses: usize,
    pub flips: usize,
    /// Smoothing moves skipped because they would fold a triangle.
    pub smoothing_refused: usize,
    /// The target edge length used.
    pub target_edge: f64,
    pub ms: f64,
    /// The whole pass refused because its result would have had faces meeting
    /// (`run::remesh_simulation` with `SimParams::collision_safe`).
    pub pass_refused: bool,
}

/// Remeshes `mesh` in place and compacts it (dense ids, vertices ordered by
/// component; on large meshes, then along a Morton curve so that neighbours stay
/// close in memory). `attrs` must have one value per vertex id
/// (`vertex_capacity()`) and comes back remapped to the compacted ids.
pub fn remesh(
    mesh: &mut HalfedgeMesh,
    attrs: &mut VertexAttributes,
    params: &RemeshParams,
) -> Result<RemeshReport, MeshError> {
    let start = Instant::now();
    attrs.check_len(mesh.vertex_capacity())?;
    for (i, w) in params.wires.iter().enumerate() {
        w.validate()
            .map_err(|e| MeshError::Invalid(format!("remesh wire {i}: {e}")))?;
    }
    let target = params
        .target_edge
        .unwrap_or_else(|| mesh.mean_edge_length());
    let mut report = RemeshReport {
        target_edge: target,
        ..Default::default()
    };
    if !(target.is_finite() && target > 0.0) || mesh.n_faces() == 0 {
        report.ms = start.elapsed().as_secs_f64() * 1e3;
        return Ok(report);
    }
    let conserved_before = conserved_integrals(mesh, attrs);
    let locality = mesh.n_vertices() >= LOCALITY_MIN_VERTICES;
    let mut r = Remesher {
        mesh,
        attrs,
        params,
        cos_max: params.max_normal_change_deg.to_radians().cos(),
        size: Vec::new(),
        target,
        need_mass: false,
        scratch: Vec::new(),
        renumbered_at: 0,
        locality,
        vertex_sums: Default::default(),
    };
    r.need_mass = r.attrs.needs_mass();
    for _ in 0..params.iterations {
        r.update_sizes();
        report.splits += r.split_long();
        r.renumber_if_split(report.splits);
        report.collapses += r.collapse_short();
        r.squeeze_if_collapsed();
        report.flips += r.flip_to_valence();
        for _ in 0..params.smoothing_passes {
            let (moved, refused) = r.smooth();
            report.positions_changed |= moved;
            report.smoothing_refused += refused;
        }
    }
    let renumbered_at = r.renumbered_at;
    report.topology_changed = report.splits + report.collapses + report.flips > 0;
    report.positions_changed |= report.topology_changed;
    if !mesh.is_compact() || report.topology_changed {
        // Vertices appended by splits since the last renumbering would otherwise
        // pile up at the end of the arrays over many remeshings of a large mesh.
        let renumber = locality && report.splits > renumbered_at;
        let map = if renumber {
            locality::compact_for_locality(mesh)
        } else {
            mesh.compact()
        };
        attrs.renumber(&map);
    }
    restore_conserved(mesh, attrs, &conserved_before);
    report.ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(report)
}

/// [`remesh`] on the simulation's compact arrays: builds the halfedge mesh, remeshes
/// and writes dense arrays back (vertices ordered by component, ids unchanged in
/// meaning). Each channel must have one value per position; on error the arrays
/// are untouched.
pub fn remesh_compact(
    positions: &mut Vec<DVec3>,
    triangles: &mut Vec<[u32; 3]>,
    component: &mut Vec<u32>,
    attrs: &mut VertexAttributes<'_>,
    params: &RemeshParams,
) -> Result<RemeshReport, MeshError> {
    let mut mesh = HalfedgeMesh::from_compact(positions, triangles, component)?;
    let report = remesh(&mut mesh, attrs, params)?;
    let (soup, comp) = mesh.to_compact();
    *positions = soup.positions;
    *triangles = soup.triangles;
    *component = comp;
    Ok(report)
}

/// `Σ h·A` per (channel, component) for `Conserved` channels.
fn conserved_integrals(mesh: &HalfedgeMesh, attrs: &VertexAttributes) -> Vec<Vec<f64>> {
    if !attrs
        .channels()
        .any(|c| c.rule() == TransferRule::Conserved)
    {
        return Vec::new();
    }
    let area = vertex_areas(mesh);
    attrs
        .channels()
        .map(|c| {
            let mut sums = vec![0.0; mesh.n_components() as usize];
            if c.rule() == TransferRule::Conserved {
                if let Some(h) = c.densities() {
                    for v in mesh.vertices() {
                        sums[mesh.component(v) as usize] += h[v.idx()] * area[v.idx()];
                    }
                }
            }
            sums
        })
        .collect()
}

fn restore_conserved(mesh: &HalfedgeMesh, attrs: &mut VertexAttributes, before: &[Vec<f64>]) {
    if before.is_empty() {
        return;
    }
    let after = conserved_integrals(mesh, attrs);
    for (ci, c) in attrs.channels_mut().enumerate() {
        if c.rule() != TransferRule::Conserved {
            continue;
        }
        let scale = restoring_scales(&before[ci], &after[ci]);
        // A vector "density" has no single integral to restore; blended only.
        if let Some(h) = c.densities_mut() {
            for v in mesh.vertices() {
                h[v.idx()] *= scale[mesh.component(v) as usize];
            }
        }
    }
}

/// Barycentric vertex areas indexed by vertex id.
fn vertex_areas(mesh: &HalfedgeMesh) -> Vec<f64> {
    let mut area = vec![0.0; mesh.vertex_capacity()];
    for f in mesh.faces() {
        let a = mesh.face_area(f) / 3.0;
        for v in mesh.face_vertices(f) {
            area[v.idx()] += a;
        }
    }
    area
}

/// Renumber between phases once more than `1/RENUMBER_FRACTION` of the vertices
/// were appended by splits: the first iteration on a coarse or stretched mesh
/// splits a fifth of its edges, later ones usually well under one percent.
const RENUMBER_FRACTION: usize = 32;

/// Meshes with fewer vertices are never renumbered: at roughly 140 bytes per
/// vertex (mesh plus smoothing sums) they fit in a 2 MiB L2 cache, where the
/// order of the arrays costs nothing, and their remeshing stays exactly the
/// id-order pipeline.
const LOCALITY_MIN_VERTICES: usize = 16_384;

struct Remesher<'a, 'c> {
    mesh: &'a mut HalfedgeMesh,
    attrs: &'a mut VertexAttributes<'c>,
    params: &'a RemeshParams,
    cos_max: f64,
    /// Per-vertex target length (adaptive sizing); empty when uniform.
    size: Vec<f64>,
    target: f64,
    need_mass: bool,
    /// Reused list of (length² / limit², edge) for the split passes.
    scratch: Vec<(f64, u32)>,
    /// Splits done when the mesh was last renumbered.
    renumbered_at: usize,
    /// The mesh is large enough for renumbering to pay (see [`LOCALITY_MIN_VERTICES`]).
    locality: bool,
    /// Smoothing's per-vertex (area, normal) sums, kept between passes.
    vertex_sums: (Vec<f64>, Vec<DVec3>),
}

impl Remesher<'_, '_> {
    /// Renumbers the mesh for memory locality once the vertices splits appended
    /// since the last renumbering (`splits` counts them cumulatively) are more than
    /// a few percent of the mesh.
    fn renumber_if_split(&mut self, splits: usize) {
        if !self.locality
            || (splits - self.renumbered_at) * RENUMBER_FRACTION <= self.mesh.n_vertices()
        {
            return;
        }
        let map = locality::compact_for_locality(self.mesh);
        self.remap(&map);
        self.renumbered_at = splits;
    }

    /// Squeezes out the holes collapses left once they are more than a few
    /// percent of the arrays: the first iteration typically collapses a quarter
    /// of the vertices, and flipping and every smoothing pass would otherwise
    /// stream the dead slots through the cache. Collapses leave neighbours where
    /// they were, so the order-preserving [`HalfedgeMesh::compact`] suffices. The
    /// later phases depend only on the relative order of ids, which it keeps for
    /// a single bubble, so this changes no result there and is done at every size.
    fn squeeze_if_collapsed(&mut self) {
        let dead = self.mesh.vertex_capacity() - self.mesh.n_vertices();
        if dead * RENUMBER_FRACTION <= self.mesh.n_vertices() {
            return;
        }
        let map = self.mesh.compact();
        self.remap(&map);
    }

    /// Carries the attributes and sizes through a compaction.
    fn remap(&mut self, map: &Renumbering) {
        self.attrs.renumber(map);
        if !self.size.is_empty() {
            map.apply_in_place(&mut self.size);
        }
    }

    fn update_sizes(&mut self) {
        if self.params.adaptive {
            self.size = sizing::vertex_sizes(
                self.mesh,
                self.target,
                self.params.adaptive_error * self.target,
                self.params.adaptive_range,
            );
        }
    }

    #[inline]
    fn edge_target(&self, a: VertexId, b: VertexId) -> f64 {
        if self.size.is_empty() {
            self.target
        } else {
            0.5 * (self.size[a.idx()] + self.size[b.idx()])
        }
    }

    fn mass_weights(&self, a: VertexId, b: VertexId) -> (f64, f64) {
        if !self.need_mass {
            return (0.5, 0.5);
        }
        let (ma, mb) = (self.mesh.vertex_area(a), self.mesh.vertex_area(b));
        if ma + mb > 0.0 {
            (ma / (ma + mb), mb / (ma + mb))
        } else {
            (0.5, 0.5)
        }
    }

    /// Splits long edges longest first, in passes over the edges existing at the
    /// start of each pass. Longest-first bisection keeps the medians it creates
    /// shorter than the split edge (≤ √3/2 of it), so it terminates; splitting in
    /// arbitrary order can refine a fan of needles forever.
    fn split_long(&mut self) -> usize {
        let mut n = 0;
        let mut long = std::mem::take(&mut self.scratch);
        for _pass in 0..32 {
            long.clear();
            for e in 0..self.mesh.edge_capacity() {
                let id = EdgeId(e as u32);
                if !self.mesh.edge_is_live(id) {
                    continue;
                }
                let [a, b] = self.mesh.edge_vertices(id);
                let hi = 4.0 / 3.0 * self.edge_target(a, b);
                let d2 = self
                    .mesh
                    .position(a)
                    .distance_squared(self.mesh.position(b));
                if d2 > hi * hi {
                    long.push((d2 / (hi * hi), e as u32));
                }
            }
            if long.is_empty() {
                break;
            }
            long.sort_unstable_by(|x, y| y.0.total_cmp(&x.0));
            for &(_, e) in &long {
                let id = EdgeId(e);
                let [a, b] = self.mesh.edge_vertices(id);
                let w = self.mass_weights(a, b);
                let on_wire = if self.mesh.is_boundary_edge(id) {
                    self.wire_point(self.mesh.position(a), self.mesh.position(b))
                } else {
                    None
                };
                let m = self.mesh.split_edge(id);
                if let Some(q) = on_wire {
                    self.move_split_vertex(m, q);
                }
                self.attrs.push_blend(a.0, b.0, (0.5, 0.5), w);
                if !self.size.is_empty() {
                    let s = 0.5 * (self.size[a.idx()] + self.size[b.idx()]);
                    self.size.push(s);
                }
                n += 1;
            }
        }
        self.scratch = long;
        n
    }

    /// Where a split of boundary edge `a`–`b` should put its vertex: the point of
    /// the nearest wire closest to the chord midpoint, if that wire runs through
    /// both ends (see [`WIRE_SNAP`]).
    fn wire_point(&self, a: DVec3, b: DVec3) -> Option<DVec3> {
        let len = a.distance(b);
        let (wire, d) = nearest_wire(&self.params.wires, a, b)?;
        if d > WIRE_SNAP * len {
            return None;
        }
        let mid = 0.5 * (a + b);
        let q = wire.closest_point(mid);
        (q.is_finite() && q.distance(mid) <= 0.5 * len).then_some(q)
    }

    /// Moves the fresh split vertex `m` (at its chord midpoint) to `q` on the wire
    /// unless that would fold one of its triangles; the few it cannot move stay on
    /// the chord, which is still on the film.
    fn move_split_vertex(&mut self, m: VertexId, q: DVec3) {
        let mesh = &*self.mesh;
        let p = mesh.position(m);
        let ok = mesh.outgoing(m).all(|g| {
            if mesh.is_boundary_halfedge(g) {
                return true;
            }
            let (pw, px) = (
                mesh.position(mesh.head(g)),
                mesh.position(mesh.head(mesh.next(g))),
            );
            self.normal_ok((pw - p).cross(px - p), (pw - q).cross(px - q))
        });
        if ok {
            self.mesh.set_position(m, q);
        }
    }

    fn collapse_short(&mut self) -> usize {
        let mut n = 0;
        for e in 0..self.mesh.edge_capacity() {
            let id = EdgeId(e as u32);
            if !self.mesh.edge_is_live(id) {
                continue;
            }
            let [a, b] = self.mesh.edge_vertices(id);
            let l = self.edge_target(a, b);
            let lo = 0.8 * l;
            let (pa, pb) = (self.mesh.position(a), self.mesh.position(b));
            if pa.distance_squared(pb) >= lo * lo {
                continue;
            }
            let h = id.halfedge();
            let boundary_edge = self.mesh.is_boundary_edge(id);
            let (ab, bb) = (
                self.mesh.is_boundary_vertex(a),
                self.mesh.is_boundary_vertex(b),
            );
            // Candidates (halfedge whose tail goes, kept position, linear weights).
            let mid = 0.5 * (pa + pb);
            let candidates: [(HalfedgeId, DVec3, (f64, f64)); 2] = if boundary_edge {
                [(h, pb, (0.0, 1.0)), (h.twin(), pa, (0.0, 1.0))]
            } else if ab && bb {
                continue;
            } else if ab {
                [
                    (h.twin(), pa, (0.0, 1.0)),
                    (HalfedgeId::INVALID, pa, (0.0, 1.0)),
                ]
            } else if bb {
                [(h, pb, (0.0, 1.0)), (HalfedgeId::INVALID, pb, (0.0, 1.0))]
            } else {
                [(h, mid, (0.5, 0.5)), (h.twin(), mid, (0.5, 0.5))]
            };
            for (g, p, lin) in candidates {
                if !g.is_valid()
                    || !self.mesh.can_collapse(g)
                    || !self.collapse_is_safe(g, p, 4.0 / 3.0 * l)
                {
                    continue;
                }
                let (gone, kept) = (self.mesh.tail(g), self.mesh.head(g));
                let w = self.mass_weights(gone, kept);
                self.attrs.set_blend(kept.0, gone.0, kept.0, lin, w);
                if !self.size.is_empty() {
                    self.size[kept.idx()] = self.size[kept.idx()].min(self.size[gone.idx()]);
                }
                self.mesh.collapse_edge(g, p);
                n += 1;
                break;
            }
        }
        n
    }

    /// Geometric guard for collapsing `h` to `p`: no resulting edge longer than
    /// `hi`, no surviving triangle turned by more than the allowed angle or
    /// made degenerate.
    fn collapse_is_safe(&self, h: HalfedgeId, p: DVec3, hi: f64) -> bool {
        let m = &*self.mesh;
        let (a, b) = (m.tail(h), m.head(h));
        let (f0, f1) = (m.face(h), m.face(h.twin()));
        let hi2 = hi * hi;
        for (v, other) in [(a, b), (b, a)] {
            for g in m.outgoing(v) {
                let w = m.head(g);
                if w != other && m.position(w).distance_squared(p) > hi2 {
                    return false;
                }
                let f = m.face(g);
                if !f.is_valid() || f == f0 || f == f1 {
                    continue;
                }
                // Triangle (v, w, x) with v moved to p.
                let x = m.head(m.next(g));
                let (pw, px) = (m.position(w), m.position(x));
                let old = (pw - m.position(v)).cross(px - m.position(v));
                let new = (pw - p).cross(px - p);
                if !self.normal_ok(old, new) {
                    return false;
                }
                // Do not sharpen the crease with the face across the far edge past 90°
                // (creases accumulating over many remeshings would become folds).
                let far = m.face(m.next(g).twin());
                if far.is_valid() && far != f0 && far != f1 {
                    let nf = m.face_area_vector(far);
                    let (od, nd) = (unit_dot(old, nf), unit_dot(new, nf));
                    if nd < od.min(0.0) {
                        return false;
                    }
                }
            }
        }
        true
    }

    /// `new` is a usable replacement for triangle normal `old` (both unnormalised).
    #[inline]
    fn normal_ok(&self, old: DVec3, new: DVec3) -> bool {
        let (lo, ln) = (old.length_squared(), new.length_squared());
        if ln <= 1e-24 * self.target.powi(4) {
            return false;
        }
        let d = old.dot(new);
        d > 0.0 && d * d >= self.cos_max * self.cos_max * lo * ln
    }

    fn flip_to_valence(&mut self) -> usize {
        let mut n = 0;
        for e in 0..self.mesh.edge_capacity() {
            let id = EdgeId(e as u32);
            if !self.mesh.edge_is_live(id) || self.mesh.is_boundary_edge(id) {
                continue;
            }
            let m = &*self.mesh;
            let h = id.halfedge();
            let t = h.twin();
            let (a, b) = (m.tail(h), m.tail(t));
            let c = m.tail(m.prev(h));
            let d = m.tail(m.prev(t));
            let target = |v: VertexId| if m.is_boundary_vertex(v) { 4i64 } else { 6 };
            let dev = |v: VertexId, delta: i64| (m.valence(v) as i64 + delta - target(v)).abs();
            let before = dev(a, 0) + dev(b, 0) + dev(c, 0) + dev(d, 0);
            let after = dev(a, -1) + dev(b, -1) + dev(c, 1) + dev(d, 1);
            if after >= before || !m.can_flip(id) {
                continue;
            }
            let [pa, pb, pc, pd] = [a, b, c, d].map(|v| m.position(v));
            let old0 = (pb - pa).cross(pc - pa); // (a, b, c)
            let old1 = (pa - pb).cross(pd - pb); // (b, a, d)
            let new0 = (pa - pc).cross(pd - pc); // (c, a, d)
            let new1 = (pb - pd).cross(pc - pd); // (d, b, c)
            let ok = self.normal_ok(old0, old1)
                && self.normal_ok(new0, new1)
                && self.normal_ok(old0, new0)
                && self.normal_ok(old0, new1)
                && self.normal_ok(old1, new0)
                && self.normal_ok(old1, new1)
                && not_needle(pc, pa, pd)
                && not_needle(pd, pb, pc);
            if ok {
                self.mesh.flip_edge(id);
                n += 1;
            }
        }
        n
    }

    /// One Gauss–Seidel pass of tangential relaxation toward the centroid of the
    /// neighbours weighted by their vertex areas. Returns (anything moved,
    /// moves refused because they would fold a triangle).
    fn smooth(&mut self) -> (bool, usize) {
        let nv = self.mesh.vertex_capacity();
        // Reused across passes: fresh multi-megabyte buffers would be page-faulted
        // in on every pass of a large mesh.
        let (mut area, mut normal) = std::mem::take(&mut self.vertex_sums);
        area.clear();
        area.resize(nv, 0.0);
        normal.clear();
        normal.resize(nv, DVec3::ZERO);
        for f in 0..self.mesh.face_capacity() {
            let f = FaceId(f as u32);
            if !self.mesh.face_is_live(f) {
                continue;
            }
            let vs = self.mesh.face_vertices(f);
            let [pa, pb, pc] = vs.map(|v| self.mesh.position(v));
            let n = (pb - pa).cross(pc - pa);
            let a = n.length() / 6.0;
            for v in vs {
                area[v.idx()] += a;
                normal[v.idx()] += n;
            }
        }
        let step = self.params.smoothing_step;
        let (mut moved, mut refused) = (false, 0);
        for (vi, vertex_normal) in normal.iter().enumerate() {
            let v = VertexId(vi as u32);
            if !self.mesh.vertex_is_live(v) {
                continue;
            }
            let m = &*self.mesh;
            let p = m.position(v);
            let boundary = m.is_boundary_vertex(v);
            let mut delta = if boundary {
                if self.params.pin_boundary {
                    continue;
                }
                // Slide along the boundary toward the middle of its two boundary neighbours.
                let out = m.vertex_halfedge(v);
                let prev = m.tail(m.prev(out));
                let next = m.head(out);
                let (q0, q1) = (m.position(prev), m.position(next));
                let tangent = (q1 - q0).normalize_or_zero();
                let d = 0.5 * (q0 + q1) - p;
                let slide = tangent * (tangent.dot(d) * step);
                // Back onto the wire the boundary is meant to follow.
                match nearest_wire(&self.params.wires, p, p) {
                    Some((w, dist)) if dist <= WIRE_SNAP * self.target => {
                        w.closest_point(p + slide) - p
                    }
                    _ => slide,
                }
            } else {
                let (mut sum, mut wsum) = (DVec3::ZERO, 0.0);
                for w in m.neighbors(v) {
                    let aw = area[w.idx()];
                    sum += aw * m.position(w);
                    wsum += aw;
                }
                if wsum <= 0.0 {
                    continue;
                }
                let d = sum / wsum - p;
                let n = vertex_normal.normalize_or_zero();
                d - n * n.dot(d)
            };
            if !boundary {
                delta *= step;
            }
            if delta.length_squared() <= 1e-30 * self.target * self.target {
                continue;
            }
            let q = p + delta;
            let safe = m.outgoing(v).all(|g| {
                if m.is_boundary_halfedge(g) {
                    return true;
                }
                let (pw, px) = (m.position(m.head(g)), m.position(m.head(m.next(g))));
                let (old, new) = ((pw - p).cross(px - p), (pw - q).cross(px - q));
                if !self.normal_ok(old, new) {
                    return false;
                }
                // Creases with the far face and with the next face around v must not
                // sharpen past 90° (the next face moves too: compare moved to moved).
                let far = m.face(m.next(g).twin());
                let crease_ok = |o: DVec3, n: DVec3, ref_old: DVec3, ref_new: DVec3| {
                    unit_dot(n, ref_new) >= unit_dot(o, ref_old).min(0.0)
                };
                if far.is_valid() {
                    let nf = m.face_area_vector(far);
                    if !crease_ok(old, new, nf, nf) {
                        return false;
                    }
                }
                let g2 = m.next(g.twin());
                if !m.is_boundary_halfedge(g2) {
                    let (pw2, px2) = (m.position(m.head(g2)), m.position(m.head(m.next(g2))));
                    let (old2, new2) = ((pw2 - p).cross(px2 - p), (pw2 - q).cross(px2 - q));
                    if !crease_ok(old, new, old2, new2) {
                        return false;
                    }
                }
                true
            });
            if safe {
                self.mesh.set_position(v, q);
                moved = true;
            } else {
                refused += 1;
            }
        }
        self.vertex_sums = (area, normal);
        (moved, refused)
    }
}

#[inline]
fn unit_dot(a: DVec3, b: DVec3) -> f64 {
    let l = (a.length_squared() * b.length_squared()).sqrt();
    if l > 0.0 {
        a.dot(b) / l
    } else {
        1.0
    }
}

/// Rejects slivers: area at least a tiny fraction of the longest edge squared.
#[inline]
fn not_needle(a: DVec3, b: DVec3, c: DVec3) -> bool {
    let l2 = (b - a)
        .length_squared()
        .max((c - b).length_squared())
        .max((a - c).length_squared());
    (b - a).cross(c - a).length() > 1e-3 * l2
}

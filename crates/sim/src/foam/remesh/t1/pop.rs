//! Vertex popping: a vertex where the region structure is not a Plateau junction is
//! split in two, pulling one region's films off it, as LosTopos's
//! `T1Transition::t1_pass` does in HGF (`LosTopos3D/t1transition.cpp`,
//! `triangulate_popped_vertex`).
//!
//! Popping region `A` off vertex `x` makes two vertices: `a` takes every face at `x`
//! that has `A` on a side, `b` every other face. Along each edge `x–v` that has `A`'s
//! films on it, the two films of `A` there separate `A` from an "upper" and a "lower"
//! region (looking down the edge); where these differ, the gap between `a` and `b` is
//! closed by a new face `(a, b, v)` between them. Every region stays closed by
//! construction; the new faces are the small film (on an edge of four faces: the
//! film between the two regions next to `A`) or the short border that now separates
//! the regions that were touching only at `x`.
//!
//! Direction: HGF uses the difference of the centroids of the two face sets; here it
//! is the one the issue asks for, the difference of the surface-tension pulls
//! (`−∂area/∂x`) of `A`'s films and of the others, so `a` moves where `A`'s films pull
//! and `b` where the rest do. HGF tries every non-adjacent region pair and keeps the
//! pops that lower the area (its `m_pull_apart_distance` is 0.002 absolute); here every
//! region at the vertex is tried and the pop kept that leaves the fewest invalid
//! junctions around it, then the one that lowers the area most, and only if it stays
//! closed and crosses nothing (HGF's pseudo-motion collision tests, done here as the
//! exact intersection test of the new faces).

use glam::DVec3;

use super::super::work::Work;
use super::local::{area, crosses, is_defect, locally_closed, regions_at, tension_pull, Journal};
use crate::mesh::VertexAttributes;

/// Splits `x`, pulling `region`'s films along `dir` by `delta` (and the rest
/// against it). Returns the two new vertices; the edit is recorded in `journal`.
pub(super) fn pop_vertex(
    w: &mut Work,
    attrs: &mut VertexAttributes,
    x: u32,
    region: u32,
    dir: DVec3,
    delta: f64,
    journal: &mut Journal,
) -> [u32; 2] {
    let p = w.pos[x as usize];
    let comp = w.component[x as usize];
    let a = w.add_vertex(p + dir * delta, comp);
    attrs.push_blend(x, x, (0.5, 0.5), (0.5, 0.5));
    let b = w.add_vertex(p - dir * delta, comp);
    attrs.push_blend(x, x, (0.5, 0.5), (0.5, 0.5));
    journal.verts_added.extend([a, b]);
    // The gap faces, from the edges at `x` before they change.
    let mut fills: Vec<([u32; 3], [u32; 2])> = Vec::new();
    for (v, _) in w.neighbors(x) {
        let (mut upper, mut lower) = (None, None);
        for f in w.edge_faces(x, v) {
            let l = w.labels[f as usize];
            if l[0] != region && l[1] != region {
                continue;
            }
            let t = w.tris[f as usize];
            let k = t.iter().position(|&u| u == x).unwrap();
            let oriented = t[(k + 1) % 3] == v;
            let other = if l[0] == region { l[1] } else { l[0] };
            if (l[0] == region) == oriented {
                upper = Some(other);
            } else {
                lower = Some(other);
            }
        }
        if let (Some(u), Some(lo)) = (upper, lower) {
            if u != lo {
                fills.push(([a, b, v], [lo, u]));
            }
        }
    }
    for f in w.vfaces[x as usize].clone() {
        let label = w.labels[f as usize];
        let to = if label.contains(&region) { a } else { b };
        let t = w.tris[f as usize].map(|u| if u == x { to } else { u });
        journal.kill(w, f);
        journal.add(w, t, label);
    }
    for (t, label) in fills {
        journal.add(w, t, label);
    }
    journal.kill_vertex(w, x);
    [a, b]
}

/// The direction that pulls `region`'s films at `x` apart from the others: the
/// difference of their surface-tension pulls, or of their faces' centroids where the
/// pulls cancel.
pub(super) fn pull_direction(w: &Work, x: u32, region: u32) -> Option<DVec3> {
    let (mut fa, mut fb) = (DVec3::ZERO, DVec3::ZERO);
    let (mut ca, mut cb, mut na, mut nb) = (DVec3::ZERO, DVec3::ZERO, 0.0, 0.0);
    for &f in &w.vfaces[x as usize] {
        let c = w.tris[f as usize]
            .iter()
            .map(|&v| w.pos[v as usize])
            .sum::<DVec3>()
            / 3.0;
        if w.labels[f as usize].contains(&region) {
            fa += tension_pull(w, f, x);
            ca += c;
            na += 1.0;
        } else {
            fb += tension_pull(w, f, x);
            cb += c;
            nb += 1.0;
        }
    }
    if na == 0.0 || nb == 0.0 {
        return None;
    }
    let d = fa - fb;
    let scale = fa.length() + fb.length();
    if d.length() > 1e-6 * scale {
        return Some(d.normalize());
    }
    (ca / na - cb / nb).try_normalize()
}

/// A pop that was tried and can be applied.
struct Candidate {
    region: u32,
    dir: DVec3,
    /// Invalid junctions left at the new vertices and the old neighbours.
    defects: usize,
    /// Area released (HGF's tendency).
    release: f64,
}

/// A pop done: the region pulled off, the faces removed and added, and the two
/// vertices `x` became (the new border or film edge between them).
pub(super) struct Popped {
    pub region: u32,
    pub removed: usize,
    pub added: usize,
    pub verts: [u32; 2],
}

/// Resolves the invalid junction at `x` by the best pop (see the module notes), or
/// `None` when no pop stays closed and crossing-free (then nothing changed).
pub(super) fn resolve(
    w: &mut Work,
    attrs: &mut VertexAttributes,
    x: u32,
    delta: f64,
) -> Option<Popped> {
    let around: Vec<u32> = w.neighbors(x).iter().map(|e| e.0).collect();
    let nearest = around
        .iter()
        .map(|&u| w.pos[u as usize].distance(w.pos[x as usize]))
        .fold(f64::INFINITY, f64::min);
    let delta = delta.min(0.25 * nearest);
    let before = w.vfaces[x as usize].clone();
    let area_before = area(w, &before);
    let mut best: Option<Candidate> = None;
    for region in regions_at(w, x) {
        let Some(dir) = pull_direction(w, x, region) else {
            continue;
        };
        let mut j = Journal::default();
        let [a, b] = pop_vertex(w, attrs, x, region, dir, delta, &mut j);
        let ok = locally_closed(w, &[a, b]) && !crosses(w, &j.added);
        if ok {
            let defects = [a, b]
                .iter()
                .chain(&around)
                .filter(|&&v| is_defect(w, v))
                .count();
            let release = area_before - area(w, &j.added);
            let better = match &best {
                None => true,
                Some(c) => (defects, -release) < (c.defects, -c.release),
            };
            if better {
                best = Some(Candidate {
                    region,
                    dir,
                    defects,
                    release,
                });
            }
        }
        j.undo(w);
    }
    let c = best?;
    let mut j = Journal::default();
    let verts = pop_vertex(w, attrs, x, c.region, c.dir, delta, &mut j);
    Some(Popped {
        region: c.region,
        removed: j.killed.len(),
        added: j.added.len(),
        verts,
    })
}

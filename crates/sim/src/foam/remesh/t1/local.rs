//! What the T1 operations ask of a vertex's neighbourhood in the editable foam
//! ([`Work`]): its regions and which of them share a film there, whether it is a
//! valid Plateau junction, whether an edit left every region closed around it, and
//! whether an edit's new faces cross anything. Plus the journal that undoes an edit.

use glam::DVec3;

use super::super::work::Work;
use crate::foam::intersect::triangles_intersect;

/// The regions of the faces around `v`, sorted.
pub(super) fn regions_at(w: &Work, v: u32) -> Vec<u32> {
    let mut r: Vec<u32> = w.vfaces[v as usize]
        .iter()
        .flat_map(|&f| w.labels[f as usize])
        .collect();
    r.sort_unstable();
    r.dedup();
    r
}

/// The unordered label pairs of the faces around `v` (the region pairs that share a
/// film at `v`), sorted.
pub(super) fn films_at(w: &Work, v: u32) -> Vec<[u32; 2]> {
    let mut p: Vec<[u32; 2]> = w.vfaces[v as usize]
        .iter()
        .map(|&f| pair(w.labels[f as usize]))
        .collect();
    p.sort_unstable();
    p.dedup();
    p
}

#[inline]
pub(super) fn pair([a, b]: [u32; 2]) -> [u32; 2] {
    [a.min(b), a.max(b)]
}

/// Whether `v` is not a valid Plateau junction: an edge of four or more faces, more
/// than four borders, more than four regions, or two of its regions that share no
/// film there (in contact only at the vertex). Vertices on a rim (an edge with one
/// face: open films) are left alone.
pub(super) fn is_defect(w: &Work, v: u32) -> bool {
    if !w.vert_live[v as usize] || w.vfaces[v as usize].is_empty() {
        return false;
    }
    let nb = w.neighbors(v);
    if nb.iter().any(|e| e.1 == 1) {
        return false;
    }
    if nb.iter().any(|e| e.1 >= 4) || nb.iter().filter(|e| e.1 == 3).count() > 4 {
        return true;
    }
    let regions = regions_at(w, v);
    if regions.len() > 4 {
        return true;
    }
    let films = films_at(w, v);
    films.len() != regions.len() * (regions.len() - 1) / 2
}

/// Whether every region stays closed at the edges around `verts`: each directed
/// edge a region sees (outward along a face's winding for `label[0]`, inward for
/// `label[1]`) is matched by its reverse.
pub(super) fn locally_closed(w: &Work, verts: &[u32]) -> bool {
    let mut counts: Vec<([u32; 3], i32)> = Vec::new();
    for &v in verts {
        for &f in &w.vfaces[v as usize] {
            let t = w.tris[f as usize];
            let [a, b] = w.labels[f as usize];
            for k in 0..3 {
                let (p, q) = (t[k], t[(k + 1) % 3]);
                if p != v && q != v {
                    continue;
                }
                let s = if p < q { 1 } else { -1 };
                let key = |r: u32| [p.min(q), p.max(q), r];
                counts.push((key(a), s));
                counts.push((key(b), -s));
            }
        }
    }
    counts.sort_unstable_by_key(|c| c.0);
    let mut i = 0;
    while i < counts.len() {
        let mut j = i;
        let mut sum = 0;
        while j < counts.len() && counts[j].0 == counts[i].0 {
            sum += counts[j].1;
            j += 1;
        }
        // Each face at an edge next to two of `verts` is counted twice: still 0.
        if sum != 0 {
            return false;
        }
        i = j;
    }
    true
}

/// Whether any of `faces` (live) crosses another live face, by the exact rule of
/// [`triangles_intersect`] (faces sharing vertices only count beyond them).
pub(super) fn crosses(w: &Work, faces: &[u32]) -> bool {
    let bbox = |f: u32| {
        let p = w.tris[f as usize].map(|v| w.pos[v as usize]);
        (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]))
    };
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let boxes: Vec<(u32, DVec3, DVec3)> = faces
        .iter()
        .filter(|&&f| w.face_live[f as usize])
        .map(|&f| {
            let (a, b) = bbox(f);
            lo = lo.min(a);
            hi = hi.max(b);
            (f, a, b)
        })
        .collect();
    for (t, g) in w.live_faces() {
        let (glo, ghi) = bbox(g as u32);
        if !(glo.cmple(hi).all() && lo.cmple(ghi).all()) {
            continue;
        }
        for &(f, flo, fhi) in &boxes {
            if f == g as u32 || !(glo.cmple(fhi).all() && flo.cmple(ghi).all()) {
                continue;
            }
            if triangles_intersect(&w.pos, w.tris[f as usize], *t) {
                return true;
            }
        }
    }
    false
}

/// `−∂(area)/∂x` of face `f` at its vertex `x`: the surface-tension pull of the face
/// on that vertex (towards the opposite edge, perpendicular to it, |edge|/2 long).
pub(super) fn tension_pull(w: &Work, f: u32, x: u32) -> DVec3 {
    let t = w.tris[f as usize];
    let k = t.iter().position(|&v| v == x).unwrap_or(0);
    let (p, q) = (
        w.pos[t[(k + 1) % 3] as usize],
        w.pos[t[(k + 2) % 3] as usize],
    );
    let e = q - p;
    let r = w.pos[x as usize] - p;
    let l2 = e.length_squared();
    if l2 <= 0.0 {
        return DVec3::ZERO;
    }
    let h = r - e * (r.dot(e) / l2);
    -h.normalize_or_zero() * (0.5 * l2.sqrt())
}

/// Total area of the live `faces`.
pub(super) fn area(w: &Work, faces: &[u32]) -> f64 {
    faces
        .iter()
        .filter(|&&f| w.face_live[f as usize])
        .map(|&f| 0.5 * w.face_area_vector(f).length())
        .sum()
}

/// What one edit did, so that it can be taken back.
#[derive(Default)]
pub(super) struct Journal {
    pub killed: Vec<u32>,
    pub added: Vec<u32>,
    pub verts_added: Vec<u32>,
    pub verts_killed: Vec<u32>,
}

impl Journal {
    pub fn kill(&mut self, w: &mut Work, f: u32) {
        w.kill_face(f);
        self.killed.push(f);
    }

    pub fn add(&mut self, w: &mut Work, t: [u32; 3], label: [u32; 2]) -> u32 {
        let f = w.add_face(t, label);
        self.added.push(f);
        f
    }

    pub fn kill_vertex(&mut self, w: &mut Work, v: u32) {
        w.vert_live[v as usize] = false;
        self.verts_killed.push(v);
    }

    /// Restores the faces and vertices as they were (vertices added stay, dead).
    pub fn undo(self, w: &mut Work) {
        for &f in self.added.iter().rev() {
            w.kill_face(f);
        }
        for &f in &self.killed {
            w.face_live[f as usize] = true;
            for v in w.tris[f as usize] {
                w.vfaces[v as usize].push(f);
            }
        }
        for &v in &self.verts_added {
            w.vert_live[v as usize] = false;
        }
        for &v in &self.verts_killed {
            w.vert_live[v as usize] = true;
        }
    }
}

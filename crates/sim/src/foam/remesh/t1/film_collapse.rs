//! The inverse swap ("H → I"): a film that has shrunk to a small triangle between
//! three corners vanishes, and the vertex where its five regions then meet is split
//! by the pop into the border the foam prefers.
//!
//! A swap ([`super::border_collapse`]) replaces a short border `A, B, C` by a
//! triangular film `D|E`. Where the foam prefers the old neighbours (a degenerate
//! start such as a lattice's four cells on an edge, or a swap made while the films
//! still moved), that film shrinks again. Its three borders then become short, but no
//! swap can take one of them alone: each corner of the film already has both `D` and
//! `E`, so swapping a side would make a second `D|E` contact. HGF gets out of it the
//! way it gets in: LosTopos collapses the short edges like any others and `t1_pass`
//! pops the vertex left. Here the film collapses to its centroid in one edit (the
//! faces with two of its corners go, the others follow their corner), leaving a
//! vertex with the five regions `A … E` where `D` and `E` share no film: an invalid
//! junction, which [`super::pop::resolve`] splits along the strongest pull (pulling
//! `D` or `E` off re-creates the border `A, B, C` across their old film).
//!
//! Refused (nothing changes) when an edge at the merged vertex would carry more than
//! three faces, two faces would coincide, a region would not close, or a new face
//! would cross another one.

use glam::DVec3;

use super::super::work::Work;
use super::local::{crosses, locally_closed, pair, Journal};
use crate::mesh::VertexAttributes;

/// The live faces of `w` (below `before`: not made by this pass) that are a whole
/// film: all three edges Plateau borders (three faces), each shorter than
/// `short(film)` for the face's (sorted) regions.
pub(super) fn small_films(w: &Work, before: usize, short: impl Fn([u32; 2]) -> f64) -> Vec<u32> {
    let mut out = Vec::new();
    for f in 0..before.min(w.tris.len()) {
        if !w.face_live[f] {
            continue;
        }
        let t = w.tris[f];
        let short = short(pair(w.labels[f]));
        let small = (0..3).all(|k| {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            w.pos[a as usize].distance(w.pos[b as usize]) < short && w.edge_faces(a, b).len() == 3
        });
        if small {
            out.push(f as u32);
        }
    }
    out
}

/// Collapses the triangular film `f` to its centroid. Returns the merged vertex and
/// the journal of the edit (to undo it if the pop that should follow is refused), or
/// `None` (nothing changed).
pub(super) fn collapse_film(
    w: &mut Work,
    attrs: &mut VertexAttributes,
    f: u32,
) -> Option<(u32, Journal)> {
    if !w.face_live[f as usize] {
        return None;
    }
    let s = w.tris[f as usize];
    collapse_to_centroid(w, attrs, &s, 3)
}

/// Collapses the vertices `s` (a film's corners, a border's vertices) to their
/// centroid: the faces with two or more of them go, the others follow their vertex.
/// Refused (`None`, nothing changed) when an edge at the merged vertex would carry
/// more than `max_faces` faces, two faces would coincide, a region would not close
/// or a new face would cross another one.
pub(super) fn collapse_to_centroid(
    w: &mut Work,
    attrs: &mut VertexAttributes,
    s: &[u32],
    max_faces: u32,
) -> Option<(u32, Journal)> {
    let in_s = |v: u32| s.contains(&v);
    let mut touching: Vec<u32> = s
        .iter()
        .flat_map(|&v| w.vfaces[v as usize].clone())
        .collect();
    touching.sort_unstable();
    touching.dedup();
    let (gone, kept): (Vec<u32>, Vec<u32>) = touching
        .into_iter()
        .partition(|&g| w.tris[g as usize].iter().filter(|&&u| in_s(u)).count() >= 2);
    let x_pos = s.iter().map(|&v| w.pos[v as usize]).sum::<DVec3>() / s.len() as f64;
    let comp = w.component[s[0] as usize];
    let mut journal = Journal::default();
    // The attributes of the merged vertex: the running mean of the vertices.
    let mut x = s[0];
    for (k, &v) in s.iter().enumerate().skip(1) {
        if k > 1 {
            w.vert_live[x as usize] = false;
        }
        let wk = 1.0 / (k + 1) as f64;
        let y = w.add_vertex(x_pos, comp);
        attrs.push_blend(x, v, (1.0 - wk, wk), (1.0 - wk, wk));
        journal.verts_added.push(y);
        x = y;
    }
    let faces_removed = gone.len();
    for &g in &gone {
        journal.kill(w, g);
    }
    for &g in &kept {
        let t = w.tris[g as usize].map(|u| if in_s(u) { x } else { u });
        let l = w.labels[g as usize];
        journal.kill(w, g);
        journal.add(w, t, l);
    }
    for &v in s {
        journal.kill_vertex(w, v);
    }
    let around: Vec<u32> = w.neighbors(x).iter().map(|e| e.0).collect();
    let mut sets: Vec<[u32; 3]> = journal
        .added
        .iter()
        .map(|&g| {
            let mut t = w.tris[g as usize];
            t.sort_unstable();
            t
        })
        .collect();
    sets.sort_unstable();
    let duplicate = sets.windows(2).any(|p| p[0] == p[1]);
    let fine = !duplicate
        && faces_removed > 0
        && w.neighbors(x).iter().all(|e| e.1 <= max_faces)
        && locally_closed(w, &[x])
        && locally_closed(w, &around)
        && !crosses(w, &journal.added);
    if !fine {
        journal.undo(w);
        return None;
    }
    Some((x, journal))
}

//! The T1 itself, in 3D: a Plateau border that has become too short vanishes and a
//! small triangular film appears in its place, the "I → H" neighbour swap of foam
//! coarsening (Weaire & Hutzler, *The Physics of Foams*, §8).
//!
//! A border between corners `p` and `q` carries three films `A|B`, `B|C`, `C|A`; the
//! corner `p` has a fourth region `D`, `q` a fourth `E`, and `D` and `E` do not
//! touch. HGF reaches the swap in two steps (LosTopos collapses the short edge like
//! any other, then `t1_pass` pops the vertex where `D` and `E` meet); its pop only
//! separates regions, which re-creates the `A, B, C` border along the old direction.
//! Here the border's vertices collapse to their centroid `x` and `x` splits at once
//! into three vertices `q_AB`, `q_BC`, `q_CA`, a short step `ρ` from `x` towards the
//! films `A|B`, `B|C`, `C|A` (perpendicular to the old border). They span the new
//! film `D|E`; its edges are the new borders `D, E, A` (`q_CA–q_AB`) and so on, its
//! corners `D, E, A, B` and so on: after the swap `D` and `E` share a wall and `A`,
//! `B`, `C` no longer share a border.
//!
//! Faces: the films of the ring (`A|B`, …) move whole to their vertex; each film of a
//! cap (`D|A`, …) is a fan around `x` from the border `D, A, B` to the border
//! `D, A, C`, cut at its middle spoke `s`: the half at the `A, B` end goes to `q_AB`,
//! the other to `q_CA`, and one new face `(q_AB, q_CA, s)` closes the cut. The faces
//! on the border's edges are removed. Refused (nothing changes) when the border's
//! neighbourhood is not exactly that (the link condition of the collapse, the two
//! corners, the nine films), when a region would not close, or when a new face would
//! cross another one.

use glam::DVec3;

use super::super::work::Work;
use super::local::{crosses, locally_closed, pair, regions_at, Journal};
use crate::mesh::VertexAttributes;

/// The regions of the swap: the ring around the vanished border, then the two caps
/// that now share a film.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Swap {
    pub ring: [u32; 3],
    pub caps: [u32; 2],
    pub faces_removed: usize,
    pub faces_added: usize,
    /// The longest side of the new film.
    pub film_side: f64,
}

/// Replaces the border `curve` (its vertices from corner to corner, ≥ 2) by a
/// triangular film of circumradius `rho` (at most half the distance to the nearest
/// vertex around, times `shrink`); `None` (nothing changed) when refused.
pub(super) fn collapse_border(
    w: &mut Work,
    attrs: &mut VertexAttributes,
    curve: &[u32],
    rho: f64,
    shrink: f64,
) -> Option<Swap> {
    let (p, q) = (curve[0], *curve.last()?);
    if curve.len() < 2 || p == q {
        return None;
    }
    // The ring: the films on the first border edge.
    let first = w.edge_faces(p, curve[1]);
    if first.len() != 3 {
        return None;
    }
    let mut ring: Vec<u32> = first.iter().flat_map(|&f| w.labels[f as usize]).collect();
    ring.sort_unstable();
    ring.dedup();
    let ring: [u32; 3] = ring.try_into().ok()?;
    let ring_films = [
        pair([ring[0], ring[1]]),
        pair([ring[1], ring[2]]),
        pair([ring[0], ring[2]]),
    ];
    // Every border edge carries exactly the ring's three films.
    let mut on_border: Vec<u32> = Vec::new();
    for e in curve.windows(2) {
        let faces = w.edge_faces(e[0], e[1]);
        let mut films: Vec<[u32; 2]> = faces.iter().map(|&f| pair(w.labels[f as usize])).collect();
        films.sort_unstable();
        let mut want = ring_films.to_vec();
        want.sort_unstable();
        if films != want {
            return None;
        }
        on_border.extend(faces);
    }
    on_border.sort_unstable();
    on_border.dedup();
    // The caps: the fourth region of each corner; inner vertices have only the ring.
    let cap = |v: u32| -> Option<u32> {
        let r = regions_at(w, v);
        let extra: Vec<u32> = r.iter().copied().filter(|x| !ring.contains(x)).collect();
        (r.len() == 4 && extra.len() == 1).then(|| extra[0])
    };
    let (d, e) = (cap(p)?, cap(q)?);
    if d == e {
        return None;
    }
    for &v in &curve[1..curve.len() - 1] {
        if regions_at(w, v) != ring.to_vec() {
            return None;
        }
    }
    // Link condition: a face off the border holds one curve vertex; a vertex next to
    // several curve vertices is next to a run of them, the apex of a face on each
    // edge of the run (so the edges it merges keep two faces between them).
    let in_curve = |v: u32| curve.contains(&v);
    let mut around: Vec<u32> = Vec::new();
    for &v in curve {
        for &f in &w.vfaces[v as usize] {
            if on_border.binary_search(&f).is_ok() {
                continue;
            }
            if w.tris[f as usize].iter().filter(|&&u| in_curve(u)).count() != 1 {
                return None;
            }
        }
        around.extend(w.neighbors(v).iter().map(|n| n.0).filter(|&u| !in_curve(u)));
    }
    around.sort_unstable();
    let mut i = 0;
    while i < around.len() {
        let u = around[i];
        let n = around[i..].iter().take_while(|&&x| x == u).count();
        if n >= 2 {
            let touching: Vec<usize> = (0..curve.len())
                .filter(|&k| w.neighbors(curve[k]).iter().any(|e| e.0 == u))
                .collect();
            let ok = touching.windows(2).all(|k| {
                k[1] == k[0] + 1
                    && w.edge_faces(curve[k[0]], curve[k[1]])
                        .iter()
                        .any(|&f| w.tris[f as usize].contains(&u))
            });
            if !ok {
                return None;
            }
        }
        i += n;
    }
    around.dedup();

    // The faces that stay, by film, with the curve vertex replaced by `x`.
    let x_pos = curve.iter().map(|&v| w.pos[v as usize]).sum::<DVec3>() / curve.len() as f64;
    let axis = (w.pos[q as usize] - w.pos[p as usize]).try_normalize()?;
    let mut kept: Vec<(u32, [u32; 3])> = Vec::new();
    for &v in curve {
        for &f in &w.vfaces[v as usize] {
            if on_border.binary_search(&f).is_err() {
                kept.push((f, w.tris[f as usize]));
            }
        }
    }
    kept.sort_unstable();
    kept.dedup();
    let other = |t: [u32; 3]| -> [u32; 2] {
        // The face's two vertices off the curve, in its winding after the curve vertex.
        let k = t.iter().position(|&u| in_curve(u)).unwrap();
        [t[(k + 1) % 3], t[(k + 2) % 3]]
    };
    let films = |film: [u32; 2]| -> Vec<(u32, [u32; 2])> {
        kept.iter()
            .filter(|(f, _)| pair(w.labels[*f as usize]) == film)
            .map(|&(f, t)| (f, other(t)))
            .collect()
    };
    // Every kept face belongs to one of the nine films.
    let caps_films: Vec<[u32; 2]> = [d, e]
        .iter()
        .flat_map(|&c| ring.iter().map(move |&r| pair([c, r])))
        .collect();
    if kept.iter().any(|(f, _)| {
        let l = pair(w.labels[*f as usize]);
        !ring_films.contains(&l) && !caps_films.contains(&l)
    }) {
        return None;
    }
    // New vertices, one per ring film, towards its spokes, perpendicular to the axis.
    let mut q_of: [u32; 3] = [0; 3];
    let mut dirs = [DVec3::ZERO; 3];
    for (i, &film) in ring_films.iter().enumerate() {
        let spokes = films(film);
        if spokes.is_empty() {
            return None;
        }
        let mean = spokes
            .iter()
            .flat_map(|(_, s)| s.iter().map(|&u| w.pos[u as usize]))
            .sum::<DVec3>()
            / (2 * spokes.len()) as f64;
        let d = mean - x_pos;
        dirs[i] = (d - axis * d.dot(axis)).try_normalize()?;
    }
    // No further than half-way to the nearest vertex around, so no face folds over.
    let nearest = around
        .iter()
        .map(|&u| w.pos[u as usize].distance(x_pos))
        .fold(f64::INFINITY, f64::min);
    let rho = rho.min(0.5 * nearest) * shrink;
    // Everything the edit needs, read before anything changes.
    let ring_fans: Vec<Vec<u32>> = ring_films
        .iter()
        .map(|&film| films(film).iter().map(|s| s.0).collect())
        .collect();
    let mut cap_fans: Vec<([usize; 2], Fan)> = Vec::new();
    for &c in &[d, e] {
        for (ri, &r) in ring.iter().enumerate() {
            let (r1, r2) = (ring[(ri + 1) % 3], ring[(ri + 2) % 3]);
            let ordered = order_fan(w, &films(pair([c, r])), curve, pair([r, r1]))?;
            let index = |film: [u32; 2]| ring_films.iter().position(|&f| f == film).unwrap();
            cap_fans.push(([index(pair([r, r1])), index(pair([r, r2]))], ordered));
        }
    }
    let mut journal = Journal::default();
    // The attributes of `x`: the running mean of the curve's vertices.
    let comp = w.component[p as usize];
    let mut x = p;
    for (k, &v) in curve.iter().enumerate().skip(1) {
        let wk = 1.0 / (k + 1) as f64;
        let y = w.add_vertex(x_pos, comp);
        attrs.push_blend(x, v, (1.0 - wk, wk), (1.0 - wk, wk));
        journal.verts_added.push(y);
        w.vert_live[y as usize] = false;
        x = y;
    }
    for (i, dir) in dirs.iter().enumerate() {
        q_of[i] = w.add_vertex(x_pos + *dir * rho, comp);
        attrs.push_blend(x, x, (0.5, 0.5), (0.5, 0.5));
        journal.verts_added.push(q_of[i]);
    }
    let removed = on_border.len();
    for &f in &on_border {
        journal.kill(w, f);
    }
    let replace = |w: &mut Work, journal: &mut Journal, f: u32, to: u32| {
        let t = w.tris[f as usize].map(|u| if curve.contains(&u) { to } else { u });
        let l = w.labels[f as usize];
        journal.kill(w, f);
        journal.add(w, t, l);
    };
    // Ring films move whole.
    for (i, fan) in ring_fans.iter().enumerate() {
        for &f in fan {
            replace(w, &mut journal, f, q_of[i]);
        }
    }
    // Cap films: cut each fan at its middle spoke.
    let mut fills = 0;
    for (qs, ordered) in &cap_fans {
        let (q1, q2) = (q_of[qs[0]], q_of[qs[1]]);
        let j = ordered.len() / 2;
        for (idx, &(f, _)) in ordered.iter().enumerate() {
            replace(w, &mut journal, f, if idx < j { q1 } else { q2 });
        }
        // The cut spoke, shared by faces j−1 (now at q1) and j (at q2); the fill
        // runs q2→s exactly where face j does not.
        let (fj, s) = ordered[j];
        let label = w.labels[fj as usize];
        let t = w.tris[fj as usize].map(|u| if curve.contains(&u) { q2 } else { u });
        let kq = t.iter().position(|&u| u == q2).unwrap();
        let fill = if t[(kq + 1) % 3] == s {
            [q2, q1, s]
        } else {
            [q1, q2, s]
        };
        journal.add(w, fill, label);
        fills += 1;
    }
    // The new film between the caps, normal from D into E.
    let mut tri = q_of;
    let n = (w.pos[tri[1] as usize] - w.pos[tri[0] as usize])
        .cross(w.pos[tri[2] as usize] - w.pos[tri[0] as usize]);
    if n.dot(axis) < 0.0 {
        tri.swap(1, 2);
    }
    journal.add(w, tri, [d, e]);
    for &v in curve {
        journal.kill_vertex(w, v);
    }
    let added = fills + 1;
    if !locally_closed(w, &q_of) || !locally_closed(w, &around) || crosses(w, &journal.added) {
        journal.undo(w);
        return None;
    }
    let film_side = (0..3)
        .map(|k| w.pos[q_of[k] as usize].distance(w.pos[q_of[(k + 1) % 3] as usize]))
        .fold(0.0, f64::max);
    Some(Swap {
        ring,
        caps: [d, e],
        faces_removed: removed,
        faces_added: added,
        film_side,
    })
}

/// A fan's faces in order, each with the spoke it shares with the previous one.
type Fan = Vec<(u32, u32)>;

/// The faces of one cap film's fan around the collapsed vertex, ordered from the end
/// on the border with film `start` (its spoke is a vertex of a `start` face at the
/// curve) to the other end; each with the spoke on its far side before it, i.e.
/// `(face, spoke_before)` where `spoke_before` is shared with the previous face (the
/// first one's: the start border's vertex). `None` if it is not a single fan.
fn order_fan(w: &Work, fan: &[(u32, [u32; 2])], curve: &[u32], start: [u32; 2]) -> Option<Fan> {
    if fan.is_empty() {
        return None;
    }
    // Spokes used by one face only are the ends.
    let mut count: Vec<(u32, usize)> = Vec::new();
    for (_, s) in fan {
        for &u in s {
            match count.iter_mut().find(|c| c.0 == u) {
                Some(c) => c.1 += 1,
                None => count.push((u, 1)),
            }
        }
    }
    let ends: Vec<u32> = count.iter().filter(|c| c.1 == 1).map(|c| c.0).collect();
    if ends.len() != 2 || count.iter().any(|c| c.1 > 2) {
        return None;
    }
    // The start end: a spoke joined to the curve by a face of film `start`.
    let on_start = |u: u32| {
        curve.iter().any(|&v| {
            w.edge_faces(v, u)
                .iter()
                .any(|&f| pair(w.labels[f as usize]) == start)
        })
    };
    let mut spoke = match (on_start(ends[0]), on_start(ends[1])) {
        (true, false) => ends[0],
        (false, true) => ends[1],
        _ => return None,
    };
    let mut out = Vec::with_capacity(fan.len());
    let mut used = vec![false; fan.len()];
    for _ in 0..fan.len() {
        let i = (0..fan.len()).find(|&i| !used[i] && fan[i].1.contains(&spoke))?;
        used[i] = true;
        out.push((fan[i].0, spoke));
        spoke = if fan[i].1[0] == spoke {
            fan[i].1[1]
        } else {
            fan[i].1[0]
        };
    }
    Some(out)
}

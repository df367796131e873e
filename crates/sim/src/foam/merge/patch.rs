//! The contact patch of one bubble's sheet: the faces that are to go, checked to be
//! one disc inside one sheet, with the loop that bounds it.
//!
//! The merge replaces a disc by a strip and a wall disc with the same boundary, so
//! the region stays closed by construction; a patch of any other shape (an annulus,
//! two pieces, a pinched loop) or one that reaches a Plateau border (its vertices
//! would be shared with other films) is refused.

use std::collections::{BTreeMap, BTreeSet};

/// The faces of every vertex (compressed rows).
pub(super) struct Incidence {
    start: Vec<usize>,
    faces: Vec<u32>,
}

impl Incidence {
    pub(super) fn new(n_vertices: usize, triangles: &[[u32; 3]]) -> Self {
        let mut start = vec![0usize; n_vertices + 1];
        for t in triangles {
            for &v in t {
                start[v as usize + 1] += 1;
            }
        }
        for i in 0..n_vertices {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut faces = vec![0u32; start[n_vertices]];
        for (f, t) in triangles.iter().enumerate() {
            for &v in t {
                faces[fill[v as usize]] = f as u32;
                fill[v as usize] += 1;
            }
        }
        Self { start, faces }
    }

    pub(super) fn faces(&self, v: u32) -> &[u32] {
        &self.faces[self.start[v as usize]..self.start[v as usize + 1]]
    }
}

/// Face `t` as seen from region `region` of its label `[a, b]`: outward from it.
pub(super) fn outward(t: [u32; 3], label: [u32; 2], region: u32) -> [u32; 3] {
    if label[0] == region {
        t
    } else {
        [t[0], t[2], t[1]]
    }
}

/// Whether `label` is a sheet of `region` against the outside air.
pub(super) fn is_sheet_of(label: [u32; 2], region: u32) -> bool {
    label == [region, 0] || label == [0, region]
}

/// A disc of one region's sheet.
#[derive(Debug)]
pub(super) struct Patch {
    pub(super) faces: Vec<usize>,
    /// The boundary, each step along an edge of a face oriented outward from the
    /// region (counter-clockwise seen from outside it).
    pub(super) boundary: Vec<u32>,
    /// Vertices of the patch not on its boundary: they go with it.
    pub(super) interior: Vec<u32>,
}

/// `faces` (of `region`'s boundary) as a [`Patch`], or `None` when they are not one
/// disc whose every vertex lies on faces of the films `films` accepts only.
pub(super) fn disc_patch(
    faces: &[usize],
    triangles: &[[u32; 3]],
    labels: &[[u32; 2]],
    incidence: &Incidence,
    region: u32,
    films: &dyn Fn([u32; 2]) -> bool,
) -> Option<Patch> {
    if faces.is_empty() || faces.iter().any(|&f| !labels[f].contains(&region)) {
        return None;
    }
    let oriented: Vec<[u32; 3]> = faces
        .iter()
        .map(|&f| outward(triangles[f], labels[f], region))
        .collect();
    // No vertex touches another film.
    for t in &oriented {
        for &v in t {
            if incidence
                .faces(v)
                .iter()
                .any(|&g| !films(labels[g as usize]))
            {
                return None;
            }
        }
    }
    oriented_disc(faces, &oriented)
}

/// `faces`, given as `oriented` (each the same way round as its neighbours), as a
/// [`Patch`] when they are one disc.
pub(super) fn oriented_disc(faces: &[usize], oriented: &[[u32; 3]]) -> Option<Patch> {
    if faces.is_empty() {
        return None;
    }
    let mut vertices = BTreeSet::new();
    for t in oriented {
        vertices.extend(t.iter().copied());
    }
    // Directed edges of the patch; those whose reverse is missing bound it.
    let mut directed: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    for (k, t) in oriented.iter().enumerate() {
        for i in 0..3 {
            directed.insert((t[i], t[(i + 1) % 3]), k);
        }
    }
    let mut next: BTreeMap<u32, u32> = BTreeMap::new();
    let mut undirected = BTreeSet::new();
    for &(u, v) in directed.keys() {
        undirected.insert((u.min(v), u.max(v)));
        if !directed.contains_key(&(v, u)) && next.insert(u, v).is_some() {
            return None; // the boundary passes a vertex twice
        }
    }
    // Connected through edges.
    let mut seen = vec![false; faces.len()];
    let mut stack = vec![0usize];
    seen[0] = true;
    while let Some(k) = stack.pop() {
        let t = oriented[k];
        for i in 0..3 {
            if let Some(&j) = directed.get(&(t[(i + 1) % 3], t[i])) {
                if !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
    }
    if seen.iter().any(|s| !s) {
        return None;
    }
    // One boundary loop and Euler characteristic 1: a disc.
    let &start = next.keys().next()?;
    let mut boundary = vec![start];
    let mut v = next[&start];
    while v != start {
        if boundary.len() > next.len() {
            return None;
        }
        boundary.push(v);
        v = *next.get(&v)?;
    }
    let euler = vertices.len() as i64 - undirected.len() as i64 + faces.len() as i64;
    if boundary.len() != next.len() || boundary.len() < 3 || euler != 1 {
        return None;
    }
    let on_boundary: BTreeSet<u32> = boundary.iter().copied().collect();
    let interior = vertices
        .into_iter()
        .filter(|v| !on_boundary.contains(v))
        .collect();
    Some(Patch {
        faces: faces.to_vec(),
        boundary,
        interior,
    })
}

/// `faces` with the whole star of every vertex that has at least half its faces in
/// them: a contact centred on a vertex then takes its full fan rather than a
/// pinched part of it, which is no disc.
pub(super) fn fill_stars(
    faces: &[usize],
    triangles: &[[u32; 3]],
    incidence: &Incidence,
) -> Vec<usize> {
    let set: BTreeSet<usize> = faces.iter().copied().collect();
    let mut out = set.clone();
    let vertices: BTreeSet<u32> = faces.iter().flat_map(|&f| triangles[f]).collect();
    for v in vertices {
        let star = incidence.faces(v);
        let inside = star
            .iter()
            .filter(|&&g| set.contains(&(g as usize)))
            .count();
        if 2 * inside >= star.len() {
            out.extend(star.iter().map(|&g| g as usize));
        }
    }
    out.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// A hexagonal fan around vertex 0 in the plane z = 0, all `[1, 0]`.
    fn fan() -> (Vec<DVec3>, Vec<[u32; 3]>, Vec<[u32; 2]>) {
        let mut p = vec![DVec3::ZERO];
        for k in 0..6 {
            let a = k as f64 * std::f64::consts::PI / 3.0;
            p.push(DVec3::new(a.cos(), a.sin(), 0.0));
        }
        let t: Vec<[u32; 3]> = (0..6).map(|k| [0, 1 + k, 1 + (k + 1) % 6]).collect();
        let l = vec![[1, 0]; 6];
        (p, t, l)
    }

    fn sheet(l: [u32; 2]) -> bool {
        is_sheet_of(l, 1)
    }

    #[test]
    fn a_fan_is_a_disc_with_its_rim_counter_clockwise() {
        let (p, t, l) = fan();
        let inc = Incidence::new(p.len(), &t);
        let faces: Vec<usize> = (0..6).collect();
        let patch = disc_patch(&faces, &t, &l, &inc, 1, &sheet).unwrap();
        assert_eq!(patch.boundary, [1, 2, 3, 4, 5, 6]);
        assert_eq!(patch.interior, [0]);
        // Seen from region 0 it turns the other way.
        let l0 = vec![[0, 1]; 6];
        let t0: Vec<[u32; 3]> = t.iter().map(|t| [t[0], t[2], t[1]]).collect();
        let patch = disc_patch(&faces, &t0, &l0, &inc, 1, &sheet).unwrap();
        assert_eq!(patch.boundary, [1, 2, 3, 4, 5, 6]);
    }

    #[test]
    fn non_discs_and_borders_are_refused() {
        let (p, t, mut l) = fan();
        let inc = Incidence::new(p.len(), &t);
        // Two faces meeting at a vertex only: the boundary passes vertex 0 twice.
        assert!(disc_patch(&[0, 3], &t, &l, &inc, 1, &sheet).is_none());
        // A face of another film at a patch vertex.
        l[5] = [1, 2];
        assert!(disc_patch(&[0, 1], &t, &l, &inc, 1, &sheet).is_none());
        assert!(disc_patch(&[], &t, &l, &inc, 1, &sheet).is_none());
    }
}

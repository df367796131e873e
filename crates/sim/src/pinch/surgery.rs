//! Cutting a film along a level of its rim distance: the band of triangles the level
//! crosses is removed and each side's new boundary loop is closed by a fan to its
//! centroid ("a small cap"). The near side keeps the component's id, the far side
//! becomes a new component after the last. Everything else in the mesh is kept as it
//! was, in its order.

use glam::DVec3;
use std::collections::HashMap;
use thiserror::Error;

/// Why a cut was refused (the mesh is left alone; a later step may try again).
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum CutError {
    #[error("the cut leaves no triangle on the {0} side")]
    EmptySide(&'static str),
    #[error("the {0} side's new boundary is not one simple loop")]
    NotOneLoop(&'static str),
    #[error("the {0} side falls apart into several pieces")]
    Disconnected(&'static str),
}

/// Where a vertex of the cut mesh comes from: an old vertex, or the centre of a cap
/// (the old loop vertices it is the centroid of), so per-vertex data can follow.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    Kept(u32),
    Cap(Vec<u32>),
}

/// The mesh after a cut, with the per-vertex component ids.
#[derive(Clone, Debug)]
pub struct Cut {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub component: Vec<u32>,
    pub origin: Vec<Origin>,
    /// The component id of the far side (the near side keeps the cut one's).
    pub far_component: u32,
    /// Faces of the band removed, their vertices (old ids), and faces the caps added.
    pub removed: Vec<[u32; 3]>,
    pub faces_added: usize,
}

#[derive(Clone, Copy, PartialEq)]
enum Side {
    Other,
    Near,
    Far,
    Band,
}

/// Cuts component `c` at `dist = level` (vertices below are the near side).
/// `num_components` is the mesh's component count (the far side gets that id).
pub fn cut_at_level(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    component_of_vertex: &[u32],
    num_components: u32,
    c: u32,
    dist: &[f64],
    level: f64,
) -> Result<Cut, CutError> {
    let side_of = |v: u32| dist[v as usize] < level;
    let face_side: Vec<Side> = triangles
        .iter()
        .map(|t| {
            if component_of_vertex[t[0] as usize] != c {
                Side::Other
            } else {
                match t.map(side_of) {
                    [true, true, true] => Side::Near,
                    [false, false, false] => Side::Far,
                    _ => Side::Band,
                }
            }
        })
        .collect();
    // Undirected edge → faces of component c using it, to tell old interior edges.
    let key = |a: u32, b: u32| (a.min(b), a.max(b));
    let mut uses: HashMap<(u32, u32), [usize; 2]> = HashMap::new();
    for (f, t) in triangles.iter().enumerate() {
        if face_side[f] == Side::Other {
            continue;
        }
        for k in 0..3 {
            let e = uses
                .entry(key(t[k], t[(k + 1) % 3]))
                .or_insert([usize::MAX; 2]);
            if e[0] == usize::MAX {
                e[0] = f;
            } else {
                e[1] = f;
            }
        }
    }
    let mut loops = Vec::new();
    for (side, name) in [(Side::Near, "near"), (Side::Far, "far")] {
        let faces: Vec<usize> = (0..triangles.len())
            .filter(|&f| face_side[f] == side)
            .collect();
        if faces.is_empty() {
            return Err(CutError::EmptySide(name));
        }
        if !connected(triangles, &faces) {
            return Err(CutError::Disconnected(name));
        }
        // New boundary: edges whose other face is in the band. Each gives the cap
        // triangle's reversed edge, so the cap continues the side's orientation.
        let mut next: HashMap<u32, u32> = HashMap::new();
        for &f in &faces {
            let t = triangles[f];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let [f0, f1] = uses[&key(a, b)];
                let other = if f0 == f { f1 } else { f0 };
                if other != usize::MAX && face_side[other] == Side::Band {
                    // The cap runs b → a; store it as the loop's successor map.
                    if next.insert(b, a).is_some() {
                        return Err(CutError::NotOneLoop(name));
                    }
                }
            }
        }
        let Some(&start) = next.keys().min() else {
            return Err(CutError::NotOneLoop(name));
        };
        let mut lp = vec![start];
        let mut v = next[&start];
        while v != start {
            if lp.len() > next.len() {
                return Err(CutError::NotOneLoop(name));
            }
            lp.push(v);
            v = match next.get(&v) {
                Some(&w) => w,
                None => return Err(CutError::NotOneLoop(name)),
            };
        }
        if lp.len() != next.len() || lp.len() < 3 {
            return Err(CutError::NotOneLoop(name));
        }
        loops.push(lp);
    }
    // Renumber: the old vertices still on a face, in order, then the two centres.
    let mut used = vec![false; positions.len()];
    for (f, t) in triangles.iter().enumerate() {
        if face_side[f] != Side::Band {
            for &v in t {
                used[v as usize] = true;
            }
        }
    }
    let far_component = num_components;
    let mut remap = vec![u32::MAX; positions.len()];
    let mut out = Cut {
        positions: Vec::with_capacity(positions.len() + 2),
        triangles: Vec::with_capacity(triangles.len() + 16),
        component: Vec::with_capacity(positions.len() + 2),
        origin: Vec::with_capacity(positions.len() + 2),
        far_component,
        removed: Vec::new(),
        faces_added: 0,
    };
    for v in 0..positions.len() {
        if used[v] {
            remap[v] = out.positions.len() as u32;
            out.positions.push(positions[v]);
            let cv = component_of_vertex[v];
            out.component.push(if cv == c && !side_of(v as u32) {
                far_component
            } else {
                cv
            });
            out.origin.push(Origin::Kept(v as u32));
        }
    }
    for (f, t) in triangles.iter().enumerate() {
        if face_side[f] == Side::Band {
            out.removed.push(*t);
        } else {
            out.triangles.push(t.map(|v| remap[v as usize]));
        }
    }
    for (lp, comp) in loops.iter().zip([c, far_component]) {
        let centre = lp.iter().map(|&v| positions[v as usize]).sum::<DVec3>() / lp.len() as f64;
        let m = out.positions.len() as u32;
        out.positions.push(centre);
        out.component.push(comp);
        out.origin.push(Origin::Cap(lp.clone()));
        for i in 0..lp.len() {
            let (a, b) = (lp[i], lp[(i + 1) % lp.len()]);
            out.triangles
                .push([remap[a as usize], remap[b as usize], m]);
        }
        out.faces_added += lp.len();
    }
    Ok(out)
}

/// Whether `faces` form one piece (faces sharing a vertex are neighbours).
fn connected(triangles: &[[u32; 3]], faces: &[usize]) -> bool {
    let mut by_vertex: HashMap<u32, Vec<usize>> = HashMap::new();
    for (i, &f) in faces.iter().enumerate() {
        for &v in &triangles[f] {
            by_vertex.entry(v).or_default().push(i);
        }
    }
    let mut seen = vec![false; faces.len()];
    let mut stack = vec![0];
    seen[0] = true;
    let mut count = 1;
    while let Some(i) = stack.pop() {
        for v in &triangles[faces[i]] {
            for &j in &by_vertex[v] {
                if !seen[j] {
                    seen[j] = true;
                    count += 1;
                    stack.push(j);
                }
            }
        }
    }
    count == faces.len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Topology;
    use crate::shapes::rings;

    /// A cylinder cut half way: two open tubes, each capped, with consistent
    /// orientation (every interior edge used once each way) and one rim each.
    #[test]
    fn a_cylinder_cut_in_two_is_two_capped_tubes() {
        let soup = rings(1.0, 2.0, 24);
        let n = soup.positions.len();
        let dist: Vec<f64> = soup.positions.iter().map(|p| p.y + 1.0).collect();
        let cut = cut_at_level(
            &soup.positions,
            &soup.triangles,
            &vec![0; n],
            1,
            0,
            &dist,
            1.0,
        )
        .unwrap();
        assert_eq!(cut.far_component, 1);
        assert_eq!(cut.faces_added, 2 * 24);
        assert_eq!(
            cut.removed.len() + cut.triangles.len() - cut.faces_added,
            soup.triangles.len()
        );
        // Directed edges: no edge twice in the same direction (orientation kept), and
        // the only unpaired ones are the two rims.
        let mut directed = HashMap::new();
        for t in &cut.triangles {
            for k in 0..3 {
                *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        assert!(directed.values().all(|&c| c == 1));
        let boundary: Vec<_> = directed
            .keys()
            .filter(|(a, b)| !directed.contains_key(&(*b, *a)))
            .collect();
        assert_eq!(boundary.len(), 2 * 24);
        for &(a, _) in &boundary {
            assert!((cut.positions[*a as usize].y.abs() - 1.0).abs() < 1e-12);
        }
        // Each side on its own component, the centres on the axis.
        for (v, p) in cut.positions.iter().enumerate() {
            assert_eq!(cut.component[v], u32::from(p.y > 0.0), "vertex {v} at {p}");
        }
        for o in &cut.origin[cut.origin.len() - 2..] {
            assert!(matches!(o, Origin::Cap(l) if l.len() == 24));
        }
        let c = cut.positions[cut.positions.len() - 1];
        assert!(c.x.abs() < 1e-12 && c.z.abs() < 1e-12);
        Topology::new(cut.positions.len(), &cut.triangles).unwrap();
        // A level below every vertex leaves the near side empty.
        assert_eq!(
            cut_at_level(
                &soup.positions,
                &soup.triangles,
                &vec![0; n],
                1,
                0,
                &dist,
                -1.0
            )
            .unwrap_err(),
            CutError::EmptySide("near")
        );
    }
}

//! What is left dangling after a wall burst retracts to the border.
//!
//! Removing one wall of a valid foam leaves every edge of it with zero faces (inside
//! the wall) or at least two (on its old Plateau borders, where the other two films
//! now meet in a kinked sheet), so in the usual cases nothing retracts. It can
//! happen when a region touched the burst wall along a border from both sides (a
//! border with four or more films), or after relabelling when a face ends up with
//! the same region on both sides; a real film has no free edge there, so such faces
//! go, and the removal repeats until no edge that had two or more faces is left
//! with exactly one. Rims (edges that had a single face before, wire films) stay.

use std::collections::HashMap;

/// Clears `keep` for faces labelled `[a, a]` and for sheets left dangling; returns how
/// many faces that removed (besides those already cleared).
pub(super) fn retract(triangles: &[[u32; 3]], labels: &[[u32; 2]], keep: &mut [bool]) -> usize {
    let mut edge_faces: HashMap<[u32; 2], Vec<u32>> = HashMap::new();
    for (f, t) in triangles.iter().enumerate() {
        for e in edges(t) {
            edge_faces.entry(e).or_default().push(f as u32);
        }
    }
    let kept_count =
        |e: &[u32; 2], keep: &[bool]| edge_faces[e].iter().filter(|&&f| keep[f as usize]).count();
    let mut removed = 0;
    let mut stack: Vec<u32> = Vec::new();
    for (f, l) in labels.iter().enumerate() {
        if keep[f] && l[0] == l[1] {
            keep[f] = false;
            removed += 1;
            stack.push(f as u32);
        }
    }
    // Faces beside a removed one are the only candidates; seed with every removed face.
    stack.extend((0..keep.len() as u32).filter(|&f| !keep[f as usize]));
    while let Some(f) = stack.pop() {
        for e in edges(&triangles[f as usize]) {
            if edge_faces[&e].len() < 2 || kept_count(&e, keep) != 1 {
                continue;
            }
            let g = *edge_faces[&e].iter().find(|&&g| keep[g as usize]).unwrap();
            keep[g as usize] = false;
            removed += 1;
            stack.push(g);
        }
    }
    removed
}

fn edges(t: &[u32; 3]) -> [[u32; 2]; 3] {
    [0, 1, 2].map(|i| {
        let (u, v) = (t[i], t[(i + 1) % 3]);
        [u.min(v), u.max(v)]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strip of two triangles: cutting one leaves the other's shared edge dangling,
    /// and it goes too; the strip's rims (single-face edges) never trigger anything.
    #[test]
    fn a_dangling_sheet_retracts_but_rims_stay() {
        let tris = [[0, 1, 2], [2, 1, 3]];
        let labels = [[1, 0], [1, 0]];
        let mut keep = [true, true];
        assert_eq!(retract(&tris, &labels, &mut keep), 0);
        assert_eq!(keep, [true, true]);
        let mut keep = [false, true];
        assert_eq!(retract(&tris, &labels, &mut keep), 1);
        assert_eq!(keep, [false, false]);
    }

    #[test]
    fn a_face_with_one_region_on_both_sides_goes() {
        let tris = [[0, 1, 2], [2, 1, 3], [1, 0, 4]];
        let labels = [[1, 1], [1, 0], [2, 0]];
        let mut keep = [true, true, true];
        // Face 0 goes; then its edges 1–2 and 0–1 each keep one face: both dangle.
        assert_eq!(retract(&tris, &labels, &mut keep), 3);
        assert_eq!(keep, [false, false, false]);
    }
}

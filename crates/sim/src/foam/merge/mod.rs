//! Two bubbles' films that come closer than a merge distance join into one wall
//! (issue 15): LosTopos's "snap"/zipper merge as HGF uses it for foams (Brochu &
//! Bridson 2009, §4.2; Ishida et al. 2017, §4.3), for the common case of two sheets
//! against the outside air whose contact is a small disc in each.
//!
//! Where a sheet `[a, 0]` of one connected piece and a sheet `[b, 0]` of another
//! (`a ≠ b`, their outward normals facing each other: the air between them) come
//! within `d`, the faces of each whose three corners are all within `d` of the other
//! sheet form its contact patch. Both patches go; a common loop midway between
//! their boundaries becomes the new Plateau border, each bubble's sheet is stitched
//! to it, and the disc inside it is the wall `[a, b]` (normal from `a` into `b`).
//! The result is checked ([`LabelledSoup::validate`], and no new face crosses any
//! other, [`crate::foam::intersect::triangles_intersect`]) before anything changes.
//!
//! A separate bubble meeting a foam merges the same way when its contact lies inside
//! one of the foam's sheets (the new wall's rim is then a border of that bubble, the
//! newcomer and the air); where the newcomer meets two sheets across the border
//! between them (the third bubble of a triple bubble), both contacts and the valley
//! between them merge at once ([`across`]).
//!
//! Not merged (`None`, the films stay apart and a later check may merge them):
//! a patch that is not one disc, one that reaches a Plateau border other than as
//! [`across`] allows, or a contact inside one connected piece. Region targets are not
//! touched: the volume solve of the next step takes back the small gap volume.

mod across;
pub mod detect;
mod patch;
mod stitch;

use std::collections::{BTreeMap, BTreeSet};

use glam::DVec3;

use crate::mesh::VertexAttributes;
use crate::renumber::Renumbering;
use crate::TriangleSoup;

use super::LabelledSoup;
use patch::{disc_patch, fill_stars, is_sheet_of, outward, Incidence};

/// The default merge distance as a fraction of the target edge length.
pub const DEFAULT_MERGE_DISTANCE: f64 = 0.3;

/// How close films must come to merge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MergeParams {
    /// The merge distance as a fraction of the remeshing target edge, in (0, 1]:
    /// well below an edge, so only films about to touch merge, and above a step's
    /// travel, so they do not pass through each other between checks.
    pub distance: f64,
}

impl Default for MergeParams {
    fn default() -> Self {
        Self {
            distance: DEFAULT_MERGE_DISTANCE,
        }
    }
}

impl MergeParams {
    pub fn validate(&self) -> Result<(), String> {
        let d = self.distance;
        if !(d.is_finite() && d > 0.0 && d <= 1.0) {
            return Err(format!(
                "merge distance must be in (0, 1] (a fraction of the target edge), not {d}"
            ));
        }
        Ok(())
    }
}

/// What one merge did.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeReport {
    /// The (first) new wall's regions: its normal points from the first into the
    /// second.
    pub regions: [u32; 2],
    /// Every new wall's regions, the same way: one, or two where a bubble met a
    /// foam across a border between two of its bubbles.
    pub walls: Vec<[u32; 2]>,
    /// Whether this merge zipped the sheets beside a wall (the `zip` regions of
    /// [`merge_films`]) rather than joined separate pieces.
    pub zipped: bool,
    pub faces_removed: usize,
    pub faces_added: usize,
    /// Old to new vertex ids. New ids whose `new_to_old` entry is at least the old
    /// vertex count are the vertices the merge made (the new border and the wall's
    /// centre).
    pub vertices: Renumbering,
}

/// Bounding box of each connected piece (`component_of_vertex`), empty ones inverted.
fn component_boxes(positions: &[DVec3], component_of_vertex: &[u32]) -> Vec<(DVec3, DVec3)> {
    let n = component_of_vertex
        .iter()
        .map(|&c| c as usize + 1)
        .max()
        .unwrap_or(0);
    let mut boxes = vec![(DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)); n];
    for (&p, &c) in positions.iter().zip(component_of_vertex) {
        let b = &mut boxes[c as usize];
        *b = (b.0.min(p), b.1.max(p));
    }
    boxes
}

fn boxes_within(a: (DVec3, DVec3), b: (DVec3, DVec3), d: f64) -> bool {
    let h = DVec3::splat(d);
    (a.0 - h).cmple(b.1).all() && (b.0 - h).cmple(a.1).all()
}

/// Pairs of connected pieces whose bounding boxes come within `d`: the cheap test
/// that lets a run skip the merge check while bubbles are apart.
pub fn components_near(positions: &[DVec3], component_of_vertex: &[u32], d: f64) -> Vec<[u32; 2]> {
    let boxes = component_boxes(positions, component_of_vertex);
    let mut out = Vec::new();
    for i in 0..boxes.len() {
        for j in i + 1..boxes.len() {
            if boxes_within(boxes[i], boxes[j], d) {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}

/// Merges one contact at distance `d` (scene units), carrying every attribute
/// channel to the new vertices, or returns `None` and changes nothing. Contacts
/// between separate pieces come first (in piece order), then the zipping of the
/// walls between the region pairs `zip` (ascending pairs: those a run merged
/// lately; a foam's settled walls are not searched). `regions` is the foam's region
/// count, `component_of_vertex` its connected pieces; the caller recomputes the
/// pieces afterwards.
#[allow(clippy::too_many_arguments)]
pub fn merge_films(
    positions: &mut Vec<DVec3>,
    triangles: &mut Vec<[u32; 3]>,
    labels: &mut Vec<[u32; 2]>,
    regions: u32,
    component_of_vertex: &[u32],
    attrs: &mut VertexAttributes,
    d: f64,
    zip: &[[u32; 2]],
) -> Option<MergeReport> {
    if d.is_nan() || d <= 0.0 || attrs.check_len(positions.len()).is_err() {
        return None;
    }
    let boxes = component_boxes(positions, component_of_vertex);
    for [c1, c2] in components_near(positions, component_of_vertex, d) {
        let (b1, b2) = (boxes[c1 as usize], boxes[c2 as usize]);
        let candidates: Vec<usize> = (0..triangles.len())
            .filter(|&f| {
                let t = triangles[f];
                let c = component_of_vertex[t[0] as usize];
                let other = if c == c1 {
                    b2
                } else if c == c2 {
                    b1
                } else {
                    return false;
                };
                sheet_region(labels[f]).is_some()
                    && boxes_within(face_box(positions, t), other, across::WIDEST * d)
            })
            .collect();
        let apart = |f: usize, g: usize| {
            component_of_vertex[triangles[f][0] as usize]
                != component_of_vertex[triangles[g][0] as usize]
        };
        // A bubble at a foam's border first: there the plain merge of one side would
        // leave a tunnel of air.
        let found = across::plan(
            positions,
            triangles,
            labels,
            regions,
            &candidates,
            &apart,
            d,
        )
        .or_else(|| {
            plan(
                positions,
                triangles,
                labels,
                regions,
                &candidates,
                &apart,
                d,
            )
        });
        if let Some(plan) = found {
            return Some(commit(plan, positions, triangles, labels, attrs));
        }
    }
    if zip.is_empty() {
        return None;
    }
    for (pair, (lo, hi, edge)) in walls(positions, triangles, labels) {
        if !zip.contains(&pair) {
            continue;
        }
        // The sheets close in on each other just beyond the wall's border.
        let margin = 2.0 * edge + d;
        let wall_box = (lo - DVec3::splat(margin), hi + DVec3::splat(margin));
        let candidates: Vec<usize> = (0..triangles.len())
            .filter(|&f| {
                sheet_region(labels[f]).is_some_and(|r| pair.contains(&r))
                    && boxes_within(face_box(positions, triangles[f]), wall_box, 0.0)
            })
            .collect();
        let beside = |_: usize, _: usize| true;
        if let Some(plan) = plan(
            positions,
            triangles,
            labels,
            regions,
            &candidates,
            &beside,
            d,
        ) {
            if plan.walls == [pair] || plan.walls == [[pair[1], pair[0]]] {
                let report = commit(plan, positions, triangles, labels, attrs);
                return Some(MergeReport {
                    zipped: true,
                    ..report
                });
            }
        }
    }
    None
}

/// Every wall between two bubbles: its region pair (ascending), box and mean edge.
fn walls(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    labels: &[[u32; 2]],
) -> BTreeMap<[u32; 2], (DVec3, DVec3, f64)> {
    let mut out: BTreeMap<[u32; 2], (DVec3, DVec3, f64, f64)> = BTreeMap::new();
    for (&t, &[a, b]) in triangles.iter().zip(labels) {
        if a == 0 || b == 0 {
            continue;
        }
        let (lo, hi) = face_box(positions, t);
        let [p, q, r] = t.map(|i| positions[i as usize]);
        let e = ((q - p).length() + (r - q).length() + (p - r).length()) / 3.0;
        let w = out
            .entry([a.min(b), a.max(b)])
            .or_insert((lo, hi, 0.0, 0.0));
        *w = (w.0.min(lo), w.1.max(hi), w.2 + e, w.3 + 1.0);
    }
    out.into_iter()
        .map(|(k, (lo, hi, e, n))| (k, (lo, hi, e / n)))
        .collect()
}

/// Close pairs `(f, g)` of sheet faces among `candidates` whose outward normals face
/// each other, by region pair `[a, b]` (`a < b`, `f` of `a`'s sheet, `g` of `b`'s).
fn facing_pairs(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    labels: &[[u32; 2]],
    candidates: &[usize],
    allowed: &dyn Fn(usize, usize) -> bool,
    d: f64,
) -> BTreeMap<[u32; 2], Vec<(usize, usize)>> {
    let local: Vec<[u32; 3]> = candidates.iter().map(|&f| triangles[f]).collect();
    // Close pairs whose outward normals face each other.
    let normal = |f: usize, r: u32| {
        let t = outward(triangles[f], labels[f], r);
        let [p, q, s] = t.map(|i| positions[i as usize]);
        ((q - p).cross(s - p), (p + q + s) / 3.0)
    };
    let mut by_pair: BTreeMap<[u32; 2], Vec<(usize, usize)>> = BTreeMap::new();
    for (i, j, _) in detect::close_pairs(positions, &local, d) {
        let (mut f, mut g) = (candidates[i as usize], candidates[j as usize]);
        let (Some(mut a), Some(mut b)) = (sheet_region(labels[f]), sheet_region(labels[g])) else {
            continue;
        };
        if a == b || !allowed(f, g) {
            continue;
        }
        if a > b {
            std::mem::swap(&mut f, &mut g);
            std::mem::swap(&mut a, &mut b);
        }
        let ((na, ca), (nb, cb)) = (normal(f, a), normal(g, b));
        if na.dot(nb) < 0.0 && na.dot(cb - ca) > 0.0 && nb.dot(ca - cb) > 0.0 {
            by_pair.entry([a, b]).or_default().push((f, g));
        }
    }
    by_pair
}

/// The faces of `mine` whose centroid is within `d` of a face of `theirs`: asking it
/// of all three corners leaves no face at the distance the first check sees (corners
/// one edge `h` off the contact axis are `h²/R` further apart).
fn near_faces(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    mine: &BTreeSet<usize>,
    theirs: &BTreeSet<usize>,
    d: f64,
) -> Vec<usize> {
    let theirs: Vec<[DVec3; 3]> = theirs
        .iter()
        .map(|&g| triangles[g].map(|i| positions[i as usize]))
        .collect();
    mine.iter()
        .copied()
        .filter(|&f| {
            let c = triangles[f]
                .iter()
                .map(|&i| positions[i as usize])
                .sum::<DVec3>()
                / 3.0;
            theirs
                .iter()
                .any(|&t| detect::point_triangle_distance(c, t) < d)
        })
        .collect()
}

/// A checked merge, not yet applied.
struct Plan {
    /// The new walls' region pairs, each from the foam's side (or the lower region)
    /// into the other.
    walls: Vec<[u32; 2]>,
    removed: BTreeSet<usize>,
    interior: BTreeSet<u32>,
    stitch: stitch::Stitch,
    /// The new positions of the appended vertices.
    extra: Vec<DVec3>,
}

fn face_box(positions: &[DVec3], t: [u32; 3]) -> (DVec3, DVec3) {
    let [p, q, r] = t.map(|i| positions[i as usize]);
    (p.min(q).min(r), p.max(q).max(r))
}

/// The region of a sheet against the air, if `label` is one.
fn sheet_region(label: [u32; 2]) -> Option<u32> {
    match label {
        [r, 0] | [0, r] if r != 0 => Some(r),
        _ => None,
    }
}

/// The merge of the closest pair of sheets among `candidates` (face ids) for which
/// `allowed(f, g)` holds, checked, or `None`. With a wall between the two regions
/// already, each patch takes the whole wall and the ring of its sheet round the
/// border too, so the new wall replaces the old one and reaches further out: the
/// zipping of the two sheets as the border spreads.
fn plan(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    labels: &[[u32; 2]],
    regions: u32,
    candidates: &[usize],
    allowed: &dyn Fn(usize, usize) -> bool,
    d: f64,
) -> Option<Plan> {
    let by_pair = facing_pairs(positions, triangles, labels, candidates, allowed, d);
    let ([a, b], pairs) = by_pair.into_iter().max_by_key(|(_, p)| p.len())?;
    let fa: BTreeSet<usize> = pairs.iter().map(|p| p.0).collect();
    let fb: BTreeSet<usize> = pairs.iter().map(|p| p.1).collect();
    let (mut pa, mut pb) = (
        near_faces(positions, triangles, &fa, &fb, d),
        near_faces(positions, triangles, &fb, &fa, d),
    );
    if pa.is_empty() || pb.is_empty() {
        return None;
    }
    let incidence = Incidence::new(positions.len(), triangles);
    // An existing wall between a and b, and the sheets' rings round its border.
    let wall: Vec<usize> = (0..labels.len())
        .filter(|&f| labels[f] == [a, b] || labels[f] == [b, a])
        .collect();
    if !wall.is_empty() {
        let wall_vertices: BTreeSet<u32> = wall.iter().flat_map(|&f| triangles[f]).collect();
        for (patch, r) in [(&mut pa, a), (&mut pb, b)] {
            let mut set: BTreeSet<usize> = patch.iter().copied().collect();
            for &v in &wall_vertices {
                for &g in incidence.faces(v) {
                    if is_sheet_of(labels[g as usize], r) {
                        set.insert(g as usize);
                    }
                }
            }
            set.extend(&wall);
            *patch = set.into_iter().collect();
        }
    }
    let films = |l: [u32; 2]| is_sheet_of(l, a) || is_sheet_of(l, b) || l == [a, b] || l == [b, a];
    let disc = |faces: &[usize], r: u32| {
        disc_patch(faces, triangles, labels, &incidence, r, &films).or_else(|| {
            let filled = fill_stars(faces, triangles, &incidence);
            disc_patch(&filled, triangles, labels, &incidence, r, &films)
        })
    };
    let patch_a = disc(&pa, a)?;
    let patch_b = disc(&pb, b)?;
    // The loops lie inside their own sheets, apart from each other and any border.
    let inside = |v: u32, r: u32| {
        incidence
            .faces(v)
            .iter()
            .all(|&g| is_sheet_of(labels[g as usize], r))
    };
    if !patch_a.boundary.iter().all(|&v| inside(v, a))
        || !patch_b.boundary.iter().all(|&v| inside(v, b))
    {
        return None;
    }
    let s = stitch::stitch(positions, &patch_a.boundary, &patch_b.boundary, a, b);
    let removed: BTreeSet<usize> = patch_a
        .faces
        .iter()
        .chain(&patch_b.faces)
        .copied()
        .collect();
    let interior: BTreeSet<u32> = patch_a
        .interior
        .iter()
        .chain(&patch_b.interior)
        .copied()
        .collect();
    checked(
        positions,
        triangles,
        labels,
        regions,
        vec![[a, b]],
        removed,
        interior,
        s,
    )
}

/// The plan that removes the faces `removed` and the vertices `interior` and adds
/// the stitch `s`, if the result is a valid foam in which no new face crosses another.
#[allow(clippy::too_many_arguments)]
fn checked(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    labels: &[[u32; 2]],
    regions: u32,
    walls: Vec<[u32; 2]>,
    removed: BTreeSet<usize>,
    interior: BTreeSet<u32>,
    s: stitch::Stitch,
) -> Option<Plan> {
    let mut extra: Vec<DVec3> = Vec::with_capacity(s.blends.len());
    let n = positions.len();
    for bl in &s.blends {
        let p = |v: u32| {
            if (v as usize) < n {
                positions[v as usize]
            } else {
                extra[v as usize - n]
            }
        };
        let q = p(bl.a) * bl.wa + p(bl.b) * bl.wb;
        extra.push(q);
    }
    // Check the result before touching anything.
    let all: Vec<DVec3> = positions.iter().chain(&extra).copied().collect();
    let mut tri: Vec<[u32; 3]> = Vec::with_capacity(triangles.len() + s.faces.len());
    let mut lab: Vec<[u32; 2]> = Vec::with_capacity(tri.capacity());
    for (f, (&t, &l)) in triangles.iter().zip(labels).enumerate() {
        if !removed.contains(&f) {
            tri.push(t);
            lab.push(l);
        }
    }
    let first_new = tri.len();
    tri.extend(&s.faces);
    lab.extend(&s.labels);
    let foam = LabelledSoup {
        soup: TriangleSoup::new(all, tri),
        labels: lab,
        regions,
    };
    if foam.validate().is_err() || crosses(&foam.soup.positions, &foam.soup.triangles, first_new) {
        return None;
    }
    Some(Plan {
        walls,
        removed,
        interior,
        stitch: s,
        extra,
    })
}

/// Whether a face from `first_new` on crosses any face (exact test).
fn crosses(positions: &[DVec3], triangles: &[[u32; 3]], first_new: usize) -> bool {
    let new = &triangles[first_new..];
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for &t in new {
        let b = face_box(positions, t);
        lo = lo.min(b.0);
        hi = hi.max(b.1);
    }
    let near: Vec<usize> = (0..triangles.len())
        .filter(|&g| {
            let b = face_box(positions, triangles[g]);
            b.0.cmple(hi).all() && lo.cmple(b.1).all()
        })
        .collect();
    new.iter().enumerate().any(|(k, &t)| {
        let f = first_new + k;
        near.iter()
            .any(|&g| g != f && super::intersect::triangles_intersect(positions, t, triangles[g]))
    })
}

fn commit(
    plan: Plan,
    positions: &mut Vec<DVec3>,
    triangles: &mut Vec<[u32; 3]>,
    labels: &mut Vec<[u32; 2]>,
    attrs: &mut VertexAttributes,
) -> MergeReport {
    let n = positions.len();
    let s = &plan.stitch;
    for bl in &s.blends {
        let w = (bl.wa, bl.wb);
        attrs.push_blend(bl.a, bl.b, w, w);
    }
    positions.extend(&plan.extra);
    let faces_removed = plan.removed.len();
    let mut tri = Vec::with_capacity(triangles.len() + s.faces.len() - faces_removed);
    let mut lab = Vec::with_capacity(tri.capacity());
    for (f, (&t, &l)) in triangles.iter().zip(labels.iter()).enumerate() {
        if !plan.removed.contains(&f) {
            tri.push(t);
            lab.push(l);
        }
    }
    tri.extend(&s.faces);
    lab.extend(&s.labels);
    let keep = |v: usize| {
        if v < n {
            !plan.interior.contains(&(v as u32))
        } else {
            s.keep[v - n]
        }
    };
    let new_to_old: Vec<u32> = (0..positions.len())
        .filter(|&v| keep(v))
        .map(|v| v as u32)
        .collect();
    let map = Renumbering::from_new_to_old(new_to_old, positions.len());
    map.apply_in_place(positions);
    attrs.renumber(&map);
    let old_to_new = map.old_to_new();
    for t in &mut tri {
        *t = t.map(|v| old_to_new[v as usize]);
    }
    *triangles = tri;
    *labels = lab;
    MergeReport {
        regions: plan.walls[0],
        walls: plan.walls.clone(),
        zipped: false,
        faces_removed,
        faces_added: s.faces.len(),
        vertices: map,
    }
}

#[cfg(test)]
mod tests;

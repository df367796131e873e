//! A lone bubble meeting a foam where the sheets of two of its bubbles meet along a
//! Plateau border: the third bubble thrown at a double bubble (issue 15's triple
//! bubble check).
//!
//! The foam's outside is a valley of 120° along the border, so a bubble coming at
//! it touches both sheets at two spots a few edges either side of the border, and
//! merging either spot alone leaves a tunnel of air between the two new walls that
//! nothing here can close. So when the lone bubble's sheet comes within the merge
//! distance `d` of one of the two sheets and within a wider distance of both, the
//! two spots and the valley between them merge as one: the foam's patch is a disc
//! of both sheets crossed once by the border (from `b₀` to `bₖ` on its rim), the
//! lone bubble's is a disc of its sheet. As in the plain merge a common loop midway
//! between the patches' rims becomes the new border and the sheets are stitched to
//! it; inside it the border's vertices `b₁ … bₖ₋₁` stay, and the old border's path,
//! carried up to the loop at each end, splits the disc into the two new walls
//! `[r₀, x]` and `[r₁, x]`. Where it reaches the loop four borders meet: the old one
//! (`r₀`, `r₁`, air), the two halves of the new loop, and the path, now the border
//! of the three bubbles. This is the topology of the triple bubble's corners; the
//! dynamics then relax the angles (HGF's merge of a bubble into a foam gives the
//! same junctions, Ishida et al. 2017, §4.3).

use std::collections::{BTreeMap, BTreeSet};

use glam::DVec3;

use super::patch::{disc_patch, fill_stars, is_sheet_of, oriented_disc, outward, Incidence};
use super::stitch::{stitch_across, FoamSide};
use super::{checked, facing_pairs, near_faces, sheet_region, Plan};

/// How much wider than the merge distance the patches reach across the valley, in
/// the order tried: the border lies about `0.07·R` from a bubble of radius `R` that
/// touches both lobes of an equal double bubble, a few merge distances.
const WIDTHS: [f64; 4] = [2.0, 3.0, 4.0, WIDEST];

/// The widest of [`WIDTHS`].
pub(super) const WIDEST: f64 = 6.0;

/// The merge of a lone bubble's sheet with two sheets of a foam across the border
/// between them (see the module), checked, or `None`. `candidates` and `allowed` are
/// as for the plain merge; `candidates` must hold every sheet face within
/// [`WIDEST`]` · d` of the other piece.
pub(super) fn plan(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    labels: &[[u32; 2]],
    regions: u32,
    candidates: &[usize],
    allowed: &dyn Fn(usize, usize) -> bool,
    d: f64,
) -> Option<Plan> {
    // Some contact at all first: the wide search only runs on touching films.
    let touching = facing_pairs(positions, triangles, labels, candidates, allowed, d);
    if touching.is_empty() {
        return None;
    }
    let incidence = Incidence::new(positions.len(), triangles);
    WIDTHS.iter().find_map(|&w| {
        let pairs = facing_pairs(positions, triangles, labels, candidates, allowed, w * d);
        plan_at(
            positions,
            triangles,
            labels,
            regions,
            &incidence,
            &pairs,
            w * d,
        )
    })
}

/// The regions `(x, [y0, y1])` of a lone sheet facing two sheets that share a wall.
fn lone_and_foam(
    pairs: &BTreeMap<[u32; 2], Vec<(usize, usize)>>,
    labels: &[[u32; 2]],
) -> Option<(u32, [u32; 2])> {
    let mut partners: BTreeMap<u32, BTreeSet<u32>> = BTreeMap::new();
    for &[a, b] in pairs.keys() {
        partners.entry(a).or_default().insert(b);
        partners.entry(b).or_default().insert(a);
    }
    partners.into_iter().find_map(|(x, ys)| {
        let ys: Vec<u32> = ys.into_iter().collect();
        let &[y0, y1] = ys.as_slice() else {
            return None;
        };
        labels
            .iter()
            .any(|&l| l == [y0, y1] || l == [y1, y0])
            .then_some((x, [y0, y1]))
    })
}

fn plan_at(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    labels: &[[u32; 2]],
    regions: u32,
    incidence: &Incidence,
    pairs: &BTreeMap<[u32; 2], Vec<(usize, usize)>>,
    width: f64,
) -> Option<Plan> {
    let (x, [y0, y1]) = lone_and_foam(pairs, labels)?;
    let (mut fx, mut fy) = (BTreeSet::new(), BTreeSet::new());
    for y in [y0, y1] {
        let key = [x.min(y), x.max(y)];
        for &(f, g) in &pairs[&key] {
            let (f, g) = if x < y { (f, g) } else { (g, f) };
            fx.insert(f);
            fy.insert(g);
        }
    }
    let px = near_faces(positions, triangles, &fx, &fy, width);
    let py = near_faces(positions, triangles, &fy, &fx, width);
    // The lone bubble's patch: one disc inside its sheet.
    let sheet_x = |l: [u32; 2]| is_sheet_of(l, x);
    let patch_x = disc_patch(&px, triangles, labels, incidence, x, &sheet_x).or_else(|| {
        let filled = fill_stars(&px, triangles, incidence);
        disc_patch(&filled, triangles, labels, incidence, x, &sheet_x)
    })?;
    let wall = |l: [u32; 2]| l == [y0, y1] || l == [y1, y0];
    let foam_film = |l: [u32; 2]| is_sheet_of(l, y0) || is_sheet_of(l, y1) || wall(l);
    let foam_disc = |faces: &[usize]| -> Option<super::patch::Patch> {
        let oriented: Vec<[u32; 3]> = faces
            .iter()
            .map(|&f| {
                let r = sheet_region(labels[f])?;
                (r == y0 || r == y1).then(|| outward(triangles[f], labels[f], r))
            })
            .collect::<Option<_>>()?;
        let touches_other = oriented.iter().flatten().any(|&v| {
            incidence
                .faces(v)
                .iter()
                .any(|&g| !foam_film(labels[g as usize]))
        });
        if touches_other {
            return None;
        }
        oriented_disc(faces, &oriented)
    };
    let patch_y = foam_disc(&py).or_else(|| foam_disc(&fill_stars(&py, triangles, incidence)))?;
    if !patch_x.boundary.iter().all(|&v| {
        incidence
            .faces(v)
            .iter()
            .all(|&g| sheet_x(labels[g as usize]))
    }) {
        return None;
    }
    let in_patch: BTreeSet<usize> = patch_y.faces.iter().copied().collect();
    let on_border = |v: u32| incidence.faces(v).iter().any(|&g| wall(labels[g as usize]));
    // The border inside the patch: a path between the two rim vertices on it.
    let rim: Vec<usize> = (0..patch_y.boundary.len())
        .filter(|&i| on_border(patch_y.boundary[i]))
        .collect();
    let &[i0, ik] = rim.as_slice() else {
        return None;
    };
    let n_rim = patch_y.boundary.len();
    let la: Vec<u32> = (0..n_rim)
        .map(|k| patch_y.boundary[(i0 + k) % n_rim])
        .collect();
    let ik = ik - i0;
    let (b0, bk) = (la[0], la[ik]);
    // An edge of the border: both sheets on it lie in the patch, and a wall face.
    let faces_of_edge = |u: u32, v: u32| -> Vec<usize> {
        incidence
            .faces(u)
            .iter()
            .map(|&g| g as usize)
            .filter(|&g| triangles[g].contains(&v))
            .collect()
    };
    let border_step = |u: u32, v: u32| -> Option<[u32; 3]> {
        let fs = faces_of_edge(u, v);
        let walls: Vec<usize> = fs.iter().copied().filter(|&g| wall(labels[g])).collect();
        let sheets: Vec<usize> = fs.iter().copied().filter(|&g| !wall(labels[g])).collect();
        (fs.len() == 3 && walls.len() == 1 && sheets.iter().all(|g| in_patch.contains(g)))
            .then(|| triangles[walls[0]])
    };
    let border_inside: BTreeSet<u32> = patch_y
        .interior
        .iter()
        .copied()
        .filter(|&v| on_border(v))
        .collect();
    let mut path = vec![b0];
    let mut old_ends = Vec::new();
    let (mut prev, mut cur) = (u32::MAX, b0);
    while cur != bk {
        let mut next = None;
        for &g in incidence.faces(cur) {
            for &v in &triangles[g as usize] {
                if v == cur || v == prev || !(v == bk || border_inside.contains(&v)) {
                    continue;
                }
                if let Some(t) = border_step(cur, v) {
                    if next.is_some_and(|(w, _)| w != v) {
                        return None; // the border branches
                    }
                    next = Some((v, t));
                }
            }
        }
        let (v, t) = next?;
        if path.len() > border_inside.len() + 1 {
            return None;
        }
        if path.len() == 1 || v == bk {
            old_ends.push(t);
        }
        path.push(v);
        (prev, cur) = (cur, v);
    }
    if path.len() != border_inside.len() + 2 {
        return None; // border vertices in the patch off the path
    }
    let old_ends = match *old_ends.as_slice() {
        [t] => [t, t],
        [a, b] => [a, b],
        _ => return None,
    };
    let label = if labels.contains(&[y0, y1]) {
        [y0, y1]
    } else {
        [y1, y0]
    };
    // Which sheet each half of the rim runs round.
    let oriented_face_of = |u: u32, v: u32| -> Option<u32> {
        patch_y.faces.iter().find_map(|&f| {
            let r = sheet_region(labels[f])?;
            let t = outward(triangles[f], labels[f], r);
            (0..3)
                .any(|i| t[i] == u && t[(i + 1) % 3] == v)
                .then_some(r)
        })
    };
    let arc0: Vec<u32> = la[..=ik].to_vec();
    let mut arc1: Vec<u32> = la[ik..].to_vec();
    arc1.push(b0);
    let side = |arc: &[u32]| -> Option<u32> {
        let rs: BTreeSet<u32> = arc
            .windows(2)
            .map(|w| oriented_face_of(w[0], w[1]))
            .collect::<Option<_>>()?;
        (rs.len() == 1).then(|| *rs.first().unwrap_or(&0))
    };
    let (r0, r1) = (side(&arc0)?, side(&arc1)?);
    if r0 == r1 {
        return None;
    }
    let foam = FoamSide {
        arcs: [&arc0, &arc1],
        regions: [r0, r1],
        path: &path,
        label,
        old_ends,
    };
    let s = stitch_across(positions, &foam, &patch_x.boundary, x);
    let removed: BTreeSet<usize> = patch_x
        .faces
        .iter()
        .chain(&patch_y.faces)
        .copied()
        .collect();
    let interior: BTreeSet<u32> = patch_x
        .interior
        .iter()
        .chain(
            patch_y
                .interior
                .iter()
                .filter(|v| !border_inside.contains(v)),
        )
        .copied()
        .collect();
    let mut walls = vec![[r0, x], [r1, x]];
    walls.sort_unstable();
    checked(
        positions, triangles, labels, regions, walls, removed, interior, s,
    )
}

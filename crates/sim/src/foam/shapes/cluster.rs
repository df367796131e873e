//! A random cluster of bubbles: balls packed so that neighbours overlap, split by
//! their power diagram (so walls are flat, as the radical planes of intersecting
//! spheres are), meshed by multi-material marching tetrahedra and snapped onto the
//! analytic surfaces.
//!
//! Regions: a point belongs to the bubble minimising the power distance
//! `|x − c_i|² − r_i²` when that minimum is negative (the point is in some ball),
//! else to the air. Each bubble is then its power cell ∩ its ball, a convex set.
//! This is the usual start for foam simulations (HGF's `foaminit` grows overlapping
//! spheres the same way); the angles are not yet Plateau's, the dynamics relax them.
//!
//! Meshing (the multi-material marching tetrahedra of Bloomenthal & Ferguson 1995,
//! "Polygonization of non-manifold implicit surfaces", on a body-centred cubic
//! lattice, whose tetrahedra are all congruent and well shaped):
//! - a tetrahedron with two labels gets the classic marching-tetrahedra triangle
//!   (one corner apart) or quad (two and two) on its edge midpoints;
//! - one with three or four labels gets, on each face, the segments that split the
//!   face between its corners' labels (edge midpoint to edge midpoint when the face
//!   has two labels, edge midpoints to the face centroid when it has three), each
//!   coned to the tetrahedron's centroid.
//!
//! Faces of both kinds agree on shared lattice faces, and vertices are keyed by the
//! lattice edge, face or tetrahedron they come from, so the result is welded and
//! every region closed. Every vertex is then moved onto its analytic surface by the
//! labels around it (two: its sphere or power plane; three: the border circle or
//! line; four: the corner point), and smoothed tangentially, borders along borders.
//! Marching makes borders about three times denser than sheets, so short edges and
//! slivers' shortest edges are then collapsed (into the endpoint with more labels,
//! under the link condition, never leaving a face without a sheet vertex) and the
//! mesh re-snapped. Only the largest connected component is kept.
//!
//! Snapping goes only onto the part of a locus that is a feature of the diagram
//! ([`Locus::snap`]): where the lattice's topology differs from the diagram's next
//! to a corner, the plain projection put vertices on the extension of a sheet or
//! border past its end and folded their faces across their neighbours (39 crossing
//! pairs for `cluster:20`, seed 1; 0 now). What is left is relaxed locally: crossing
//! faces and slivers by Laplacian passes on their neighbourhood, undone when they do
//! not help ([`relax_crossings`]), then slivers vertex by vertex ([`improve_slivers`]).
//!
//! Where that still leaves a defect, the same clean-up after the foam remesher
//! (`remesh_foam`, 3 iterations at `h`) is tried and kept if cleaner.
//!
//! Known limits: where the diagram has a wall much smaller than the lattice (two
//! corners of the same labels a fraction of an edge apart) the marching mesh has a
//! strip of wall without interior vertices, which the snap flattens: `cluster:8,2`
//! keeps faces down to 1.7° (no crossings), `cluster:64,1` 0.2°. Resolving that
//! needs a topological change (dropping the tiny wall, part 2's T1).

use std::collections::HashMap;

use glam::DVec3;

use super::builder::Builder;
use crate::foam::LabelledSoup;

/// Default edge length of [`cluster`], in units of the mean bubble radius (1).
pub const CLUSTER_EDGE: f64 = 0.15;

/// Neighbours are packed until their centre distance is `(1 − OVERLAP)·(r_i + r_j)`.
pub const OVERLAP: f64 = 0.2;

/// Radii are uniform in `[RADIUS_MIN, RADIUS_MAX]`.
const RADIUS_MIN: f64 = 0.7;
const RADIUS_MAX: f64 = 1.3;

/// BCC cube size over the target edge: the marching triangles' edges are about
/// half a lattice edge.
const LATTICE_PER_EDGE: f64 = 2.8;

const SMOOTHING_PASSES: usize = 30;

/// The balls of a cluster, before meshing.
#[derive(Clone, Debug, PartialEq)]
pub struct ClusterPacking {
    pub centres: Vec<DVec3>,
    pub radii: Vec<f64>,
}

impl ClusterPacking {
    /// The region of `x`: `i + 1` for the ball `i` of least power distance when that
    /// is negative, else 0 (air).
    pub fn region(&self, x: DVec3) -> u32 {
        let mut best = (0.0, 0);
        for (i, (c, r)) in self.centres.iter().zip(&self.radii).enumerate() {
            let power = x.distance_squared(*c) - r * r;
            if power < best.0 {
                best = (power, i as u32 + 1);
            }
        }
        best.1
    }

    /// The radical plane between bubbles `i` and `j` (regions `i + 1`, `j + 1`) as
    /// `(unit normal from i to j, offset)`.
    fn plane(&self, i: usize, j: usize) -> (DVec3, f64) {
        let (ci, cj) = (self.centres[i], self.centres[j]);
        let (ri, rj) = (self.radii[i], self.radii[j]);
        let axis = cj - ci;
        let l = axis.length();
        let offset = (cj.length_squared() - ci.length_squared() - rj * rj + ri * ri) / (2.0 * l);
        (axis / l, offset)
    }

    /// Whether the balls' overlap graph is connected.
    #[allow(clippy::needless_range_loop)] // j indexes three arrays
    pub fn connected(&self) -> bool {
        let n = self.centres.len();
        let mut seen = vec![false; n];
        let mut stack = vec![0];
        seen[0] = true;
        while let Some(i) = stack.pop() {
            for j in 0..n {
                if !seen[j]
                    && self.centres[i].distance(self.centres[j]) < self.radii[i] + self.radii[j]
                {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        seen.iter().all(|&s| s)
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a tiny deterministic generator, enough
/// for placing bubbles.
pub(super) struct SplitMix(pub(super) u64);

impl SplitMix {
    pub(super) fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(super) fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform on the unit sphere (rejection from the cube).
    fn direction(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(self.unit(), self.unit(), self.unit()) * 2.0 - 1.0;
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
}

/// Packs `n` balls: each new one touches a random earlier one at the target
/// distance, then rounds of a pull towards the centroid and pairwise pushes out to
/// the target distance make the cluster compact and connected.
pub fn cluster_packing(n: u32, seed: u64) -> ClusterPacking {
    let n = n.max(1) as usize;
    let mut rng = SplitMix(seed);
    let radii: Vec<f64> = (0..n)
        .map(|_| RADIUS_MIN + (RADIUS_MAX - RADIUS_MIN) * rng.unit())
        .collect();
    let target = |i: usize, j: usize| (1.0 - OVERLAP) * (radii[i] + radii[j]);
    let mut centres = vec![DVec3::ZERO];
    for i in 1..n {
        let j = (rng.next() % i as u64) as usize;
        let c = centres[j] + rng.direction() * target(i, j);
        centres.push(c);
    }
    let mut packing = ClusterPacking {
        centres,
        radii: radii.clone(),
    };
    for round in 0..1000 {
        let c = &mut packing.centres;
        let centroid = c.iter().sum::<DVec3>() / n as f64;
        for p in c.iter_mut() {
            *p += (centroid - *p) * 0.05;
        }
        for _ in 0..4 {
            for i in 0..n {
                for j in i + 1..n {
                    let d = c[j] - c[i];
                    let l = d.length();
                    let t = target(i, j);
                    if l < t {
                        let push = if l > 1e-12 { d / l } else { DVec3::X } * (0.5 * (t - l));
                        c[i] -= push;
                        c[j] += push;
                    }
                }
            }
        }
        if round >= 100 && packing.connected() {
            break;
        }
    }
    let centroid = packing.centres.iter().sum::<DVec3>() / n as f64;
    for p in &mut packing.centres {
        *p -= centroid;
    }
    packing
}

/// `n` bubbles (regions 1..=n) of radii 0.7..1.3 packed by [`cluster_packing`] with
/// seed `seed`, meshed with edges about `h` long (clamped to at least 0.02). The
/// faces between bubble `i` and the air are `[i, 0]`; walls are `[i, j]`, `i < j`.
pub fn cluster(n: u32, seed: u64, h: f64) -> LabelledSoup {
    foam_of_balls(&cluster_packing(n, seed), h)
}

/// The core every ball-based built-in shares ([`cluster`], `lattice`): the foam of
/// the power diagram of `packing`'s balls (each bubble its power cell ∩ its ball),
/// meshed with edges about `h` long (clamped to at least 0.02) and labelled `[i, 0]`
/// against the air, `[i, j]` with `i < j` in walls.
pub(crate) fn foam_of_balls(packing: &ClusterPacking, h: f64) -> LabelledSoup {
    let mut foam = mesh(packing, h.max(0.02));
    orient_sheets(&mut foam);
    foam
}

/// Rewinds the faces the marching left labelled the other way round (each
/// tetrahedron orients its own pieces) to the documented labels. The same surface
/// and regions, but each sheet then wound one way, which the volume solve relies on
/// to use the integrator's normals instead of re-gathering every vertex of a sheet
/// wound both ways.
fn orient_sheets(foam: &mut LabelledSoup) {
    for (t, l) in foam.soup.triangles.iter_mut().zip(&mut foam.labels) {
        let [a, b] = *l;
        let want = if a.min(b) == 0 {
            [a.max(b), 0]
        } else {
            [a.min(b), a.max(b)]
        };
        if *l != want {
            t.swap(1, 2);
            *l = want;
        }
    }
}

/// Lattice point code from doubled integer coordinates (corners even, cube centres
/// odd), 21 bits each.
fn code(p: [i64; 3]) -> u64 {
    (p[0] as u64) | ((p[1] as u64) << 21) | ((p[2] as u64) << 42)
}

fn mesh(packing: &ClusterPacking, h: f64) -> LabelledSoup {
    let n = packing.centres.len();
    let a = LATTICE_PER_EDGE * h;
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for (c, r) in packing.centres.iter().zip(&packing.radii) {
        lo = lo.min(*c - DVec3::splat(*r));
        hi = hi.max(*c + DVec3::splat(*r));
    }
    let origin = lo - DVec3::splat(1.5 * a);
    let cells = ((hi - lo) / a).ceil().as_i64vec3() + 3;
    let position =
        |p: [i64; 3]| origin + DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) * (0.5 * a);
    let mut label_cache: HashMap<u64, u32> = HashMap::new();
    let mut label = |p: [i64; 3]| {
        *label_cache
            .entry(code(p))
            .or_insert_with(|| packing.region(position(p)))
    };

    let mut b = Builder::default();
    let mut keys: HashMap<[u64; 4], u32> = HashMap::new();
    let mut vertex = |b: &mut Builder, corners: &[[i64; 3]]| -> u32 {
        let mut key = [u64::MAX; 4];
        for (k, c) in corners.iter().enumerate() {
            key[k] = code(*c);
        }
        key[..corners.len()].sort_unstable();
        *keys.entry(key).or_insert_with(|| {
            let p = corners.iter().map(|&c| position(c)).sum::<DVec3>() / corners.len() as f64;
            b.vertex(p)
        })
    };

    let dims = [cells.x, cells.y, cells.z];
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for i in 0..dims[0] {
            for j in 0..dims[1] {
                for k in 0..dims[2] {
                    let cube = [i, j, k];
                    if cube[axis] + 1 >= dims[axis] {
                        continue;
                    }
                    let centre = |c: [i64; 3]| [2 * c[0] + 1, 2 * c[1] + 1, 2 * c[2] + 1];
                    let mut next = cube;
                    next[axis] += 1;
                    let (pa, pb) = (centre(cube), centre(next));
                    // The shared face's corners in cyclic order.
                    let mut face = [[0i64; 3]; 4];
                    for (q, (du, dv)) in [(0, 0), (1, 0), (1, 1), (0, 1)].into_iter().enumerate() {
                        let mut c = [2 * i, 2 * j, 2 * k];
                        c[axis] += 2;
                        c[u] += 2 * du;
                        c[v] += 2 * dv;
                        face[q] = c;
                    }
                    for q in 0..4 {
                        let tet = [pa, pb, face[q], face[(q + 1) % 4]];
                        let labels = tet.map(&mut label);
                        if labels.iter().all(|&l| l == labels[0]) {
                            continue;
                        }
                        march(&mut b, &mut vertex, &tet, labels, &position);
                    }
                }
            }
        }
    }
    let mut foam = b.finish(n as u32 + 1);
    keep_largest_component(&mut foam);
    snap_and_smooth(&mut foam, packing);
    // Marching leaves borders about three times denser than sheets (a face and a
    // tetrahedron centroid per tetrahedron crossed) and slivers where the snap
    // squeezed rows: collapse short edges where that keeps the topology, re-snap.
    for _ in 0..COLLAPSE_ROUNDS {
        if collapse_short_edges(&mut foam, packing, COLLAPSE_BELOW * h) == 0 {
            break;
        }
        snap_and_smooth(&mut foam, packing);
    }
    for _ in 0..UNFOLD_ROUNDS {
        if unfold(&mut foam, packing) == 0 {
            break;
        }
    }
    // What the snap still gets wrong is local: relax it, then the slivers.
    let unfolded = foam.clone();
    clean_up(&mut foam, packing);
    let defects = defect_count(&foam);
    if defects != (0, 0) {
        // Where a wall is below the lattice's resolution the foam remesher's flips
        // and collapses can give the relaxation room: keep whichever is cleaner.
        let mut other = unfolded;
        let params = crate::foam::remesh::FoamRemeshParams {
            target_edge: Some(h),
            iterations: 3,
            // Uniform: this pass only gives the relaxation room, at the lattice's size.
            border_refinement: 1.0,
            ..Default::default()
        };
        let remeshed = crate::foam::remesh::remesh_foam(
            &mut other,
            &mut crate::mesh::VertexAttributes::default(),
            &params,
        );
        if remeshed.is_ok() {
            clean_up(&mut other, packing);
            if defect_count(&other) < defects && other.validate().is_ok() {
                foam = other;
            }
        }
    }
    foam
}

/// [`relax_crossings`], then rounds of [`improve_slivers`].
fn clean_up(foam: &mut LabelledSoup, packing: &ClusterPacking) {
    relax_crossings(foam, packing, RELAX_ROUNDS, RELAX_BELOW_DEGREES);
    for _ in 0..SLIVER_ROUNDS {
        if improve_slivers(foam, packing, SLIVER_GOAL_DEGREES) == 0 {
            break;
        }
    }
}

/// Crossing pairs, and faces with an angle under 5°.
fn defect_count(foam: &LabelledSoup) -> (usize, usize) {
    let pairs =
        crate::foam::intersect::find_intersections(&foam.soup.positions, &foam.soup.triangles);
    let thin = foam
        .soup
        .triangles
        .iter()
        .filter(|t| face_min_angle(t.map(|v| foam.soup.positions[v as usize])) < 5.0)
        .count();
    (pairs.len(), thin)
}

/// Greedy removal of slivers: each vertex of a face with an angle under
/// `min_deg` tries positions (towards its neighbours' mean; a sheet vertex also
/// away from the line of each opposite edge) on its locus where that is a real
/// feature there, else free, and takes the one with the best smallest angle
/// around it when that beats the current one and keeps every face around it
/// facing its old way. Moves that create an intersection are undone. Corners
/// snapped to the diagram's corners stay put. Returns the number of moves kept.
fn improve_slivers(foam: &mut LabelledSoup, packing: &ClusterPacking, min_deg: f64) -> usize {
    let (all, along) = neighbourhoods(foam);
    let vertex_labels = labels_at_vertices(foam);
    let nv = foam.soup.positions.len();
    let mut faces_of: Vec<Vec<usize>> = vec![Vec::new(); nv];
    for (f, t) in foam.soup.triangles.iter().enumerate() {
        for &v in t {
            faces_of[v as usize].push(f);
        }
    }
    let mut suspects: Vec<usize> = Vec::new();
    for t in &foam.soup.triangles {
        if face_min_angle(t.map(|v| foam.soup.positions[v as usize])) < min_deg {
            suspects.extend(t.map(|v| v as usize));
        }
    }
    suspects.sort_unstable();
    suspects.dedup();
    let before = foam.soup.positions.clone();
    let mut moved_set: Vec<usize> = Vec::new();
    for v in suspects {
        let labels = &vertex_labels[v];
        let locus = Locus::of(labels, packing);
        let p = foam.soup.positions[v];
        let fixed_corner =
            labels.len() >= 4 && locus.snap(packing, p).is_some_and(|q| q.distance(p) < 1e-9);
        if fixed_corner || labels.len() > 4 {
            continue;
        }
        let place = |x: DVec3| locus.snap(packing, x).unwrap_or(x);
        let score = |foam: &LabelledSoup, at: DVec3| -> (f64, bool) {
            let mut worst = f64::INFINITY;
            let mut turned = false;
            for &f in &faces_of[v] {
                let t = foam.soup.triangles[f];
                let old = t.map(|x| foam.soup.positions[x as usize]);
                let new = t.map(|x| {
                    if x as usize == v {
                        at
                    } else {
                        foam.soup.positions[x as usize]
                    }
                });
                worst = worst.min(face_min_angle(new));
                let n0 = (old[1] - old[0]).cross(old[2] - old[0]);
                let n1 = (new[1] - new[0]).cross(new[2] - new[0]);
                if n0.dot(n1) <= 0.0 && face_min_angle(old) > 1.0 {
                    turned = true;
                }
            }
            (worst, turned)
        };
        let ring: &[u32] = if labels.len() == 3 {
            &along[v]
        } else {
            &all[v]
        };
        let mean = ring
            .iter()
            .map(|&u| foam.soup.positions[u as usize])
            .sum::<DVec3>()
            / ring.len().max(1) as f64;
        let mut candidates: Vec<DVec3> = [0.25, 0.5, 1.0]
            .iter()
            .map(|t| p + *t * (mean - p))
            .collect();
        let full_mean = all[v]
            .iter()
            .map(|&u| foam.soup.positions[u as usize])
            .sum::<DVec3>()
            / all[v].len().max(1) as f64;
        for &f in &faces_of[v] {
            let others: Vec<DVec3> = foam.soup.triangles[f]
                .iter()
                .filter(|&&x| x as usize != v)
                .map(|&x| foam.soup.positions[x as usize])
                .collect();
            let (a, b) = (others[0], others[1]);
            let e = (b - a).normalize_or_zero();
            let foot = a + e * (p - a).dot(e);
            let mut away = p - foot;
            if away.length() < 1e-9 {
                away = full_mean - foot;
                away -= e * away.dot(e);
            }
            let away = away.normalize_or_zero() * a.distance(b);
            let m = 0.5 * (a + b);
            for s in [0.15, 0.3, 0.5] {
                candidates.push(p + away * s);
                candidates.push(m + (p - m) - e * (p - m).dot(e) + away * s);
            }
        }
        let (here, _) = score(foam, p);
        let mut best = (here, p);
        for c in candidates {
            let q = place(c);
            if !q.is_finite() {
                continue;
            }
            let (s, turned) = score(foam, q);
            if !turned && s > best.0 + 1e-6 {
                best = (s, q);
            }
        }
        if best.1 != p {
            foam.soup.positions[v] = best.1;
            moved_set.push(v);
        }
    }
    // Undo moves that made faces cross.
    for _ in 0..4 {
        let pairs =
            crate::foam::intersect::find_intersections(&foam.soup.positions, &foam.soup.triangles);
        let mut undone = 0;
        for pr in pairs {
            for f in pr {
                for x in foam.soup.triangles[f as usize] {
                    let x = x as usize;
                    if foam.soup.positions[x] != before[x] {
                        foam.soup.positions[x] = before[x];
                        undone += 1;
                    }
                }
            }
        }
        if undone == 0 {
            break;
        }
    }
    moved_set
        .iter()
        .filter(|&&v| foam.soup.positions[v] != before[v])
        .count()
}

/// Sheet neighbours (all edges) and border neighbours (edges with 3+ faces).
fn neighbourhoods(foam: &LabelledSoup) -> (Vec<Vec<u32>>, Vec<Vec<u32>>) {
    let nv = foam.soup.positions.len();
    let mut faces_of_edge: HashMap<[u32; 2], u32> = HashMap::new();
    for t in &foam.soup.triangles {
        for k in 0..3 {
            let (u, v) = (t[k], t[(k + 1) % 3]);
            *faces_of_edge.entry([u.min(v), u.max(v)]).or_default() += 1;
        }
    }
    let mut all: Vec<Vec<u32>> = vec![Vec::new(); nv];
    let mut along: Vec<Vec<u32>> = vec![Vec::new(); nv];
    let mut edges: Vec<(&[u32; 2], &u32)> = faces_of_edge.iter().collect();
    edges.sort_unstable();
    for (e, &count) in edges {
        for (x, y) in [(e[0], e[1]), (e[1], e[0])] {
            all[x as usize].push(y);
            if count >= 3 {
                along[x as usize].push(y);
            }
        }
    }
    (all, along)
}

fn face_min_angle(p: [DVec3; 3]) -> f64 {
    let a = (0..3)
        .map(|k| (p[(k + 1) % 3] - p[k]).angle_between(p[(k + 2) % 3] - p[k]))
        .fold(f64::INFINITY, f64::min);
    if a.is_nan() {
        0.0
    } else {
        a.to_degrees()
    }
}

/// Local relaxation of faces that still cross: the vertices of intersecting
/// pairs and `ring` rings of neighbours around them get a few unconstrained
/// Laplacian passes (sheet vertices over all neighbours, border vertices along
/// their border, corners fixed), which untangles what the snap folded since the
/// marching mesh itself is embedded. A round that does not reduce the number of
/// crossing pairs is undone and retried with a wider ring.
fn relax_crossings(foam: &mut LabelledSoup, packing: &ClusterPacking, rounds: usize, min_deg: f64) {
    let (all, along) = neighbourhoods(foam);
    let vertex_labels = labels_at_vertices(foam);
    // Corners on the diagram's corners stay; the others follow their neighbours.
    let pinned: Vec<bool> = vertex_labels
        .iter()
        .zip(&foam.soup.positions)
        .map(|(l, &p)| l.len() > 4 || Locus::of(l, packing).project(p).distance(p) < 1e-9)
        .collect();
    let nv = foam.soup.positions.len();
    let mut ring = 1;
    let slivers = |foam: &LabelledSoup| -> Vec<usize> {
        (0..foam.soup.triangles.len())
            .filter(|&f| {
                let t = foam.soup.triangles[f];
                face_min_angle(t.map(|v| foam.soup.positions[v as usize])) < min_deg
            })
            .collect()
    };
    let mut best: Option<((usize, usize), Vec<DVec3>)> = None;
    for _ in 0..rounds {
        let mut pairs =
            crate::foam::intersect::find_intersections(&foam.soup.positions, &foam.soup.triangles);
        let mut thin = slivers(foam);
        let score = (pairs.len(), thin.len());
        if let Some((count, saved)) = &best {
            if score >= *count {
                foam.soup.positions = saved.clone();
                ring += 1;
                if ring > 5 {
                    break;
                }
                pairs = crate::foam::intersect::find_intersections(
                    &foam.soup.positions,
                    &foam.soup.triangles,
                );
                thin = slivers(foam);
            } else {
                best = Some((score, foam.soup.positions.clone()));
            }
        } else {
            best = Some((score, foam.soup.positions.clone()));
        }
        if pairs.is_empty() && thin.is_empty() {
            break;
        }
        let mut mark = vec![false; nv];
        for f in pairs.iter().flatten().map(|&f| f as usize).chain(thin) {
            for v in foam.soup.triangles[f] {
                mark[v as usize] = true;
            }
        }
        for _ in 0..ring {
            let m = mark.clone();
            for v in 0..nv {
                if m[v] {
                    for &u in &all[v] {
                        mark[u as usize] = true;
                    }
                }
            }
        }
        let set: Vec<usize> = (0..nv).filter(|&v| mark[v]).collect();
        for _ in 0..RELAX_PASSES {
            let positions = &foam.soup.positions;
            let next: Vec<(usize, DVec3)> = set
                .iter()
                .map(|&v| {
                    let p = positions[v];
                    let mean = |n: &[u32]| {
                        if n.is_empty() {
                            p
                        } else {
                            n.iter().map(|&u| positions[u as usize]).sum::<DVec3>() / n.len() as f64
                        }
                    };
                    let q = match vertex_labels[v].len() {
                        2 => 0.5 * (p + mean(&all[v])),
                        3 => 0.5 * (p + mean(&along[v])),
                        _ if pinned[v] => p,
                        _ => 0.5 * (p + mean(&all[v])),
                    };
                    (v, q)
                })
                .collect();
            for (v, q) in next {
                foam.soup.positions[v] = q;
            }
        }
    }
    if let Some((count, saved)) = best {
        let now =
            crate::foam::intersect::find_intersections(&foam.soup.positions, &foam.soup.triangles);
        if (now.len(), slivers(foam).len()) > count {
            foam.soup.positions = saved;
        }
    }
}

const UNFOLD_ROUNDS: usize = 6;
/// Rounds of [`relax_crossings`] and its Laplacian passes per round.
const RELAX_ROUNDS: usize = 4;
const RELAX_PASSES: usize = 5;
/// Faces with an angle under this are relaxed with the crossings.
const RELAX_BELOW_DEGREES: f64 = 5.0;
/// Rounds of [`improve_slivers`], and the smallest angle it works towards.
const SLIVER_ROUNDS: usize = 6;
const SLIVER_GOAL_DEGREES: f64 = 6.0;

/// Greedy untangling of faces that face against their sheet: each sheet or border
/// vertex of such a face tries a few positions on its own locus (towards and past
/// its neighbours' mean, through the midpoints of the folded faces' other edges)
/// and takes the one with the fewest folded faces around it, then the best
/// smallest angle, only if strictly better than where it is. Returns the number of
/// vertices moved.
fn unfold(foam: &mut LabelledSoup, packing: &ClusterPacking) -> usize {
    let folded = |foam: &LabelledSoup, f: usize, v: usize, at: DVec3| -> (bool, f64) {
        let t = foam.soup.triangles[f];
        let p = t.map(|x| {
            if x as usize == v {
                at
            } else {
                foam.soup.positions[x as usize]
            }
        });
        let n = (p[1] - p[0]).cross(p[2] - p[0]);
        let wrong = n.dot(expected_normal(
            packing,
            foam.labels[f],
            (p[0] + p[1] + p[2]) / 3.0,
        )) <= 0.0;
        let angle = (0..3)
            .map(|k| (p[(k + 1) % 3] - p[k]).angle_between(p[(k + 2) % 3] - p[k]))
            .fold(f64::INFINITY, f64::min);
        (wrong, if angle.is_nan() { 0.0 } else { angle })
    };
    let nv = foam.soup.positions.len();
    let mut faces_of: Vec<Vec<usize>> = vec![Vec::new(); nv];
    for (f, t) in foam.soup.triangles.iter().enumerate() {
        for &v in t {
            faces_of[v as usize].push(f);
        }
    }
    let vertex_labels = labels_at_vertices(foam);
    let mut suspects: Vec<usize> = Vec::new();
    for f in 0..foam.soup.triangles.len() {
        let t = foam.soup.triangles[f];
        if folded(foam, f, usize::MAX, DVec3::ZERO).0 {
            suspects.extend(
                t.iter()
                    .map(|&v| v as usize)
                    .filter(|&v| matches!(vertex_labels[v].len(), 2 | 3)),
            );
        }
    }
    suspects.sort_unstable();
    suspects.dedup();
    let mut moved = 0;
    for v in suspects {
        let locus = Locus::of(&vertex_labels[v], packing);
        let p = foam.soup.positions[v];
        let score = |foam: &LabelledSoup, at: DVec3| -> (usize, f64) {
            let mut wrong = 0;
            let mut worst = f64::INFINITY;
            for &f in &faces_of[v] {
                let (w, a) = folded(foam, f, v, at);
                wrong += usize::from(w);
                worst = worst.min(a);
            }
            (wrong, -worst)
        };
        let mut neighbours: Vec<DVec3> = Vec::new();
        let mut candidates: Vec<DVec3> = Vec::new();
        for &f in &faces_of[v] {
            let others: Vec<DVec3> = foam.soup.triangles[f]
                .iter()
                .filter(|&&x| x as usize != v)
                .map(|&x| foam.soup.positions[x as usize])
                .collect();
            let m = 0.5 * (others[0] + others[1]);
            candidates.push(m + 0.25 * (m - p));
            candidates.push(m + 0.5 * (m - p));
            neighbours.extend(others);
        }
        let mean = neighbours.iter().sum::<DVec3>() / neighbours.len().max(1) as f64;
        for t in [0.5, 1.0, 1.5] {
            candidates.push(p + t * (mean - p));
        }
        let here = score(foam, p);
        // Never trade a fold for a needle: keep the worst angle above 1° (or what
        // it already was, if less).
        let floor = (-here.1).min(1f64.to_radians());
        let mut best = (here, p);
        for c in candidates {
            let q = locus.snap(packing, c).unwrap_or(c);
            if !q.is_finite() {
                continue;
            }
            let s = score(foam, q);
            if -s.1 >= floor
                && (s.0 < best.0 .0 || (s.0 == best.0 .0 && best.1 != p && s.1 < best.0 .1))
            {
                best = (s, q);
            }
        }
        if best.1 != p {
            foam.soup.positions[v] = best.1;
            moved += 1;
        }
    }
    moved
}

/// The direction a face labelled `[a, b]` at `x` should face: out of sphere `a`,
/// into sphere `b`, or along the radical plane's normal from `a` to `b`.
fn expected_normal(packing: &ClusterPacking, [a, b]: [u32; 2], x: DVec3) -> DVec3 {
    match (a, b) {
        (0, j) => packing.centres[j as usize - 1] - x,
        (i, 0) => x - packing.centres[i as usize - 1],
        (i, j) => packing.plane(i as usize - 1, j as usize - 1).0,
    }
}

/// Faces facing the wrong way, by [`expected_normal`] (for the tests).
#[cfg(test)]
fn inverted_faces(foam: &LabelledSoup, packing: &ClusterPacking) -> Vec<usize> {
    (0..foam.soup.triangles.len())
        .filter(|&f| {
            let p = foam.soup.triangles[f].map(|v| foam.soup.positions[v as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            n.dot(expected_normal(
                packing,
                foam.labels[f],
                (p[0] + p[1] + p[2]) / 3.0,
            )) <= 0.0
        })
        .collect()
}

/// Edges shorter than this fraction of `h` are collapsed where allowed.
const COLLAPSE_BELOW: f64 = 0.5;
const COLLAPSE_ROUNDS: usize = 8;
/// Faces with an angle below this get their shortest edge collapsed too.
const SLIVER_DEGREES: f64 = 12.0;

/// The sorted labels of the faces around each vertex.
fn labels_at_vertices(foam: &LabelledSoup) -> Vec<Vec<u32>> {
    let mut vertex_labels: Vec<Vec<u32>> = vec![Vec::new(); foam.soup.positions.len()];
    for (t, l) in foam.soup.triangles.iter().zip(&foam.labels) {
        for &v in t {
            for &r in l {
                if !vertex_labels[v as usize].contains(&r) {
                    vertex_labels[v as usize].push(r);
                }
            }
        }
    }
    for l in &mut vertex_labels {
        l.sort_unstable();
    }
    vertex_labels
}

/// One greedy pass of edge collapses, shortest edges first: an edge collapses into
/// the endpoint whose labels include the other's (a sheet vertex into a border or
/// corner, a border vertex into a corner, or alike vertices into their projected
/// midpoint), only when the link condition holds (the endpoints' common neighbours
/// are exactly the edge's opposite vertices, so no face is duplicated and no region
/// opens) and no remaining face turns over. Returns the number of collapses.
fn collapse_short_edges(foam: &mut LabelledSoup, packing: &ClusterPacking, below: f64) -> usize {
    let vertex_labels = labels_at_vertices(foam);
    let nv = foam.soup.positions.len();
    let mut faces_of: Vec<Vec<usize>> = vec![Vec::new(); nv];
    for (f, t) in foam.soup.triangles.iter().enumerate() {
        for &v in t {
            faces_of[v as usize].push(f);
        }
    }
    // Short edges, and the shortest edge of every sliver (a vertex squeezed
    // against a border, where no flip is allowed).
    let mut candidates: Vec<(f64, u32, u32)> = Vec::new();
    for t in &foam.soup.triangles {
        let p = t.map(|v| foam.soup.positions[v as usize]);
        let sliver = (0..3).any(|k| {
            (p[(k + 1) % 3] - p[k])
                .angle_between(p[(k + 2) % 3] - p[k])
                .to_degrees()
                < SLIVER_DEGREES
        });
        let mut shortest = (f64::INFINITY, 0, 0);
        for k in 0..3 {
            let (u, v) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
            let l = p[k].distance(p[(k + 1) % 3]);
            if l < below {
                candidates.push((l, u, v));
            }
            if l < shortest.0 {
                shortest = (l, u, v);
            }
        }
        if sliver && shortest.0 >= below {
            candidates.push(shortest);
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    candidates.dedup_by(|a, b| a.1 == b.1 && a.2 == b.2);
    let mut alive = vec![true; foam.soup.triangles.len()];
    let mut touched = vec![false; nv];
    let mut collapses = 0;
    for (_, u, v) in candidates {
        let (u, v) = (u as usize, v as usize);
        if touched[u] || touched[v] {
            continue;
        }
        let (lu, lv) = (&vertex_labels[u], &vertex_labels[v]);
        if lu.len() > 4 || lv.len() > 4 {
            continue;
        }
        let subset = |a: &[u32], b: &[u32]| a.iter().all(|x| b.contains(x));
        let (keep, gone) = if subset(lv, lu) {
            (u, v)
        } else if subset(lu, lv) {
            (v, u)
        } else {
            continue;
        };
        let p = &foam.soup.positions;
        let locus = Locus::of(&vertex_labels[keep], packing);
        let target = if lu == lv {
            let m = 0.5 * (p[u] + p[v]);
            locus.snap(packing, m).unwrap_or(m)
        } else {
            p[keep]
        };
        let edge_faces: Vec<usize> = faces_of[keep]
            .iter()
            .copied()
            .filter(|&f| alive[f] && foam.soup.triangles[f].contains(&(gone as u32)))
            .collect();
        if edge_faces.is_empty() {
            continue;
        }
        let neighbours = |w: usize| -> Vec<u32> {
            let mut n: Vec<u32> = faces_of[w]
                .iter()
                .filter(|&&f| alive[f])
                .flat_map(|&f| foam.soup.triangles[f])
                .filter(|&x| x as usize != u && x as usize != v)
                .collect();
            n.sort_unstable();
            n.dedup();
            n
        };
        let (nu, nk) = (neighbours(gone), neighbours(keep));
        let common: Vec<u32> = nu.iter().copied().filter(|x| nk.contains(x)).collect();
        let mut opposite: Vec<u32> = edge_faces
            .iter()
            .flat_map(|&f| foam.soup.triangles[f])
            .filter(|&x| x as usize != u && x as usize != v)
            .collect();
        opposite.sort_unstable();
        opposite.dedup();
        if common != opposite {
            continue;
        }
        // No face of either endpoint may turn over or collapse to a sliver.
        let moved = |x: u32| {
            if x as usize == u || x as usize == v {
                target
            } else {
                p[x as usize]
            }
        };
        let flips = faces_of[keep]
            .iter()
            .chain(&faces_of[gone])
            .filter(|&&f| alive[f] && !edge_faces.contains(&f))
            .any(|&f| {
                let t = foam.soup.triangles[f];
                let [a, b, c] = t.map(|x| p[x as usize]);
                let before = (b - a).cross(c - a);
                // Every face keeps a sheet vertex: three border vertices would be
                // snapped onto one border curve, a straight line or nearly.
                let rank = |x: u32| {
                    vertex_labels[if x as usize == gone { keep } else { x as usize }].len()
                };
                if t.iter().all(|&x| rank(x) >= 3) {
                    return true;
                }
                let [a, b, c] = t.map(moved);
                let after = (b - a).cross(c - a);
                after.dot(before) <= 0.25 * before.length() * after.length()
            });
        if flips {
            continue;
        }
        for &f in &edge_faces {
            alive[f] = false;
        }
        let moving: Vec<usize> = faces_of[gone]
            .iter()
            .copied()
            .filter(|&f| alive[f])
            .collect();
        for f in moving {
            for x in &mut foam.soup.triangles[f] {
                if *x as usize == gone {
                    *x = keep as u32;
                }
            }
            faces_of[keep].push(f);
        }
        foam.soup.positions[keep] = target;
        touched[u] = true;
        touched[v] = true;
        collapses += 1;
    }
    if collapses > 0 {
        let mut f = 0;
        foam.soup.triangles.retain(|_| {
            f += 1;
            alive[f - 1]
        });
        let mut f = 0;
        foam.labels.retain(|_| {
            f += 1;
            alive[f - 1]
        });
        // Renumber the vertices still used, in order.
        let mut remap = vec![u32::MAX; nv];
        let mut positions = Vec::new();
        for t in &mut foam.soup.triangles {
            for x in t.iter_mut() {
                if remap[*x as usize] == u32::MAX {
                    remap[*x as usize] = positions.len() as u32;
                    positions.push(foam.soup.positions[*x as usize]);
                }
                *x = remap[*x as usize];
            }
        }
        foam.soup.positions = positions;
    }
    collapses
}

/// Emits the interface triangles of one tetrahedron with at least two labels.
fn march(
    b: &mut Builder,
    vertex: &mut impl FnMut(&mut Builder, &[[i64; 3]]) -> u32,
    tet: &[[i64; 3]; 4],
    labels: [u32; 4],
    position: &impl Fn([i64; 3]) -> DVec3,
) {
    let x = tet.map(position);
    let mut distinct = labels.to_vec();
    distinct.sort_unstable();
    distinct.dedup();
    let mid = |b: &mut Builder,
               vertex: &mut dyn FnMut(&mut Builder, &[[i64; 3]]) -> u32,
               i: usize,
               j: usize| { vertex(b, &[tet[i], tet[j]]) };
    if distinct.len() == 2 {
        let group: Vec<usize> = (0..4).filter(|&c| labels[c] == labels[0]).collect();
        let other: Vec<usize> = (0..4).filter(|&c| labels[c] != labels[0]).collect();
        let mean = |s: &[usize]| s.iter().map(|&c| x[c]).sum::<DVec3>() / s.len() as f64;
        let dir = mean(&other) - mean(&group);
        let pair = [labels[group[0]], labels[other[0]]];
        let normal = move |_: DVec3| dir;
        match (group.len(), other.len()) {
            (1, 3) | (3, 1) => {
                let (lone, rest) = if group.len() == 1 {
                    (group[0], &other)
                } else {
                    (other[0], &group)
                };
                let t = [0, 1, 2].map(|k| mid(b, vertex, lone, rest[k]));
                b.triangle(t, pair, &normal);
            }
            _ => {
                let (i, j, k, l) = (group[0], group[1], other[0], other[1]);
                let q = [
                    mid(b, vertex, i, k),
                    mid(b, vertex, i, l),
                    mid(b, vertex, j, l),
                    mid(b, vertex, j, k),
                ];
                let p = |v: u32| b.positions[v as usize];
                if p(q[0]).distance_squared(p(q[2])) <= p(q[1]).distance_squared(p(q[3])) {
                    b.triangle([q[0], q[1], q[2]], pair, &normal);
                    b.triangle([q[0], q[2], q[3]], pair, &normal);
                } else {
                    b.triangle([q[0], q[1], q[3]], pair, &normal);
                    b.triangle([q[1], q[2], q[3]], pair, &normal);
                }
            }
        }
        return;
    }
    let centroid = vertex(b, tet);
    for omit in 0..4 {
        let f: Vec<usize> = (0..4).filter(|&c| c != omit).collect();
        let (l0, l1, l2) = (labels[f[0]], labels[f[1]], labels[f[2]]);
        if l0 == l1 && l1 == l2 {
            continue;
        }
        if l0 != l1 && l1 != l2 && l0 != l2 {
            let centre = vertex(b, &[tet[f[0]], tet[f[1]], tet[f[2]]]);
            for (p, q) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
                let m = mid(b, vertex, p, q);
                let dir = x[q] - x[p];
                b.triangle([m, centre, centroid], [labels[p], labels[q]], &move |_| dir);
            }
        } else {
            // Two labels: the lone corner against the pair.
            let lone = *f
                .iter()
                .find(|&&c| f.iter().filter(|&&d| labels[d] == labels[c]).count() == 1)
                .expect("a face with two labels has a lone corner");
            let pair: Vec<usize> = f.iter().copied().filter(|&c| c != lone).collect();
            let m0 = mid(b, vertex, pair[0], lone);
            let m1 = mid(b, vertex, pair[1], lone);
            let dir = x[lone] - 0.5 * (x[pair[0]] + x[pair[1]]);
            b.triangle(
                [m0, m1, centroid],
                [labels[pair[0]], labels[lone]],
                &move |_| dir,
            );
        }
    }
}

/// Drops every connected component (faces joined by edges) but the largest, and
/// the vertices left unused, keeping the order of what remains.
fn keep_largest_component(foam: &mut LabelledSoup) {
    let faces = foam.soup.triangles.len();
    let mut parent: Vec<usize> = (0..faces).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    let mut first_of_edge: HashMap<[u32; 2], usize> = HashMap::new();
    for (f, t) in foam.soup.triangles.iter().enumerate() {
        for k in 0..3 {
            let (u, v) = (t[k], t[(k + 1) % 3]);
            let e = [u.min(v), u.max(v)];
            match first_of_edge.get(&e) {
                Some(&g) => {
                    let (a, b) = (find(&mut parent, f), find(&mut parent, g));
                    parent[a.max(b)] = a.min(b);
                }
                None => {
                    first_of_edge.insert(e, f);
                }
            }
        }
    }
    let mut size = vec![0usize; faces];
    for f in 0..faces {
        let r = find(&mut parent, f);
        size[r] += 1;
    }
    let Some(biggest) = (0..faces).max_by_key(|&r| (size[r], std::cmp::Reverse(r))) else {
        return;
    };
    let keep: Vec<bool> = (0..faces)
        .map(|f| find(&mut parent, f) == biggest)
        .collect();
    let mut remap = vec![u32::MAX; foam.soup.positions.len()];
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut labels = Vec::new();
    for (f, &kept) in keep.iter().enumerate() {
        if !kept {
            continue;
        }
        let t = foam.soup.triangles[f].map(|v| {
            if remap[v as usize] == u32::MAX {
                remap[v as usize] = positions.len() as u32;
                positions.push(foam.soup.positions[v as usize]);
            }
            remap[v as usize]
        });
        triangles.push(t);
        labels.push(foam.labels[f]);
    }
    foam.soup.positions = positions;
    foam.soup.triangles = triangles;
    foam.labels = labels;
}

/// What a vertex is constrained to, from the labels of its faces.
#[derive(Clone, Debug)]
enum Constraint {
    /// Two labels: a sphere (one of them air) or a radical plane.
    Sheet(Locus),
    /// Three labels: a border circle or line; smoothed along its border edges.
    Border(Locus),
    /// Four labels: a corner point, fixed once snapped.
    Corner,
    /// More labels, or a second vertex claiming the same corner: it only follows its
    /// neighbours.
    Free,
}

/// The intersection of up to three planes and at most one sphere.
#[derive(Clone, Debug)]
struct Locus {
    planes: Vec<(DVec3, f64)>,
    sphere: Option<(DVec3, f64)>,
    /// The labels it separates, sorted.
    labels: Vec<u32>,
    /// The other labels that can have a smaller power distance on it: the air,
    /// and the balls overlapping its first ball (a point of that ball, or of its
    /// sphere, is outside every ball that does not overlap it).
    rivals: Vec<u32>,
}

impl Locus {
    fn of(labels: &[u32], packing: &ClusterPacking) -> Self {
        let bubbles: Vec<usize> = labels
            .iter()
            .filter(|&&l| l > 0)
            .map(|&l| l as usize - 1)
            .collect();
        let air = bubbles.len() < labels.len();
        let planes = bubbles[1..]
            .iter()
            .map(|&j| packing.plane(bubbles[0], j))
            .collect();
        let sphere = air.then(|| (packing.centres[bubbles[0]], packing.radii[bubbles[0]]));
        let mut rivals: Vec<u32> = Vec::new();
        if !labels.contains(&0) {
            rivals.push(0);
        }
        if let Some(&i) = bubbles.first() {
            let (ci, ri) = (packing.centres[i], packing.radii[i]);
            for (j, (c, r)) in packing.centres.iter().zip(&packing.radii).enumerate() {
                let l = j as u32 + 1;
                if !labels.contains(&l) && c.distance(ci) < r + ri {
                    rivals.push(l);
                }
            }
        }
        Locus {
            planes,
            sphere,
            labels: labels.to_vec(),
            rivals,
        }
    }

    /// [`Locus::project`] when the point lands on the part of the locus that is
    /// really a feature of the power diagram (no other label has a smaller power
    /// distance there, the air counting as 0), else `None`. Near a corner where
    /// the lattice's topology differs from the diagram's, the plain projection
    /// lands on the extension of a sheet or border past its end, folding the faces
    /// around it over their neighbours: such vertices are left free instead.
    fn snap(&self, packing: &ClusterPacking, p: DVec3) -> Option<DVec3> {
        let q = self.project(p);
        let power = |l: u32| {
            if l == 0 {
                0.0
            } else {
                let i = l as usize - 1;
                q.distance_squared(packing.centres[i]) - packing.radii[i] * packing.radii[i]
            }
        };
        let own = self.labels.iter().map(|&l| power(l)).sum::<f64>() / self.labels.len() as f64;
        let valid = self.rivals.iter().all(|&l| power(l) >= own - 1e-12);
        (valid && q.is_finite()).then_some(q)
    }

    /// The nearest point of the locus to `p`, near enough: the closest point of the
    /// planes' intersection, then onto the sphere within it.
    fn project(&self, p: DVec3) -> DVec3 {
        let onto_planes = |p: DVec3| affine_projection(&self.planes, p);
        let q = onto_planes(p);
        let Some((c, r)) = self.sphere else {
            return q;
        };
        match self.planes.len() {
            0 => c + (p - c).normalize_or(DVec3::X) * r,
            1 => {
                let cc = onto_planes(c);
                let radius2 = r * r - cc.distance_squared(c);
                if radius2 <= 0.0 {
                    return q;
                }
                cc + (q - cc).normalize_or(DVec3::X) * radius2.sqrt()
            }
            _ => {
                let dir = self.planes[0]
                    .0
                    .cross(self.planes[1].0)
                    .normalize_or(DVec3::X);
                let cc = onto_planes(c);
                let half2 = r * r - cc.distance_squared(c);
                if half2 <= 0.0 {
                    return q;
                }
                let half = half2.sqrt();
                let (a, b) = (cc + dir * half, cc - dir * half);
                if a.distance_squared(p) <= b.distance_squared(p) {
                    a
                } else {
                    b
                }
            }
        }
    }
}

/// Closest point to `p` on the intersection of the planes `n·x = d` (1 to 3 of
/// them, independent): `p − Nᵀ(NNᵀ)⁻¹(Np − d)`.
fn affine_projection(planes: &[(DVec3, f64)], p: DVec3) -> DVec3 {
    let k = planes.len();
    if k == 0 {
        return p;
    }
    let mut g = [[0.0; 4]; 3];
    for i in 0..k {
        for j in 0..k {
            g[i][j] = planes[i].0.dot(planes[j].0);
        }
        g[i][3] = planes[i].0.dot(p) - planes[i].1;
    }
    // Gaussian elimination with partial pivoting on the k×k Gram system.
    for col in 0..k {
        let pivot = (col..k)
            .max_by(|&a, &b| g[a][col].abs().total_cmp(&g[b][col].abs()))
            .unwrap_or(col);
        g.swap(col, pivot);
        if g[col][col].abs() < 1e-12 {
            return p;
        }
        for row in 0..k {
            if row != col {
                let f = g[row][col] / g[col][col];
                let pivot_row = g[col];
                for (x, y) in g[row][col..].iter_mut().zip(&pivot_row[col..]) {
                    *x -= f * y;
                }
            }
        }
    }
    let mut q = p;
    for i in 0..k {
        q -= planes[i].0 * (g[i][3] / g[i][i]);
    }
    q
}

fn snap_and_smooth(foam: &mut LabelledSoup, packing: &ClusterPacking) {
    let nv = foam.soup.positions.len();
    let vertex_labels = labels_at_vertices(foam);
    // Neighbours for smoothing: sheets average all, borders only along borders.
    let (all, along) = neighbourhoods(foam);
    let mut constraint: Vec<Constraint> = Vec::with_capacity(nv);
    let mut corners: HashMap<Vec<u32>, (usize, f64)> = HashMap::new();
    for (v, labels) in vertex_labels.iter().enumerate() {
        let locus = Locus::of(labels, packing);
        constraint.push(match labels.len() {
            2 => Constraint::Sheet(locus),
            3 => Constraint::Border(locus),
            4 => {
                // Several discrete corners may claim one analytic corner; only the
                // nearest snaps to it, or they would coincide.
                let p = foam.soup.positions[v];
                let d = locus.project(p).distance_squared(p);
                let entry = corners.entry(labels.clone()).or_insert((v, d));
                if d < entry.1 {
                    *entry = (v, d);
                }
                Constraint::Corner
            }
            _ => Constraint::Free,
        });
    }
    for (v, labels) in vertex_labels.iter().enumerate() {
        if labels.len() == 4 && corners[labels].0 != v {
            constraint[v] = Constraint::Free;
        }
        // A corner of labels that do not meet there in the power diagram (the
        // lattice's topology differs from the diagram's) only follows.
        if matches!(constraint[v], Constraint::Corner)
            && Locus::of(labels, packing)
                .snap(packing, foam.soup.positions[v])
                .is_none()
        {
            constraint[v] = Constraint::Free;
        }
    }
    let positions = &mut foam.soup.positions;
    for (v, c) in constraint.iter().enumerate() {
        let p = positions[v];
        positions[v] = match c {
            Constraint::Sheet(l) | Constraint::Border(l) => l.snap(packing, p).unwrap_or(p),
            Constraint::Corner => Locus::of(&vertex_labels[v], packing)
                .snap(packing, p)
                .unwrap_or(p),
            Constraint::Free => p,
        };
    }
    for _ in 0..SMOOTHING_PASSES {
        let next: Vec<DVec3> = (0..nv)
            .map(|v| {
                let p = positions[v];
                let mean = |n: &[u32]| {
                    if n.is_empty() {
                        p
                    } else {
                        n.iter().map(|&u| positions[u as usize]).sum::<DVec3>() / n.len() as f64
                    }
                };
                match &constraint[v] {
                    Constraint::Sheet(l) => {
                        let x = 0.5 * (p + mean(&all[v]));
                        l.snap(packing, x).unwrap_or(x)
                    }
                    Constraint::Border(l) => {
                        let x = 0.5 * (p + mean(&along[v]));
                        l.snap(packing, x).unwrap_or(x)
                    }
                    Constraint::Corner => p,
                    Constraint::Free => 0.5 * (p + mean(&all[v])),
                }
            })
            .collect();
        *positions = next;
    }
}

#[cfg(test)]
mod tests {
    use super::super::builder::checks;
    use super::*;

    /// Monte Carlo volumes of the exact regions (power cells ∩ balls) over the
    /// packing's bounding box, from a fixed-seed generator.
    fn monte_carlo_volumes(packing: &ClusterPacking, samples: usize) -> Vec<f64> {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for (c, r) in packing.centres.iter().zip(&packing.radii) {
            lo = lo.min(*c - DVec3::splat(*r));
            hi = hi.max(*c + DVec3::splat(*r));
        }
        let mut rng = SplitMix(12345);
        let mut counts = vec![0usize; packing.centres.len() + 1];
        for _ in 0..samples {
            let u = DVec3::new(rng.unit(), rng.unit(), rng.unit());
            counts[packing.region(lo + (hi - lo) * u) as usize] += 1;
        }
        let box_volume = (hi - lo).element_product();
        counts
            .iter()
            .map(|&c| box_volume * c as f64 / samples as f64)
            .collect()
    }

    #[test]
    fn clusters_validate_with_every_bubble_and_power_diagram_volumes() {
        for (n, seed) in [(2, 1), (5, 1), (8, 3)] {
            let packing = cluster_packing(n, seed);
            assert!(packing.connected());
            let foam = cluster(n, seed, CLUSTER_EDGE);
            foam.validate().unwrap();
            checks::assert_welded(&foam);
            assert_eq!(foam.regions, n + 1);
            let v = foam.region_volumes();
            let exact = monte_carlo_volumes(&packing, 1_000_000);
            for k in 1..=n as usize {
                assert!(v[k] > 0.0, "{n},{seed}: region {k} volume {}", v[k]);
                // Monte Carlo σ ≲ 1% and the snapped mesh: measured ≤ 1.5%.
                let err = (v[k] - exact[k]).abs() / exact[k];
                assert!(
                    err < 0.05,
                    "{n},{seed}: region {k} {} vs {}: {err}",
                    v[k],
                    exact[k]
                );
            }
        }
    }

    #[test]
    fn cluster_20_fits_the_budget_and_is_one_connected_foam() {
        let foam = cluster(20, 1, CLUSTER_EDGE);
        foam.validate().unwrap();
        // The documented labels: [i, 0] against the air, [i, j] with i < j in walls.
        assert!(foam.labels.iter().all(|&[a, b]| a > 0 && (b == 0 || a < b)));
        let faces = foam.soup.triangles.len();
        // Measured 17.8k faces (15.8k for seed 2).
        assert!(faces <= 25_000, "{faces} faces");
        let v = foam.region_volumes();
        assert!(v[1..].iter().all(|&x| x > 0.0), "{v:?}");
        // One component: every face reachable from face 0 through shared edges.
        let mut component = foam.clone();
        keep_largest_component(&mut component);
        assert_eq!(component.soup.triangles.len(), faces);
        // Borders exist, and nothing degenerate (measured min angle 6.2°; see
        // `clusters_are_intersection_free_and_well_shaped` for the 5° bound).
        let hist = foam.edge_face_histogram();
        assert!(hist.len() >= 4 && hist[3] > 0 && hist[1] == 0, "{hist:?}");
        let min = checks::min_angle(&foam);
        assert!(min > 5.0, "min angle {min}°");
        // Faces facing against the analytic sheet's normal: that normal is only a
        // guess next to corners (where the relaxation leaves the loci), measured 2
        // of 17.8k with no crossing; 6 and 13 with 39 crossings before. Bounded so
        // that it cannot grow unnoticed.
        let folded = inverted_faces(&foam, &cluster_packing(20, 1)).len();
        assert!(folded <= 20, "{folded} faces facing the wrong way");
        assert!(inverted_faces(&cluster(5, 1, CLUSTER_EDGE), &cluster_packing(5, 1)).is_empty());
        assert!(checks::min_angle(&cluster(5, 1, CLUSTER_EDGE)) > 5.0);
    }

    /// Clusters that are clean input for the simulation: valid, no two faces
    /// crossing (exact orient3d test), no face thinner than 5°, every region's
    /// volume the power diagram's. Measured min angles 6.0°–16.2° over these.
    #[test]
    fn clusters_are_intersection_free_and_well_shaped() {
        let mut cases: Vec<(u32, u64)> = Vec::new();
        for n in [2, 3, 5, 8, 20] {
            for seed in 1..=3 {
                if KNOWN_TINY_WALLS.contains(&(n, seed)) {
                    continue;
                }
                cases.push((n, seed));
            }
        }
        for (n, seed) in cases {
            let packing = cluster_packing(n, seed);
            let foam = cluster(n, seed, CLUSTER_EDGE);
            foam.validate().unwrap();
            let pairs = crate::foam::intersect::find_intersections(
                &foam.soup.positions,
                &foam.soup.triangles,
            );
            assert!(
                pairs.is_empty(),
                "cluster:{n},{seed}: crossing pairs {pairs:?}"
            );
            let min = checks::min_angle(&foam);
            assert!(min > 5.0, "cluster:{n},{seed}: min angle {min}°");
            let v = foam.region_volumes();
            let exact = monte_carlo_volumes(&packing, 400_000);
            for k in 1..=n as usize {
                let err = (v[k] - exact[k]).abs() / exact[k];
                assert!(
                    err < 0.05,
                    "cluster:{n},{seed}: region {k} {} vs {}",
                    v[k],
                    exact[k]
                );
            }
        }
    }

    /// Known defect: where the power diagram has a wall much smaller than the
    /// lattice (two corners of the same four labels a fraction of an edge apart),
    /// the marching mesh has a strip of wall with no interior vertex and the
    /// snap can only flatten it. Pinned so that it cannot grow unnoticed.
    #[test]
    fn clusters_with_walls_below_the_lattice_are_bounded() {
        for &(n, seed) in KNOWN_TINY_WALLS {
            let foam = cluster(n, seed, CLUSTER_EDGE);
            foam.validate().unwrap();
            let pairs = crate::foam::intersect::find_intersections(
                &foam.soup.positions,
                &foam.soup.triangles,
            );
            // Measured 0 (3 before the remeshing fallback, 12 before the snap fix).
            assert!(
                pairs.is_empty(),
                "cluster:{n},{seed}: {} pairs",
                pairs.len()
            );
            let thin = foam
                .soup
                .triangles
                .iter()
                .filter(|t| face_min_angle(t.map(|v| foam.soup.positions[v as usize])) < 5.0)
                .count();
            // Measured min angle 1.74°.
            assert!(thin <= 4, "cluster:{n},{seed}: {thin} faces under 5°");
            assert!(checks::min_angle(&foam) > 1.0);
        }
    }

    const KNOWN_TINY_WALLS: &[(u32, u64)] = &[(8, 2)];

    /// Prints figures: faces, intersecting pairs, min angle, time (`cargo test -p
    /// bubble-sim --lib cluster_quality_figures -- --ignored --nocapture`).
    #[test]
    #[ignore = "prints figures, asserts nothing"]
    fn cluster_quality_figures() {
        let mut cases: Vec<(u32, u64)> = Vec::new();
        for n in [2, 3, 5, 8, 20] {
            for seed in 1..=3 {
                cases.push((n, seed));
            }
        }
        cases.push((64, 1));
        for (n, seed) in cases {
            let t = std::time::Instant::now();
            let foam = cluster(n, seed, CLUSTER_EDGE);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let pairs = crate::foam::intersect::find_intersections(
                &foam.soup.positions,
                &foam.soup.triangles,
            );
            let folded = inverted_faces(&foam, &cluster_packing(n, seed)).len();
            if std::env::var("CLUSTER_SLIVERS").is_ok() {
                let vl = labels_at_vertices(&foam);
                for (f, t) in foam.soup.triangles.iter().enumerate() {
                    let p = t.map(|v| foam.soup.positions[v as usize]);
                    let a = face_min_angle(p);
                    if a < 5.0 {
                        println!(
                            "  sliver f{f} {:?} {a:.2}° {:?} edges {:.3} {:.3} {:.3}",
                            foam.labels[f],
                            t.map(|v| (v, vl[v as usize].clone())),
                            p[0].distance(p[1]),
                            p[1].distance(p[2]),
                            p[2].distance(p[0])
                        );
                    }
                }
            }
            if std::env::var("CLUSTER_PAIRS").is_ok() {
                let vl = labels_at_vertices(&foam);
                for pr in pairs.iter().take(12) {
                    let d: Vec<String> = pr
                        .iter()
                        .map(|&f| {
                            let t = foam.soup.triangles[f as usize];
                            format!(
                                "f{f} {:?} {:?} ang {:.1}",
                                foam.labels[f as usize],
                                t.map(|v| (v, vl[v as usize].clone())),
                                face_min_angle(t.map(|v| foam.soup.positions[v as usize]))
                            )
                        })
                        .collect();
                    println!("  {}", d.join("  X  "));
                }
            }
            println!(
                "cluster:{n},{seed}: {} faces, {} intersecting pairs, {folded} folded, min angle {:.2}°, {ms:.0} ms",
                foam.soup.triangles.len(),
                pairs.len(),
                checks::min_angle(&foam)
            );
        }
    }

    #[test]
    fn clusters_are_deterministic_per_seed() {
        let a = cluster(6, 7, CLUSTER_EDGE);
        assert_eq!(a, cluster(6, 7, CLUSTER_EDGE));
        assert_ne!(a.soup.positions, cluster(6, 8, CLUSTER_EDGE).soup.positions);
        assert_ne!(cluster_packing(6, 7), cluster_packing(6, 8));
    }

    #[test]
    fn snap_refuses_the_extension_of_a_feature_past_its_end() {
        let packing = cluster_packing(2, 1);
        let (c0, c1) = (packing.centres[0], packing.centres[1]);
        let wall = Locus::of(&[1, 2], &packing);
        // Between the centres the wall is real ...
        let q = wall.snap(&packing, 0.5 * (c0 + c1)).expect("on the wall");
        assert!(wall.project(q).distance(q) < 1e-12);
        // ... far along its plane it is outside both balls: the air's.
        let side = (c1 - c0).any_orthogonal_vector().normalize() * 10.0;
        assert!(wall.snap(&packing, 0.5 * (c0 + c1) + side).is_none());
        // A sphere point inside the other ball belongs to the wall, not the air.
        let sphere = Locus::of(&[0, 1], &packing);
        assert!(sphere.snap(&packing, c1).is_none());
        assert!(sphere.snap(&packing, c0 + (c0 - c1)).is_some());
    }

    #[test]
    fn locus_projection_lands_on_every_constraint() {
        let packing = cluster_packing(4, 2);
        let p = DVec3::new(0.3, -0.2, 0.1);
        for labels in [
            vec![0, 1],
            vec![1, 2],
            vec![0, 1, 2],
            vec![1, 2, 3],
            vec![1, 2, 3, 4],
        ] {
            let locus = Locus::of(&labels, &packing);
            let q = locus.project(p);
            for &(n, d) in &locus.planes {
                assert!((n.dot(q) - d).abs() < 1e-12, "{labels:?}");
            }
            if let Some((c, r)) = locus.sphere {
                assert!((q.distance(c) - r).abs() < 1e-12, "{labels:?}");
            }
            // Idempotent.
            assert!(locus.project(q).distance(q) < 1e-12);
        }
    }
}

use glam::DVec3;

use super::*;
use crate::foam::intersect::find_intersections;
use crate::foam::shapes::{foam_of_balls, lattice, ClusterPacking};
use crate::mesh::{Channel, TransferRule};

/// The junction figures of a foam: (most faces on an edge, most borders at a vertex,
/// vertices where two regions touch without a film, vertices with over 4 regions).
fn junctions(foam: &LabelledSoup) -> (usize, usize, usize, usize) {
    let w = Work::new(
        foam.soup.positions.clone(),
        foam.soup.triangles.clone(),
        foam.labels.clone(),
    );
    let edges = w.edges().iter().map(|e| e.degree as usize).max().unwrap();
    let (mut borders, mut contacts, mut crowded) = (0, 0, 0);
    for v in 0..w.pos.len() as u32 {
        let nb = w.neighbors(v);
        borders = borders.max(nb.iter().filter(|e| e.1 == 3).count());
        let r = local::regions_at(&w, v);
        if r.len() > 4 {
            crowded += 1;
        }
        if local::films_at(&w, v).len() != r.len() * (r.len().saturating_sub(1)) / 2 {
            contacts += 1;
        }
    }
    (edges, borders, contacts, crowded)
}

fn assert_clean(foam: &LabelledSoup, what: &str) {
    foam.validate().unwrap_or_else(|e| panic!("{what}: {e}"));
    let pairs = find_intersections(&foam.soup.positions, &foam.soup.triangles);
    assert!(pairs.is_empty(), "{what}: {} crossing pairs", pairs.len());
    let (edges, borders, contacts, crowded) = junctions(foam);
    assert!(edges <= 3, "{what}: an edge with {edges} faces");
    assert!(borders <= 4, "{what}: a vertex with {borders} borders");
    assert_eq!((contacts, crowded), (0, 0), "{what}: invalid junctions");
}

/// Three balls in a ring around the Z axis (regions 1–3) and one above and one below
/// (4, 5): the cells 1–3 share a border on the axis, `2·(d² − 0.81)/(2d)` long for
/// caps at `z = ±d` (0.19 for d = 1), with corners 1,2,3,4 and 1,2,3,5.
fn short_border_foam(d: f64) -> LabelledSoup {
    let mut centres: Vec<DVec3> = (0..3)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 3.0;
            DVec3::new(0.9 * a.cos(), 0.9 * a.sin(), 0.0)
        })
        .collect();
    centres.push(DVec3::new(0.0, 0.0, d));
    centres.push(DVec3::new(0.0, 0.0, -d));
    let packing = ClusterPacking {
        centres,
        radii: vec![1.0; 5],
    };
    foam_of_balls(&packing, 0.08)
}

/// Scales face `t`'s corners about its centroid by `factor`.
fn shrink_face(foam: &mut LabelledSoup, t: [u32; 3], factor: f64) {
    let c = t
        .iter()
        .map(|&v| foam.soup.positions[v as usize])
        .sum::<DVec3>()
        / 3.0;
    for v in t {
        let q = &mut foam.soup.positions[v as usize];
        *q = c + (*q - c) * factor;
    }
}

#[test]
fn a_short_border_swaps_for_a_film_between_its_caps() {
    let mut foam = short_border_foam(1.0);
    assert_clean(&foam, "before");
    let film = |f: &LabelledSoup, a: u32, b: u32| {
        f.labels
            .iter()
            .filter(|&&l| local::pair(l) == [a, b])
            .count()
    };
    assert_eq!(film(&foam, 4, 5), 0, "the caps do not touch before");
    let volumes = foam.region_volumes();
    let mut velocity: Vec<DVec3> = foam
        .soup
        .positions
        .iter()
        .map(|p| DVec3::new(p.z, 0.0, 0.0))
        .collect();
    let mut attrs = VertexAttributes::new().with(Channel::new(
        "velocity",
        &mut velocity,
        TransferRule::MassWeighted,
    ));
    // The border is 0.19 long: under 2.5 × 0.1.
    let params = T1Params { threshold: 2.5 };
    let report = t1_transitions(&mut foam, &mut attrs, 0.1, &params).unwrap();
    drop(attrs);
    assert_eq!(velocity.len(), foam.soup.positions.len());
    let swaps: Vec<&T1Event> = report
        .events
        .iter()
        .filter(|e| e.kind == T1Kind::BorderSwap)
        .collect();
    assert_eq!(swaps.len(), 1, "{report:?}");
    let r = &swaps[0].regions;
    assert_eq!(r[..3], [1, 2, 3], "the ring first");
    assert!(r[3..] == [4, 5] || r[3..] == [5, 4], "then the caps: {r:?}");
    assert_clean(&foam, "after");
    assert!(film(&foam, 4, 5) > 0, "the caps share a film after");
    // No border of the ring is left on the axis: 1, 2, 3 share no 3-face edge.
    let w = Work::new(
        foam.soup.positions.clone(),
        foam.soup.triangles.clone(),
        foam.labels.clone(),
    );
    let ring_border = w.edges().iter().any(|e| {
        e.degree == 3 && {
            let mut r: Vec<u32> = w
                .edge_faces(e.a, e.b)
                .iter()
                .flat_map(|&f| w.labels[f as usize])
                .collect();
            r.sort_unstable();
            r.dedup();
            r == [1, 2, 3]
        }
    });
    assert!(!ring_border);
    // The swap moves a few vertices by a fraction of an edge: volumes barely change
    // (the run's projection restores them exactly).
    let after = foam.region_volumes();
    for k in 1..=5 {
        let rel = (after[k] - volumes[k]).abs() / volumes[k];
        assert!(rel < 1e-2, "region {k}: {} → {}", volumes[k], after[k]);
    }
    // Velocities ride along: the field was v = (z, 0, 0); a new vertex has the mean
    // of the border's vertices and sits within ρ ≤ 0.25 of their centroid.
    for (v, p) in velocity.iter().zip(&foam.soup.positions) {
        assert!((v.x - p.z).abs() < 0.25 && v.y == 0.0, "{v} at {p}");
    }
}

#[test]
fn a_long_border_is_left_alone() {
    let mut foam = short_border_foam(1.0);
    let before = foam.clone();
    let report = t1_transitions(
        &mut foam,
        &mut VertexAttributes::new(),
        0.1,
        &T1Params::default(),
    )
    .unwrap();
    assert!(report.events.is_empty(), "{report:?}");
    assert_eq!(foam, before);
}

/// Voxels of size `s` on `[0, nx)×[0, ny)×[0, nz)` with region `region(i, j, k)` (0:
/// air) as a labelled soup: a face between two voxels of different regions `a`
/// (below along the axis) and `b` is two triangles with normal from `a` into `b`.
fn voxels(n: [i64; 3], s: f64, region: impl Fn([i64; 3]) -> u32, regions: u32) -> LabelledSoup {
    let at = |c: [i64; 3]| {
        if (0..3).all(|a| (0..n[a]).contains(&c[a])) {
            region(c)
        } else {
            0
        }
    };
    let mut index: std::collections::HashMap<[i64; 3], u32> = Default::default();
    let mut positions = Vec::new();
    let mut vertex = |p: [i64; 3]| {
        *index.entry(p).or_insert_with(|| {
            positions.push(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) * s);
            (positions.len() - 1) as u32
        })
    };
    let (mut triangles, mut labels) = (Vec::new(), Vec::new());
    for i in -1..n[0] {
        for j in -1..n[1] {
            for k in -1..n[2] {
                for axis in 0..3 {
                    let c = [i, j, k];
                    let mut d = c;
                    d[axis] += 1;
                    let (a, b) = (at(c), at(d));
                    if a == b {
                        continue;
                    }
                    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                    let corner = |du: i64, dv: i64| {
                        let mut p = d;
                        p[u] += du;
                        p[v] += dv;
                        p
                    };
                    // Counter-clockwise about +axis: normal along +axis, from a to b.
                    let q =
                        [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)].map(&mut vertex);
                    triangles.push([q[0], q[1], q[2]]);
                    triangles.push([q[0], q[2], q[3]]);
                    labels.push([a, b]);
                    labels.push([a, b]);
                }
            }
        }
    }
    LabelledSoup {
        soup: crate::TriangleSoup::new(positions, triangles),
        labels,
        regions,
    }
}

/// Four quarter cells of a square prism around its axis: the axis is a line of
/// edges with four faces, and its ends have five regions.
fn quarter_cells() -> LabelledSoup {
    voxels(
        [4, 4, 3],
        0.25,
        |[i, j, _]| match (i >= 2, j >= 2) {
            (true, true) => 1,
            (false, true) => 2,
            (false, false) => 3,
            (true, false) => 4,
        },
        5,
    )
}

#[test]
fn edges_of_four_faces_split_into_borders_with_a_new_film() {
    let mut foam = quarter_cells();
    foam.validate().unwrap();
    assert_eq!(junctions(&foam).0, 4);
    let volumes = foam.region_volumes();
    let report = t1_transitions(
        &mut foam,
        &mut VertexAttributes::new(),
        0.25,
        &T1Params::default(),
    )
    .unwrap();
    assert!(
        report.events.iter().all(|e| e.kind == T1Kind::VertexPop),
        "{report:?}"
    );
    assert_eq!(report.unresolved, 0, "{report:?}");
    assert_clean(&foam, "after");
    // The new small film separates one pair of opposite quarters.
    let film = |a: u32, b: u32| foam.labels.iter().any(|&l| local::pair(l) == [a, b]);
    assert!(film(1, 3) || film(2, 4));
    let after = foam.region_volumes();
    for k in 1..=4 {
        let rel = (after[k] - volumes[k]).abs() / volumes[k];
        assert!(rel < 0.05, "region {k}: {} → {}", volumes[k], after[k]);
    }
}

#[test]
fn a_lattice_coarsens_through_swaps_and_stays_clean() {
    let mut foam = lattice(2, 2, 2, 1, 0.2);
    let mut report = T1Report::default();
    // A large threshold swaps the lattice's small walls' borders.
    for _ in 0..3 {
        let r = t1_transitions(
            &mut foam,
            &mut VertexAttributes::new(),
            0.2,
            &T1Params { threshold: 1.0 },
        )
        .unwrap();
        report.events.extend(r.events);
    }
    assert!(!report.events.is_empty());
    assert_clean(&foam, "lattice:2,2,2 after swaps");
}

/// The inverse swap: the film a swap made between the caps 4 and 5, shrunk to a
/// twentieth, collapses and its junction pops back into a border of the ring 1, 2, 3.
#[test]
fn a_film_that_shrank_back_collapses_into_the_old_border() {
    let mut foam = short_border_foam(1.0);
    let params = T1Params { threshold: 2.5 };
    let swap = t1_transitions(&mut foam, &mut VertexAttributes::new(), 0.1, &params).unwrap();
    assert!(swap.events.iter().any(|e| e.kind == T1Kind::BorderSwap));
    let film: Vec<usize> = (0..foam.labels.len())
        .filter(|&f| local::pair(foam.labels[f]) == [4, 5])
        .collect();
    assert_eq!(film.len(), 1, "the swap makes a one-face film");
    let t = foam.soup.triangles[film[0]];
    shrink_face(&mut foam, t, 0.05);
    assert_clean(&foam, "shrunk");
    let report = t1_transitions(&mut foam, &mut VertexAttributes::new(), 0.1, &params).unwrap();
    let collapses: Vec<&T1Event> = report
        .events
        .iter()
        .filter(|e| e.kind == T1Kind::FilmCollapse)
        .collect();
    assert_eq!(collapses.len(), 1, "{report:?}");
    assert_eq!(collapses[0].regions[..2], [4, 5]);
    assert!([4, 5].contains(&collapses[0].regions[2]), "{report:?}");
    assert!(
        !report.events.iter().any(|e| e.kind == T1Kind::BorderSwap),
        "the new border is not swapped in the pass that made it: {report:?}"
    );
    assert_clean(&foam, "after");
    assert!(!foam.labels.iter().any(|&l| local::pair(l) == [4, 5]));
    let w = Work::new(
        foam.soup.positions.clone(),
        foam.soup.triangles.clone(),
        foam.labels.clone(),
    );
    let ring_border = w.edges().iter().any(|e| {
        e.degree == 3 && {
            let mut r: Vec<u32> = w
                .edge_faces(e.a, e.b)
                .iter()
                .flat_map(|&f| w.labels[f as usize])
                .collect();
            r.sort_unstable();
            r.dedup();
            r == [1, 2, 3]
        }
    });
    assert!(ring_border, "the ring's border is back");
}

/// The hysteresis: the film a swap made, remembered, survives shrinking to 0.7 of its
/// size although it is under the film-collapse size, where a pass without the memory
/// collapses it; shrunk to 0.3 it collapses with the memory too, and the border that
/// replaces it is remembered in turn.
#[test]
fn a_remembered_film_collapses_only_once_it_has_shrunk() {
    let mut foam = short_border_foam(1.0);
    let mut memory = T1Memory::default();
    let params = T1Params { threshold: 2.5 };
    let swap = t1_transitions_remembering(
        &mut foam,
        &mut VertexAttributes::new(),
        0.1,
        &params,
        &mut memory,
    )
    .unwrap();
    assert!(swap.events.iter().any(|e| e.kind == T1Kind::BorderSwap));
    // The film between the caps: its one face's corners.
    let corners = |foam: &LabelledSoup| {
        let film: Vec<usize> = (0..foam.labels.len())
            .filter(|&f| local::pair(foam.labels[f]) == [4, 5])
            .collect();
        assert_eq!(film.len(), 1, "the swap makes a one-face film");
        foam.soup.triangles[film[0]]
    };
    let side = |foam: &LabelledSoup| {
        let p = corners(foam).map(|v| foam.soup.positions[v as usize]);
        (0..3)
            .map(|k| p[k].distance(p[(k + 1) % 3]))
            .fold(0.0, f64::max)
    };
    let born = side(&foam);
    assert_eq!(memory.films, vec![([4, 5], born)]);
    let shrink = |foam: &mut LabelledSoup, factor: f64| {
        let t = corners(foam);
        shrink_face(foam, t, factor);
    };
    // A target edge that puts the film-collapse size (a quarter of it) at 2× the
    // film's sides when made, so only the memory keeps the film.
    let target = 8.0 * born;
    let small = T1Params { threshold: 0.25 };
    shrink(&mut foam, 0.7);
    assert_clean(&foam, "shrunk to 0.7");
    let remembering = |foam: &mut LabelledSoup, memory: &mut T1Memory| {
        t1_transitions_remembering(foam, &mut VertexAttributes::new(), target, &small, memory)
            .unwrap()
    };
    let collapses = |r: &T1Report| {
        r.events
            .iter()
            .filter(|e| e.kind == T1Kind::FilmCollapse)
            .count()
    };
    let mut forgetful = foam.clone();
    let r = t1_transitions(&mut forgetful, &mut VertexAttributes::new(), target, &small).unwrap();
    assert_eq!(collapses(&r), 1, "without the memory: {r:?}");
    let r = remembering(&mut foam, &mut memory);
    assert_eq!(collapses(&r), 0, "with the memory: {r:?}");
    assert!(
        (side(&foam) / born - 0.7).abs() < 1e-9,
        "the film is as it was"
    );
    assert_eq!(memory.films.len(), 1, "and still remembered");
    shrink(&mut foam, 0.3 / 0.7);
    let r = remembering(&mut foam, &mut memory);
    assert_eq!(collapses(&r), 1, "shrunk to 0.3: {r:?}");
    assert_clean(&foam, "after the collapse");
    assert!(memory.films.is_empty(), "{memory:?}");
    assert_eq!(memory.borders.len(), 1, "{memory:?}");
}

/// The fallback of a refused swap: the short axis border collapsed to a point and
/// popped leaves a clean foam (Plateau junctions only, no crossing, every region
/// closed) and one fewer border of the ring 1, 2, 3 at that place.
#[test]
fn a_vanishing_border_collapses_and_pops_clean() {
    let mut foam = short_border_foam(1.0);
    let mut w = Work::new(
        foam.soup.positions.clone(),
        foam.soup.triangles.clone(),
        foam.labels.clone(),
    );
    let curve = border_curves(&w)
        .into_iter()
        .find(|c| ring_of(&w, c[0], c[1]) == Some([1, 2, 3]) && curve_length(&w, c) < 0.25)
        .expect("the axis border");
    let mut attrs = VertexAttributes::new();
    let (event, _) = collapse_and_pop(&mut w, &mut attrs, &curve, 0.05).expect("collapse and pop");
    assert_eq!(event.kind, T1Kind::BorderCollapse);
    let mut rest = event.regions[1..].to_vec();
    rest.sort_unstable();
    assert_eq!(rest.len(), 4, "{event:?}");
    assert!(curve.iter().all(|&v| !w.vert_live[v as usize]));
    let (f, _, _) = compact(w, foam.regions);
    foam = f;
    assert_clean(&foam, "after the collapse and pop");
}

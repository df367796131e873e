//! The shipped sample models load, and the .glb and .dae exports of each model
//! describe the same surface (an independent cross-check of both readers).

use std::collections::HashSet;
use std::path::PathBuf;

use bubble_sim::io::{load_mesh, MeshIoError};
use bubble_sim::TriangleSoup;
use glam::DVec3;

fn model(name: &str) -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/assets/models"
    ))
    .join(name)
}

/// Welds positions closer than `tol` (via a quantisation grid plus neighbour search,
/// so points straddling a cell boundary still merge). Returns the unique points and
/// the old-to-new index map.
fn weld(soup: &TriangleSoup, tol: f64) -> (Vec<DVec3>, Vec<u32>) {
    use std::collections::HashMap;
    let key = |p: DVec3| (p / tol).floor().as_i64vec3();
    let mut grid: HashMap<glam::I64Vec3, Vec<u32>> = HashMap::new();
    let mut unique: Vec<DVec3> = Vec::new();
    let mut map = Vec::with_capacity(soup.positions.len());
    for &p in &soup.positions {
        let k = key(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(ids) = grid.get(&(k + glam::I64Vec3::new(dx, dy, dz))) {
                        if let Some(&id) = ids
                            .iter()
                            .find(|&&id| unique[id as usize].distance(p) < tol)
                        {
                            found = Some(id);
                            break 'search;
                        }
                    }
                }
            }
        }
        let id = found.unwrap_or_else(|| {
            unique.push(p);
            let id = unique.len() as u32 - 1;
            grid.entry(k).or_default().push(id);
            id
        });
        map.push(id);
    }
    (unique, map)
}

/// Triangles as welded-vertex triples rotated so the smallest index comes first,
/// which keeps orientation while making equal triangles compare equal.
fn canonical_triangles(soup: &TriangleSoup, map: &[u32], relabel: &[u32]) -> HashSet<[u32; 3]> {
    soup.triangles
        .iter()
        .map(|t| {
            let v = t.map(|i| relabel[map[i as usize] as usize]);
            let r = (0..3).min_by_key(|&k| v[k]).unwrap();
            [v[r], v[(r + 1) % 3], v[(r + 2) % 3]]
        })
        .collect()
}

/// Asserts `a` and `b` have the same welded vertex set (within `tol`) and the same
/// oriented triangles over it. Returns the welded vertex count.
fn assert_same_surface(a: &TriangleSoup, b: &TriangleSoup, tol: f64) -> usize {
    let weld_tol = 1e-6;
    let (ua, ma) = weld(a, weld_tol);
    let (ub, mb) = weld(b, weld_tol);
    assert_eq!(ua.len(), ub.len(), "welded vertex counts differ");
    assert_eq!(
        a.triangles.len(),
        b.triangles.len(),
        "triangle counts differ"
    );
    // Sorted comparison first (the simple check), then a nearest-neighbour matching
    // that is immune to ties in the sort order.
    let sorted = |u: &[DVec3]| {
        let mut v = u.to_vec();
        v.sort_by(|p, q| p.to_array().partial_cmp(&q.to_array()).unwrap());
        v
    };
    let (sa, sb) = (sorted(&ua), sorted(&ub));
    let close = sa
        .iter()
        .zip(&sb)
        .filter(|(p, q)| p.distance(**q) < tol)
        .count();
    assert!(
        close as f64 > 0.99 * sa.len() as f64,
        "only {close} of {} sorted points match",
        sa.len()
    );
    let mut b_to_a = vec![0u32; ub.len()];
    for (j, q) in ub.iter().enumerate() {
        let (i, d) = ua
            .iter()
            .enumerate()
            .map(|(i, p)| (i, p.distance(*q)))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap();
        assert!(
            d < tol,
            "point {q} of the second mesh is {d} from the first"
        );
        b_to_a[j] = i as u32;
    }
    let identity: Vec<u32> = (0..ua.len() as u32).collect();
    let ta = canonical_triangles(a, &ma, &identity);
    let tb = canonical_triangles(b, &mb, &b_to_a);
    assert_eq!(ta, tb, "triangles differ");
    ua.len()
}

#[test]
fn bunny_glb_and_dae_load_with_5648_triangles() {
    let glb = load_mesh(&model("bunny.glb")).unwrap();
    let dae = load_mesh(&model("bunny.dae")).unwrap();
    assert_eq!(glb.triangles.len(), 5648);
    assert_eq!(dae.triangles.len(), 5648);
    assert!(glb.positions.len() >= 2826);
    assert_eq!(dae.positions.len(), 2826);
}

#[test]
fn bunny_glb_and_dae_describe_the_same_surface() {
    let glb = load_mesh(&model("bunny.glb")).unwrap();
    let dae = load_mesh(&model("bunny.dae")).unwrap();
    // The .dae stores 7 significant digits; the .glb stores f32.
    let n = assert_same_surface(&glb, &dae, 1e-5);
    assert_eq!(n, 2826);
    // Same placement and size, not merely the same shape: bounds agree too.
    let (la, ha) = glb.bounds().unwrap();
    let (lb, hb) = dae.bounds().unwrap();
    assert!(la.distance(lb) < 1e-5 && ha.distance(hb) < 1e-5);
}

#[test]
fn cube_glb_and_dae_have_386_welded_vertices() {
    let glb = load_mesh(&model("cube.glb")).unwrap();
    let dae = load_mesh(&model("cube.dae")).unwrap();
    assert_eq!(glb.triangles.len(), 768);
    assert_eq!(assert_same_surface(&glb, &dae, 1e-6), 386);
    // Independent reference: the cube spans [-0.8, 0.8]^3.
    let (lo, hi) = glb.bounds().unwrap();
    assert!((lo + DVec3::splat(0.8)).abs().max_element() < 1e-6);
    assert!((hi - DVec3::splat(0.8)).abs().max_element() < 1e-6);
}

#[test]
fn icosphere_dae_has_642_vertices_on_the_unit_sphere() {
    let soup = load_mesh(&model("icosphere.dae")).unwrap();
    let (unique, _) = weld(&soup, 1e-6);
    assert_eq!(unique.len(), 642);
    assert_eq!(soup.triangles.len(), 1280);
    for p in &unique {
        assert!(
            (p.length() - 1.0).abs() < 1e-6,
            "{p} is off the unit sphere"
        );
    }
    // Euler characteristic of a sphere: V - E + F = 2 with E = 3F/2.
    assert_eq!(unique.len() as i64 - 1280 * 3 / 2 + 1280, 2);
}

#[test]
fn suzanne_open_loads_as_a_soup() {
    let soup = load_mesh(&model("suzanne_open.glb")).unwrap();
    assert_eq!(soup.positions.len(), 7503);
    assert_eq!(soup.triangles.len(), 44526 / 3);
}

#[test]
fn draco_glb_is_rejected_with_advice() {
    let path = model("bunny_draco.glb");
    let err = load_mesh(&path).unwrap_err();
    assert!(matches!(err, MeshIoError::Draco { .. }), "{err:?}");
    assert_eq!(
        err.to_string(),
        format!(
            "{}: Draco-compressed glTF is not supported; re-export without Draco compression",
            path.display()
        )
    );
}

//! T1 transitions inside the run: after the foam remesher, with their events in the
//! stats line and every region's volume held.

use glam::DVec3;

use super::*;
use crate::foam::intersect::find_intersections;
use crate::foam::shapes::{foam_of_balls, ClusterPacking};
use crate::foam::{FoamMesh, LabelledSoup};

/// Cells 1–3 in a ring around the Z axis and 4, 5 above and below: a Plateau border
/// 0.19 long on the axis between corners 1,2,3,4 and 1,2,3,5.
fn short_border_foam() -> LabelledSoup {
    let mut centres: Vec<DVec3> = (0..3)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 3.0;
            DVec3::new(0.9 * a.cos(), 0.9 * a.sin(), 0.0)
        })
        .collect();
    centres.extend([DVec3::Z, -DVec3::Z]);
    foam_of_balls(
        &ClusterPacking {
            centres,
            radii: vec![1.0; 5],
        },
        0.08,
    )
}

fn foam_of(run: &SimRun) -> LabelledSoup {
    LabelledSoup::from_parts(run.soup(), run.face_labels().unwrap().clone())
}

#[test]
fn a_short_border_swaps_in_the_run_with_an_event_and_volumes_kept() {
    let foam = short_border_foam();
    let n = foam.soup.positions.len();
    let (soup, labels) = foam.split();
    let input = RunInput {
        component: soup.vertex_components(),
        thickness_nm: vec![500.0; n],
        ior: vec![1.33],
        soup,
        labels: Some(labels),
        ..RunInput::default()
    };
    let config = RunConfig {
        remesh: RemeshConfig {
            every: 1,
            target_edge: Some(0.15),
            // 0.19 < 1.5 × 0.15: the axis border swaps at the first remeshing.
            t1_threshold: Some(1.5),
            ..RemeshConfig::default()
        },
        ..RunConfig::default()
    };
    let mut run = SimRun::new(input, config).unwrap();
    let targets = run.simulation().unwrap().target_volumes().to_vec();
    let mut t1 = Vec::new();
    for _ in 0..3 {
        let rec = run.step().unwrap();
        for g in &rec.regions {
            assert!((g.volume / g.target - 1.0).abs() < 1e-6, "{g:?}");
        }
        let json = rec.to_json();
        for e in json["events"].as_array().unwrap() {
            if e["event"] == "t1" {
                t1.push(e.clone());
            }
        }
        let foam = foam_of(&run);
        foam.validate().unwrap();
        assert!(find_intersections(&foam.soup.positions, &foam.soup.triangles).is_empty());
    }
    // The swap happened at the initial remeshing or the first step's.
    assert!(!t1.is_empty(), "no t1 event");
    let regions: Vec<u64> = t1[0]["regions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_u64().unwrap())
        .collect();
    assert_eq!(regions[..3], [1, 2, 3], "{t1:?}");
    assert_eq!(t1[0]["reason"], "short_border");
    assert_eq!(run.simulation().unwrap().target_volumes(), &targets[..]);
    // Regions 4 and 5 now share a film; no edge has more than three faces.
    let foam = foam_of(&run);
    assert!(foam
        .labels
        .iter()
        .any(|&[a, b]| a.min(b) == 4 && a.max(b) == 5));
    let mesh = FoamMesh::new(&foam).unwrap();
    assert!(mesh.edges().all(|e| mesh.edge_degree(e) <= 3));
}

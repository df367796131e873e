//! Helpers shared by the simulation tests.
#![allow(dead_code)]

use bubble_sim::dynamics::SimParams;
use bubble_sim::dynamics::Simulation;
use bubble_sim::foam::LabelledSoup;
use bubble_sim::remesh::RemeshParams;
use bubble_sim::run::{remesh_simulation, RemeshConfig, RunConfig, RunInput, SimRun};
use glam::DVec3;

/// Remeshes the simulation's mesh with the velocities carried along (mass-weighted, as
/// a run's remesher does).
pub fn remesh_sim(sim: &mut Simulation, params: &RemeshParams) {
    remesh_simulation(sim, params, None).expect("remeshing");
}

/// A run's input of one foam with films of `thickness_nm` everywhere and IOR 1.33.
pub fn foam_input(foam: LabelledSoup, thickness_nm: f64) -> RunInput {
    let (soup, labels) = foam.split();
    let n = soup.positions.len();
    RunInput {
        component: soup.vertex_components(),
        thickness_nm: vec![thickness_nm; n],
        ior: vec![1.33],
        soup,
        labels: Some(labels),
        ..RunInput::default()
    }
}

/// The vertices of the wall between regions `a` and `b` with their barycentric areas
/// on it (a third of each of its faces at the vertex), the weights of [`fit_sphere`].
pub fn wall_areas(foam: &LabelledSoup, a: u32, b: u32) -> (Vec<DVec3>, Vec<f64>) {
    let mut area = vec![0.0; foam.soup.positions.len()];
    for (t, l) in foam.soup.triangles.iter().zip(&foam.labels) {
        if *l == [a, b] || *l == [b, a] {
            let [p, q, r] = t.map(|v| foam.soup.positions[v as usize]);
            let third = (q - p).cross(r - p).length() / 6.0;
            for &v in t {
                area[v as usize] += third;
            }
        }
    }
    (0..area.len())
        .filter(|&v| area[v] > 0.0)
        .map(|v| (foam.soup.positions[v], area[v]))
        .unzip()
}

/// Least-squares sphere through `p` weighted by `w` (algebraic fit: |x|² = 2c·x + k,
/// linear in c and k; Pratt 1987), as (centre, radius, weighted rms distance of the
/// points from it). The weights are the vertices' areas, so that the fit is of the
/// surface and not of its sampling: the remesher's border refinement puts more
/// vertices near the borders, where the discrete walls bend to meet at 120°, and an
/// unweighted fit of a shallow cap (the `double:1,2` wall) leans on them.
pub fn fit_sphere((p, w): &(Vec<DVec3>, Vec<f64>)) -> (DVec3, f64, f64) {
    // Normal equations of [2x 2y 2z 1]·[c k] = |x|², centred for conditioning.
    let wsum: f64 = w.iter().sum();
    let o = p.iter().zip(w).map(|(&q, &w)| q * w).sum::<DVec3>() / wsum;
    let mut a = [[0.0f64; 5]; 4];
    for (&q, &wq) in p.iter().zip(w) {
        let q = q - o;
        let row = [2.0 * q.x, 2.0 * q.y, 2.0 * q.z, 1.0];
        let rhs = q.length_squared();
        for i in 0..4 {
            for j in 0..4 {
                a[i][j] += wq * row[i] * row[j];
            }
            a[i][4] += wq * row[i] * rhs;
        }
    }
    let x = solve4(a);
    let c = DVec3::new(x[0], x[1], x[2]);
    let r = (x[3] + c.length_squared()).sqrt();
    let rms = (p
        .iter()
        .zip(w)
        .map(|(&q, &wq)| wq * ((q - o - c).length() - r).powi(2))
        .sum::<f64>()
        / wsum)
        .sqrt();
    (c + o, r, rms)
}

/// Gaussian elimination with partial pivoting on an augmented 4×5 system.
pub fn solve4(mut a: [[f64; 5]; 4]) -> [f64; 4] {
    for k in 0..4 {
        let p = (k..4)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .unwrap();
        a.swap(k, p);
        for i in k + 1..4 {
            let pivot = a[k];
            let f = a[i][k] / pivot[k];
            for (x, &y) in a[i].iter_mut().zip(&pivot).skip(k) {
                *x -= f * y;
            }
        }
    }
    let mut x = [0.0; 4];
    for k in (0..4).rev() {
        x[k] = (a[k][4] - (k + 1..4).map(|j| a[k][j] * x[j]).sum::<f64>()) / a[k][k];
    }
    x
}

/// `border_refinement`: the foam remesher's target at the Plateau borders as a
/// fraction of the target edge (1: uniform; see `foam/remesh/sizing.rs`).
pub fn run_of(
    foam: LabelledSoup,
    damping: f64,
    remesh_every: usize,
    border_refinement: f64,
) -> SimRun {
    let input = foam_input(foam, 500.0);
    let config = RunConfig {
        params: SimParams {
            damping,
            ..SimParams::default()
        },
        remesh: RemeshConfig {
            every: remesh_every,
            border_refinement,
            ..RemeshConfig::default()
        },
        ..RunConfig::default()
    };
    SimRun::new(input, config).unwrap()
}

/// The foam tests' perturbation: a volume-preserving stretch (det 1) about the centroid, so their targets stay the exact
/// meshes' volumes.
pub fn stretched(mut foam: LabelledSoup) -> LabelledSoup {
    let n = foam.soup.positions.len() as f64;
    let o = foam.soup.positions.iter().copied().sum::<DVec3>() / n;
    let s = DVec3::new(1.1, 0.92, 1.0 / (1.1 * 0.92));
    for q in &mut foam.soup.positions {
        *q = o + (*q - o) * s;
    }
    foam
}

/// Gershgorin's row bounds of `M⁻¹L` per vertex, largest first (what `Dt::Auto`
/// takes the largest of: its step is `1/√λ` at σ = 1).
pub fn gershgorin_rows(pos: &[DVec3], tris: &[[u32; 3]]) -> Vec<(f64, usize)> {
    let nv = pos.len();
    let (mut diag, mut abs, mut mass) = (vec![0.0; nv], vec![0.0; nv], vec![0.0; nv]);
    for t in tris {
        let p3 = t.map(|v| pos[v as usize]);
        let a2 = (p3[1] - p3[0]).cross(p3[2] - p3[0]).length();
        for k in 0..3 {
            let (i, j, l) = (
                t[k] as usize,
                t[(k + 1) % 3] as usize,
                t[(k + 2) % 3] as usize,
            );
            let (u, w) = (pos[i] - pos[l], pos[j] - pos[l]);
            let wij = 0.5 * u.dot(w) / u.cross(w).length();
            diag[i] -= wij;
            diag[j] -= wij;
            abs[i] += wij.abs();
            abs[j] += wij.abs();
            mass[t[k] as usize] += a2 / 6.0;
        }
    }
    let mut lam: Vec<(f64, usize)> = (0..nv)
        .filter(|&i| mass[i] > 0.0)
        .map(|i| ((diag[i].abs() + abs[i]) / mass[i], i))
        .collect();
    lam.sort_by(|a, b| b.0.total_cmp(&a.0));
    lam
}

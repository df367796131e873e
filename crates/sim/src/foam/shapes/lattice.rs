//! A block of `NX × NY × NZ` cells on a cubic lattice: the start of the coarsening
//! check of issue 15 ("a 3×3×3 lattice of cells coarsens through T1s").
//!
//! The cells are the balls of [`super::cluster`]'s power-diagram pipeline
//! ([`super::cluster::foam_of_balls`]) with centres on the lattice and radii about
//! one spacing, so that every point inside the block is in some ball (the cube's
//! half-diagonal is √3/2 ≈ 0.87 spacings) and no air is trapped between cells.
//!
//! An exact cubic lattice is not a foam: four cells meet on each lattice edge and
//! eight at each lattice point, which Plateau's laws forbid (three films per border,
//! four borders per corner). A seeded jitter of the centres (and, slightly, the
//! radii) makes the power diagram generic: each degenerate lattice edge opens into
//! small walls and short borders, which are exactly what T1 transitions then
//! remove as the foam relaxes.

use glam::DVec3;

use super::cluster::{foam_of_balls, ClusterPacking, SplitMix};
use crate::foam::LabelledSoup;

/// Default edge length of `lattice:`, in units of the lattice spacing (1): five
/// edges along a cell's side (`lattice:3,3,3`: 10.4k faces, meshed in about 1 s).
pub const LATTICE_EDGE: f64 = 0.2;

/// Ball radius over the spacing: above √3/2 ≈ 0.87 plus the jitter's reach, so that
/// no air is left inside the block; the outer cells bulge by 0.6 spacings.
const RADIUS: f64 = 1.1;

/// Radii are `RADIUS·(1 ± RADIUS_JITTER)`.
const RADIUS_JITTER: f64 = 0.03;

/// Each centre coordinate moves by up to `± CENTRE_JITTER` spacings: enough that the
/// small walls replacing a lattice edge are about a mesh edge wide, and within the
/// `RADIUS` − √3/2 margin of coverage.
const CENTRE_JITTER: f64 = 0.1;

/// Largest cell count accepted by `lattice:` (the cluster's budget, about 1k faces a
/// cell).
pub const LATTICE_MAX_CELLS: u32 = 64;

/// The jittered balls of the lattice: cell `(i, j, k)` is region
/// `1 + i + NX·(j + NY·k)`, its centre `(i, j, k)` (spacing 1) plus the jitter,
/// centred on the origin.
pub fn lattice_packing(nx: u32, ny: u32, nz: u32, seed: u64) -> ClusterPacking {
    let mut rng = SplitMix(seed);
    let mut jitter = |amplitude: f64| amplitude * (2.0 * rng.unit() - 1.0);
    let mut centres = Vec::new();
    let mut radii = Vec::new();
    let middle = DVec3::new(nx as f64 - 1.0, ny as f64 - 1.0, nz as f64 - 1.0) * 0.5;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let d = DVec3::new(
                    jitter(CENTRE_JITTER),
                    jitter(CENTRE_JITTER),
                    jitter(CENTRE_JITTER),
                );
                centres.push(DVec3::new(i as f64, j as f64, k as f64) - middle + d);
                radii.push(RADIUS * (1.0 + jitter(RADIUS_JITTER)));
            }
        }
    }
    ClusterPacking { centres, radii }
}

/// The lattice foam (regions 1..=NX·NY·NZ, see [`lattice_packing`]) meshed with edges
/// about `h` long.
pub fn lattice(nx: u32, ny: u32, nz: u32, seed: u64, h: f64) -> LabelledSoup {
    foam_of_balls(&lattice_packing(nx, ny, nz, seed), h)
}

#[cfg(test)]
mod tests {
    use super::super::builder::checks;
    use super::*;
    use crate::foam::FoamMesh;

    /// The generic-foam figures of a mesh: (max faces on an edge, max borders at a
    /// vertex).
    fn worst_junctions(foam: &LabelledSoup) -> (usize, usize) {
        let mesh = FoamMesh::new(foam).unwrap();
        let edges = mesh.edges().map(|e| mesh.edge_degree(e)).max().unwrap();
        let borders = mesh
            .vertices()
            .map(|v| {
                mesh.vertex_edges(v)
                    .into_iter()
                    .filter(|&e| mesh.is_border(e))
                    .count()
            })
            .max()
            .unwrap();
        (edges, borders)
    }

    #[test]
    fn a_jittered_lattice_is_a_clean_generic_foam() {
        let foam = lattice(2, 2, 2, 1, LATTICE_EDGE);
        foam.validate().unwrap();
        checks::assert_welded(&foam);
        assert_eq!(foam.regions, 9);
        let v = foam.region_volumes();
        // Each cell: its octant of the 2³ block (1 spacing³) plus a bulge outside (measured 2.6–3.3).
        for (k, &vk) in v.iter().enumerate().skip(1) {
            assert!(vk > 0.5 && vk < 5.0, "cell {k}: {vk}");
        }
        let pairs =
            crate::foam::intersect::find_intersections(&foam.soup.positions, &foam.soup.triangles);
        assert!(pairs.is_empty(), "{} crossing pairs", pairs.len());
        // Plateau's combinatorics (a border has three films, a corner four borders)
        // hold on the mesh; an unjittered lattice would have 4 films on an edge.
        assert_eq!(worst_junctions(&foam), (3, 4));
    }

    #[test]
    fn lattices_are_deterministic_per_seed() {
        assert_eq!(lattice_packing(3, 2, 1, 5), lattice_packing(3, 2, 1, 5));
        assert_ne!(lattice_packing(3, 2, 1, 5), lattice_packing(3, 2, 1, 6));
        let p = lattice_packing(3, 3, 3, 1);
        assert_eq!(p.centres.len(), 27);
        assert!(p.connected());
    }

    /// No air inside the block: every point of the box spanned by the lattice points
    /// belongs to a cell (a trapped pocket of air would be a second outside).
    #[test]
    fn no_air_is_trapped_inside_the_block() {
        for seed in 1..=5 {
            let p = lattice_packing(3, 3, 3, seed);
            let mut rng = SplitMix(99);
            for _ in 0..200_000 {
                let x = DVec3::new(rng.unit(), rng.unit(), rng.unit()) * 2.0 - 1.0;
                assert_ne!(p.region(x), 0, "seed {seed}: air at {x}");
            }
        }
    }

    /// `lattice:3,3,3` (the default): valid, welded, intersection-free, every cell a
    /// region, Plateau's combinatorics (measured: 10,436 faces, min angle 1.63°, 1 s;
    /// `-- --nocapture` prints the figures).
    #[test]
    fn the_default_lattice_is_clean() {
        let t = std::time::Instant::now();
        let foam = lattice(3, 3, 3, 1, LATTICE_EDGE);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        foam.validate().unwrap();
        checks::assert_welded(&foam);
        let v = foam.region_volumes();
        assert!(v[1..].iter().all(|&x| x > 0.3), "{v:?}");
        let pairs =
            crate::foam::intersect::find_intersections(&foam.soup.positions, &foam.soup.triangles);
        assert!(pairs.is_empty(), "{} crossing pairs", pairs.len());
        let (edges, borders) = worst_junctions(&foam);
        println!(
            "lattice:3,3,3,1: {} faces, {ms:.0} ms, min angle {:.2}°, max faces on an edge {edges}, max borders at a vertex {borders}",
            foam.soup.triangles.len(),
            checks::min_angle(&foam)
        );
        assert_eq!((edges, borders), (3, 4));
    }
}

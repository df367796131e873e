//! The one conversion from a simulation run to what the renderers draw: the live
//! bubbles, then the films of popped bubbles whose rupture hole is still opening
//! ([`SimRun::hole_meshes`]). A popped bubble is simply absent: its pop bumped
//! `topology_version`, so callers rebuild their BVH.
//!
//! Two layouts of the same films: one [`BubbleMesh`] per component (`bubble render`,
//! which builds one BVH leaf set per bubble), or all of them concatenated in the run's
//! vertex order ([`FlatFilms`], the window, whose preview and picking index the run's
//! vertices directly).

use crate::tracer::BubbleMesh;
use bubble_sim::run::{HoleFilm, SimRun};
use glam::Vec3;

/// The component id [`FlatFilms::component`] gives vertices of opening holes (not
/// simulated, not pickable).
pub const HOLE_COMPONENT: u32 = u32::MAX;

/// One mesh per live component (in component order, with its film's refractive index),
/// then one per opening hole.
pub fn bubble_meshes(run: &SimRun) -> Vec<BubbleMesh> {
    let pos = run.positions();
    let comp = run.component_of_vertex();
    let ior = run.bubble_ior();
    let mut meshes: Vec<BubbleMesh> = (0..run.bubble_ids().len())
        .map(|c| BubbleMesh {
            ior: ior.get(c).map_or(1.33, |&n| n as f32),
            ..Default::default()
        })
        .collect();
    let mut local = vec![0u32; pos.len()];
    for (i, p) in pos.iter().enumerate() {
        let m = &mut meshes[comp[i] as usize];
        local[i] = m.positions.len() as u32;
        m.positions.push(p.as_vec3());
        m.thickness_nm.push(run.thickness_nm[i] as f32);
    }
    for t in run.triangles() {
        meshes[comp[t[0] as usize] as usize]
            .triangles
            .push(t.map(|v| local[v as usize]));
    }
    for h in run.hole_meshes() {
        meshes.push(BubbleMesh {
            positions: h.positions.iter().map(|p| p.as_vec3()).collect(),
            triangles: h.triangles,
            thickness_nm: h.thickness_nm.iter().map(|&h| h as f32).collect(),
            ior: h.ior as f32,
        });
    }
    meshes
}

/// The run's films as one vertex array: the simulated vertices in the run's order,
/// then each opening hole's. Each part is built on demand (the window sends triangles
/// and thickness only when they changed).
pub struct FlatFilms<'a> {
    run: &'a SimRun,
    holes: Vec<HoleFilm>,
}

impl<'a> FlatFilms<'a> {
    pub fn new(run: &'a SimRun) -> Self {
        Self {
            run,
            holes: run.hole_meshes(),
        }
    }

    pub fn positions(&self) -> Vec<Vec3> {
        let mut p: Vec<Vec3> = self.run.positions().iter().map(|p| p.as_vec3()).collect();
        for h in &self.holes {
            p.extend(h.positions.iter().map(|p| p.as_vec3()));
        }
        p
    }

    pub fn triangles(&self) -> Vec<[u32; 3]> {
        let mut t = self.run.triangles().to_vec();
        let mut base = self.run.positions().len() as u32;
        for h in &self.holes {
            t.extend(h.triangles.iter().map(|t| t.map(|v| v + base)));
            base += h.positions.len() as u32;
        }
        t
    }

    /// Simulation component of each vertex, [`HOLE_COMPONENT`] for hole films.
    pub fn component(&self) -> Vec<u32> {
        let mut c = self.run.component_of_vertex().to_vec();
        let n = self.run.positions().len()
            + self.holes.iter().map(|h| h.positions.len()).sum::<usize>();
        c.resize(n, HOLE_COMPONENT);
        c
    }

    pub fn thickness_nm(&self) -> Vec<f32> {
        let mut h: Vec<f32> = self.run.thickness_nm.iter().map(|&t| t as f32).collect();
        for hole in &self.holes {
            h.extend(hole.thickness_nm.iter().map(|&t| t as f32));
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bubble_sim::dynamics::{Dt, SimParams};
    use bubble_sim::run::{BurstReason, BurstingConfig, RemeshConfig, RunConfig, RunInput};

    /// Two icospheres side by side, the second popped with a slow hole: both layouts
    /// hold the live bubble and the hole, with the same vertices, and the hole keeps
    /// the popped bubble's film index (not the first bubble's).
    #[test]
    fn both_layouts_hold_the_live_bubbles_then_the_holes() {
        let mut soup = bubble_sim::shapes::icosphere(2);
        let n0 = soup.positions.len();
        let mut b = bubble_sim::shapes::icosphere(1);
        for p in &mut b.positions {
            p.x += 3.0;
        }
        soup.append(&b);
        let n = soup.positions.len();
        let input = RunInput {
            component: [vec![0; n0], vec![1; n - n0]].concat(),
            thickness_nm: (0..n).map(|i| 300.0 + i as f64).collect(),
            ior: vec![1.33, 1.45],
            soup,
            ..RunInput::default()
        };
        let config = RunConfig {
            params: SimParams {
                dt: Dt::Fixed(0.001),
                ..SimParams::default()
            },
            remesh: RemeshConfig {
                every: 0,
                ..RemeshConfig::default()
            },
            bursting: BurstingConfig {
                threshold_nm: None,
                hole_duration: 1.0,
            },
            ..RunConfig::default()
        };
        let mut run = SimRun::new(input, config).unwrap();
        run.step().unwrap();
        run.pop(1, BurstReason::User).unwrap().unwrap();
        let meshes = bubble_meshes(&run);
        assert_eq!(meshes.len(), 2, "the live bubble, then the hole");
        assert_eq!(meshes[0].positions.len(), n0);
        assert_eq!((meshes[0].ior, meshes[1].ior), (1.33, 1.45));
        let flat = FlatFilms::new(&run);
        let (p, t, c, h) = (
            flat.positions(),
            flat.triangles(),
            flat.component(),
            flat.thickness_nm(),
        );
        let total: usize = meshes.iter().map(|m| m.positions.len()).sum();
        assert_eq!((p.len(), c.len(), h.len()), (total, total, total));
        assert_eq!(
            t.len(),
            meshes.iter().map(|m| m.triangles.len()).sum::<usize>()
        );
        assert!(c[..n0].iter().all(|&c| c == 0));
        assert!(c[n0..].iter().all(|&c| c == HOLE_COMPONENT));
        assert_eq!(p[n0..], meshes[1].positions[..]);
        assert_eq!(h[..n0], meshes[0].thickness_nm[..]);
        assert!(t.iter().flatten().all(|&v| (v as usize) < total));
    }
}

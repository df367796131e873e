//! The one conversion from a simulation run to what the renderers draw: the live
//! bubbles, then the films of popped bubbles whose rupture hole is still opening
//! ([`SimRun::hole_meshes`]). A popped bubble is simply absent: its pop bumped
//! `topology_version`, so callers rebuild their BVH.
//!
//! Two layouts of the same films: all of them concatenated in the run's vertex order
//! ([`FlatFilms`], the window, whose preview and picking index the run's vertices
//! directly), or that layout split into one [`BubbleMesh`] per film ([`split_films`]:
//! `bubble render` per frame, the window on its mirror of the flat layout), so both
//! shade each bubble with its own film index.

use crate::tracer::BubbleMesh;
use bubble_sim::run::{HoleFilm, SimRun};
use glam::Vec3;

/// The component id [`FlatFilms::component`] gives vertices of opening holes (not
/// simulated, not pickable).
pub const HOLE_COMPONENT: u32 = u32::MAX;

/// One mesh per live component (in component order, with its film's refractive index),
/// then one per opening hole: the flat layout split by [`FlatFilms::films`].
pub fn bubble_meshes(run: &SimRun) -> Vec<BubbleMesh> {
    let flat = FlatFilms::new(run);
    split_films(
        &flat.positions(),
        &flat.triangles(),
        &flat.thickness_nm(),
        &flat.films(),
    )
}

/// Which film each vertex of the flat layout belongs to, and each film's refractive
/// index: what the flat layout lacks to be shaded as [`bubble_meshes`] shades it, each
/// bubble with its own film table rather than the first bubble's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FilmParts {
    /// Film of each vertex: its live component, or past the live ones, its hole's.
    pub of_vertex: Vec<u32>,
    /// Refractive index of each film, by film.
    pub ior: Vec<f32>,
}

impl FilmParts {
    /// The film index of each vertex (the default film's where a vertex has none).
    pub fn vertex_ior(&self) -> Vec<f32> {
        let default = BubbleMesh::default().ior;
        self.of_vertex
            .iter()
            .map(|&f| self.ior.get(f as usize).copied().unwrap_or(default))
            .collect()
    }
}

/// One mesh per film of `films` (empty ones kept, so mesh `i` is film `i`), with that
/// film's index, its vertices and triangles in the flat layout's order. A triangle goes
/// to the film of its first vertex. Inconsistent input is not an error: a vertex
/// without a film goes to film 0, a film without an index gets the default film's, a
/// missing thickness is 0 and a triangle naming a vertex past the end is left out.
pub fn split_films(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    thickness_nm: &[f32],
    films: &FilmParts,
) -> Vec<BubbleMesh> {
    let film_of = |v: usize| films.of_vertex.get(v).map_or(0, |&f| f as usize);
    let count = (0..positions.len())
        .map(|v| film_of(v) + 1)
        .max()
        .unwrap_or(0)
        .max(films.ior.len());
    let mut meshes: Vec<BubbleMesh> = (0..count)
        .map(|f| BubbleMesh {
            ior: films
                .ior
                .get(f)
                .copied()
                .unwrap_or(BubbleMesh::default().ior),
            ..Default::default()
        })
        .collect();
    let mut local = vec![0u32; positions.len()];
    for (v, p) in positions.iter().enumerate() {
        let m = &mut meshes[film_of(v)];
        local[v] = m.positions.len() as u32;
        m.positions.push(*p);
        m.thickness_nm
            .push(thickness_nm.get(v).copied().unwrap_or(0.0));
    }
    for t in triangles {
        if t.iter().all(|&v| (v as usize) < positions.len()) {
            meshes[film_of(t[0] as usize)]
                .triangles
                .push(t.map(|v| local[v as usize]));
        }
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

    /// The film of each vertex (live components first, then one film per hole) and
    /// each film's refractive index.
    pub fn films(&self) -> FilmParts {
        let live = self.run.bubble_ids().len();
        let mut of_vertex = self.run.component_of_vertex().to_vec();
        let ior = self.run.bubble_ior();
        let mut iors: Vec<f32> = (0..live)
            .map(|c| ior.get(c).map_or(BubbleMesh::default().ior, |&n| n as f32))
            .collect();
        for (k, h) in self.holes.iter().enumerate() {
            of_vertex.extend(std::iter::repeat_n((live + k) as u32, h.positions.len()));
            iors.push(h.ior as f32);
        }
        FilmParts {
            of_vertex,
            ior: iors,
        }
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
        let films = flat.films();
        assert_eq!(
            films.ior,
            [1.33, 1.45],
            "the hole keeps the popped film's index"
        );
        assert!(films.of_vertex[..n0].iter().all(|&f| f == 0));
        assert!(films.of_vertex[n0..].iter().all(|&f| f == 1));
    }

    /// Two films whose vertices and triangles interleave come apart with their own
    /// indices, vertex order and thickness; a triangle naming a missing vertex is left
    /// out, and a film no vertex belongs to is kept (mesh `i` is film `i`).
    #[test]
    fn split_films_sorts_vertices_and_triangles_by_film() {
        let p = |x: f32| Vec3::new(x, 0.0, 0.0);
        let positions = vec![p(0.0), p(1.0), p(2.0), p(3.0), p(4.0), p(5.0)];
        let films = FilmParts {
            of_vertex: vec![0, 1, 0, 1, 0, 1],
            ior: vec![1.33, 1.45, 1.5],
        };
        let triangles = vec![[1, 3, 5], [0, 2, 4], [4, 2, 9]];
        let thickness = [10.0, 11.0, 12.0, 13.0, 14.0, 15.0];
        let m = split_films(&positions, &triangles, &thickness, &films);
        assert_eq!(m.len(), 3);
        assert_eq!(
            m.iter().map(|m| m.ior).collect::<Vec<_>>(),
            [1.33, 1.45, 1.5]
        );
        assert_eq!(m[0].positions, [p(0.0), p(2.0), p(4.0)]);
        assert_eq!(m[1].positions, [p(1.0), p(3.0), p(5.0)]);
        assert_eq!(m[0].thickness_nm, [10.0, 12.0, 14.0]);
        assert_eq!(m[1].thickness_nm, [11.0, 13.0, 15.0]);
        assert_eq!(m[0].triangles, [[0, 1, 2]]);
        assert_eq!(m[1].triangles, [[0, 1, 2]]);
        assert!(m[2].positions.is_empty() && m[2].triangles.is_empty());
    }
}

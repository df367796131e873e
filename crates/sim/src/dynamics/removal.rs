//! Taking one component (a popped bubble) out of a running simulation, leaving the
//! others bit for bit as they were: the vertex and face arrays are filtered in their
//! order, survivors renumbered, and their velocities and target volumes kept.

use super::{SimError, Simulation};
use crate::foam::FaceLabels;
use crate::TriangleSoup;
use glam::DVec3;

/// What [`Simulation::remove_component`] took out, and how to split per-vertex data
/// the caller keeps beside the simulation (film thickness) the same way.
#[derive(Clone, Debug, PartialEq)]
pub struct RemovedComponent {
    /// The removed vertices, in their old order.
    pub positions: Vec<DVec3>,
    /// The removed faces, on [`Self::positions`].
    pub triangles: Vec<[u32; 3]>,
    /// The volume the component was held at (a foam's: the sum of its bubbles').
    pub target_volume: f64,
    /// The component was the last one: the simulation is left as it was (it cannot hold
    /// an empty mesh) and the caller drops it.
    pub was_last: bool,
    /// For each vertex before the removal, whether it went.
    removed: Vec<bool>,
}

impl RemovedComponent {
    /// Splits per-vertex values, indexed like the vertices before the removal, into
    /// the survivors' and the removed ones', each in the old order.
    pub fn split<T: Copy>(&self, values: &[T]) -> (Vec<T>, Vec<T>) {
        let (mut kept, mut gone) = (Vec::new(), Vec::new());
        for (&v, &r) in values.iter().zip(&self.removed) {
            if r {
                gone.push(v);
            } else {
                kept.push(v);
            }
        }
        (kept, gone)
    }
}

impl Simulation {
    /// Removes component `c`: its vertices, faces, velocities and target volume go;
    /// the other components are renumbered (those above `c` move down by one) and keep
    /// positions, velocities and target volumes bit for bit.
    pub fn remove_component(&mut self, c: u32) -> Result<RemovedComponent, SimError> {
        if c as usize >= self.num_components() {
            return Err(SimError::NoComponent {
                component: c,
                count: self.num_components(),
            });
        }
        let comp = self.component_of_vertex();
        let (pos, vel) = (self.positions(), self.velocities());
        let n = pos.len();
        // New index of each vertex among the survivors, or among the removed ones.
        let mut remap = vec![0u32; n];
        let (mut keep, mut gone) = (0u32, 0u32);
        for (v, &cv) in comp.iter().enumerate() {
            if cv == c {
                remap[v] = gone;
                gone += 1;
            } else {
                remap[v] = keep;
                keep += 1;
            }
        }
        let mut s_pos = Vec::with_capacity(keep as usize);
        let mut s_vel = Vec::with_capacity(keep as usize);
        let mut s_comp = Vec::with_capacity(keep as usize);
        let mut g_pos = Vec::new();
        for v in 0..n {
            if comp[v] == c {
                g_pos.push(pos[v]);
            } else {
                s_pos.push(pos[v]);
                s_vel.push(vel[v]);
                s_comp.push(if comp[v] > c { comp[v] - 1 } else { comp[v] });
            }
        }
        let (mut s_tris, mut g_tris) = (Vec::new(), Vec::new());
        let mut s_labels = Vec::new();
        for (f, t) in self.triangles().iter().enumerate() {
            let local = t.map(|v| remap[v as usize]);
            if comp[t[0] as usize] == c {
                g_tris.push(local);
            } else {
                s_tris.push(local);
                if let Some(l) = self.face_labels() {
                    s_labels.push(l.labels[f]);
                }
            }
        }
        let removed = comp.iter().map(|&cv| cv == c).collect();
        let mut targets = self.target_volumes().to_vec();
        let target_volume = targets.remove(c as usize);
        let was_last = s_pos.is_empty();
        if was_last {
            // Nothing to rebuild: the caller drops the simulation.
        } else if let Some(labels) = self.face_labels() {
            // A foam keeps its region ids and targets; the removed bubbles' ids
            // simply bound no face any more.
            let labels = FaceLabels {
                labels: s_labels,
                regions: labels.regions,
            };
            let soup = TriangleSoup::new(s_pos, s_tris);
            self.replace_foam_mesh(soup, s_comp, labels, s_vel, None)?;
        } else {
            self.replace_mesh(
                TriangleSoup::new(s_pos, s_tris),
                s_comp,
                s_vel,
                Some(targets),
            )?;
        }
        Ok(RemovedComponent {
            positions: g_pos,
            triangles: g_tris,
            target_volume,
            was_last,
            removed,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::icosphere;

    fn two() -> Simulation {
        let mut soup = icosphere(1);
        let n = soup.positions.len();
        let mut other = icosphere(2);
        for p in &mut other.positions {
            *p += DVec3::new(3.0, 0.0, 0.0);
        }
        let m = other.positions.len();
        soup.append(&other);
        let comp = [vec![0; n], vec![1; m]].concat();
        Simulation::new(soup, comp).unwrap()
    }

    #[test]
    fn removing_a_component_keeps_the_other_as_it_was() {
        let mut sim = two();
        let n0 = icosphere(1).positions.len();
        let (pos, targets) = (sim.positions().to_vec(), sim.target_volumes().to_vec());
        let r = sim.remove_component(0).unwrap();
        assert!(!r.was_last);
        assert_eq!(r.positions, pos[..n0]);
        assert_eq!(r.triangles, icosphere(1).triangles);
        assert_eq!(r.target_volume, targets[0]);
        assert_eq!(sim.positions(), &pos[n0..]);
        assert_eq!(sim.target_volumes(), &targets[1..]);
        assert!(sim.component_of_vertex().iter().all(|&c| c == 0));
        let h: Vec<usize> = (0..pos.len()).collect();
        let (kept, gone) = r.split(&h);
        assert_eq!((kept[0], gone.len()), (n0, n0));
        let last = sim.remove_component(0).unwrap();
        assert!(last.was_last);
        assert_eq!(sim.positions(), &pos[n0..], "the last one leaves the mesh");
        assert!(matches!(
            sim.remove_component(1),
            Err(SimError::NoComponent { component: 1, .. })
        ));
    }
}

//! Walls of a foam that burst, as pure surgery on a [`LabelledSoup`]: the faces of
//! the burst wall go, the region that lost its film is relabelled, and whatever is
//! left dangling retracts. The dynamics does the rest (the neighbours spring back,
//! the kinks the old Plateau borders leave relax).
//!
//! Two kinds ([`outer`], [`inner`]), after HGF's `burstBubbles` (sdsgisd/HGF,
//! Ishida et al. 2017), which bursts outer walls only; bursting an inner wall so two
//! cells coalesce is the same surgery with the absorbed region relabelled to the
//! kept one instead of to the air. Both keep every face, vertex and position that
//! is not removed bit for bit, in the same order ([`Burst::vertices`],
//! [`Burst::faces`] carry any per-element arrays across), and every untouched
//! region's target volume bit for bit.

mod inner;
mod outer;
mod retract;

pub use inner::burst_inner;
pub use outer::burst_outer;

use super::{FoamError, LabelledSoup};
use crate::renumber::Renumbering;

/// The foam after a burst, with the numberings that carry per-vertex and per-face
/// arrays of the old foam across.
#[derive(Clone, Debug)]
pub struct Burst {
    pub foam: LabelledSoup,
    /// Old → new vertices: the vertices no face uses any more are dropped, the others
    /// keep their order.
    pub vertices: Renumbering,
    /// Old → new faces: the burst wall's faces (and the retracted ones) are dropped.
    pub faces: Renumbering,
    /// Target volume per region id: untouched regions' entries as given, bit for bit.
    pub targets: Vec<f64>,
    /// Faces of the burst wall itself.
    pub wall_faces: usize,
    /// Faces removed besides, because they were left dangling ([`retract`]).
    pub retracted_faces: usize,
}

impl Burst {
    /// The old ids of every removed face (the wall and what retracted), ascending.
    pub fn removed_faces(&self) -> Vec<u32> {
        (0..self.faces.old_len() as u32)
            .filter(|&f| self.faces.new_id(f).is_none())
            .collect()
    }
}

/// Why a burst could not be done. One line naming the region or wall.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BurstError {
    #[error("region {region} does not exist (the foam has regions 0..{regions}, 0 the air)")]
    NoSuchRegion { region: u32, regions: u32 },
    #[error("region 0 is the air: it has no wall of its own to burst")]
    Air,
    #[error("region {region} bounds no face (it burst or coalesced already)")]
    EmptyRegion { region: u32 },
    #[error("region {region} has no wall against the air (an inner cell): burst one of its walls instead")]
    NoOuterWall { region: u32 },
    #[error("regions {a} and {b} share no wall")]
    NoWall { a: u32, b: u32 },
    #[error("a wall separates two different regions, got [{a}, {a}]")]
    SameRegion { a: u32 },
    #[error("{got} target volumes for {regions} regions")]
    TargetCount { got: usize, regions: u32 },
    #[error("the foam after the burst is not valid: {0}")]
    Invalid(FoamError),
}

/// Checks `region` is a bubble of `foam` that bounds a face.
fn check_region(foam: &LabelledSoup, region: u32) -> Result<(), BurstError> {
    if region == 0 {
        return Err(BurstError::Air);
    }
    if region >= foam.regions {
        return Err(BurstError::NoSuchRegion {
            region,
            regions: foam.regions,
        });
    }
    if !foam.labels.iter().any(|l| l.contains(&region)) {
        return Err(BurstError::EmptyRegion { region });
    }
    Ok(())
}

/// The surgery both kinds share: drop the faces whose labels `wall` accepts, rename
/// the regions of the others with `relabel`, retract what dangles, drop unused
/// vertices, validate.
fn cut(
    foam: &LabelledSoup,
    wall: impl Fn([u32; 2]) -> bool,
    relabel: impl Fn(u32) -> u32,
    targets: Vec<f64>,
) -> Result<Burst, BurstError> {
    let mut keep: Vec<bool> = foam.labels.iter().map(|&l| !wall(l)).collect();
    let wall_faces = keep.iter().filter(|k| !**k).count();
    let labels: Vec<[u32; 2]> = foam.labels.iter().map(|l| l.map(&relabel)).collect();
    let retracted_faces = retract::retract(&foam.soup.triangles, &labels, &mut keep);
    let faces = Renumbering::from_new_to_old(
        (0..keep.len() as u32)
            .filter(|&f| keep[f as usize])
            .collect(),
        keep.len(),
    );
    let mut used = vec![false; foam.soup.positions.len()];
    for &f in faces.new_to_old() {
        for &v in &foam.soup.triangles[f as usize] {
            used[v as usize] = true;
        }
    }
    let vertices = Renumbering::from_new_to_old(
        (0..used.len() as u32)
            .filter(|&v| used[v as usize])
            .collect(),
        used.len(),
    );
    let triangles = faces
        .apply(&foam.soup.triangles)
        .into_iter()
        .map(|t| t.map(|v| vertices.old_to_new()[v as usize]))
        .collect();
    let result = LabelledSoup {
        soup: crate::TriangleSoup::new(vertices.apply(&foam.soup.positions), triangles),
        labels: faces.apply(&labels),
        regions: foam.regions,
    };
    result.validate().map_err(BurstError::Invalid)?;
    Ok(Burst {
        foam: result,
        vertices,
        faces,
        targets,
        wall_faces,
        retracted_faces,
    })
}

fn check_targets(foam: &LabelledSoup, targets: &[f64]) -> Result<(), BurstError> {
    if targets.len() != foam.regions as usize {
        return Err(BurstError::TargetCount {
            got: targets.len(),
            regions: foam.regions,
        });
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod test_support {
    use crate::foam::shapes::parse_foam_builtin;
    use crate::foam::LabelledSoup;

    pub(crate) fn builtin(name: &str) -> LabelledSoup {
        parse_foam_builtin(name).unwrap().unwrap()
    }

    /// Every region's measured volume: the targets a run would start with.
    pub(crate) fn targets(foam: &LabelledSoup) -> Vec<f64> {
        let mut t = foam.region_volumes();
        t[0] = 0.0;
        t
    }
}

//! The remesher reports quality with the geometry module's figures.

pub use crate::geometry::quality::MeshQuality;

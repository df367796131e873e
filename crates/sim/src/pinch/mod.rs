//! Pinch-off of an open film's neck: a catenoid pulled past its limit snapping into
//! two discs, a blown bubble leaving its wand.
//!
//! The neck is found on the film's own surface ([`neck`]): a Dijkstra distance from
//! one rim, and the level of that distance whose iso-contour is shortest among those
//! with contours at least twice as long on both sides. Any contour at a level below
//! every far-rim vertex's distance separates the two rims, so a contour shorter than
//! the threshold *is* a short separating curve: the test never fires on a film that
//! has none. (It may fire late on a neck that no level set follows — a strongly
//! slanted one —, never early.) When it is shorter than the threshold the film is cut
//! there ([`surgery`]): the band of triangles the contour crosses goes, and each side's
//! new boundary loop is closed by a fan to its centroid, so a catenoid becomes two
//! open films on one ring each (no volume constraint: the flow flattens them into
//! discs) and a blown film a closed bubble plus a disc on its wand.
//!
//! This replaces what HGF and LosTopos do with their merge of nearly touching faces
//! (the neck's two sides snap and the shared faces are removed): on a manifold open
//! film the neck is a loop on the surface, so it can be found and cut directly,
//! before its triangles shrink to the sizes where the time step collapses.

pub mod neck;
pub mod surgery;

pub use neck::{find_neck, rim_distances, Neck};
pub use surgery::{cut_at_level, Cut, CutError, Origin};

/// Default of [`crate::run::RunConfig::pinch_loop_edges`]: a neck pinches once it is
/// shorter than this many target edges (a neck of radius about one edge).
pub const DEFAULT_PINCH_LOOP_EDGES: f64 = 6.0;

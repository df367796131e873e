//! T1 transitions: the topology changes that let a foam coarsen (issue 15), run
//! after the foam remesher, which itself never changes the border graph.
//!
//! The operations, after HGF (Ishida et al. 2017, sdsgisd/HGF), whose vendored
//! LosTopos does T1 in `LosTopos3D/t1transition.cpp` (`T1Transition::t1_pass`,
//! `try_pull_vertex_apart_using_surface_tension`, `triangulate_popped_vertex`):
//!
//! - **short borders** ([`border_collapse`]): a Plateau border between two corners
//!   shorter than [`T1Params::threshold`] target edges vanishes and the small
//!   triangular film between the two regions at its ends takes its place (the 3D
//!   neighbour swap). HGF gets there by an ordinary edge collapse followed by a vertex
//!   pop; its pop only separates regions, so this step is done here as one operation
//!   (see that module for why);
//! - **films that shrank back** ([`film_collapse`]): a triangular film whose three
//!   borders are all short (a swap the foam undoes) collapses to a point and the
//!   junction left is popped, the inverse swap; done before the swaps, which cannot
//!   take those borders;
//! - **borders no swap can take** ([`collapse_and_pop`]): a short border whose
//!   neighbourhood the swap refuses (a side of a one-face film, a vertex next to both
//!   its corners, a film that would cross a neighbour) collapses to a point and the
//!   junction is popped, HGF's own T1, once it has nearly vanished ([`VANISHING`]);
//! - **invalid junctions** ([`pop`]): any vertex with an edge of four or more faces,
//!   more than four borders, more than four regions, or two regions in contact only
//!   there, is split by HGF's vertex pop, pulling one region's films off it along the
//!   difference of the surface-tension pulls; repeated until every junction is a
//!   Plateau one (or no pop is possible without a crossing).
//!
//! Hysteresis ([`T1Memory`]): what a swap or a film collapse made is taken back only
//! once it has shrunk to [`UNDO_FRACTION`] of its size when made, so that an element
//! made under the other operation's size is not undone at the next pass.
//!
//! What was taken from HGF: the pop's face assignment and gap triangulation verbatim
//! (`triangulate_popped_vertex`), its tendency (the area released by a trial pop),
//! the rule that a pop must not introduce a collision (here: the exact intersection
//! test of the new faces against every face near them), and running T1 as its own
//! pass after the remesher's split / collapse / flip / smooth. What differs: the swap
//! of a short border in one step, the pull direction from the films' tension instead
//! of face centroids, and the candidate order (fewest invalid junctions left first).
//!
//! Volumes: each operation moves vertices by a fraction of an edge, so region volumes
//! change slightly; the run's volume projection restores them to their (unchanged)
//! targets. Velocities and thickness ride along in [`VertexAttributes`]: a new vertex
//! takes the value of the vertex it came from (a collapsed border: the mean of its
//! vertices), and `Conserved` channels are rescaled per component at the end as the
//! remesher does.

mod border_collapse;
mod film_collapse;
mod local;
mod pop;
#[cfg(test)]
mod tests;

use std::time::Instant;

use super::work::Work;
use super::{compact, conserved_integrals, restore_conserved, FoamRemeshError};
use crate::foam::mesh::FoamMesh;
use crate::foam::LabelledSoup;
use crate::mesh::VertexAttributes;
use crate::TriangleSoup;
use local::pair;

/// T1 controls, lengths in units of the remeshing target edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct T1Params {
    /// A border shorter than this many target edges swaps (0 disables the swaps; the
    /// invalid junctions are resolved whatever it is).
    pub threshold: f64,
}

/// Default [`T1Params::threshold`]: a border under 0.4 target edges swaps. The film
/// that replaces it has borders of 1.7× that, so it is not swapped straight back.
pub const DEFAULT_T1_THRESHOLD: f64 = 0.4;

impl Default for T1Params {
    fn default() -> Self {
        Self {
            threshold: DEFAULT_T1_THRESHOLD,
        }
    }
}

/// Which operation a [`T1Event`] was.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum T1Kind {
    /// A short border vanished and a film between its caps appeared.
    BorderSwap,
    /// An invalid junction was split.
    VertexPop,
    /// A small triangular film vanished and the junction it left was split: the
    /// inverse of a swap.
    FilmCollapse,
    /// A short border no swap could take vanished and the junction it left was
    /// split.
    BorderCollapse,
}

/// One T1 operation.
#[derive(Clone, Debug, PartialEq)]
pub struct T1Event {
    pub kind: T1Kind,
    /// A swap: the three regions around the vanished border, then the two that now
    /// share a film. A pop: the region pulled off, then the others at the vertex. A
    /// film collapse: the film's two regions, then the region pulled off. A border
    /// collapse: the region pulled off, then the others at the border.
    pub regions: Vec<u32>,
    pub faces_removed: usize,
    pub faces_added: usize,
}

/// What [`t1_transitions`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct T1Report {
    pub events: Vec<T1Event>,
    /// Short borders left as they were (their neighbourhood did not allow the swap).
    pub swaps_refused: usize,
    /// Invalid junctions left (no pop stays closed and crossing-free).
    pub unresolved: usize,
    pub ms: f64,
}

/// A triangular film collapses once all its sides are under this many target edges
/// (and under the swap threshold): smaller than the mesh resolves, so it has shrunk
/// since a swap made it, and clear of the size a swap gives it, so the two do not
/// undo each other from one pass to the next.
const FILM_COLLAPSE: f64 = 0.25;

/// What a T1 made (a swap's film, the border an inverse swap re-creates) is taken
/// back by the inverse operation only once it has shrunk below this fraction of its
/// size when made (and below the usual size). Both are made small (a swap's film
/// has sides `√3·ρ` at most, a pop's border `2·δ`, each capped by the distance to the
/// nearest vertex), often under the other operation's size from the start: without
/// it the lattice's four-cell edges swapped and collapsed back at every pass (most
/// of its 217–462 events in 2,000 steps) and never came to rest.
const UNDO_FRACTION: f64 = 0.5;

/// What the T1 passes of one run remember from one call to the next: the elements
/// they made, by the regions that identify them (which survive the remeshing and
/// compaction between calls, unlike vertex numbers), with their size when made, so
/// that one is taken back only once it has shrunk (see [`UNDO_FRACTION`]). An
/// element no longer there is forgotten.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct T1Memory {
    /// Films a swap made: their two regions (sorted) and their longest side.
    films: Vec<([u32; 2], f64)>,
    /// Borders a film or border collapse made.
    borders: Vec<MadeBorder>,
}

impl T1Memory {
    /// The size under which the film between `pair` collapses: `usual`, or less for
    /// a film a swap made.
    fn film_limit(&self, pair: [u32; 2], usual: f64) -> f64 {
        self.films
            .iter()
            .find(|f| f.0 == pair)
            .map_or(usual, |f| usual.min(UNDO_FRACTION * f.1))
    }

    /// The length under which the border of `ring` swaps: `usual`, or less for a
    /// border a film collapse made.
    fn border_limit(&self, ring: Option<[u32; 3]>, usual: f64) -> f64 {
        ring.and_then(|r| self.borders.iter().find(|b| b.0 == r))
            .map_or(usual, |b| usual.min(UNDO_FRACTION * b.1))
    }

    /// Whether the border of `ring`, `length` long, is a side of a film a swap made
    /// that has not shrunk to [`UNDO_FRACTION`] of the film's size: such a film goes
    /// by the film collapse, not side by side (one made smaller than the fallback's
    /// size would otherwise be taken back at the next pass). A side that did shrink
    /// so (the film pressed into a needle) may go.
    fn is_film_side(&self, ring: Option<[u32; 3]>, length: f64) -> bool {
        ring.is_some_and(|r| {
            self.films.iter().any(|f| {
                r.contains(&f.0[0]) && r.contains(&f.0[1]) && length >= UNDO_FRACTION * f.1
            })
        })
    }

    fn made_film(&mut self, pair: [u32; 2], size: f64) {
        self.films.retain(|f| f.0 != pair);
        self.films.push((pair, size));
    }

    fn made_border(&mut self, ring: [u32; 3], size: f64) {
        self.borders.retain(|b| b.0 != ring);
        self.borders.push((ring, size));
    }

    /// Forgets what is no longer there: films with no face, borders with no edge.
    fn prune(&mut self, w: &Work) {
        let mut pairs: Vec<[u32; 2]> = w.live_faces().map(|(_, f)| pair(w.labels[f])).collect();
        pairs.sort_unstable();
        pairs.dedup();
        self.films.retain(|f| pairs.binary_search(&f.0).is_ok());
        let mut rings: Vec<[u32; 3]> = w
            .edges()
            .into_iter()
            .filter(|e| e.degree == 3)
            .filter_map(|e| ring_of(w, e.a, e.b))
            .collect();
        rings.sort_unstable();
        rings.dedup();
        self.borders.retain(|b| rings.binary_search(&b.0).is_ok());
    }
}

/// The three regions around the border edge `a–b` (sorted), if it is one.
fn ring_of(w: &Work, a: u32, b: u32) -> Option<[u32; 3]> {
    let faces = w.edge_faces(a, b);
    if faces.len() != 3 {
        return None;
    }
    let mut r: Vec<u32> = faces.iter().flat_map(|&f| w.labels[f as usize]).collect();
    r.sort_unstable();
    r.dedup();
    r.try_into().ok()
}

/// At most this many operations per call (a foam has few short borders at a time).
const MAX_OPERATIONS: usize = 256;

/// Runs the T1 pass on `foam` (see the module notes) with remeshing target edge
/// `target_edge`, and compacts it when anything changed. `attrs` must have one value
/// per vertex and comes back remapped. On error nothing is changed. A run calls
/// [`t1_transitions_remembering`] instead, with one memory for all its passes.
pub fn t1_transitions(
    foam: &mut LabelledSoup,
    attrs: &mut VertexAttributes,
    target_edge: f64,
    params: &T1Params,
) -> Result<T1Report, FoamRemeshError> {
    t1_transitions_remembering(foam, attrs, target_edge, params, &mut T1Memory::default())
}

/// [`t1_transitions`] with the elements earlier passes made in `memory` (and this
/// pass's added to it): those are taken back only once they have shrunk.
pub fn t1_transitions_remembering(
    foam: &mut LabelledSoup,
    attrs: &mut VertexAttributes,
    target_edge: f64,
    params: &T1Params,
    memory: &mut T1Memory,
) -> Result<T1Report, FoamRemeshError> {
    let start = Instant::now();
    FoamMesh::new(foam)?;
    attrs.check_len(foam.soup.positions.len())?;
    for (name, value) in [
        ("target_edge", target_edge),
        ("t1 threshold", params.threshold),
    ] {
        if !value.is_finite() || value < 0.0 || (name == "target_edge" && value == 0.0) {
            return Err(FoamRemeshError::Param { name, value });
        }
    }
    let mut report = T1Report::default();
    let mut w = Work::new(
        foam.soup.positions.clone(),
        foam.soup.triangles.clone(),
        foam.labels.clone(),
    );
    let conserved_before = conserved_integrals(&w, attrs);
    memory.prune(&w);
    let short = params.threshold * target_edge;
    // The new film's circumradius: its borders are √3·ρ, clear of the threshold.
    let rho = short.max(0.1 * target_edge);
    // A pop moves its two vertices this far from the old one, each way (at most a
    // quarter of the way to its nearest neighbour): the new border is 2·δ = ρ long.
    let delta = 0.5 * rho;
    // Films that shrank back first: their sides are short borders that no swap can
    // take (see [`film_collapse`]). Not the films this pass makes, nor one as large
    // as a swap makes them (sides √3·ρ, ρ at most half-way to the nearest vertex).
    let film_short = short.min(FILM_COLLAPSE * target_edge);
    let before = w.tris.len();
    // Vertices from here on are this pass's: a border between two of them (one a
    // film collapse just made) is left to the dynamics until the next pass.
    let made_from = w.pos.len() as u32;
    let mut films_refused: Vec<u32> = Vec::new();
    while short > 0.0 && report.events.len() < MAX_OPERATIONS {
        let Some(f) = film_collapse::small_films(&w, before, |p| memory.film_limit(p, film_short))
            .into_iter()
            .find(|f| !films_refused.contains(f))
        else {
            break;
        };
        let film = w.labels[f as usize];
        let collapsed = film_collapse::collapse_film(&mut w, attrs, f).and_then(|(x, journal)| {
            // The border the pop makes is 2·ρ long (at most half-way to the nearest
            // vertex), clear of the swap threshold ρ, so it is not swapped straight
            // back.
            let gone = journal.killed.len() - journal.added.len();
            match pop::resolve(&mut w, attrs, x, rho) {
                Some(p) => {
                    let [a, b] = p.verts;
                    if let Some(ring) = ring_of(&w, a, b) {
                        memory.made_border(ring, w.pos[a as usize].distance(w.pos[b as usize]));
                    }
                    Some((p.region, p.removed + gone, p.added))
                }
                None => {
                    journal.undo(&mut w);
                    None
                }
            }
        });
        match collapsed {
            Some((region, removed, added)) => {
                memory.films.retain(|m| m.0 != pair(film));
                report.events.push(T1Event {
                    kind: T1Kind::FilmCollapse,
                    regions: vec![film[0].min(film[1]), film[0].max(film[1]), region],
                    faces_removed: removed,
                    faces_added: added,
                })
            }
            None => films_refused.push(f),
        }
    }
    let mut refused: Vec<Vec<u32>> = Vec::new();
    while short > 0.0 && report.events.len() < MAX_OPERATIONS {
        let Some(curve) = border_curves(&w)
            .into_iter()
            .filter(|c| {
                curve_length(&w, c) < memory.border_limit(ring_of(&w, c[0], c[1]), short)
                    && !refused.contains(c)
                    && (c[0] < made_from || c[c.len() - 1] < made_from)
            })
            .min_by(|a, b| curve_length(&w, a).total_cmp(&curve_length(&w, b)))
        else {
            break;
        };
        // A smaller film where the first one would cross a neighbour.
        let swap = [1.0, 0.5, 0.25]
            .iter()
            .find_map(|&s| border_collapse::collapse_border(&mut w, attrs, &curve, rho, s));
        let ring = ring_of(&w, curve[0], curve[1]);
        let length = curve_length(&w, &curve);
        if swap.is_none()
            && length < memory.border_limit(ring, VANISHING * short)
            && !memory.is_film_side(ring, length)
        {
            if let Some((e, made)) = collapse_and_pop(&mut w, attrs, &curve, rho) {
                if let Some(r) = ring {
                    memory.borders.retain(|b| b.0 != r);
                }
                if let Some(made) = made {
                    memory.made_border(made.0, made.1);
                }
                report.events.push(e);
                continue;
            }
        }
        match swap {
            Some(s) => {
                memory.borders.retain(|b| b.0 != s.ring);
                memory.made_film(pair(s.caps), s.film_side);
                report.events.push(T1Event {
                    kind: T1Kind::BorderSwap,
                    regions: s.ring.iter().chain(&s.caps).copied().collect(),
                    faces_removed: s.faces_removed,
                    faces_added: s.faces_added,
                })
            }
            None => refused.push(curve),
        }
    }
    report.swaps_refused = refused.len();
    let mut stuck: Vec<u32> = Vec::new();
    while report.events.len() < MAX_OPERATIONS {
        let Some(x) =
            (0..w.pos.len() as u32).find(|&v| !stuck.contains(&v) && local::is_defect(&w, v))
        else {
            break;
        };
        let others = local::regions_at(&w, x);
        match pop::resolve(&mut w, attrs, x, delta) {
            Some(p) => report.events.push(T1Event {
                kind: T1Kind::VertexPop,
                regions: std::iter::once(p.region)
                    .chain(others.into_iter().filter(|&r| r != p.region))
                    .collect(),
                faces_removed: p.removed,
                faces_added: p.added,
            }),
            None => stuck.push(x),
        }
    }
    report.unresolved = (0..w.pos.len() as u32)
        .filter(|&v| local::is_defect(&w, v))
        .count();
    // Refused attempts leave dead vertices (and their attribute values) behind.
    if !report.events.is_empty() || w.pos.len() > foam.soup.positions.len() {
        let (new_foam, map, component) = compact(w, foam.regions);
        attrs.renumber(&map);
        restore_conserved(&new_foam, &component, attrs, &conserved_before);
        *foam = new_foam;
    }
    report.ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(report)
}

/// A border that no swap can take (its neighbourhood is not the swap's: a side of a
/// one-face film, a vertex next to both its corners, or a film that would cross a
/// neighbour) collapses to a point and the junction left is popped, as HGF does every
/// T1 (LosTopos collapses the short edge, `t1_pass` pops the vertex), once it is
/// shorter than this fraction of the swap threshold. Left alone, such borders went
/// on shrinking: the lattice's shortest reached under 0.001 target edges, its faces'
/// angles 0.00°, and the automatic step fell from 3e-3 to 1e-4 (t = 1.47 at step
/// 500; with this fallback and the hysteresis, t = 21.1 after 2,000 steps).
const VANISHING: f64 = 0.25;

/// A border a T1 made: its three regions (sorted) and its length.
type MadeBorder = ([u32; 3], f64);

/// The fallback of a refused swap (see [`VANISHING`]): `curve` collapses to its
/// centroid (edges of four or more faces allowed there: the pop splits them) and the
/// vertex is popped by `delta`; `None` with nothing changed when either is refused.
/// With the event, the border the pop made (its ring and length), if it made one.
fn collapse_and_pop(
    w: &mut Work,
    attrs: &mut VertexAttributes,
    curve: &[u32],
    delta: f64,
) -> Option<(T1Event, Option<MadeBorder>)> {
    let mut ring: Vec<u32> = curve
        .iter()
        .flat_map(|&v| local::regions_at(w, v))
        .collect();
    ring.sort_unstable();
    ring.dedup();
    let (x, journal) = film_collapse::collapse_to_centroid(w, attrs, curve, u32::MAX)?;
    let gone = journal.killed.len() - journal.added.len();
    match pop::resolve(w, attrs, x, delta) {
        Some(p) => {
            let [a, b] = p.verts;
            let made = ring_of(w, a, b).map(|r| (r, w.pos[a as usize].distance(w.pos[b as usize])));
            let event = T1Event {
                kind: T1Kind::BorderCollapse,
                regions: std::iter::once(p.region)
                    .chain(ring.into_iter().filter(|&r| r != p.region))
                    .collect(),
                faces_removed: p.removed + gone,
                faces_added: p.added,
            };
            Some((event, made))
        }
        None => {
            journal.undo(w);
            None
        }
    }
}

/// [`t1_transitions_remembering`] on a simulation's arrays (positions, triangles, one
/// label pair per face). On error the arrays are untouched.
#[allow(clippy::too_many_arguments)]
pub fn t1_transitions_arrays(
    positions: &mut Vec<glam::DVec3>,
    triangles: &mut Vec<[u32; 3]>,
    labels: &mut Vec<[u32; 2]>,
    regions: u32,
    attrs: &mut VertexAttributes,
    target_edge: f64,
    params: &T1Params,
    memory: &mut T1Memory,
) -> Result<T1Report, FoamRemeshError> {
    let mut foam = LabelledSoup {
        soup: TriangleSoup::new(std::mem::take(positions), std::mem::take(triangles)),
        labels: std::mem::take(labels),
        regions,
    };
    let result = t1_transitions_remembering(&mut foam, attrs, target_edge, params, memory);
    *positions = foam.soup.positions;
    *triangles = foam.soup.triangles;
    *labels = foam.labels;
    result
}

/// The Plateau borders between corners: maximal chains of 3-face edges whose inner
/// vertices have exactly two border edges, each from corner to corner (closed loops
/// and borders ending elsewhere are left out), as vertex lists.
fn border_curves(w: &Work) -> Vec<Vec<u32>> {
    let n = w.pos.len();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for e in w.edges() {
        if e.degree == 3 {
            adj[e.a as usize].push(e.b);
            adj[e.b as usize].push(e.a);
        }
    }
    let corner = |v: u32| adj[v as usize].len() >= 3;
    let mut out = Vec::new();
    for p in 0..n as u32 {
        if !corner(p) {
            continue;
        }
        for &first in &adj[p as usize] {
            let mut curve = vec![p, first];
            let mut prev = p;
            let mut cur = first;
            let mut ok = true;
            while !corner(cur) {
                let next: Vec<u32> = adj[cur as usize]
                    .iter()
                    .copied()
                    .filter(|&u| u != prev)
                    .collect();
                if next.len() != 1 || curve.len() > n {
                    ok = false;
                    break;
                }
                prev = cur;
                cur = next[0];
                curve.push(cur);
            }
            // Each curve once: from its lower-numbered corner (ties: first edge).
            if ok && cur != p && p < cur {
                out.push(curve);
            }
        }
    }
    out
}

fn curve_length(w: &Work, curve: &[u32]) -> f64 {
    curve
        .windows(2)
        .map(|e| w.pos[e[0] as usize].distance(w.pos[e[1] as usize]))
        .sum()
}

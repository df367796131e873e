//! The liquid of a foam's Plateau borders: the reservoir the films drain into.
//!
//! A Plateau border is the channel of liquid where three films meet. Its cross-section
//! is the curved triangle between three circular arcs of radius `r` (the border's
//! radius of curvature) that meet the films tangentially, of area
//! `a = (√3 − π/2) r² ≈ 0.161 r²` (Weaire & Hutzler, *The Physics of Foams*, 1999,
//! §8.2; [`PLATEAU_AREA_FACTOR`]). The liquid is stored per border vertex (every end
//! of an edge with three or more faces) as a volume `L_v = a_v ℓ_v` in scene units³,
//! `ℓ_v` half the lengths of its border edges, so it is conserved while the borders
//! stretch (`a = L/ℓ` with the current lengths), as the film's `q = h·A` is.
//!
//! Two processes move it, both conservative:
//! - **Suction** ([`BorderLiquid::absorb`]): the border's liquid is at a lower
//!   pressure than the films' (`p = p_gas − γ/r`), so film liquid at a border vertex
//!   beyond [`ThicknessParams::border_thickness_nm`] is taken into the border (the
//!   pattern of `wire_thickness_nm` on open films). Film liquid is nm × units²; it
//!   becomes units³ with [`ThicknessParams::scene_unit_m`] (1 nm = 1e-9 m).
//! - **Drainage along the border network** ([`BorderLiquid::drain`]): the foam
//!   drainage equation (Verbist, Weaire & Kraynik, *J. Phys.: Condens. Matter* 8,
//!   3715, 1996; Weaire & Hutzler §9), Poiseuille flow along each channel driven by
//!   gravity against the capillary pressure gradient:
//!   `Q = K (ρ g·t̂ a² − (γ√C/2) √a ∂a/∂s) / ρ`, here
//!   `Q = k ((g·t̂) a² − c √a ∂a/∂s)` with `k` = [`ThicknessParams::border_drainage`]
//!   and `c` = [`ThicknessParams::border_capillarity`]. The capillary term spreads a
//!   swelling so the liquid does not pile up in the lowest vertex. Fluxes run along
//!   border edges between their two end vertices (gravity upwinded), so corners,
//!   shared by four borders, pass liquid from one border to the next, and what one
//!   vertex loses the other gains. Explicit substeps keep each vertex's outflow under
//!   half its liquid per substep; a limiter (the film's) keeps `L ≥ 0` beyond that.
//!
//! Borders are a few hundred vertices, so all of this is serial and cheap.

use super::ThicknessParams;
use glam::DVec3;

/// `√3 − π/2`: the cross-section of a Plateau border over its radius squared (three
/// arcs of radius r meeting at 120° corners of an equilateral triangle of side 2r;
/// Weaire & Hutzler, *The Physics of Foams*, §8.2).
pub const PLATEAU_AREA_FACTOR: f64 = 1.732_050_807_568_877_2 - std::f64::consts::FRAC_PI_2;

/// Most explicit substeps per drainage update; beyond it the limiter holds `L ≥ 0`.
const MAX_SUBSTEPS: usize = 256;
/// Largest fraction of its liquid a vertex gives away in one substep.
const CFL: f64 = 0.5;
/// The limiter lets a vertex give away at most this fraction of its liquid.
const LIMIT: f64 = 1.0 - 1e-12;

/// Cross-section area of a Plateau border of radius `r`: `(√3 − π/2) r²`.
pub fn border_cross_section(radius: f64) -> f64 {
    PLATEAU_AREA_FACTOR * radius * radius
}

/// Radius of a Plateau border of cross-section `area` (the inverse of
/// [`border_cross_section`]); 0 for no liquid.
pub fn border_radius(area: f64) -> f64 {
    (area.max(0.0) / PLATEAU_AREA_FACTOR).sqrt()
}

/// The liquid of every Plateau border of a mesh, per border vertex.
#[derive(Clone, Debug, Default)]
pub struct BorderLiquid {
    /// Mesh ids of the border vertices, ascending.
    vertices: Vec<u32>,
    /// Border edges as pairs of indices into `vertices`.
    edges: Vec<[u32; 2]>,
    /// Liquid volume (scene units³) held at each border vertex.
    liquid: Vec<f64>,
    // Scratch of the drainage update.
    half_length: Vec<f64>,
    flux: Vec<f64>,
    out: Vec<f64>,
}

/// What a [`BorderLiquid`] held, where, for carrying it across a remesh.
#[derive(Clone, Debug, Default)]
pub struct BorderSnapshot {
    points: Vec<DVec3>,
    areas: Vec<f64>,
    /// Liquid per mesh component.
    totals: Vec<f64>,
}

impl BorderLiquid {
    /// Borders of `triangles` (edges with 3+ faces) filled to cross-section radius
    /// `radius` everywhere.
    pub fn new(positions: &[DVec3], triangles: &[[u32; 3]], radius: f64) -> Self {
        let mut b = Self::default();
        b.rebuild(triangles);
        let a = border_cross_section(radius);
        b.liquid = b.half_lengths(positions).iter().map(|&l| a * l).collect();
        b
    }

    /// Finds the border edges by sorting the triangles' edge keys.
    fn rebuild(&mut self, triangles: &[[u32; 3]]) {
        let mut keys: Vec<(u32, u32)> = triangles
            .iter()
            .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
            .collect();
        keys.sort_unstable();
        let mut border = Vec::new();
        let mut i = 0;
        while i < keys.len() {
            let mut j = i + 1;
            while j < keys.len() && keys[j] == keys[i] {
                j += 1;
            }
            if j - i >= 3 {
                border.push(keys[i]);
            }
            i = j;
        }
        let mut vertices: Vec<u32> = border.iter().flat_map(|&(a, b)| [a, b]).collect();
        vertices.sort_unstable();
        vertices.dedup();
        let local = |v: u32| vertices.binary_search(&v).unwrap() as u32;
        self.edges = border.iter().map(|&(a, b)| [local(a), local(b)]).collect();
        self.vertices = vertices;
        self.liquid = vec![0.0; self.vertices.len()];
    }

    /// Mesh ids of the border vertices, ascending.
    pub fn vertices(&self) -> &[u32] {
        &self.vertices
    }

    /// Border edges, as indices into [`Self::vertices`].
    pub fn edges(&self) -> &[[u32; 2]] {
        &self.edges
    }

    /// Liquid (scene units³) per border vertex.
    pub fn liquid(&self) -> &[f64] {
        &self.liquid
    }

    /// All the borders' liquid (scene units³).
    pub fn total(&self) -> f64 {
        self.liquid.iter().sum()
    }

    /// `ℓ_v`: half the length of each border vertex's border edges.
    pub fn half_lengths(&self, positions: &[DVec3]) -> Vec<f64> {
        let mut l = vec![0.0; self.vertices.len()];
        for &[i, j] in &self.edges {
            let d = 0.5
                * self
                    .position(positions, i)
                    .distance(self.position(positions, j));
            l[i as usize] += d;
            l[j as usize] += d;
        }
        l
    }

    fn position(&self, positions: &[DVec3], local: u32) -> DVec3 {
        positions[self.vertices[local as usize] as usize]
    }

    /// Cross-section area `a = L/ℓ` (scene units²) per border vertex.
    pub fn areas(&self, positions: &[DVec3]) -> Vec<f64> {
        self.liquid
            .iter()
            .zip(self.half_lengths(positions))
            .map(|(&q, l)| if l > 0.0 { q / l } else { 0.0 })
            .collect()
    }

    /// Border radius `r = √(a / (√3 − π/2))` per border vertex.
    pub fn radii(&self, positions: &[DVec3]) -> Vec<f64> {
        self.areas(positions)
            .into_iter()
            .map(border_radius)
            .collect()
    }

    /// Suction: takes the film liquid beyond `cap_nm` at every border vertex into its
    /// border; `areas` are the lumped vertex areas the film's liquid `h·A` is measured
    /// on. Returns the film liquid taken (nm × units²).
    pub fn absorb(
        &mut self,
        thickness_nm: &mut [f64],
        areas: &[f64],
        cap_nm: f64,
        nm_to_units: f64,
    ) -> f64 {
        let mut taken = 0.0;
        for (k, &v) in self.vertices.iter().enumerate() {
            let v = v as usize;
            if thickness_nm[v] > cap_nm {
                let q = (thickness_nm[v] - cap_nm) * areas[v];
                thickness_nm[v] = cap_nm;
                taken += q;
                self.liquid[k] += q * nm_to_units;
            }
        }
        taken
    }

    /// Drains the borders along their network for `dt` seconds under `gravity`
    /// (scene units/s²) with [`ThicknessParams::border_drainage`] and
    /// [`ThicknessParams::border_capillarity`]; returns the substeps taken.
    pub fn drain(
        &mut self,
        positions: &[DVec3],
        gravity: DVec3,
        dt: f64,
        params: &ThicknessParams,
    ) -> usize {
        let (k, c) = (params.border_drainage, params.border_capillarity);
        if self.edges.is_empty() || k == 0.0 || dt.is_nan() || dt <= 0.0 {
            return 0;
        }
        self.half_length = self.half_lengths(positions);
        let rate = self.fluxes(positions, gravity, k, c, dt);
        let substeps = ((rate * dt / CFL).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        let dt_sub = dt / substeps as f64;
        for _ in 0..substeps {
            if substeps > 1 {
                self.fluxes(positions, gravity, k, c, dt_sub);
            }
            self.apply(dt_sub);
        }
        substeps
    }

    /// Flux (positive along the edge's direction) of every border edge and each
    /// vertex's outflow, for a substep of `dt`; returns the largest outflow over
    /// liquid held.
    ///
    /// The capillary part is stiff on the short border edges the remesher leaves by
    /// corners (its rate grows as 1/ℓ²): over `dt` it moves at most half of what
    /// would make the two ends' cross-sections equal, `(a_i − a_j) ℓ_i ℓ_j /
    /// (ℓ_i + ℓ_j)`, so it can only smooth, never overshoot into an emptied vertex.
    fn fluxes(&mut self, positions: &[DVec3], gravity: DVec3, k: f64, c: f64, dt: f64) -> f64 {
        let area = |v: usize| {
            let l = self.half_length[v];
            if l > 0.0 {
                self.liquid[v] / l
            } else {
                0.0
            }
        };
        self.flux.clear();
        self.out.clear();
        self.out.resize(self.vertices.len(), 0.0);
        for &[i, j] in &self.edges {
            let d = self.position(positions, j) - self.position(positions, i);
            let len = d.length();
            let (i, j) = (i as usize, j as usize);
            let q = if len > 0.0 {
                let g_t = gravity.dot(d) / len;
                let (ai, aj) = (area(i), area(j));
                let up = if g_t > 0.0 { ai } else { aj };
                let (li, lj) = (self.half_length[i], self.half_length[j]);
                let equalise = (ai - aj) * li * lj / (li + lj);
                let spread = k * c * (0.5 * (ai + aj)).sqrt() * (ai - aj) / len;
                let most = 0.5 * equalise.abs() / dt;
                k * g_t * up * up + spread.clamp(-most, most)
            } else {
                0.0
            };
            self.flux.push(q);
            if q > 0.0 {
                self.out[i] += q;
            } else {
                self.out[j] -= q;
            }
        }
        self.out
            .iter()
            .zip(&self.liquid)
            .map(|(&o, &q)| match (o > 0.0, q > 0.0) {
                (false, _) => 0.0,
                (true, true) => o / q,
                (true, false) => f64::INFINITY,
            })
            .fold(0.0, f64::max)
    }

    /// Moves `flux·min(dt, capacity of the source)` along every edge: a vertex whose
    /// outflows would exceed its liquid has them all scaled down.
    fn apply(&mut self, dt: f64) {
        let cap: Vec<f64> = self
            .out
            .iter()
            .zip(&self.liquid)
            .map(|(&o, &q)| {
                if o > 0.0 {
                    LIMIT * q / o
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        for (&[i, j], &q) in self.edges.iter().zip(&self.flux) {
            let (i, j) = (i as usize, j as usize);
            let src = if q > 0.0 { i } else { j };
            let moved = q * cap[src].min(dt);
            self.liquid[i] -= moved;
            self.liquid[j] += moved;
        }
        // Round-off may leave −1e-30 where a vertex gave everything.
        for q in &mut self.liquid {
            if *q < 0.0 && *q > -1e-300 {
                *q = 0.0;
            }
        }
    }

    /// Where the liquid is and how much each mesh component holds, before a remesh.
    pub fn snapshot(&self, positions: &[DVec3], component_of_vertex: &[u32]) -> BorderSnapshot {
        let mut totals = Vec::new();
        for (&v, &q) in self.vertices.iter().zip(&self.liquid) {
            let c = component_of_vertex
                .get(v as usize)
                .map_or(0, |&c| c as usize);
            if totals.len() <= c {
                totals.resize(c + 1, 0.0);
            }
            totals[c] += q;
        }
        BorderSnapshot {
            points: self
                .vertices
                .iter()
                .map(|&v| positions[v as usize])
                .collect(),
            areas: self.areas(positions),
            totals,
        }
    }

    /// The borders of a remeshed surface, filled from `before`: each new border vertex
    /// takes the cross-section of the nearest old one, then each component's liquid is
    /// scaled back to what it held (`mesh::restoring_scales`), so the total is
    /// conserved to round-off, per component.
    pub fn transferred(
        before: &BorderSnapshot,
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        component_of_vertex: &[u32],
    ) -> Self {
        let mut b = Self::default();
        b.rebuild(triangles);
        let points: Vec<DVec3> = b.vertices.iter().map(|&v| positions[v as usize]).collect();
        let Some(areas) = super::nearest_values(&before.points, &before.areas, &points) else {
            return b;
        };
        b.liquid = areas
            .iter()
            .zip(b.half_lengths(positions))
            .map(|(&a, l)| a * l)
            .collect();
        let comp = |v: u32| {
            component_of_vertex
                .get(v as usize)
                .map_or(0, |&c| c as usize)
        };
        let mut after = vec![0.0; before.totals.len()];
        for (&v, &q) in b.vertices.iter().zip(&b.liquid) {
            if let Some(t) = after.get_mut(comp(v)) {
                *t += q;
            }
        }
        let scale = crate::mesh::restoring_scales(&before.totals, &after);
        for (&v, q) in b.vertices.iter().zip(&mut b.liquid) {
            *q *= scale.get(comp(v)).copied().unwrap_or(1.0);
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three fins on a straight vertical border of `n` edges along Y: every edge of
    /// the spine has three faces.
    fn fins(n: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        fins_at(&(0..=n).map(|i| i as f64).collect::<Vec<_>>())
    }

    /// The same with the spine's vertices at heights `ys`.
    fn fins_at(ys: &[f64]) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let n = ys.len() - 1;
        let spine = |i: usize| DVec3::new(0.0, ys[i], 0.0);
        let mut positions: Vec<DVec3> = (0..=n).map(spine).collect();
        let mut triangles = Vec::new();
        for dir in [
            DVec3::X,
            DVec3::new(-0.5, 0.0, 0.866),
            DVec3::new(-0.5, 0.0, -0.866),
        ] {
            let base = positions.len() as u32;
            positions.extend((0..=n).map(|i| spine(i) + dir));
            for i in 0..n as u32 {
                triangles.push([i, i + 1, base + i]);
                triangles.push([i + 1, base + i + 1, base + i]);
            }
        }
        (positions, triangles)
    }

    #[test]
    fn cross_section_and_radius_are_inverse_and_match_the_curved_triangle() {
        // The curved triangle: an equilateral triangle of side 2r (√3 r²) less three
        // 60° sectors of radius r (π r²/2).
        let r = 0.37;
        let a = 3f64.sqrt() * r * r - std::f64::consts::PI * r * r / 2.0;
        assert!((border_cross_section(r) - a).abs() < 1e-15);
        assert!((PLATEAU_AREA_FACTOR - 0.161_254).abs() < 1e-6);
        for r in [0.0, 1e-4, 0.02, 3.0] {
            assert!((border_radius(border_cross_section(r)) - r).abs() <= 1e-15 * r.max(1.0));
        }
        assert_eq!(border_radius(-1.0), 0.0);
    }

    #[test]
    fn a_border_starts_at_its_radius_and_holds_a_times_its_length() {
        let (p, t) = fins(10);
        let b = BorderLiquid::new(&p, &t, 0.1);
        assert_eq!(b.vertices(), (0..=10).collect::<Vec<u32>>());
        assert_eq!(b.edges().len(), 10);
        for r in b.radii(&p) {
            assert!((r - 0.1).abs() < 1e-15, "{r}");
        }
        assert!((b.total() - border_cross_section(0.1) * 10.0).abs() < 1e-15);
    }

    #[test]
    fn gravity_drains_a_vertical_border_downward_conserving_its_liquid() {
        let (p, t) = fins(20);
        let mut b = BorderLiquid::new(&p, &t, 0.05);
        let total = b.total();
        // Ten times the default speed: the liquid reaches the bottom within the run.
        let params = ThicknessParams {
            border_drainage: 2000.0,
            ..ThicknessParams::default()
        };
        let mut substeps = 0;
        for _ in 0..50 {
            substeps = substeps.max(b.drain(&p, DVec3::new(0.0, -9.81, 0.0), 0.02, &params));
        }
        assert!(substeps >= 1);
        assert!((b.total() / total - 1.0).abs() < 1e-12);
        let r = b.radii(&p);
        let lower: f64 = b.liquid()[..10].iter().sum();
        let upper: f64 = b.liquid()[11..].iter().sum();
        assert!(lower > 2.0 * upper, "lower {lower} upper {upper}");
        assert!(r[1] > 0.05 && r[19] < 0.05, "{r:?}");
        assert!(b.liquid().iter().all(|&q| q >= 0.0 && q.is_finite()));
        // The capillary term spreads the heap: the bottom vertex does not hold it all.
        assert!(b.liquid()[0] < 0.9 * total, "{:?}", b.liquid());
        // Without gravity only the capillary term acts: a bump spreads out, the same
        // total, lower peak.
        let mut b = BorderLiquid::new(&p, &t, 0.05);
        b.liquid[10] *= 10.0;
        let (peak, total) = (b.liquid[10], b.total());
        for _ in 0..20 {
            b.drain(&p, DVec3::ZERO, 0.02, &params);
        }
        assert!(b.liquid[10] < 0.8 * peak, "{} vs {peak}", b.liquid[10]);
        assert!((b.total() / total - 1.0).abs() < 1e-12);
    }

    /// A border edge a thousandth of the others (as the remesher leaves by corners)
    /// makes the capillary term stiff; its ends still only even out, neither
    /// empties, however long the update.
    #[test]
    fn a_tiny_border_edge_neither_empties_nor_oscillates() {
        let (p, t) = fins_at(&[0.0, 1.0, 2.0, 2.001, 3.0, 4.0]);
        let mut b = BorderLiquid::new(&p, &t, 0.05);
        b.liquid[2] *= 3.0;
        let total = b.total();
        let params = ThicknessParams::default();
        for _ in 0..10 {
            b.drain(&p, DVec3::ZERO, 0.5, &params);
            let a = b.areas(&p);
            assert!(
                a.iter().all(|&a| a > 0.5 * border_cross_section(0.05)),
                "{a:?}"
            );
            assert!(a[2] >= a[3] * (1.0 - 1e-9), "{a:?}");
        }
        assert!((b.total() / total - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_border_parameters_are_named() {
        for (p, name) in [
            (
                ThicknessParams {
                    scene_unit_m: 0.0,
                    ..Default::default()
                },
                "scene_unit_m",
            ),
            (
                ThicknessParams {
                    border_drainage: -1.0,
                    ..Default::default()
                },
                "border_drainage",
            ),
            (
                ThicknessParams {
                    border_capillarity: f64::NAN,
                    ..Default::default()
                },
                "border_capillarity",
            ),
            (
                ThicknessParams {
                    border_thickness_nm: Some(-1.0),
                    ..Default::default()
                },
                "border_thickness_nm",
            ),
        ] {
            let e = p.validate().unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        }
        assert!(ThicknessParams::default().validate().is_ok());
        assert!((ThicknessParams::default().nm_to_units() / 1e-7 - 1.0).abs() < 1e-15);
    }

    #[test]
    fn suction_takes_the_film_beyond_the_cap_into_the_border() {
        let (p, t) = fins(4);
        let mut b = BorderLiquid::new(&p, &t, 0.05);
        let before = b.total();
        let mut h = vec![500.0; p.len()];
        h[2] = 1500.0;
        h[7] = 9000.0; // not a border vertex: kept
        let areas = vec![0.5; p.len()];
        let taken = b.absorb(&mut h, &areas, 1000.0, 1e-7);
        assert_eq!(taken, 500.0 * 0.5);
        assert_eq!((h[2], h[7]), (1000.0, 9000.0));
        assert!((b.total() - before - taken * 1e-7).abs() < 1e-18);
    }

    #[test]
    fn a_remesh_keeps_each_component_s_liquid() {
        let (p, t) = fins(8);
        let mut b = BorderLiquid::new(&p, &t, 0.05);
        b.liquid[3] *= 4.0;
        let snap = b.snapshot(&p, &vec![0; p.len()]);
        // Twice as fine: every border edge split (the new spine has 17 vertices).
        let (p2, t2) = fins(16);
        let p2: Vec<DVec3> = p2.iter().map(|q| DVec3::new(q.x, q.y * 0.5, q.z)).collect();
        let b2 = BorderLiquid::transferred(&snap, &p2, &t2, &vec![0; p2.len()]);
        assert_eq!(b2.vertices().len(), 17);
        assert!((b2.total() / b.total() - 1.0).abs() < 1e-14);
        // The swelling stays where it was (y = 3).
        let a2 = b2.areas(&p2);
        let peak = (0..17).max_by(|&x, &y| a2[x].total_cmp(&a2[y])).unwrap();
        assert!(
            (p2[b2.vertices()[peak] as usize].y - 3.0).abs() <= 0.5,
            "{a2:?}"
        );
    }
}

//! The per-corner kernel every gather is built from.

use glam::DVec3;

/// What one triangle contributes to its corner vertex `i`, given the two edge
/// vectors `u = x_j − x_i`, `w = x_l − x_i` (j, l the next two vertices in the
/// triangle's counter-clockwise order).
#[derive(Clone, Copy, Debug, Default)]
pub struct CornerTerms {
    /// Area vector `u × w` (twice the area, along the outward normal).
    pub cross: DVec3,
    /// `|u × w|`, i.e. twice the triangle area.
    pub double_area: f64,
    /// Laplacian weight of edge i–j, `½ cot(angle at l)`.
    pub w_ij: f64,
    /// Laplacian weight of edge i–l, `½ cot(angle at j)`.
    pub w_il: f64,
}

/// Cotangents from dot products over `|u × w|`: no trigonometry, one square root.
/// A degenerate triangle (zero area) contributes nothing rather than infinities, so
/// one collapsed sliver cannot poison every neighbour with NaN; the blow-up check
/// reports it instead.
#[inline(always)]
pub fn corner_terms(u: DVec3, w: DVec3) -> CornerTerms {
    let cross = u.cross(w);
    let double_area = cross.length();
    let uu = u.length_squared();
    let ww = w.length_squared();
    let uw = u.dot(w);
    let inv = if double_area > 0.0 {
        0.5 / double_area
    } else {
        0.0
    };
    // cot(l) = (x_i − x_l)·(x_j − x_l) / |N| = (ww − uw)/|N|; cot(j) = (uu − uw)/|N|.
    CornerTerms {
        cross,
        double_area,
        w_ij: (ww - uw) * inv,
        w_il: (uu - uw) * inv,
    }
}

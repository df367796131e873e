//! Wires: the closed curves that open soap films span.
//!
//! A film's boundary vertices are pinned by the dynamics, so the wire itself is
//! only needed when the boundary is refined: a split boundary edge must put its new
//! vertex on the curve, not on the chord, or every remeshing would pull the
//! boundary inward by the sagitta and the film would creep off a round ring.

use glam::DVec3;

/// Samples a circle gets when a map that is not a similarity forces it into a polyline.
const CIRCLE_SAMPLES: usize = 1024;

/// A closed curve in space.
#[derive(Clone, Debug, PartialEq)]
pub enum Wire {
    /// The circle of `radius` around `center` in the plane normal to `axis` (unit).
    /// Kept analytic so projected vertices are exactly on the ring (to round-off).
    Circle {
        center: DVec3,
        axis: DVec3,
        radius: f64,
    },
    /// A closed polyline through `points` (the last point joins the first); sample
    /// curved wires densely, projection is to the nearest point on the segments.
    Polyline { points: Vec<DVec3> },
}

impl Wire {
    /// A circle; `axis` need not be unit length.
    pub fn circle(center: DVec3, axis: DVec3, radius: f64) -> Self {
        Wire::Circle {
            center,
            axis: axis.normalize_or_zero(),
            radius,
        }
    }

    /// `Err` says why the wire cannot be used (non-finite, degenerate).
    pub fn validate(&self) -> Result<(), String> {
        match self {
            Wire::Circle {
                center,
                axis,
                radius,
            } => {
                if !(center.is_finite() && axis.is_finite() && radius.is_finite()) {
                    return Err("wire circle has non-finite parameters".into());
                }
                if (axis.length() - 1.0).abs() > 1e-9 {
                    return Err(format!("wire circle axis {axis} is not a unit vector"));
                }
                if *radius <= 0.0 {
                    return Err(format!("wire circle radius must be positive, got {radius}"));
                }
            }
            Wire::Polyline { points } => {
                if points.len() < 2 {
                    return Err(format!(
                        "wire polyline needs at least 2 points, got {}",
                        points.len()
                    ));
                }
                if let Some(i) = points.iter().position(|p| !p.is_finite()) {
                    return Err(format!("wire polyline point {i} is not finite"));
                }
            }
        }
        Ok(())
    }

    /// The point of the wire nearest to `p`. For a circle and a `p` on its axis
    /// every point is nearest; one fixed point is returned.
    pub fn closest_point(&self, p: DVec3) -> DVec3 {
        match self {
            Wire::Circle {
                center,
                axis,
                radius,
            } => {
                let q = p - *center;
                let radial = q - *axis * axis.dot(q);
                let dir = match radial.try_normalize() {
                    Some(d) => d,
                    None => axis.any_orthonormal_vector(),
                };
                *center + dir * *radius
            }
            Wire::Polyline { points } => {
                let mut best = (f64::INFINITY, points[0]);
                for (i, &a) in points.iter().enumerate() {
                    let b = points[(i + 1) % points.len()];
                    let ab = b - a;
                    let l2 = ab.length_squared();
                    let t = if l2 > 0.0 {
                        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let c = a + ab * t;
                    let d2 = c.distance_squared(p);
                    if d2 < best.0 {
                        best = (d2, c);
                    }
                }
                best.1
            }
        }
    }

    /// Centre, unit axis and radius: a circle's own; for a polyline its centroid,
    /// Newell normal (Z when it has none) and half its bounding-box diagonal. What
    /// moving a wire "along its axis" and sizing its drawn tube need.
    pub fn frame(&self) -> (DVec3, DVec3, f64) {
        match self {
            Wire::Circle {
                center,
                axis,
                radius,
            } => (*center, *axis, *radius),
            Wire::Polyline { points } => {
                let c = points.iter().sum::<DVec3>() / points.len().max(1) as f64;
                let mut normal = DVec3::ZERO;
                for (k, &a) in points.iter().enumerate() {
                    let b = points[(k + 1) % points.len()];
                    normal += (a - c).cross(b - c);
                }
                let (lo, hi) = points
                    .iter()
                    .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &p| {
                        (lo.min(p), hi.max(p))
                    });
                (c, normal.normalize_or(DVec3::Z), 0.5 * (hi - lo).length())
            }
        }
    }

    /// Distance from `p` to the wire.
    pub fn distance(&self, p: DVec3) -> f64 {
        self.closest_point(p).distance(p)
    }

    /// `n ≥ 3` points along the wire (a polyline returns its own points).
    pub fn sample(&self, n: usize) -> Vec<DVec3> {
        match self {
            Wire::Circle {
                center,
                axis,
                radius,
            } => {
                let u = axis.any_orthonormal_vector();
                let v = axis.cross(u);
                let n = n.max(3);
                (0..n)
                    .map(|i| {
                        let t = std::f64::consts::TAU * i as f64 / n as f64;
                        *center + (u * t.cos() + v * t.sin()) * *radius
                    })
                    .collect()
            }
            Wire::Polyline { points } => points.clone(),
        }
    }

    /// The wire carried through the map `f` (the same map applied to the mesh, e.g.
    /// a scene's scale and translation, or a scripted wire motion). A circle stays
    /// analytic when `f` is a similarity on it (rigid motion and uniform scale);
    /// otherwise it becomes a densely sampled polyline of its image.
    pub fn transformed(&self, f: impl Fn(DVec3) -> DVec3) -> Wire {
        match self {
            Wire::Circle {
                center,
                axis,
                radius,
            } => {
                let u = axis.any_orthonormal_vector();
                let v = axis.cross(u);
                let c = f(*center);
                // Images of four radii: a similarity keeps them equal, perpendicular
                // and centred, which pins it down on the circle's plane.
                let imgs = [u, v, -u, -v].map(|d| f(*center + d * *radius) - c);
                let r = imgs[0].length();
                let tol = 1e-12 * (r + c.length());
                let similar = r > 0.0
                    && imgs.iter().all(|d| (d.length() - r).abs() <= tol)
                    && imgs[0].dot(imgs[1]).abs() <= tol * r
                    && (imgs[0] + imgs[2]).length() <= tol
                    && (imgs[1] + imgs[3]).length() <= tol;
                if similar {
                    Wire::circle(c, imgs[0].cross(imgs[1]), r)
                } else {
                    Wire::Polyline {
                        points: self.sample(CIRCLE_SAMPLES).into_iter().map(f).collect(),
                    }
                }
            }
            Wire::Polyline { points } => Wire::Polyline {
                points: points.iter().map(|&p| f(p)).collect(),
            },
        }
    }
}

/// The wire nearest to the segment `a`–`b` (by the larger endpoint distance), with
/// that distance; `None` for no wires.
pub fn nearest_wire(wires: &[Wire], a: DVec3, b: DVec3) -> Option<(&Wire, f64)> {
    wires
        .iter()
        .map(|w| (w, w.distance(a).max(w.distance(b))))
        .min_by(|x, y| x.1.total_cmp(&y.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_projection_is_on_the_circle() {
        let w = Wire::circle(DVec3::new(1.0, 2.0, 3.0), DVec3::new(0.0, 2.0, 0.0), 1.5);
        for p in [
            DVec3::new(5.0, 7.0, -1.0),
            DVec3::new(1.0, 0.0, 3.0),
            DVec3::new(1.1, 2.0, 3.0),
        ] {
            let q = w.closest_point(p);
            let d = q - DVec3::new(1.0, 2.0, 3.0);
            assert!((d.y).abs() < 1e-15);
            assert!((d.length() - 1.5).abs() < 1e-14);
            assert!(w.distance(q) < 1e-14);
        }
        // The chord midpoint projects to the arc midpoint.
        let q = w.closest_point(DVec3::new(1.0 + 0.5, 2.0, 3.0 + 0.5));
        let e = (q - DVec3::new(1.0, 2.0, 3.0)) / 1.5;
        assert!((e.x - e.z).abs() < 1e-15 && (e.x - 0.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn polyline_projection() {
        let w = Wire::Polyline {
            points: vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y],
        };
        assert_eq!(w.closest_point(DVec3::new(0.5, -1.0, 0.3)), DVec3::X * 0.5);
        // The closing segment from the last point back to the first counts.
        assert_eq!(
            w.closest_point(DVec3::new(-2.0, 0.25, 0.0)),
            DVec3::new(0.0, 0.25, 0.0)
        );
        assert!(w.validate().is_ok());
        assert!(Wire::Polyline { points: vec![] }.validate().is_err());
    }

    #[test]
    fn frames_of_a_circle_and_a_square() {
        let w = Wire::circle(DVec3::X, DVec3::Y * 3.0, 2.0);
        assert_eq!(w.frame(), (DVec3::X, DVec3::Y, 2.0));
        let sq = Wire::Polyline {
            points: vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y],
        };
        let (c, n, r) = sq.frame();
        assert_eq!(c, DVec3::new(0.5, 0.5, 0.0));
        assert_eq!(n, DVec3::Z);
        assert!((r - 0.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn transformed_circle() {
        let w = Wire::circle(DVec3::ZERO, DVec3::Z, 1.0);
        let moved = w.transformed(|p| p * 2.0 + DVec3::new(0.0, 1.0, 0.0));
        match moved {
            Wire::Circle {
                center,
                axis,
                radius,
            } => {
                assert!((center - DVec3::Y).length() < 1e-15);
                assert!((axis - DVec3::Z).length() < 1e-12);
                assert!((radius - 2.0).abs() < 1e-15);
            }
            other => panic!("similarity should keep a circle: {other:?}"),
        }
        let squashed = w.transformed(|p| DVec3::new(p.x * 2.0, p.y, p.z));
        let Wire::Polyline { points } = &squashed else {
            panic!("a non-uniform scale cannot keep a circle")
        };
        assert_eq!(points.len(), CIRCLE_SAMPLES);
        assert!(squashed.distance(DVec3::new(2.0, 0.0, 0.0)) < 1e-12);
        assert!(squashed.distance(DVec3::new(0.0, 1.0, 0.0)) < 1e-12);
    }
}

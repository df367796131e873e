//! A 3D lookup table over the unit cube, read with tetrahedral interpolation: what an OCIO
//! `FileTransform {interpolation: tetrahedral}` does with a `.cube`, so that a view built
//! from the same grid gives the same colours between the grid points, not just on them.
//!
//! Each cell is split into the six tetrahedra that share its main diagonal; the weights
//! are the sorted fractional coordinates. Along the diagonal (greys) and on any affine
//! function the interpolation is exact.

/// `n³` samples of a function of `[0, 1]³`, sample `(i, j, k)` at `(i, j, k) / (n − 1)`.
pub struct Lut3 {
    n: usize,
    /// Red index fastest, then green, then blue.
    data: Vec<[f32; 3]>,
}

impl Lut3 {
    /// Samples `f` on an `n`-point grid per axis (`n ≥ 2`), one blue slice per rayon task.
    pub fn build(n: usize, f: impl Fn([f64; 3]) -> [f64; 3] + Sync) -> Self {
        use rayon::prelude::*;
        assert!(n >= 2, "a 3D LUT needs at least 2 points per axis");
        let step = 1.0 / (n - 1) as f64;
        let mut data = vec![[0.0f32; 3]; n * n * n];
        data.par_chunks_mut(n * n)
            .enumerate()
            .for_each(|(b, slice)| {
                for (k, out) in slice.iter_mut().enumerate() {
                    let (r, g) = (k % n, k / n);
                    let v = f([r as f64 * step, g as f64 * step, b as f64 * step]);
                    *out = v.map(|x| x as f32);
                }
            });
        Self { n, data }
    }

    fn at(&self, r: usize, g: usize, b: usize) -> [f32; 3] {
        self.data[(b * self.n + g) * self.n + r]
    }

    /// The interpolated value at `p`, each coordinate clamped to `[0, 1]` (NaN reads as 0).
    pub fn lookup(&self, p: [f32; 3]) -> [f32; 3] {
        let last = (self.n - 1) as f32;
        let mut i = [0usize; 3];
        let mut f = [0.0f32; 3];
        for c in 0..3 {
            let x = if p[c].is_nan() {
                0.0
            } else {
                p[c].clamp(0.0, 1.0)
            } * last;
            let cell = (x as usize).min(self.n - 2);
            i[c] = cell;
            f[c] = x - cell as f32;
        }
        let [r, g, b] = i;
        // The corner one step along each axis in order of decreasing fraction.
        let (order, w) = sort_desc(f);
        let mut corner = [r, g, b];
        let mut prev = self.at(r, g, b);
        let mut out = prev;
        for (axis, weight) in order.into_iter().zip(w) {
            corner[axis] += 1;
            let next = self.at(corner[0], corner[1], corner[2]);
            for c in 0..3 {
                out[c] += weight * (next[c] - prev[c]);
            }
            prev = next;
        }
        out
    }
}

/// Axis indices by decreasing fraction, and the fractions in that order (the six
/// tetrahedra as branches: this runs per pixel).
fn sort_desc(f: [f32; 3]) -> ([usize; 3], [f32; 3]) {
    let order = if f[0] >= f[1] {
        if f[1] >= f[2] {
            [0, 1, 2]
        } else if f[0] >= f[2] {
            [0, 2, 1]
        } else {
            [2, 0, 1]
        }
    } else if f[0] >= f[2] {
        [1, 0, 2]
    } else if f[1] >= f[2] {
        [1, 2, 0]
    } else {
        [2, 1, 0]
    };
    (order, order.map(|a| f[a]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn affine_functions_are_reproduced_between_the_grid_points() {
        let affine = |p: [f64; 3]| {
            [
                0.2 + 0.5 * p[0] - 0.3 * p[1] + 0.1 * p[2],
                -0.1 + 0.2 * p[0] + 0.9 * p[1],
                0.7 * p[2] - 0.4 * p[0],
            ]
        };
        let lut = Lut3::build(5, affine);
        let mut x = 7u32;
        for _ in 0..500 {
            let p = [0; 3].map(|_| {
                x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (x >> 8) as f32 / (1u32 << 24) as f32
            });
            let want = affine(p.map(|v| v as f64));
            let got = lut.lookup(p);
            for c in 0..3 {
                assert!(
                    (got[c] as f64 - want[c]).abs() < 1e-5,
                    "{p:?}: {got:?} vs {want:?}"
                );
            }
        }
        // Out of the cube and NaN clamp to its faces.
        assert_eq!(
            lut.lookup([f32::NAN, -3.0, 9.0]),
            lut.lookup([0.0, 0.0, 1.0])
        );
    }

    #[test]
    fn the_interpolation_is_tetrahedral_not_trilinear() {
        // f = r·g·b is 0 on every corner of the unit cell except (1, 1, 1); tetrahedral
        // interpolation gives min(r, g, b) there, in each of the six tetrahedra; trilinear
        // would give r·g·b.
        let lut = Lut3::build(2, |p| [p[0] * p[1] * p[2]; 3]);
        for p in [
            [0.9, 0.5, 0.7],
            [0.9, 0.7, 0.5],
            [0.5, 0.9, 0.7],
            [0.7, 0.9, 0.5],
            [0.5, 0.7, 0.9],
            [0.7, 0.5, 0.9],
        ] {
            let got = lut.lookup(p)[0];
            assert!((got - 0.5).abs() < 1e-6, "{p:?}: {got}");
        }
    }
}

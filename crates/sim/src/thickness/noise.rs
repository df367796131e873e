//! Seeded 3D gradient noise: the stream function behind the swirl and the noisy
//! initial thickness.
//!
//! Hash-based (no permutation table) so a seed is just a `u64` and two fields with
//! different seeds are independent; deterministic across platforms because it uses
//! only integer hashing and IEEE arithmetic.

use glam::DVec3;

const MIX: u64 = 0xBF58_476D_1CE4_E5B9;

/// One hash round. The lattice hash folds x, then y, then z through this, so the
/// eight corners of a cell share their x and xy prefixes (see [`corner_gradients`]).
#[inline(always)]
fn round(h: u64, v: i64) -> u64 {
    let h = (h ^ v as u64).wrapping_mul(MIX);
    h ^ (h >> 31)
}

#[inline(always)]
fn finish(h: u64) -> u64 {
    let h = h.wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^ (h >> 29)
}

#[inline(always)]
fn start(seed: u64) -> u64 {
    seed ^ 0x9E37_79B9_7F4A_7C15
}

/// The 12 cube-edge gradients. A table instead of a 12-way `match` on random hash
/// bits: the match compiled to unpredictable branches that dominated the cost.
const GRADS: [[f64; 3]; 12] = [
    [1.0, 1.0, 0.0],
    [-1.0, 1.0, 0.0],
    [1.0, -1.0, 0.0],
    [-1.0, -1.0, 0.0],
    [1.0, 0.0, 1.0],
    [-1.0, 0.0, 1.0],
    [1.0, 0.0, -1.0],
    [-1.0, 0.0, -1.0],
    [0.0, 1.0, 1.0],
    [0.0, -1.0, 1.0],
    [0.0, 1.0, -1.0],
    [0.0, -1.0, -1.0],
];

#[inline(always)]
fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[inline(always)]
fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + (b - a) * t
}

/// `⌊x⌋`. `f64::floor` is a libm call on baseline x86-64 (no SSE4.1), and it ran
/// three times per noise sample; exact for |x| < 2⁵³, far beyond any scene.
#[inline(always)]
fn floor_i64(x: f64) -> i64 {
    let i = x as i64;
    i - ((i as f64) > x) as i64
}

/// Cell, offset in the cell and fade weights of `p`.
#[inline(always)]
fn cell(p: DVec3) -> ([i64; 3], [f64; 3], [f64; 3]) {
    let ix = [floor_i64(p.x), floor_i64(p.y), floor_i64(p.z)];
    let f = [p.x - ix[0] as f64, p.y - ix[1] as f64, p.z - ix[2] as f64];
    (ix, f, [fade(f[0]), fade(f[1]), fade(f[2])])
}

/// Gradient indices of the cell's eight corners (corner `dx | dy<<1 | dz<<2`); the
/// hashes are built as a prefix tree (2 x-, 4 xy-, 8 xyz-rounds instead of 24),
/// bit-identical to hashing every corner from scratch.
#[inline(always)]
fn corner_gradients(seed: u64, ix: [i64; 3]) -> [u8; 8] {
    let h0 = start(seed);
    let mut g = [0u8; 8];
    for dx in 0..2 {
        let hx = round(h0, ix[0] + dx);
        for dy in 0..2 {
            let hxy = round(hx, ix[1] + dy);
            for dz in 0..2 {
                let h = finish(round(hxy, ix[2] + dz));
                g[(dx | dy << 1 | dz << 2) as usize] = ((h >> 40) % 12) as u8;
            }
        }
    }
    g
}

/// The noise in a located cell from its corner gradients.
#[inline(always)]
fn in_cell(g: &[u8; 8], f: [f64; 3], w: [f64; 3]) -> f64 {
    let mut corner = [0.0; 8];
    for (c, value) in corner.iter_mut().enumerate() {
        let d = [
            f[0] - (c & 1) as f64,
            f[1] - (c >> 1 & 1) as f64,
            f[2] - (c >> 2) as f64,
        ];
        let g = &GRADS[g[c] as usize % 12];
        *value = g[0] * d[0] + g[1] * d[1] + g[2] * d[2];
    }
    let x00 = lerp(corner[0], corner[1], w[0]);
    let x10 = lerp(corner[2], corner[3], w[0]);
    let x01 = lerp(corner[4], corner[5], w[0]);
    let x11 = lerp(corner[6], corner[7], w[0]);
    lerp(lerp(x00, x10, w[1]), lerp(x01, x11, w[1]), w[2])
}

/// Perlin-style gradient noise, zero at lattice points, roughly in [−1, 1], with
/// unit feature size.
pub fn gradient_noise(seed: u64, p: DVec3) -> f64 {
    let (ix, f, w) = cell(p);
    in_cell(&corner_gradients(seed, ix), f, w)
}

/// Samples `(gradient_noise(a, p), gradient_noise(b, p))` at many points, keeping
/// the corner gradients of the last lattice cell: points in Morton order (as the
/// simulation keeps its vertices) mostly fall in the cell of the one before, and
/// hashing the corners was most of the cost. Values are bit-identical to
/// [`gradient_noise`].
pub(crate) struct NoisePair {
    seeds: [u64; 2],
    cell: Option<[i64; 3]>,
    /// Per corner, per axis, the gradient component of both fields side by side,
    /// so the two fields are interpolated as pairs (two-lane SIMD where the
    /// compiler sees it) with the offsets and weights shared.
    gradients: [[[f64; 2]; 3]; 8],
}

impl NoisePair {
    pub fn new(a: u64, b: u64) -> Self {
        Self {
            seeds: [a, b],
            cell: None,
            gradients: [[[0.0; 2]; 3]; 8],
        }
    }

    #[inline]
    pub fn sample(&mut self, p: DVec3) -> (f64, f64) {
        let (ix, f, w) = cell(p);
        if self.cell != Some(ix) {
            self.cell = Some(ix);
            let [ga, gb] = self.seeds.map(|s| corner_gradients(s, ix));
            for c in 0..8 {
                let (a, b) = (&GRADS[ga[c] as usize % 12], &GRADS[gb[c] as usize % 12]);
                self.gradients[c] = [[a[0], b[0]], [a[1], b[1]], [a[2], b[2]]];
            }
        }
        // The same operations, in the same order, as `in_cell` for each field.
        let mut corner = [[0.0; 2]; 8];
        for (c, value) in corner.iter_mut().enumerate() {
            let d = [
                f[0] - (c & 1) as f64,
                f[1] - (c >> 1 & 1) as f64,
                f[2] - (c >> 2) as f64,
            ];
            let g = &self.gradients[c];
            for s in 0..2 {
                value[s] = g[0][s] * d[0] + g[1][s] * d[1] + g[2][s] * d[2];
            }
        }
        let lerp2 = |a: [f64; 2], b: [f64; 2], t: f64| [lerp(a[0], b[0], t), lerp(a[1], b[1], t)];
        let x00 = lerp2(corner[0], corner[1], w[0]);
        let x10 = lerp2(corner[2], corner[3], w[0]);
        let x01 = lerp2(corner[4], corner[5], w[0]);
        let x11 = lerp2(corner[6], corner[7], w[0]);
        let n = lerp2(lerp2(x00, x10, w[1]), lerp2(x01, x11, w[1]), w[2]);
        (n[0], n[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The noise as first written (a hash per corner, a `match` per gradient): the
    /// table and prefix-tree versions must reproduce it, or scenes' initial noise and
    /// swirl patterns would silently change.
    fn reference(seed: u64, p: DVec3) -> f64 {
        fn hash(seed: u64, x: i64, y: i64, z: i64) -> u64 {
            let mut h = seed ^ 0x9E37_79B9_7F4A_7C15;
            for v in [x, y, z] {
                h ^= v as u64;
                h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
                h ^= h >> 31;
            }
            h = h.wrapping_mul(0x94D0_49BB_1331_11EB);
            h ^ (h >> 29)
        }
        fn grad(h: u64, d: DVec3) -> f64 {
            match (h >> 40) % 12 {
                0 => d.x + d.y,
                1 => -d.x + d.y,
                2 => d.x - d.y,
                3 => -d.x - d.y,
                4 => d.x + d.z,
                5 => -d.x + d.z,
                6 => d.x - d.z,
                7 => -d.x - d.z,
                8 => d.y + d.z,
                9 => -d.y + d.z,
                10 => d.y - d.z,
                _ => -d.y - d.z,
            }
        }
        let base = p.floor();
        let f = p - base;
        let (ix, iy, iz) = (base.x as i64, base.y as i64, base.z as i64);
        let (u, v, w) = (fade(f.x), fade(f.y), fade(f.z));
        let corner = |dx: i64, dy: i64, dz: i64| {
            let d = f - DVec3::new(dx as f64, dy as f64, dz as f64);
            grad(hash(seed, ix + dx, iy + dy, iz + dz), d)
        };
        let x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), u);
        let x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), u);
        let x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), u);
        let x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), u);
        lerp(lerp(x00, x10, v), lerp(x01, x11, v), w)
    }

    #[test]
    fn deterministic_bounded_and_seed_dependent() {
        let mut differs = false;
        let mut max_abs: f64 = 0.0;
        for i in 0..2000 {
            let p = DVec3::new(
                i as f64 * 0.137,
                i as f64 * 0.071 - 3.0,
                (i % 17) as f64 * 0.29,
            );
            let a = gradient_noise(7, p);
            assert_eq!(a, gradient_noise(7, p));
            max_abs = max_abs.max(a.abs());
            differs |= a != gradient_noise(8, p);
        }
        assert!(differs);
        assert!(max_abs > 0.2 && max_abs < 1.5, "{max_abs}");
        assert_eq!(gradient_noise(3, DVec3::new(2.0, -1.0, 5.0)), 0.0);
    }

    #[test]
    fn fast_paths_match_the_original_noise() {
        // Points that walk slowly, so consecutive ones mostly share a cell (the
        // cached gradients) and sometimes do not (a fresh hash).
        let mut pair = NoisePair::new(11, 11u64.wrapping_add(0x5EED));
        for i in 0..5000 {
            let t = i as f64;
            let p = if i % 7 == 0 {
                // A jump.
                DVec3::new(
                    (t * 0.7548).sin() * 7.3,
                    t * 0.0123 - 30.0,
                    (t * 0.3117).cos() * 4.1,
                )
            } else {
                DVec3::new(t * 0.013 - 20.0, (t * 0.001).sin() * 3.0, -0.5 - t * 0.0007)
            };
            let (a, b) = pair.sample(p);
            let ra = reference(11, p);
            let rb = reference(11u64.wrapping_add(0x5EED), p);
            // `==` ignores the sign of a zero, the one thing the table's `0·d` can change.
            assert!(a == ra && b == rb, "{p}: {a} {ra} {b} {rb}");
            assert_eq!(gradient_noise(11, p), a);
        }
    }
}

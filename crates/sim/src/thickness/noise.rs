//! Seeded 3D gradient noise: the stream function behind the swirl and the noisy
//! initial thickness.
//!
//! Hash-based (no permutation table) so a seed is just a `u64` and two fields with
//! different seeds are independent; deterministic across platforms because it uses
//! only integer hashing and IEEE arithmetic.

use glam::DVec3;

#[inline(always)]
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

/// One of the 12 cube-edge gradients, dotted with the offset `d`.
#[inline(always)]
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

#[inline(always)]
fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// Perlin-style gradient noise, zero at lattice points, roughly in [−1, 1], with
/// unit feature size.
pub fn gradient_noise(seed: u64, p: DVec3) -> f64 {
    let base = p.floor();
    let f = p - base;
    let (ix, iy, iz) = (base.x as i64, base.y as i64, base.z as i64);
    let (u, v, w) = (fade(f.x), fade(f.y), fade(f.z));
    let corner = |dx: i64, dy: i64, dz: i64| {
        let d = f - DVec3::new(dx as f64, dy as f64, dz as f64);
        grad(hash(seed, ix + dx, iy + dy, iz + dz), d)
    };
    let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
    let x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), u);
    let x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), u);
    let x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), u);
    let x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), u);
    lerp(lerp(x00, x10, v), lerp(x01, x11, v), w)
}

#[cfg(test)]
mod tests {
    use super::*;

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
}

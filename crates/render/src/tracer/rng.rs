//! The per-pixel random streams of `shaders/pathtrace.wgsl` (PCG hash, Jarzynski & Olano
//! 2020), bit for bit, so the CPU reference can draw the same numbers.

pub(crate) fn pcg(v: u32) -> u32 {
    let s = v.wrapping_mul(747796405).wrapping_add(2891336453);
    let w = ((s >> ((s >> 28) + 4)) ^ s).wrapping_mul(277803737);
    (w >> 22) ^ w
}

pub(crate) struct Rng(u32);

impl Rng {
    pub fn for_sample(seed: u32, sample: u32, pixel: u32) -> Self {
        Rng(pcg(pcg(pcg(seed).wrapping_add(sample)).wrapping_add(pixel)))
    }

    pub fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(747796405).wrapping_add(2891336453);
        let s = self.0;
        let mut w = ((s >> ((s >> 28) + 4)) ^ s).wrapping_mul(277803737);
        w ^= w >> 22;
        (w >> 8) as f32 * (1.0 / 16777216.0)
    }

    pub fn next2(&mut self) -> glam::Vec2 {
        let a = self.next();
        let b = self.next();
        glam::Vec2::new(a, b)
    }
}

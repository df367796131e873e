//! Fixed chunking for parallel passes with per-component reductions.
//!
//! Chunk boundaries depend only on the item count, so sums come out bit-identical
//! run to run, and the per-chunk accumulators live in a buffer allocated once.

/// How `items` are cut into `count` chunks of `len` (the last may be shorter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Chunking {
    pub len: usize,
    pub count: usize,
}

impl Chunking {
    /// At most 64 chunks (enough to balance two to a few dozen cores), fewer when
    /// there are many components so the accumulators stay small next to the mesh.
    pub fn new(items: usize, components: usize) -> Self {
        let wanted = (items / (components.max(1) * 64)).clamp(1, 64);
        let len = items.div_ceil(wanted).max(1);
        Self {
            len,
            count: items.div_ceil(len).max(1),
        }
    }
}

/// Per-chunk global flags that every pass can raise.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ChunkFlags {
    /// Largest Gershgorin bound of `M⁻¹ L` seen.
    pub lambda_max: f64,
    /// First offending element (vertex or face id), `usize::MAX` if none.
    pub first_bad: usize,
    /// Largest `|x' − x| / √mᵢ` seen: a vertex's displacement in units of its local
    /// edge length.
    pub max_move: f64,
    /// Generic scalar sums for the solver (dot products).
    pub sums: [f64; 3],
}

impl Default for ChunkFlags {
    fn default() -> Self {
        Self {
            lambda_max: 0.0,
            first_bad: usize::MAX,
            max_move: 0.0,
            sums: [0.0; 3],
        }
    }
}

impl ChunkFlags {
    pub fn merge(flags: &[ChunkFlags]) -> ChunkFlags {
        flags.iter().fold(ChunkFlags::default(), |a, b| ChunkFlags {
            lambda_max: a.lambda_max.max(b.lambda_max),
            first_bad: a.first_bad.min(b.first_bad),
            max_move: a.max_move.max(b.max_move),
            sums: [
                a.sums[0] + b.sums[0],
                a.sums[1] + b.sums[1],
                a.sums[2] + b.sums[2],
            ],
        })
    }
}

/// Adds up `count` blocks of `stride` f64 from `acc` into `out` (length `stride`).
pub(crate) fn sum_blocks(acc: &[f64], stride: usize, out: &mut [f64]) {
    out.iter_mut().for_each(|o| *o = 0.0);
    for block in acc.chunks_exact(stride) {
        out.iter_mut().zip(block).for_each(|(o, b)| *o += b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunking_covers_everything() {
        for items in [0usize, 1, 5, 63, 64, 1000, 163_842] {
            for comps in [1usize, 3, 1000] {
                let c = Chunking::new(items, comps);
                assert!(c.count * c.len >= items);
                assert!((c.count - 1) * c.len < items.max(1));
                assert!(c.count <= 64);
            }
        }
    }
}

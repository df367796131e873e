//! Edge splits (LosTopos `EdgeSplitter`): every face on the edge is halved, so a
//! Plateau border stays a border (its new vertex has the two halves as its border
//! edges) and no label changes. The new vertex is the chord midpoint: each halved face
//! stays in its plane, so no region's volume changes. Edges with four or more faces
//! (irregular junctions, which T1 resolves) are not split.

use super::Remesher;

impl Remesher<'_, '_> {
    /// Splits edges longer than 4/3 of their target ([`Remesher::edge_size`]), longest
    /// relative to it first, in passes over the edges that exist at the start of each
    /// pass (longest-first bisection terminates, see [`crate::remesh`]).
    pub(super) fn split_long(&mut self) -> usize {
        let mut n = 0;
        for _pass in 0..32 {
            let mut long: Vec<(f64, u32, u32)> = self
                .w
                .edges()
                .into_iter()
                // Edges of four or more faces are irregular junctions awaiting a T1
                // (part 2); they stay exactly as they are.
                .filter(|e| e.degree <= 3)
                .filter_map(|e| {
                    let d2 = self.w.pos[e.a as usize].distance_squared(self.w.pos[e.b as usize]);
                    let s = self.edge_size(e.a, e.b);
                    // Uniform sizes keep the absolute order (and exact arithmetic).
                    let key = if self.sizing.is_uniform() {
                        d2
                    } else {
                        d2 / (s * s)
                    };
                    let hi = 4.0 / 3.0 * s;
                    (d2 > hi * hi).then_some((key, e.a, e.b))
                })
                .collect();
            if long.is_empty() {
                break;
            }
            long.sort_unstable_by(|x, y| y.0.total_cmp(&x.0));
            for &(_, a, b) in &long {
                let faces = self.w.edge_faces(a, b);
                if faces.is_empty() {
                    continue;
                }
                self.split_edge(a, b, &faces);
                n += 1;
            }
        }
        n
    }

    /// Halves each face `(u, x, c)` on edge `u–x` into `(u, m, c)` (in place) and
    /// `(m, x, c)` (new, same labels), keeping each face's orientation.
    fn split_edge(&mut self, a: u32, b: u32, faces: &[u32]) -> u32 {
        let w = self.mass_weights(a, b);
        let p = 0.5 * (self.w.pos[a as usize] + self.w.pos[b as usize]);
        let comp = self.w.component[a as usize];
        let m = self.w.add_vertex(p, comp);
        self.size.push(self.edge_size(a, b));
        self.attrs.push_blend(a, b, (0.5, 0.5), w);
        for &f in faces {
            let t = self.w.tris[f as usize];
            let k = (0..3)
                .find(|&k| {
                    let (u, x) = (t[k], t[(k + 1) % 3]);
                    (u == a && x == b) || (u == b && x == a)
                })
                .expect("face holds the edge");
            let (x, c) = (t[(k + 1) % 3], t[(k + 2) % 3]);
            let mut halved = t;
            halved[(k + 1) % 3] = m;
            self.w.tris[f as usize] = halved;
            super::work::remove(&mut self.w.vfaces[x as usize], f);
            self.w.vfaces[m as usize].push(f);
            let label = self.w.labels[f as usize];
            self.w.add_face([m, x, c], label);
        }
        m
    }
}

//! Per-vertex data that must follow the vertices through welding, remeshing and
//! compaction (velocity, film thickness, anything added later).
//!
//! One mechanism covers every channel: each operation that creates or merges a
//! vertex states the new value as a two-point blend of old vertices, once with
//! positional weights and once with mass (barycentric area) weights; the channel's
//! [`TransferRule`] picks which. A new kind of per-vertex data therefore needs no
//! new code in the mesh operations.

use glam::DVec3;

/// How a channel's values are blended when vertices are split or merged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TransferRule {
    /// Interpolate by position along the edge (e.g. temperature, colour).
    Linear,
    /// `v = (m0 v0 + m1 v1)/(m0 + m1)` with `m` the vertex's barycentric area
    /// (the seed's velocity rule; conserves momentum of the merged pair).
    MassWeighted,
    /// An intensive density whose integral `∫h dA` must be conserved (film
    /// thickness): blended like `MassWeighted`, then each component is rescaled
    /// at the end of remeshing so its `Σ h·A` equals the value before. Doing the
    /// bookkeeping per operation instead would turn the area changes of
    /// tangential smoothing into spurious thickness ripples.
    Conserved,
}

/// How duplicates are combined when the builder welds coincident vertices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WeldMode {
    #[default]
    Average,
    /// Keep the value of the lowest-numbered input vertex.
    First,
}

#[derive(Clone, Debug, PartialEq)]
pub enum AttributeData {
    Scalar(Vec<f64>),
    Vector(Vec<DVec3>),
}

impl AttributeData {
    pub fn len(&self) -> usize {
        match self {
            AttributeData::Scalar(d) => d.len(),
            AttributeData::Vector(d) => d.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct AttributeChannel {
    pub name: String,
    pub data: AttributeData,
    pub rule: TransferRule,
}

impl AttributeChannel {
    pub fn scalar(name: &str, data: Vec<f64>, rule: TransferRule) -> Self {
        Self {
            name: name.to_string(),
            data: AttributeData::Scalar(data),
            rule,
        }
    }
    pub fn vector(name: &str, data: Vec<DVec3>, rule: TransferRule) -> Self {
        Self {
            name: name.to_string(),
            data: AttributeData::Vector(data),
            rule,
        }
    }
}

/// Set of channels, all indexed by the same vertex ids as the mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VertexAttributes {
    pub channels: Vec<AttributeChannel>,
}

fn blend<T: Copy + std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>>(
    d: &[T],
    a: u32,
    b: u32,
    w: (f64, f64),
) -> T {
    d[a as usize] * w.0 + d[b as usize] * w.1
}

impl VertexAttributes {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn with(mut self, channel: AttributeChannel) -> Self {
        self.channels.push(channel);
        self
    }
    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }
    pub fn get(&self, name: &str) -> Option<&AttributeChannel> {
        self.channels.iter().find(|c| c.name == name)
    }
    pub fn get_mut(&mut self, name: &str) -> Option<&mut AttributeChannel> {
        self.channels.iter_mut().find(|c| c.name == name)
    }
    /// Scalar values of a channel, if it exists and is scalar.
    pub fn scalar(&self, name: &str) -> Option<&[f64]> {
        match &self.get(name)?.data {
            AttributeData::Scalar(d) => Some(d),
            AttributeData::Vector(_) => None,
        }
    }
    pub fn vector(&self, name: &str) -> Option<&[DVec3]> {
        match &self.get(name)?.data {
            AttributeData::Vector(d) => Some(d),
            AttributeData::Scalar(_) => None,
        }
    }

    /// Fails if a channel does not have exactly `n` values.
    pub fn check_len(&self, n: usize) -> Result<(), super::MeshError> {
        for c in &self.channels {
            if c.data.len() != n {
                return Err(super::MeshError::AttributeLength {
                    name: c.name.clone(),
                    len: c.data.len(),
                    expected: n,
                });
            }
        }
        Ok(())
    }

    /// Whether any channel needs vertex masses (so callers can skip computing them).
    pub fn needs_mass(&self) -> bool {
        self.channels.iter().any(|c| c.rule != TransferRule::Linear)
    }

    /// Appends one value per channel: the blend of vertices `a` and `b` with
    /// positional weights `lin` or mass weights `mass`, per the channel's rule.
    pub fn push_blend(&mut self, a: u32, b: u32, lin: (f64, f64), mass: (f64, f64)) {
        for c in &mut self.channels {
            let w = if c.rule == TransferRule::Linear {
                lin
            } else {
                mass
            };
            match &mut c.data {
                AttributeData::Scalar(d) => d.push(blend(d, a, b, w)),
                AttributeData::Vector(d) => d.push(blend(d, a, b, w)),
            }
        }
    }

    /// Overwrites vertex `dst` with the blend of `a` and `b` (see [`Self::push_blend`]).
    pub fn set_blend(&mut self, dst: u32, a: u32, b: u32, lin: (f64, f64), mass: (f64, f64)) {
        for c in &mut self.channels {
            let w = if c.rule == TransferRule::Linear {
                lin
            } else {
                mass
            };
            match &mut c.data {
                AttributeData::Scalar(d) => d[dst as usize] = blend(d, a, b, w),
                AttributeData::Vector(d) => d[dst as usize] = blend(d, a, b, w),
            }
        }
    }

    /// Reorders after [`super::HalfedgeMesh::compact`]: `old_to_new[i]` is the new id
    /// of old vertex `i` or `INVALID` if it was removed; `n_new` values remain.
    pub fn remap(&mut self, old_to_new: &[u32], n_new: usize) {
        fn go<T: Copy + Default>(d: &mut Vec<T>, map: &[u32], n: usize) {
            let mut out = vec![T::default(); n];
            for (i, &m) in map.iter().enumerate() {
                if m != super::INVALID && i < d.len() {
                    out[m as usize] = d[i];
                }
            }
            *d = out;
        }
        for c in &mut self.channels {
            match &mut c.data {
                AttributeData::Scalar(d) => go(d, old_to_new, n_new),
                AttributeData::Vector(d) => go(d, old_to_new, n_new),
            }
        }
    }

    /// Carries input-soup values onto mesh vertices after building:
    /// `input_to_mesh[i]` is the mesh vertex of soup vertex `i` (`INVALID` if it
    /// was dropped); welded duplicates are averaged or the first one is kept.
    pub fn weld(&mut self, input_to_mesh: &[u32], n_mesh: usize, mode: WeldMode) {
        fn go<T>(d: &mut Vec<T>, map: &[u32], n: usize, mode: WeldMode)
        where
            T: Copy + Default + std::ops::Add<Output = T> + std::ops::Mul<f64, Output = T>,
        {
            let mut out = vec![T::default(); n];
            let mut count = vec![0u32; n];
            for (i, &m) in map.iter().enumerate() {
                if m == super::INVALID || i >= d.len() {
                    continue;
                }
                let m = m as usize;
                match mode {
                    WeldMode::First if count[m] > 0 => {}
                    _ => out[m] = out[m] + d[i],
                }
                count[m] += 1;
            }
            if mode == WeldMode::Average {
                for (o, &c) in out.iter_mut().zip(&count) {
                    if c > 1 {
                        *o = *o * (1.0 / c as f64);
                    }
                }
            }
            *d = out;
        }
        for c in &mut self.channels {
            match &mut c.data {
                AttributeData::Scalar(d) => go(d, input_to_mesh, n_mesh, mode),
                AttributeData::Vector(d) => go(d, input_to_mesh, n_mesh, mode),
            }
        }
    }
}

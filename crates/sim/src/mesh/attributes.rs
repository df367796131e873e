//! Per-vertex data that must follow the vertices through welding, remeshing and
//! compaction (velocity, film thickness, anything added later).
//!
//! Typed in the manner of geometry-central's `VertexData<T>` and pmp-library's
//! `VertexProperty<T>`: a [`Channel<T>`] is the caller's own `Vec<T>`, borrowed
//! for the duration of the mesh operation, together with its [`TransferRule`].
//! The value type says how it blends ([`Attribute`], implemented for `f64` and
//! `DVec3`); the mesh operations see the channels only through the type-erased
//! [`VertexChannel`], so a caller hands in `Vec<DVec3>` velocities and
//! `Vec<f64>` thicknesses and has them back, remapped, with no run-time type
//! match.
//!
//! One mechanism covers every channel: each operation that creates or merges a
//! vertex states the new value as a two-point blend of old vertices, once with
//! positional weights and once with mass (barycentric area) weights; the channel's
//! [`TransferRule`] picks which. A new kind of per-vertex data therefore needs no
//! new code in the mesh operations.

use crate::renumber::Renumbering;
use glam::DVec3;

/// How a channel's values are blended when vertices are split or merged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TransferRule {
    /// Interpolate by position along the edge (e.g. temperature, colour).
    Linear,
    /// `v = (m0 v0 + m1 v1)/(m0 + m1)` with `m` the vertex's barycentric area
    /// (conserves the momentum of the merged pair; the velocity rule).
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

/// A value that can live in a per-vertex channel: it knows how to blend.
/// `Default` is the zero of the sums welding forms.
pub trait Attribute: Copy + Default + 'static {
    /// `a·wa + b·wb`, in that operation order (results are compared bit for bit).
    fn blend(a: Self, wa: f64, b: Self, wb: f64) -> Self;
    fn add(self, other: Self) -> Self;
    fn scale(self, s: f64) -> Self;
    /// The scalar densities a [`TransferRule::Conserved`] channel keeps the area
    /// integral of: the values themselves for scalars, `None` for types with no
    /// single integral (a vector "density" is blended only).
    fn densities(values: &[Self]) -> Option<&[f64]> {
        let _ = values;
        None
    }
    /// [`Self::densities`], writable.
    fn densities_mut(values: &mut [Self]) -> Option<&mut [f64]> {
        let _ = values;
        None
    }
}

impl Attribute for f64 {
    #[inline]
    fn blend(a: f64, wa: f64, b: f64, wb: f64) -> f64 {
        a * wa + b * wb
    }
    #[inline]
    fn add(self, other: f64) -> f64 {
        self + other
    }
    #[inline]
    fn scale(self, s: f64) -> f64 {
        self * s
    }
    fn densities(values: &[f64]) -> Option<&[f64]> {
        Some(values)
    }
    fn densities_mut(values: &mut [f64]) -> Option<&mut [f64]> {
        Some(values)
    }
}

impl Attribute for DVec3 {
    #[inline]
    fn blend(a: DVec3, wa: f64, b: DVec3, wb: f64) -> DVec3 {
        a * wa + b * wb
    }
    #[inline]
    fn add(self, other: DVec3) -> DVec3 {
        self + other
    }
    #[inline]
    fn scale(self, s: f64) -> DVec3 {
        self * s
    }
}

/// One per-vertex array, borrowed from its owner, with the rule that carries it
/// through mesh operations. The values are indexed by vertex id.
#[derive(Debug)]
pub struct Channel<'a, T: Attribute> {
    /// Used in error messages only.
    pub name: &'a str,
    pub values: &'a mut Vec<T>,
    pub rule: TransferRule,
}

impl<'a, T: Attribute> Channel<'a, T> {
    pub fn new(name: &'a str, values: &'a mut Vec<T>, rule: TransferRule) -> Self {
        Self { name, values, rule }
    }
}

/// What the mesh operations need of a channel, whatever its value type; the
/// type-erased face of [`Channel`]. Weights are `(w_a, w_b)` pairs.
pub trait VertexChannel {
    fn name(&self) -> &str;
    fn rule(&self) -> TransferRule;
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Appends the blend of vertices `a` and `b`.
    fn push_blend(&mut self, a: u32, b: u32, w: (f64, f64));
    /// Overwrites vertex `dst` with the blend of `a` and `b`.
    fn set_blend(&mut self, dst: u32, a: u32, b: u32, w: (f64, f64));
    /// Moves the values to the new vertex ids.
    fn renumber(&mut self, map: &Renumbering);
    /// See [`VertexAttributes::weld`].
    fn weld(&mut self, input_to_mesh: &[u32], n_mesh: usize, mode: WeldMode);
    /// The scalar densities of a `Conserved` channel (see [`Attribute::densities`]).
    fn densities(&self) -> Option<&[f64]>;
    fn densities_mut(&mut self) -> Option<&mut [f64]>;
}

impl<T: Attribute> VertexChannel for Channel<'_, T> {
    fn name(&self) -> &str {
        self.name
    }
    fn rule(&self) -> TransferRule {
        self.rule
    }
    fn len(&self) -> usize {
        self.values.len()
    }
    fn push_blend(&mut self, a: u32, b: u32, w: (f64, f64)) {
        let d = &mut *self.values;
        d.push(T::blend(d[a as usize], w.0, d[b as usize], w.1));
    }
    fn set_blend(&mut self, dst: u32, a: u32, b: u32, w: (f64, f64)) {
        let d = &mut *self.values;
        d[dst as usize] = T::blend(d[a as usize], w.0, d[b as usize], w.1);
    }
    fn renumber(&mut self, map: &Renumbering) {
        map.apply_in_place(self.values);
    }
    fn weld(&mut self, map: &[u32], n: usize, mode: WeldMode) {
        let d = &mut *self.values;
        let mut out = vec![T::default(); n];
        let mut count = vec![0u32; n];
        for (i, &m) in map.iter().enumerate() {
            if m == super::INVALID || i >= d.len() {
                continue;
            }
            let m = m as usize;
            match mode {
                WeldMode::First if count[m] > 0 => {}
                _ => out[m] = out[m].add(d[i]),
            }
            count[m] += 1;
        }
        if mode == WeldMode::Average {
            for (o, &c) in out.iter_mut().zip(&count) {
                if c > 1 {
                    *o = o.scale(1.0 / c as f64);
                }
            }
        }
        *d = out;
    }
    fn densities(&self) -> Option<&[f64]> {
        T::densities(self.values)
    }
    fn densities_mut(&mut self) -> Option<&mut [f64]> {
        T::densities_mut(self.values)
    }
}

/// The channels one mesh operation carries, all indexed by the mesh's vertex
/// ids. Build it around the caller's arrays for the call:
/// `VertexAttributes::new().with(Channel::new("velocity", &mut v, TransferRule::MassWeighted))`.
#[derive(Default)]
pub struct VertexAttributes<'a> {
    channels: Vec<Box<dyn VertexChannel + 'a>>,
}

impl<'a> VertexAttributes<'a> {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn with<T: Attribute>(mut self, channel: Channel<'a, T>) -> Self {
        self.push(channel);
        self
    }
    pub fn push<T: Attribute>(&mut self, channel: Channel<'a, T>) {
        self.channels.push(Box::new(channel));
    }
    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }
    pub fn len(&self) -> usize {
        self.channels.len()
    }
    pub fn channels(&self) -> impl Iterator<Item = &(dyn VertexChannel + 'a)> + '_ {
        self.channels.iter().map(|c| &**c)
    }
    pub fn channels_mut(&mut self) -> impl Iterator<Item = &mut (dyn VertexChannel + 'a)> + '_ {
        self.channels.iter_mut().map(|c| &mut **c)
    }

    /// Fails if a channel does not have exactly `n` values.
    pub fn check_len(&self, n: usize) -> Result<(), super::MeshError> {
        for c in &self.channels {
            if c.len() != n {
                return Err(super::MeshError::AttributeLength {
                    name: c.name().to_string(),
                    len: c.len(),
                    expected: n,
                });
            }
        }
        Ok(())
    }

    /// Whether any channel needs vertex masses (so callers can skip computing them).
    pub fn needs_mass(&self) -> bool {
        self.channels
            .iter()
            .any(|c| c.rule() != TransferRule::Linear)
    }

    /// Appends one value per channel: the blend of vertices `a` and `b` with
    /// positional weights `lin` or mass weights `mass`, per the channel's rule.
    pub fn push_blend(&mut self, a: u32, b: u32, lin: (f64, f64), mass: (f64, f64)) {
        for c in &mut self.channels {
            let w = if c.rule() == TransferRule::Linear {
                lin
            } else {
                mass
            };
            c.push_blend(a, b, w);
        }
    }

    /// Overwrites vertex `dst` with the blend of `a` and `b` (see [`Self::push_blend`]).
    pub fn set_blend(&mut self, dst: u32, a: u32, b: u32, lin: (f64, f64), mass: (f64, f64)) {
        for c in &mut self.channels {
            let w = if c.rule() == TransferRule::Linear {
                lin
            } else {
                mass
            };
            c.set_blend(dst, a, b, w);
        }
    }

    /// Carries every channel through a renumbering of the vertices (e.g. the one
    /// [`super::HalfedgeMesh::compact`] returns).
    pub fn renumber(&mut self, map: &Renumbering) {
        for c in &mut self.channels {
            c.renumber(map);
        }
    }

    /// Carries input-soup values onto mesh vertices after building:
    /// `input_to_mesh[i]` is the mesh vertex of soup vertex `i` (`INVALID` if it
    /// was dropped); welded duplicates are averaged or the first one is kept.
    pub fn weld(&mut self, input_to_mesh: &[u32], n_mesh: usize, mode: WeldMode) {
        for c in &mut self.channels {
            c.weld(input_to_mesh, n_mesh, mode);
        }
    }
}

/// Per-component factors that bring a [`TransferRule::Conserved`] channel's integrals
/// from `after` back to `before`: `before / after`, or 1 where the integral vanished
/// or the old one is not finite (nothing sensible to restore). Every remesher and the
/// run's post-remesh volume projection rescale densities by these.
pub fn restoring_scales(before: &[f64], after: &[f64]) -> Vec<f64> {
    before
        .iter()
        .zip(after)
        .map(|(&b, &a)| {
            if a.abs() > 0.0 && b.is_finite() {
                b / a
            } else {
                1.0
            }
        })
        .collect()
}

impl std::fmt::Debug for VertexAttributes<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(
                self.channels
                    .iter()
                    .map(|c| (c.name().to_string(), c.rule(), c.len())),
            )
            .finish()
    }
}

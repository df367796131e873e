//! Renumbering of mesh elements: the one routine that carries per-element arrays
//! (positions, components, halfedge links, attribute channels, sizing fields)
//! through a compaction or a reordering.
//!
//! Compaction after collapses ([`crate::mesh::HalfedgeMesh::compact`]), the
//! locality renumbering of large remeshes and the Morton reordering of compact
//! arrays ([`crate::geometry::reorder_for_locality`]) differ only in the order
//! they choose; each builds a [`Renumbering`] and lets [`Renumbering::apply`]
//! move every array, so no array can be forgotten or permuted differently.

use crate::mesh::INVALID;

/// An old → new numbering of one kind of element (vertices, edges or faces).
/// Old ids that are dropped map to [`INVALID`]; surviving ones get the dense ids
/// `0..len()`. Both directions are kept: `old_to_new` rewrites references,
/// `new_to_old` gathers values.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Renumbering {
    old_to_new: Vec<u32>,
    new_to_old: Vec<u32>,
}

impl Renumbering {
    /// From the new order: `new_to_old[n]` is the old id given new id `n`; the
    /// other `n_old - new_to_old.len()` old ids are dropped.
    pub fn from_new_to_old(new_to_old: Vec<u32>, n_old: usize) -> Self {
        let mut old_to_new = vec![INVALID; n_old];
        for (n, &o) in new_to_old.iter().enumerate() {
            old_to_new[o as usize] = n as u32;
        }
        Self {
            old_to_new,
            new_to_old,
        }
    }

    /// From the new id of each old id (`INVALID`: dropped). The valid entries
    /// must be exactly `0..k` for some `k`.
    pub fn from_old_to_new(old_to_new: Vec<u32>) -> Self {
        let n_new = old_to_new.iter().filter(|&&n| n != INVALID).count();
        let mut new_to_old = vec![INVALID; n_new];
        for (o, &n) in old_to_new.iter().enumerate() {
            if n != INVALID {
                new_to_old[n as usize] = o as u32;
            }
        }
        debug_assert!(new_to_old.iter().all(|&o| o != INVALID), "not dense");
        Self {
            old_to_new,
            new_to_old,
        }
    }

    /// `old_to_new[old]`: the new id, or [`INVALID`] for a dropped element.
    pub fn old_to_new(&self) -> &[u32] {
        &self.old_to_new
    }

    /// `new_to_old[new]`: the old id each new id was taken from.
    pub fn new_to_old(&self) -> &[u32] {
        &self.new_to_old
    }

    /// Number of elements after renumbering.
    pub fn len(&self) -> usize {
        self.new_to_old.len()
    }

    pub fn is_empty(&self) -> bool {
        self.new_to_old.is_empty()
    }

    /// Number of elements before renumbering (live and dropped).
    pub fn old_len(&self) -> usize {
        self.old_to_new.len()
    }

    /// The per-element values `old` (indexed by old id) in the new numbering.
    pub fn apply<T: Copy>(&self, old: &[T]) -> Vec<T> {
        self.new_to_old.iter().map(|&o| old[o as usize]).collect()
    }

    /// [`Self::apply`] in place.
    pub fn apply_in_place<T: Copy>(&self, values: &mut Vec<T>) {
        *values = self.apply(values);
    }

    /// The new id of an old one, `None` when it was dropped.
    pub fn new_id(&self, old: u32) -> Option<u32> {
        match self.old_to_new.get(old as usize) {
            Some(&n) if n != INVALID => Some(n),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_directions_agree() {
        // Old ids 0..5; 1 and 3 dropped; new order 4, 0, 2.
        let r = Renumbering::from_new_to_old(vec![4, 0, 2], 5);
        assert_eq!(r.old_to_new(), &[1, INVALID, 2, INVALID, 0]);
        assert_eq!(Renumbering::from_old_to_new(r.old_to_new().to_vec()), r);
        assert_eq!(r.apply(&['a', 'b', 'c', 'd', 'e']), vec!['e', 'a', 'c']);
        assert_eq!((r.len(), r.old_len()), (3, 5));
        assert_eq!(
            (r.new_id(4), r.new_id(3), r.new_id(9)),
            (Some(0), None, None)
        );
        let mut v = vec![10.0, 11.0, 12.0, 13.0, 14.0];
        r.apply_in_place(&mut v);
        assert_eq!(v, vec![14.0, 10.0, 12.0]);
    }
}

//! The balanced photon map: a left-balanced kd-tree stored as an implicit heap (the children
//! of node i are 2i+1 and 2i+2, no pointers), over compact structure-of-arrays columns.
//!
//! Bytes per photon: position 8 (three 21-bit coordinates quantised over the map's
//! bounding box, error below extent / 2^22), power 4 (RGBE), a direction 2 (octahedral:
//! the surface normal, or wi in the volume map), flags and split axis 1: **15 bytes**,
//! against Jensen's 20.

use std::marker::PhantomData;

use bevy_ecs::prelude::Resource;
use glam::Vec3;

use crate::Spectrum;
use crate::photon::{
    MapKind, StoredPhotons, decode_octahedral, decode_rgbe, encode_octahedral, encode_rgbe, flags,
};

const QBITS: u32 = 21;
const QMAX: u32 = (1 << QBITS) - 1;

/// Bytes one stored photon occupies in a [`PhotonMap`].
pub const BYTES_PER_PHOTON: usize = 8 + 4 + 2 + 1;
const _: () = assert!(
    BYTES_PER_PHOTON <= 16,
    "the map must beat Jensen's 20 bytes a photon"
);

/// A balanced kd-tree photon map.
#[derive(Resource)]
pub struct PhotonMap<M: MapKind> {
    /// Quantised positions, heap order.
    pos: Vec<u64>,
    /// RGBE power, heap order.
    power: Vec<u32>,
    /// Octahedral incident direction, heap order.
    dir: Vec<u16>,
    /// Photon flags; the low two bits are the node's split axis.
    flags: Vec<u8>,
    /// Lower corner of the quantisation box, m.
    origin: Vec3,
    /// Metres per quantisation step, per axis.
    step: Vec3,
    _kind: PhantomData<M>,
}

impl<M: MapKind> Default for PhotonMap<M> {
    fn default() -> Self {
        Self {
            pos: Vec::new(),
            power: Vec::new(),
            dir: Vec::new(),
            flags: Vec::new(),
            origin: Vec3::ZERO,
            step: Vec3::ONE,
            _kind: PhantomData,
        }
    }
}

/// Reusable buffers of a k-nearest-neighbour query (one per thread).
#[derive(Default, Clone, Debug)]
pub struct KnnScratch {
    /// Max-heap of squared distances, m².
    d2: Vec<f32>,
    /// Photon (node) index of each heap entry.
    idx: Vec<u32>,
}

impl KnnScratch {
    /// Found photons: (node index, squared distance), in heap (not sorted) order.
    pub fn found(&self) -> impl Iterator<Item = (u32, f32)> + '_ {
        self.idx.iter().copied().zip(self.d2.iter().copied())
    }

    /// Number of photons found.
    pub fn len(&self) -> usize {
        self.idx.len()
    }

    /// True when the query found nothing.
    pub fn is_empty(&self) -> bool {
        self.idx.is_empty()
    }

    #[inline]
    fn push(&mut self, k: usize, d2: f32, i: u32) -> f32 {
        if self.d2.len() < k {
            // Sift up.
            let mut c = self.d2.len();
            self.d2.push(d2);
            self.idx.push(i);
            while c > 0 {
                let p = (c - 1) / 2;
                if self.d2[p] >= d2 {
                    break;
                }
                self.d2.swap(p, c);
                self.idx.swap(p, c);
                c = p;
            }
        } else {
            // Replace the farthest and sift down.
            let n = self.d2.len();
            let mut c = 0;
            loop {
                let l = 2 * c + 1;
                if l >= n {
                    break;
                }
                let r = l + 1;
                let m = if r < n && self.d2[r] > self.d2[l] { r } else { l };
                if self.d2[m] <= d2 {
                    break;
                }
                self.d2[c] = self.d2[m];
                self.idx[c] = self.idx[m];
                c = m;
            }
            self.d2[c] = d2;
            self.idx[c] = i;
        }
        if self.d2.len() == k {
            self.d2[0]
        } else {
            f32::INFINITY
        }
    }
}

/// Size of the left subtree of a complete binary tree with `n` nodes.
fn left_subtree_size(n: usize) -> usize {
    if n <= 1 {
        return 0;
    }
    let h = usize::BITS - 1 - n.leading_zeros(); // depth of the last level
    let full = (1usize << h) - 1; // nodes above the last level
    let last = n - full;
    (full - 1) / 2 + last.min(1usize << (h - 1))
}

impl<M: MapKind> PhotonMap<M> {
    /// Balances `stored` into a kd-tree. O(n log n); equal positions are fine (ties go to
    /// either side; the query visits both sides when the split distance is zero).
    pub fn build(stored: &StoredPhotons<M>) -> Self {
        let n = stored.len();
        let mut map = Self::default();
        if n == 0 {
            return map;
        }
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for p in &stored.position {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        map.origin = lo;
        map.step = ((hi - lo) / QMAX as f32).max(Vec3::splat(f32::MIN_POSITIVE));
        let quant: Vec<[u32; 3]> = stored
            .position
            .iter()
            .map(|p| {
                let q = ((*p - lo) / map.step).round();
                [q.x as u32, q.y as u32, q.z as u32].map(|c| c.min(QMAX))
            })
            .collect();
        // Balance a permutation; the split uses the quantised coordinates, which are exactly
        // what the query decodes.
        let mut perm: Vec<u32> = (0..n as u32).collect();
        let mut heap = vec![0u32; n];
        let mut axis = vec![0u8; n];
        balance(&quant, &mut perm, 0, &mut heap, &mut axis);
        map.pos = heap
            .iter()
            .map(|&i| {
                let [x, y, z] = quant[i as usize];
                x as u64 | ((y as u64) << QBITS) | ((z as u64) << (2 * QBITS))
            })
            .collect();
        map.power = heap
            .iter()
            .map(|&i| encode_rgbe(stored.power[i as usize]))
            .collect();
        let dirs = if M::KEEPS_NORMAL {
            &stored.normal
        } else {
            &stored.wi
        };
        map.dir = heap
            .iter()
            .map(|&i| encode_octahedral(dirs[i as usize]))
            .collect();
        map.flags = heap
            .iter()
            .zip(&axis)
            .map(|(&i, &a)| (stored.flags[i as usize] & !flags::AXIS_MASK) | a)
            .collect();
        map
    }

    /// Number of photons.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True for an empty map.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Bytes held by the photon columns.
    pub fn bytes(&self) -> usize {
        self.len() * BYTES_PER_PHOTON
    }

    /// Position of node `i`, m.
    #[inline]
    pub fn position(&self, i: u32) -> Vec3 {
        let v = self.pos[i as usize];
        let q = Vec3::new(
            (v & QMAX as u64) as f32,
            ((v >> QBITS) & QMAX as u64) as f32,
            ((v >> (2 * QBITS)) & QMAX as u64) as f32,
        );
        self.origin + q * self.step
    }

    /// Power of node `i`, W per channel.
    #[inline]
    pub fn power(&self, i: u32) -> Spectrum {
        decode_rgbe(self.power[i as usize])
    }

    /// The direction column of node `i`: the arrival-side surface normal for surface maps,
    /// the incident direction (towards the photon's source) for the volume map (see
    /// [`MapKind::KEEPS_NORMAL`]).
    #[inline]
    pub fn dir(&self, i: u32) -> Vec3 {
        decode_octahedral(self.dir[i as usize])
    }

    /// Photon flags of node `i` (without the axis bits).
    #[inline]
    pub fn photon_flags(&self, i: u32) -> u8 {
        self.flags[i as usize] & !flags::AXIS_MASK
    }

    /// The `k` nearest photons to `q` within `max_dist2` (m²) that pass `accept`, into
    /// `scratch`. Returns the squared radius of the estimate: the k-th distance if k photons
    /// were found, else `max_dist2` (a fixed-radius estimate where photons are sparse).
    #[inline]
    pub fn knn(
        &self,
        q: Vec3,
        k: usize,
        max_dist2: f32,
        scratch: &mut KnnScratch,
        accept: impl Fn(u32) -> bool,
    ) -> f32 {
        scratch.d2.clear();
        scratch.idx.clear();
        if self.is_empty() || k == 0 {
            return max_dist2;
        }
        let mut r2 = max_dist2;
        self.locate(0, q, k, &mut r2, scratch, &accept);
        if scratch.len() == k { r2 } else { max_dist2 }
    }

    fn locate(
        &self,
        i: usize,
        q: Vec3,
        k: usize,
        r2: &mut f32,
        s: &mut KnnScratch,
        accept: &impl Fn(u32) -> bool,
    ) {
        let n = self.pos.len();
        let p = self.position(i as u32);
        let left = 2 * i + 1;
        if left < n {
            let axis = (self.flags[i] & flags::AXIS_MASK) as usize;
            let delta = q[axis] - p[axis];
            let (near, far) = if delta > 0.0 {
                (left + 1, left)
            } else {
                (left, left + 1)
            };
            if near < n {
                self.locate(near, q, k, r2, s, accept);
            }
            if far < n && delta * delta < *r2 {
                self.locate(far, q, k, r2, s, accept);
            }
        }
        let d2 = p.distance_squared(q);
        if d2 < *r2 && accept(i as u32) {
            let top = s.push(k, d2, i as u32);
            if top.is_finite() {
                *r2 = top;
            }
        }
    }
}

/// Places the median of `perm` (by the widest axis) at heap node `node`, recursively.
fn balance(quant: &[[u32; 3]], perm: &mut [u32], node: usize, heap: &mut [u32], axis_of: &mut [u8]) {
    let n = perm.len();
    if n == 0 {
        return;
    }
    if n == 1 {
        heap[node] = perm[0];
        return;
    }
    let (mut lo, mut hi) = ([u32::MAX; 3], [0u32; 3]);
    for &i in perm.iter() {
        let c = quant[i as usize];
        for a in 0..3 {
            lo[a] = lo[a].min(c[a]);
            hi[a] = hi[a].max(c[a]);
        }
    }
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
        0
    } else if ext[1] >= ext[2] {
        1
    } else {
        2
    };
    let m = left_subtree_size(n);
    perm.select_nth_unstable_by_key(m, |&i| quant[i as usize][axis]);
    heap[node] = perm[m];
    axis_of[node] = axis as u8;
    let (l, r) = perm.split_at_mut(m);
    balance(quant, l, 2 * node + 1, heap, axis_of);
    balance(quant, &mut r[1..], 2 * node + 2, heap, axis_of);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn left_subtree_sizes_make_a_complete_tree() {
        for (n, l) in [
            (1, 0),
            (2, 1),
            (3, 1),
            (4, 2),
            (5, 3),
            (6, 3),
            (7, 3),
            (8, 4),
            (12, 7),
            (15, 7),
        ] {
            assert_eq!(left_subtree_size(n), l, "n = {n}");
        }
    }
}

//! The balanced photon map: a kd-tree over buckets of photons, laid out as an implicit
//! heap (the children of node i are 2i+1 and 2i+2, no pointers), over compact
//! structure-of-arrays columns.
//!
//! Photons are sorted into leaves of [`LEAF`] consecutive slots: leaf j holds slots
//! `j·LEAF .. (j+1)·LEAF`, only the last leaves are partly filled (or empty). The tree is
//! complete over 2^D leaves; internal node i splits its photons at the median slot
//! boundary along the widest axis of their bounding box. Buckets instead of one photon a
//! node make a query test photons in small flat loops (a leaf's distances vectorise) and
//! skip whole leaves by their bounding box.
//!
//! Bytes per photon: position 6 (three 16-bit coordinates quantised over the photon's
//! leaf box: error below leaf extent / 2^17), power 4 (RGBE; a single-wavelength photon's
//! wavelength and scalar power, [`crate::photon::encoding::encode_spectral`]), a direction 2 (octahedral:
//! the surface normal, or wi in the volume map and for photons on glossy surfaces), flags 1: **13 bytes**, plus per leaf its
//! box (24 bytes) and per internal node its split (8 bytes): 14.0 bytes a photon for a
//! full last level, at most 15 (half of it empty), against Jensen's 20.

use std::marker::PhantomData;
use std::sync::atomic::{AtomicU8, AtomicU32, Ordering};

use bevy_ecs::prelude::Resource;
use glam::Vec3;
use rayon::prelude::*;

use crate::Spectrum;
use crate::photon::encoding::{
    decode_octahedral, decode_rgbe, decode_spectral, encode_rgbe, encode_spectral, rgbe_dither,
};
use crate::photon::store::{MapLayout, StoredPhotons};

/// log2 of the photons a leaf holds.
const LEAF_BITS: u32 = 5;
/// Photons a leaf holds.
pub const LEAF: usize = 1 << LEAF_BITS;
/// Largest quantised coordinate.
const QMAX: f32 = u16::MAX as f32;
/// Bytes of one photon's columns.
const COLUMN_BYTES: usize = 3 * 2 + 4 + 2 + 1;
/// Bytes of one leaf's box (lower corner and step, 3 f32 each).
const LEAF_BYTES: usize = 24;
/// Bytes of one internal node (split f32, axis u8).
const NODE_BYTES: usize = 8;
/// Bytes a photon costs in the worst case: the last level half empty.
/// Most bytes the balanced map keeps a photon: its columns plus its share of leaf boxes and
/// splits.
pub const MAX_BYTES_PER_PHOTON: usize = COLUMN_BYTES + (2 * (LEAF_BYTES + NODE_BYTES)).div_ceil(LEAF);
const _: () = assert!(
    MAX_BYTES_PER_PHOTON <= 16,
    "the map must beat Jensen's 20 bytes a photon"
);
/// Below this many photons a subtree is balanced on the calling thread.
/// Bytes a photon of balancing scratch while a map is built: the (position, index) items,
/// the power codes and the leaf order.
pub const BUILD_SCRATCH_BYTES_PER_PHOTON: usize = size_of::<(glam::Vec3, u32)>() + 2 * size_of::<u32>();

const PARALLEL_BUILD: usize = 1 << 15;

/// A balanced kd-tree photon map.
#[derive(Resource)]
pub struct PhotonMap<M: MapLayout> {
    /// Quantised positions in their leaf's box, one block of [`LEAF`] x, then y, then z
    /// codes a leaf (only the last block is padded), so a leaf is three adjacent cache lines.
    pos: Vec<u16>,
    /// Photons.
    len: usize,
    /// RGBE power (or a single-wavelength photon's wavelength and power,
    /// [`crate::photon::encoding::encode_spectral`]), slot order.
    power: Vec<u32>,
    /// Octahedral direction, slot order.
    dir: Vec<u16>,
    /// Photon flags, slot order.
    flags: Vec<u8>,
    /// Some photon's direction is an incident direction (a surface map's photons on
    /// glossy surfaces, [`crate::photon::store::flags::surface::INCIDENT`]), not a normal.
    incident: bool,
    /// Some photon carries one wavelength ([`crate::photon::store::flags::SPECTRAL`]).
    spectral: bool,
    /// Every flag bit some photon has (the union): an estimate of a class no photon has is
    /// skipped, not searched.
    any_flags: u8,
    /// Each non-empty leaf's box.
    leaves: Vec<LeafBox>,
    /// Internal nodes, heap order.
    nodes: Vec<Split>,
    _kind: PhantomData<M>,
}

impl<M: MapLayout> Default for PhotonMap<M> {
    fn default() -> Self {
        Self {
            pos: Vec::new(),
            len: 0,
            power: Vec::new(),
            dir: Vec::new(),
            flags: Vec::new(),
            incident: false,
            spectral: false,
            any_flags: 0,
            leaves: Vec::new(),
            nodes: Vec::new(),
            _kind: PhantomData,
        }
    }
}

/// A leaf's quantisation box: photon positions are `lo + code · step`, m.
#[derive(Clone, Copy, Debug)]
struct LeafBox {
    lo: Vec3,
    step: Vec3,
}

/// An internal node: photons of the left subtree have `p[axis] <= at`, of the right
/// subtree `p[axis] >= at` (+inf: the right subtree is empty).
#[derive(Clone, Copy, Debug)]
struct Split {
    at: f32,
    axis: u32,
}

/// Reusable buffers of a k-nearest-neighbour query (one per thread).
#[derive(Default, Clone, Debug)]
pub struct KnnScratch {
    /// Candidates packed as (squared distance bits << 32) | slot: non-negative f32 bits
    /// order like the floats, so one integer selection ranks them.
    found: Vec<u64>,
    /// Whether the radius has been shrunk to the k-th candidate's yet.
    bounded: bool,
}

#[inline]
fn pack(d2: f32, i: u32) -> u64 {
    ((d2.to_bits() as u64) << 32) | i as u64
}

#[inline]
fn unpack_d2(v: u64) -> f32 {
    f32::from_bits((v >> 32) as u32)
}

impl KnnScratch {
    /// Found photons: (slot, squared distance), in no particular order.
    pub fn found(&self) -> impl Iterator<Item = (u32, f32)> + '_ {
        self.found.iter().map(|&v| (v as u32, unpack_d2(v)))
    }

    /// Number of photons found.
    pub fn len(&self) -> usize {
        self.found.len()
    }

    /// True when the query found nothing.
    pub fn is_empty(&self) -> bool {
        self.found.is_empty()
    }

    /// Keeps the `k` nearest candidates; returns the squared distance of the k-th.
    #[inline]
    fn keep_nearest(&mut self, k: usize) -> f32 {
        select_smallest(&mut self.found, k);
        self.found.truncate(k);
        unpack_d2(self.found[k - 1])
    }
}

/// One k-NN query's fixed inputs.
struct Query<'a, F> {
    q: Vec3,
    /// `q` padded to four lanes, indexed by split axis without a bounds check.
    q4: [f32; 4],
    k: usize,
    /// Candidates held before the k nearest are selected and the radius shrinks.
    cap: usize,
    accept: &'a F,
}

impl<M: MapLayout> PhotonMap<M> {
    /// Balances `stored` into a kd-tree. O(n log n), top levels in parallel; equal positions
    /// are fine (ties go to either side; the query visits both sides when the split
    /// distance is zero).
    pub fn build(stored: &StoredPhotons<M>) -> Self {
        let items = stored
            .position
            .par_iter()
            .copied()
            .zip(0..stored.len() as u32)
            .collect();
        let power = |i: u32| encode_power(stored, i);
        Self::from_items(
            items,
            power,
            &stored.dir,
            &stored.flags,
            !stored.lambda.is_empty(),
        )
    }

    /// [`Self::build`] consuming `stored`, each column freed once it is encoded: the
    /// powers first, then the positions once the balancing buffer holds them (35 bytes a
    /// photon at the peak instead of 49).
    pub fn build_owned(stored: StoredPhotons<M>) -> Self {
        let codes: Vec<u32> = (0..stored.len() as u32)
            .into_par_iter()
            .map(|i| encode_power(&stored, i))
            .collect();
        let StoredPhotons {
            position,
            power,
            dir,
            flags,
            lambda,
            ..
        } = stored;
        let spectral = !lambda.is_empty();
        drop((power, lambda));
        let n = position.len() as u32;
        let items = position.into_par_iter().zip(0..n).collect();
        Self::from_items(items, |i| codes[i as usize], &dir, &flags, spectral)
    }

    /// Balances `items` (each photon's position and index) into a kd-tree over the
    /// photons' columns: `power(i)` the code of photon i's power, `dir` and `flags` indexed
    /// by i.
    fn from_items(
        mut items: Vec<(Vec3, u32)>,
        power: impl Fn(u32) -> u32 + Sync,
        dir: &[u16],
        flags: &[u8],
        spectral: bool,
    ) -> Self {
        let n = items.len();
        let mut map = Self::default();
        if n == 0 {
            return map;
        }
        let filled = n.div_ceil(LEAF);
        let leaves = filled.next_power_of_two();
        let nodes = NodeSlots {
            split: (0..leaves - 1)
                .map(|_| AtomicU32::new(f32::INFINITY.to_bits()))
                .collect(),
            axis: (0..leaves - 1).map(|_| AtomicU8::new(0)).collect(),
        };
        balance(&mut items, 0, leaves * LEAF, &nodes);
        map.nodes = nodes
            .split
            .into_iter()
            .zip(nodes.axis)
            .map(|(at, axis)| Split {
                at: f32::from_bits(at.into_inner()),
                axis: axis.into_inner() as u32,
            })
            .collect();

        // Each leaf's box, then its positions quantised in it. The step is nudged down until
        // the largest code decodes inside the box: every decoded position stays on its side
        // of every split, so queries on decoded positions are exact.
        map.len = n;
        map.pos = vec![0u16; filled * 3 * LEAF];
        map.leaves = items
            .par_chunks(LEAF)
            .zip(map.pos.par_chunks_mut(3 * LEAF))
            .map(|(slots, codes)| {
                let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
                for (p, _) in slots {
                    lo = lo.min(*p);
                    hi = hi.max(*p);
                }
                let mut step = (hi - lo) / QMAX;
                for a in 0..3 {
                    while lo[a] + QMAX * step[a] > hi[a] {
                        step[a] = step[a].next_down();
                    }
                }
                for (j, (p, _)) in slots.iter().enumerate() {
                    for a in 0..3 {
                        if step[a] > 0.0 {
                            codes[a * LEAF + j] = ((p[a] - lo[a]) / step[a]).round().clamp(0.0, QMAX) as u16;
                        }
                    }
                }
                LeafBox { lo, step }
            })
            .collect();
        // The positions are encoded: the balancing buffer becomes the slots' photon
        // indices in place (a quarter of it) before the other columns are gathered.
        let mut order: Vec<u32> = items.into_iter().map(|(_, i)| i).collect();
        order.shrink_to_fit();
        map.power = order.par_iter().map(|&i| power(i)).collect();
        map.dir = order.par_iter().map(|&i| dir[i as usize]).collect();
        map.flags = order.par_iter().map(|&i| flags[i as usize]).collect();
        map.incident = M::KEEPS_NORMAL
            && map
                .flags
                .par_iter()
                .any(|f| f & crate::photon::store::flags::surface::INCIDENT != 0);
        map.spectral = spectral;
        map.any_flags = map.flags.par_iter().copied().reduce(|| 0, |a, b| a | b);
        map
    }

    /// True when some photon carries one wavelength: estimates must apply reflectances at
    /// each photon's wavelength ([`Self::reflected_power`]), so no RGB result of them may
    /// be cached for later multiplication.
    pub fn has_spectral(&self) -> bool {
        self.spectral
    }

    /// True when some photon has every bit of `flags` set (the class an estimate counts,
    /// e.g. [`crate::photon::store::flags::surface::MEDIUM_LAST`]).
    pub fn has_photon_with(&self, flags: u8) -> bool {
        self.any_flags & flags == flags
    }

    /// True when some photon's direction column holds its incident direction (photons on
    /// glossy surfaces), not a surface normal.
    pub fn has_incident(&self) -> bool {
        self.incident
    }

    /// Number of photons.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True for an empty map.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Bytes held by the photon columns, the leaf boxes and the split nodes.
    pub fn bytes(&self) -> usize {
        self.pos.len() * 2
            + self.power.len() * 4
            + self.dir.len() * 2
            + self.flags.len()
            + self.leaves.len() * LEAF_BYTES
            + self.nodes.len() * NODE_BYTES
    }

    /// Position of slot `i`, m.
    #[inline]
    pub fn position(&self, i: u32) -> Vec3 {
        let (leaf, j) = (i as usize >> LEAF_BITS, i as usize & (LEAF - 1));
        let b = &self.pos[leaf * 3 * LEAF..];
        let q = Vec3::new(b[j] as f32, b[LEAF + j] as f32, b[2 * LEAF + j] as f32);
        let bx = self.leaves[leaf];
        bx.lo + q * bx.step
    }

    /// Power of slot `i`, W per channel: for a single-wavelength photon, the film RGB its
    /// power adds on a white surface, Φ c(λ) (channels may be negative).
    #[inline]
    pub fn power(&self, i: u32) -> Spectrum {
        let v = self.power[i as usize];
        if self.flags[i as usize] & crate::photon::store::flags::SPECTRAL != 0 {
            let (l, phi) = decode_spectral(v);
            return crate::util::spectral::film_rgb(l) * phi;
        }
        decode_rgbe(v)
    }

    /// Power of slot `i` scaled by a reflectance or BSDF value `albedo`: Φ ρ per channel,
    /// or for a single-wavelength photon Φ ρ(λ) c(λ), the value upsampled at its
    /// wavelength ([`crate::util::spectral::reflectance`]).
    #[inline]
    pub fn reflected_power(&self, i: u32, albedo: Spectrum) -> Spectrum {
        let v = self.power[i as usize];
        if self.flags[i as usize] & crate::photon::store::flags::SPECTRAL != 0 {
            let (l, phi) = decode_spectral(v);
            return crate::util::spectral::film_rgb(l)
                * (phi * crate::util::spectral::reflectance(l, albedo));
        }
        decode_rgbe(v) * albedo
    }

    /// The direction column of slot `i`: the arrival-side surface normal for surface maps,
    /// the incident direction (towards the photon's source) for the volume map (see
    /// [`MapLayout::KEEPS_NORMAL`]).
    #[inline]
    pub fn dir(&self, i: u32) -> Vec3 {
        decode_octahedral(self.dir[i as usize])
    }

    /// The octahedral code of slot `i`'s direction ([`Self::dir`] decodes it).
    #[inline]
    pub fn dir_code(&self, i: u32) -> u16 {
        self.dir[i as usize]
    }

    /// Photon flags of slot `i`.
    #[inline]
    pub fn photon_flags(&self, i: u32) -> u8 {
        self.flags[i as usize]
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
        scratch.found.clear();
        scratch.bounded = false;
        if self.is_empty() || k == 0 {
            return max_dist2;
        }
        let query = Query {
            q,
            q4: q.extend(0.0).to_array(),
            k,
            cap: k + 32,
            accept: &accept,
        };
        let mut r2 = max_dist2;
        self.search(0, Vec3::ZERO, &query, &mut r2, scratch);
        if scratch.len() > k {
            scratch.keep_nearest(k)
        } else if scratch.len() == k {
            scratch.found().map(|(_, d2)| d2).fold(0.0, f32::max)
        } else {
            max_dist2
        }
    }

    /// Visits heap node `node`, whose cell lies at per-axis distances `off` from the query.
    fn search<F: Fn(u32) -> bool>(
        &self,
        node: usize,
        off: Vec3,
        qy: &Query<F>,
        r2: &mut f32,
        s: &mut KnnScratch,
    ) {
        let internal = self.nodes.len();
        if node >= internal {
            self.scan_leaf(node - internal, qy, r2, s);
            return;
        }
        let Split { at, axis } = self.nodes[node];
        let axis = axis as usize & 3;
        let d = qy.q4[axis] - at;
        let (near, far) = if d > 0.0 {
            (2 * node + 2, 2 * node + 1)
        } else {
            (2 * node + 1, 2 * node + 2)
        };
        if 2 * near + 1 >= internal && near < internal {
            // The grandchildren are leaves: start fetching all four before any is tested.
            let first = 4 * node + 3 - internal;
            for leaf in first..first + 4 {
                self.prefetch_leaf(leaf);
            }
        }
        self.search(near, off, qy, r2, s);
        let mut far_off = off;
        far_off[axis] = d;
        // Same operation order as a photon's squared distance: never larger than it.
        let rd = far_off.x * far_off.x + far_off.y * far_off.y + far_off.z * far_off.z;
        if rd < *r2 {
            self.search(far, far_off, qy, r2, s);
        }
    }

    /// Hints the CPU to load leaf `leaf`'s box and positions.
    #[inline]
    fn prefetch_leaf(&self, leaf: usize) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            if leaf < self.leaves.len() {
                let block = self.pos[leaf * 3 * LEAF..].as_ptr().cast::<i8>();
                // SAFETY: SSE is part of the x86_64 baseline, and a prefetch never faults
                // (both addresses lie inside live allocations anyway).
                unsafe {
                    _mm_prefetch::<_MM_HINT_T0>((&raw const self.leaves[leaf]).cast());
                    for line in 0..(3 * LEAF * 2).div_ceil(64) {
                        _mm_prefetch::<_MM_HINT_T0>(block.wrapping_add(64 * line));
                    }
                }
            }
        }
    }

    /// Tests the photons of leaf `leaf`.
    #[inline]
    fn scan_leaf<F: Fn(u32) -> bool>(&self, leaf: usize, qy: &Query<F>, r2: &mut f32, s: &mut KnnScratch) {
        // Empty leaves sit only under +inf splits, which a query never crosses.
        let Some(&LeafBox { lo, step }) = self.leaves.get(leaf) else {
            return;
        };
        let q = qy.q;
        let hi = lo + QMAX * step;
        let gap = (lo - q).max(q - hi).max(Vec3::ZERO);
        if gap.x * gap.x + gap.y * gap.y + gap.z * gap.z >= *r2 {
            return;
        }
        let start = leaf << LEAF_BITS;
        let count = (self.len - start).min(LEAF);
        let block = &self.pos[leaf * 3 * LEAF..(leaf + 1) * 3 * LEAF];
        let (xs, rest) = block.split_at(LEAF);
        let (ys, zs) = rest.split_at(LEAF);
        let mut d2 = [0.0f32; LEAF];
        for j in 0..LEAF {
            let x = (lo.x + xs[j] as f32 * step.x) - q.x;
            let y = (lo.y + ys[j] as f32 * step.y) - q.y;
            let z = (lo.z + zs[j] as f32 * step.z) - q.z;
            d2[j] = x * x + y * y + z * z;
        }
        // Branch-free pass over the distances (which photons are inside is unpredictable),
        // then the predicate on the few inside.
        let mut inside = [0u8; LEAF];
        let mut m = 0;
        for (j, &d) in d2[..count].iter().enumerate() {
            inside[m] = j as u8;
            m += (d < *r2) as usize;
        }
        for &j in &inside[..m] {
            let (slot, d) = ((start + j as usize) as u32, d2[j as usize]);
            // The nearest-photon query (k = 1) tightens the radius at every find, so the
            // predicate runs only on photons nearer than the best so far.
            if d < *r2 && (qy.accept)(slot) {
                s.found.push(pack(d, slot));
                if qy.k == 1 {
                    *r2 = d;
                }
            }
        }
        let len = s.found.len();
        if len >= qy.cap || (len >= qy.k && !s.bounded) {
            // The k nearest so far bound the radius; the first time as soon as k are found.
            *r2 = s.keep_nearest(qy.k);
            s.bounded = true;
        }
    }
}

/// The 4-byte code of photon `i`'s power: RGBE dithered by its index, or its wavelength
/// and scalar power.
fn encode_power<M: MapLayout>(stored: &StoredPhotons<M>, i: u32) -> u32 {
    let (phi, u) = (stored.power[i as usize], rgbe_dither(i));
    match stored.wavelength(i as usize).nm() {
        Some(l) => encode_spectral(l, phi.x, u),
        None => encode_rgbe(phi, u),
    }
}

/// Moves the `k` smallest of `v` (1 <= k <= len) to `v[..k]`, the k-th smallest at
/// `v[k - 1]`. Quickselect with a branch-free Lomuto partition and a median-of-three
/// pivot; the standard library's generic selection does not inline its comparisons and
/// costed a third of a query.
fn select_smallest(v: &mut [u64], k: usize) {
    let nth = k - 1;
    let (mut lo, mut hi) = (0, v.len());
    loop {
        if hi - lo <= 16 {
            for i in lo + 1..hi {
                let x = v[i];
                let mut j = i;
                while j > lo && v[j - 1] > x {
                    v[j] = v[j - 1];
                    j -= 1;
                }
                v[j] = x;
            }
            return;
        }
        let (a, b, c) = (v[lo], v[lo + (hi - lo) / 2], v[hi - 1]);
        let pivot = a.max(b).min(a.min(b).max(c));
        let mut mid = partition(&mut v[lo..hi], |x| x < pivot) + lo;
        if mid == lo {
            // The pivot is the minimum: split off everything equal to it instead.
            mid = partition(&mut v[lo..hi], |x| x <= pivot) + lo;
            if nth < mid {
                return; // v[lo..mid] all equal the pivot
            }
        }
        if nth < mid {
            hi = mid;
        } else {
            lo = mid;
        }
    }
}

/// Moves the elements passing `left` to the front of `v` without branching on them;
/// returns how many there are.
#[inline(always)]
fn partition(v: &mut [u64], left: impl Fn(u64) -> bool) -> usize {
    let mut store = 0;
    for i in 0..v.len() {
        let x = v[i];
        v.swap(i, store);
        store += left(x) as usize;
    }
    store
}

/// The internal nodes' columns while [`balance`] writes them from several threads (the
/// subtrees of a heap interleave level by level, so they cannot be split as slices).
struct NodeSlots {
    split: Vec<AtomicU32>,
    axis: Vec<AtomicU8>,
}

/// Balances `items`, the photons of a subtree of `slots` slots rooted at heap node `node`:
/// the left child takes the first `slots / 2` slots, split at the median of the widest
/// axis of the photons' box.
fn balance(items: &mut [(Vec3, u32)], node: usize, slots: usize, nodes: &NodeSlots) {
    if slots <= LEAF || items.is_empty() {
        return;
    }
    let half = slots / 2;
    if items.len() > half {
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for (p, _) in items.iter() {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let ext = hi - lo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        items.select_nth_unstable_by(half, |a, b| a.0[axis].total_cmp(&b.0[axis]));
        nodes.split[node].store(items[half].0[axis].to_bits(), Ordering::Relaxed);
        nodes.axis[node].store(axis as u8, Ordering::Relaxed);
    }
    let (l, r) = items.split_at_mut(half.min(items.len()));
    let (ln, rn) = (2 * node + 1, 2 * node + 2);
    if l.len() + r.len() >= PARALLEL_BUILD {
        rayon::join(|| balance(l, ln, half, nodes), || balance(r, rn, half, nodes));
    } else {
        balance(l, ln, half, nodes);
        balance(r, rn, half, nodes);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn select_smallest_matches_sorting() {
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            state >> 40
        };
        for len in [1usize, 2, 5, 16, 17, 40, 133, 1000] {
            for distinct in [3u64, 1 << 24] {
                let v: Vec<u64> = (0..len).map(|_| next() % distinct).collect();
                let mut sorted = v.clone();
                sorted.sort_unstable();
                for k in [1, len / 3 + 1, len] {
                    let mut w = v.clone();
                    select_smallest(&mut w, k);
                    let mut head = w[..k].to_vec();
                    head.sort_unstable();
                    assert_eq!(head, sorted[..k], "len {len}, k {k}");
                    assert_eq!(w[k - 1], sorted[k - 1], "len {len}, k {k}");
                }
            }
        }
    }
}

//! A bounding volume hierarchy over the scene's shapes, so a ray costs about log(n) box
//! tests instead of n shape tests. Built with binned surface-area splits over all three
//! centroid axes (huge hills and tiny seedlings end up in separate subtrees) and stable
//! partitions, so the tree (and hence every pixel) is the same on every run.

use super::geometry::{Aabb, Ray};
#[cfg(not(target_arch = "x86_64"))]
use super::math::Vec3;

/// Ranges this small always become leaves.
const LEAF_SIZE: usize = 1;

/// Ranges up to this size become leaves when the SAH says splitting does not pay.
const MAX_LEAF: usize = 4;

/// Cost of visiting an inner node (two box tests) relative to one shape test.
const TRAVERSAL: f32 = 0.6;

/// The bin of centroid coordinate `c`.
#[inline]
fn bin(c: f32, c0: f32, scale: f32, bins: usize) -> usize {
    (((c - c0) * scale) as usize).min(bins - 1)
}

#[derive(Debug, Clone)]
struct Node {
    bounds: Aabb,
    /// Leaf: first index into `order`; inner: index of the second child (the first follows).
    a: u32,
    /// Leaf: shape count; inner: 0.
    count: u32,
}

/// A reference to a subtree: an inner node (`count == 0`, `index` into `Bvh::wide`) or a
/// leaf (`count` shapes from position `index` in `Bvh::order`).
#[derive(Debug, Clone, Copy, Default)]
struct Child {
    index: u32,
    count: u32,
}

/// An inner node as traversal reads it: both children's boxes side by side, laid out per
/// axis as `[lo_a, lo_b, hi_a, hi_b]` so one 4-wide operation per axis tests both, in one
/// 64-byte cache line.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Wide {
    x: [f32; 4],
    y: [f32; 4],
    z: [f32; 4],
    child: [Child; 2],
}

/// The hierarchy; `order` lists shape indices leaf by leaf.
#[derive(Debug, Clone, Default)]
pub(crate) struct Bvh {
    /// Build-time nodes (children adjacent in depth-first order).
    nodes: Vec<Node>,
    /// The traversal form of the inner nodes.
    wide: Vec<Wide>,
    /// The root box and subtree.
    root: Option<(Aabb, Child)>,
    order: Vec<u32>,
}

impl Bvh {
    /// Builds over the given bounding boxes (index i = shape i).
    pub fn build(bounds: &[Aabb]) -> Bvh {
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(bounds.len() / 2 + 1),
            order: (0..bounds.len() as u32).collect(),
            ..Bvh::default()
        };
        if !bounds.is_empty() {
            let centres: Vec<_> = bounds.iter().map(|b| b.centre()).collect();
            let n = bounds.len();
            bvh.build_range(bounds, &centres, 0, n, 0);
            let root = bvh.widen(0);
            bvh.root = Some((bvh.nodes[0].bounds, root));
        }
        bvh
    }

    /// Converts the subtree at build node `i` to the traversal form.
    fn widen(&mut self, i: usize) -> Child {
        let n = self.nodes[i].clone();
        if n.count > 0 {
            return Child {
                index: n.a,
                count: n.count,
            };
        }
        let me = self.wide.len();
        let (a, b) = (i + 1, n.a as usize);
        let (ba, bb) = (self.nodes[a].bounds, self.nodes[b].bounds);
        self.wide.push(Wide {
            x: [ba.lo.x, bb.lo.x, ba.hi.x, bb.hi.x],
            y: [ba.lo.y, bb.lo.y, ba.hi.y, bb.hi.y],
            z: [ba.lo.z, bb.lo.z, ba.hi.z, bb.hi.z],
            child: [Child::default(); 2],
        });
        let ca = self.widen(a);
        let cb = self.widen(b);
        self.wide[me].child = [ca, cb];
        Child {
            index: me as u32,
            count: 0,
        }
    }

    fn build_range(
        &mut self,
        bounds: &[Aabb],
        centres: &[super::math::Vec3],
        lo: usize,
        hi: usize,
        depth: usize,
    ) -> usize {
        let me = self.nodes.len();
        let mut bb = Aabb::EMPTY;
        let mut cb = Aabb::EMPTY;
        for &i in &self.order[lo..hi] {
            bb = bb.union(bounds[i as usize]);
            let c = centres[i as usize];
            cb = cb.union(Aabb { lo: c, hi: c });
        }
        self.nodes.push(Node {
            bounds: bb,
            a: lo as u32,
            count: (hi - lo) as u32,
        });
        if hi - lo <= LEAF_SIZE {
            return me;
        }
        let ext = cb.hi - cb.lo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        // Deep in the tree, fall back to rank halving: it bounds the depth (and so the
        // traversal stack) whatever the SAH would do with degenerate layouts.
        let sah = if depth < 32 {
            self.sah_split(bounds, centres, lo, hi, cb, area(bb))
        } else {
            None
        };
        let mid = match sah {
            Some(m) => m,
            // A cheap leaf (the SAH declined to split a small range).
            None if hi - lo <= MAX_LEAF => {
                return me;
            }
            None => {
                // All centroids in one bin (or the SAH found nothing better): halve by rank.
                let mid = (lo + hi) / 2;
                self.order[lo..hi].select_nth_unstable_by(mid - lo, |&a, &b| {
                    centres[a as usize]
                        .axis(axis)
                        .total_cmp(&centres[b as usize].axis(axis))
                        .then(a.cmp(&b))
                });
                mid
            }
        };
        self.build_range(bounds, centres, lo, mid, depth + 1);
        let right = self.build_range(bounds, centres, mid, hi, depth + 1);
        let node = &mut self.nodes[me];
        node.a = right as u32;
        node.count = 0;
        me
    }

    /// Binned surface-area split over all three centroid axes: the bin boundary
    /// minimising area(left)·count(left) + area(right)·count(right). Partitions
    /// `order[lo..hi]` in place (keeping relative order, so the result is deterministic)
    /// and returns the split, or `None` when a leaf is cheaper (only for small ranges) or
    /// no boundary separates anything.
    fn sah_split(
        &mut self,
        bounds: &[Aabb],
        centres: &[super::math::Vec3],
        lo: usize,
        hi: usize,
        cb: Aabb,
        parent_area: f32,
    ) -> Option<usize> {
        const BINS: usize = 32;
        // (cost, axis, boundary)
        let mut best = (f32::INFINITY, 0usize, 0usize);
        for axis in 0..3 {
            let (c0, c1) = (cb.lo.axis(axis), cb.hi.axis(axis));
            if c1 - c0 <= 1e-6 {
                continue;
            }
            let scale = BINS as f32 / (c1 - c0);
            let mut boxes = [Aabb::EMPTY; BINS];
            let mut counts = [0usize; BINS];
            for &i in &self.order[lo..hi] {
                let b = bin(centres[i as usize].axis(axis), c0, scale, BINS);
                boxes[b] = boxes[b].union(bounds[i as usize]);
                counts[b] += 1;
            }
            let mut right_area = [0f32; BINS];
            let mut right_count = [0usize; BINS];
            let mut acc = Aabb::EMPTY;
            let mut n = 0;
            for k in (1..BINS).rev() {
                acc = acc.union(boxes[k]);
                n += counts[k];
                right_area[k] = area(acc);
                right_count[k] = n;
            }
            let mut acc = Aabb::EMPTY;
            let mut n = 0;
            for k in 1..BINS {
                acc = acc.union(boxes[k - 1]);
                n += counts[k - 1];
                if n == 0 || right_count[k] == 0 {
                    continue;
                }
                let cost = area(acc) * n as f32 + right_area[k] * right_count[k] as f32;
                if cost < best.0 {
                    best = (cost, axis, k);
                }
            }
        }
        let (cost, axis, k) = best;
        if k == 0 {
            return None;
        }
        // Leaf versus split, in units of one shape test: a box test costs about a third of
        // a shape test, and each child costs one.
        let count = hi - lo;
        if count <= MAX_LEAF && parent_area > 0.0 && TRAVERSAL + cost / parent_area >= count as f32
        {
            return None;
        }
        let (c0, c1) = (cb.lo.axis(axis), cb.hi.axis(axis));
        let scale = BINS as f32 / (c1 - c0);
        let (left, right): (Vec<u32>, Vec<u32>) = self.order[lo..hi]
            .iter()
            .partition(|&&i| bin(centres[i as usize].axis(axis), c0, scale, BINS) < k);
        let mid = lo + left.len();
        self.order[lo..mid].copy_from_slice(&left);
        self.order[mid..hi].copy_from_slice(&right);
        Some(mid)
    }

    /// Shape indices in leaf order: [`Bvh::traverse`] reports positions in this list, so
    /// callers can store their shapes in this order and read them contiguously.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Visits candidate shapes roughly front to back. `visit(k, tmax)` gets the shape's
    /// position `k` in [`Bvh::order`] and returns the new
    /// `tmax` (smaller after a hit), or `None` to stop at once (any-hit queries). Children
    /// are box-tested before they are pushed, nearer first, and a popped node whose entry
    /// lies beyond the current `tmax` is skipped.
    #[inline]
    pub(crate) fn traverse(
        &self,
        r: &Ray,
        mut tmax: f32,
        mut visit: impl FnMut(u32, f32) -> Option<f32>,
    ) -> f32 {
        let Some((root_box, root)) = self.root else {
            return tmax;
        };
        if root_box.hit(r, tmax).is_none() {
            return tmax;
        }
        // Left uninitialised: zeroing 768 bytes per ray cost 2% of a frame. Only entries
        // below `sp` are read, and each was written first.
        let mut stack = [std::mem::MaybeUninit::<(Child, f32)>::uninit(); 64];
        let mut sp = 0;
        let mut node = root;
        loop {
            if node.count > 0 {
                let start = node.index;
                for i in start..start + node.count {
                    match visit(i, tmax) {
                        Some(t) => tmax = t,
                        None => return tmax,
                    }
                }
            } else {
                let w = &self.wide[node.index as usize];
                let (ta, tb, mask) = hit2(w, r, tmax);
                let [a, b] = w.child;
                match mask {
                    3 => {
                        let (near, far, tfar) = if ta <= tb { (a, b, tb) } else { (b, a, ta) };
                        stack[sp].write((far, tfar));
                        sp += 1;
                        node = near;
                        continue;
                    }
                    1 => {
                        node = a;
                        continue;
                    }
                    2 => {
                        node = b;
                        continue;
                    }
                    _ => {}
                }
            }
            loop {
                if sp == 0 {
                    return tmax;
                }
                sp -= 1;
                // SAFETY: `stack[sp]` was written when `sp` was last incremented past it.
                let (next, entry) = unsafe { stack[sp].assume_init() };
                if entry <= tmax {
                    node = next;
                    break;
                }
            }
        }
    }
}

/// Tests both children of `w`: their entry distances and a mask (bit 0: first child hit
/// before `tmax`, bit 1: second). Lane for lane the same arithmetic as [`Aabb::hit`], so
/// the answers are identical.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn hit2(w: &Wide, r: &Ray, tmax: f32) -> (f32, f32, u32) {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of the x86_64 baseline, and the loads read 4 floats from
    // 4-float arrays.
    unsafe {
        let slab = |v: &[f32; 4], o: f32, inv: f32| {
            // [t1a, t1b, t2a, t2b] → lanes 0, 1 of min/max(t1, t2).
            let t = _mm_mul_ps(
                _mm_sub_ps(_mm_loadu_ps(v.as_ptr()), _mm_set1_ps(o)),
                _mm_set1_ps(inv),
            );
            let t2 = _mm_movehl_ps(t, t);
            (_mm_min_ps(t, t2), _mm_max_ps(t, t2))
        };
        let (nx, fx) = slab(&w.x, r.o.x, r.inv.x);
        let (ny, fy) = slab(&w.y, r.o.y, r.inv.y);
        let (nz, fz) = slab(&w.z, r.o.z, r.inv.z);
        let tn = _mm_max_ps(_mm_max_ps(_mm_max_ps(nx, ny), nz), _mm_setzero_ps());
        let tf = _mm_min_ps(_mm_min_ps(_mm_min_ps(fx, fy), fz), _mm_set1_ps(tmax));
        let mask = (_mm_movemask_ps(_mm_cmple_ps(tn, tf)) & 3) as u32;
        let ta = _mm_cvtss_f32(tn);
        let tb = _mm_cvtss_f32(_mm_shuffle_ps(tn, tn, 1));
        (ta, tb, mask)
    }
}

/// Portable form of the two-child box test.
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn hit2(w: &Wide, r: &Ray, tmax: f32) -> (f32, f32, u32) {
    let one = |k: usize| {
        Aabb {
            lo: Vec3::new(w.x[k], w.y[k], w.z[k]),
            hi: Vec3::new(w.x[k + 2], w.y[k + 2], w.z[k + 2]),
        }
        .hit(r, tmax)
    };
    let (a, b) = (one(0), one(1));
    (
        a.unwrap_or(0.0),
        b.unwrap_or(0.0),
        u32::from(a.is_some()) | (u32::from(b.is_some()) << 1),
    )
}

/// Surface area of a box (the SAH's probability that a ray hits it, up to a constant).
fn area(b: Aabb) -> f32 {
    let e = b.hi - b.lo;
    if e.x < 0.0 {
        return 0.0;
    }
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

#[cfg(test)]
mod tests {
    use super::super::geometry::{Shape, Yaw};
    use super::super::math::Vec3;
    use super::*;

    #[test]
    fn finds_the_same_nearest_hit_as_brute_force() {
        let mut rng = super::super::rng::Rng::new(3);
        let shapes: Vec<Shape> = (0..300)
            .map(|_| Shape::Box {
                c: Vec3::new(
                    rng.range(-20.0, 20.0),
                    rng.range(0.0, 3.0),
                    rng.range(0.0, 40.0),
                ),
                h: Vec3::splat(rng.range(0.1, 0.8)),
                yaw: Yaw::new(rng.range(0.0, 3.0)),
            })
            .collect();
        let bvh = Bvh::build(&shapes.iter().map(Shape::bounds).collect::<Vec<_>>());
        for k in 0..200 {
            let a = k as f32 * 0.013 - 1.3;
            let r = Ray::new(
                Vec3::new(0.0, 1.0, -1.0),
                Vec3::new(a.sin(), 0.05 * (k % 7) as f32 - 0.1, a.cos()),
            );
            let brute = shapes
                .iter()
                .filter_map(|s| s.intersect(&r, 1e9).map(|h| h.t))
                .fold(1e9f32, f32::min);
            let fast = bvh.traverse(&r, 1e9, |k, tmax| {
                let i = bvh.order()[k as usize];
                Some(shapes[i as usize].intersect(&r, tmax).map_or(tmax, |h| h.t))
            });
            assert_eq!(brute, fast, "ray {k}");
        }
    }
}

//! A bounding volume hierarchy over the scene's shapes, so a ray costs about log(n) box
//! tests instead of n shape tests. Built with binned surface-area splits on the widest
//! centroid axis (huge hills and tiny seedlings end up in separate subtrees) and stable
//! partitions, so the tree (and hence every pixel) is the same on every run.

use super::geometry::{Aabb, Ray};

/// Shapes per leaf at most.
const LEAF_SIZE: usize = 4;

#[derive(Debug, Clone)]
struct Node {
    bounds: Aabb,
    /// Leaf: first index into `order`; inner: index of the second child (the first follows).
    a: u32,
    /// Leaf: shape count; inner: 0.
    count: u32,
}

/// The hierarchy; `order` lists shape indices leaf by leaf.
#[derive(Debug, Clone, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    order: Vec<u32>,
}

impl Bvh {
    /// Builds over the given bounding boxes (index i = shape i).
    pub fn build(bounds: &[Aabb]) -> Bvh {
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(bounds.len() / 2 + 1),
            order: (0..bounds.len() as u32).collect(),
        };
        if !bounds.is_empty() {
            let centres: Vec<_> = bounds.iter().map(|b| b.centre()).collect();
            let n = bounds.len();
            bvh.build_range(bounds, &centres, 0, n, 0);
        }
        bvh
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
            self.sah_split(bounds, centres, lo, hi, axis, cb)
        } else {
            None
        };
        let mid = match sah {
            Some(m) => m,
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

    /// Binned surface-area split: the bin boundary minimising
    /// area(left)·count(left) + area(right)·count(right). Partitions `order[lo..hi]` in
    /// place (keeping relative order, so the result is deterministic) and returns the split.
    fn sah_split(
        &mut self,
        bounds: &[Aabb],
        centres: &[super::math::Vec3],
        lo: usize,
        hi: usize,
        axis: usize,
        cb: Aabb,
    ) -> Option<usize> {
        const BINS: usize = 16;
        let (c0, c1) = (cb.lo.axis(axis), cb.hi.axis(axis));
        if c1 - c0 <= 1e-6 {
            return None;
        }
        let scale = BINS as f32 / (c1 - c0);
        let bin_of =
            |i: u32| (((centres[i as usize].axis(axis) - c0) * scale) as usize).min(BINS - 1);
        let mut boxes = [Aabb::EMPTY; BINS];
        let mut counts = [0usize; BINS];
        for &i in &self.order[lo..hi] {
            let b = bin_of(i);
            boxes[b] = boxes[b].union(bounds[i as usize]);
            counts[b] += 1;
        }
        let mut right_area = [0f32; BINS];
        let mut acc = Aabb::EMPTY;
        let mut n = 0;
        let mut right_count = [0usize; BINS];
        for k in (1..BINS).rev() {
            acc = acc.union(boxes[k]);
            n += counts[k];
            right_area[k] = area(acc);
            right_count[k] = n;
        }
        let mut best = (f32::INFINITY, 0);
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
                best = (cost, k);
            }
        }
        if best.1 == 0 {
            return None;
        }
        let (left, right): (Vec<u32>, Vec<u32>) = self.order[lo..hi]
            .iter()
            .partition(|&&i| bin_of(i) < best.1);
        let mid = lo + left.len();
        self.order[lo..mid].copy_from_slice(&left);
        self.order[mid..hi].copy_from_slice(&right);
        Some(mid)
    }

    /// Visits candidate shapes roughly front to back. `visit(shape, tmax)` returns the new
    /// `tmax` (smaller after a hit), or `None` to stop at once (any-hit queries). Children
    /// are box-tested before they are pushed, nearer first, and a popped node whose entry
    /// lies beyond the current `tmax` is skipped.
    #[inline]
    pub fn traverse(
        &self,
        r: &Ray,
        mut tmax: f32,
        mut visit: impl FnMut(u32, f32) -> Option<f32>,
    ) -> f32 {
        let Some(root) = self.nodes.first() else {
            return tmax;
        };
        if root.bounds.hit(r, tmax).is_none() {
            return tmax;
        }
        let mut stack = [(0u32, 0f32); 64];
        let mut sp = 0;
        let mut node = 0usize;
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                let start = n.a as usize;
                for &i in &self.order[start..start + n.count as usize] {
                    match visit(i, tmax) {
                        Some(t) => tmax = t,
                        None => return tmax,
                    }
                }
            } else {
                let (a, b) = (node + 1, n.a as usize);
                let ta = self.nodes[a].bounds.hit(r, tmax);
                let tb = self.nodes[b].bounds.hit(r, tmax);
                match (ta, tb) {
                    (Some(ta), Some(tb)) => {
                        let (near, far, tfar) = if ta <= tb { (a, b, tb) } else { (b, a, ta) };
                        stack[sp] = (far as u32, tfar);
                        sp += 1;
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            loop {
                if sp == 0 {
                    return tmax;
                }
                sp -= 1;
                let (next, entry) = stack[sp];
                if entry <= tmax {
                    node = next as usize;
                    break;
                }
            }
        }
    }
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
            let fast = bvh.traverse(&r, 1e9, |i, tmax| {
                Some(shapes[i as usize].intersect(&r, tmax).map_or(tmax, |h| h.t))
            });
            assert_eq!(brute, fast, "ray {k}");
        }
    }
}

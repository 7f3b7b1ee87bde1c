//! Rays, bounding boxes and the primitive shapes with their exact ray intersections.
//!
//! Every shape stands upright: it may turn about the vertical axis (yaw) but never tilts,
//! which keeps the intersections cheap. Tilted surfaces (roofs, slopes, roof ribs) are
//! convex hulls of a few planes in the shape's own frame.

use super::math::Vec3;

/// Rays closer than this to their origin are ignored (self-intersection guard).
pub(crate) const T_MIN: f32 = 1e-4;

/// A ray with unit direction and its precomputed reciprocal (for slab tests).
#[derive(Debug, Clone, Copy)]
pub struct Ray {
    /// Origin.
    pub o: Vec3,
    /// Unit direction.
    pub d: Vec3,
    /// `1 / d`, component-wise (±inf for zero components).
    pub inv: Vec3,
}

impl Ray {
    /// A ray from `o` along `d` (normalised here).
    pub fn new(o: Vec3, d: Vec3) -> Self {
        let d = d.normalized();
        Ray {
            o,
            d,
            inv: Vec3::new(1.0 / d.x, 1.0 / d.y, 1.0 / d.z),
        }
    }

    /// The point at distance `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// An axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Low corner.
    pub lo: Vec3,
    /// High corner.
    pub hi: Vec3,
}

impl Aabb {
    /// The empty box (union identity).
    pub(crate) const EMPTY: Aabb = Aabb {
        lo: Vec3::splat(f32::INFINITY),
        hi: Vec3::splat(f32::NEG_INFINITY),
    };

    /// Smallest box holding both.
    pub(crate) fn union(self, o: Aabb) -> Aabb {
        Aabb {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }

    /// Centre point.
    pub fn centre(self) -> Vec3 {
        (self.lo + self.hi) * 0.5
    }

    /// Entry distance of `r` into the box if it enters before `tmax`.
    #[inline]
    pub fn hit(&self, r: &Ray, tmax: f32) -> Option<f32> {
        let t1x = (self.lo.x - r.o.x) * r.inv.x;
        let t2x = (self.hi.x - r.o.x) * r.inv.x;
        let t1y = (self.lo.y - r.o.y) * r.inv.y;
        let t2y = (self.hi.y - r.o.y) * r.inv.y;
        let t1z = (self.lo.z - r.o.z) * r.inv.z;
        let t2z = (self.hi.z - r.o.z) * r.inv.z;
        // Plain compares compile to single minss/maxss; `f32::min` adds NaN fix-ups that
        // cost a third of the traversal. NaN only arises for a ray lying exactly in a
        // slab plane with a zero direction component, and then `tn <= tf` still decides.
        let tn = fmax(
            fmax(fmax(fmin(t1x, t2x), fmin(t1y, t2y)), fmin(t1z, t2z)),
            0.0,
        );
        let tf = fmin(
            fmin(fmin(fmax(t1x, t2x), fmax(t1y, t2y)), fmax(t1z, t2z)),
            tmax,
        );
        (tn <= tf).then_some(tn)
    }
}

/// `min` without NaN handling (one instruction).
#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

/// `max` without NaN handling (one instruction).
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// Rotation about the vertical axis, stored as cosine and sine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Yaw {
    /// cos(yaw).
    pub c: f32,
    /// sin(yaw).
    pub s: f32,
}

impl Yaw {
    /// No rotation.
    pub const ZERO: Yaw = Yaw { c: 1.0, s: 0.0 };

    /// The rotation by `rad` radians (positive turns +z towards +x).
    pub fn new(rad: f32) -> Self {
        Yaw {
            c: rad.cos(),
            s: rad.sin(),
        }
    }

    /// World offset → local frame.
    #[inline]
    pub(crate) fn to_local(self, v: Vec3) -> Vec3 {
        Vec3::new(
            self.c * v.x - self.s * v.z,
            v.y,
            self.s * v.x + self.c * v.z,
        )
    }

    /// Local frame → world offset.
    #[inline]
    pub(crate) fn to_world(self, v: Vec3) -> Vec3 {
        Vec3::new(
            self.c * v.x + self.s * v.z,
            v.y,
            -self.s * v.x + self.c * v.z,
        )
    }

    /// Horizontal half extents in world axes of a local box with half sizes `hx`, `hz`.
    fn extents(self, hx: f32, hz: f32) -> (f32, f32) {
        let (c, s) = (self.c.abs(), self.s.abs());
        (c * hx + s * hz, s * hx + c * hz)
    }
}

/// One bounding plane of a hull, in the hull's frame: points with `n·p ≤ d` are inside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Plane {
    /// Unit outward normal.
    pub n: Vec3,
    /// Offset.
    pub d: f32,
}

impl Plane {
    /// A plane with outward normal `n` (normalised here) through the point `p`.
    pub fn through(n: Vec3, p: Vec3) -> Plane {
        let n = n.normalized();
        Plane { n, d: n.dot(p) }
    }
}

/// Most planes a hull may have.
pub(crate) const MAX_PLANES: usize = 6;

/// Plane slots in [`HullPlanes`]: two 4-wide groups.
const PLANE_SLOTS: usize = 8;

/// A hull's planes as the intersection test reads them: one array per component, so four
/// planes are tested at once. Unused slots hold a plane that never cuts (zero normal,
/// offset 1: parallel to every ray, and every point is inside it).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(16))]
pub struct HullPlanes {
    nx: [f32; PLANE_SLOTS],
    ny: [f32; PLANE_SLOTS],
    nz: [f32; PLANE_SLOTS],
    d: [f32; PLANE_SLOTS],
}

impl HullPlanes {
    fn new(planes: &[Plane]) -> HullPlanes {
        let mut h = HullPlanes {
            nx: [0.0; PLANE_SLOTS],
            ny: [0.0; PLANE_SLOTS],
            nz: [0.0; PLANE_SLOTS],
            d: [1.0; PLANE_SLOTS],
        };
        for (i, p) in planes.iter().enumerate() {
            h.nx[i] = p.n.x;
            h.ny[i] = p.n.y;
            h.nz[i] = p.n.z;
            h.d[i] = p.d;
        }
        h
    }

    /// Plane `i`.
    fn plane(&self, i: usize) -> Plane {
        Plane {
            n: Vec3::new(self.nx[i], self.ny[i], self.nz[i]),
            d: self.d[i],
        }
    }
}

/// A primitive shape. Positions are world coordinates in metres.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A box with centre `c`, half sizes `h` in its own frame, turned by `yaw`.
    Box {
        /// Centre.
        c: Vec3,
        /// Half sizes.
        h: Vec3,
        /// Turn about the vertical.
        yaw: Yaw,
    },
    /// An ellipsoid with centre `c` and radii `r` in its own frame, turned by `yaw`
    /// (build it with [`Shape::ellipsoid`]).
    Ellipsoid {
        /// Centre.
        c: Vec3,
        /// Radii.
        r: Vec3,
        /// `1 / r`, component-wise: the intersection scales by it, and dividing once here
        /// saves three divisions per ray test.
        inv: Vec3,
        /// Turn about the vertical.
        yaw: Yaw,
    },
    /// A vertical cylinder standing on `base` (centre of the bottom disc).
    Cylinder {
        /// Bottom centre.
        base: Vec3,
        /// Radius.
        r: f32,
        /// Height.
        h: f32,
    },
    /// A vertical cone standing on `base` with its apex `h` above it.
    Cone {
        /// Bottom centre.
        base: Vec3,
        /// Base radius.
        r: f32,
        /// Height.
        h: f32,
    },
    /// A convex hull of planes in a frame at `c` turned by `yaw`; `lo`..`hi` bound it in
    /// that frame.
    Hull {
        /// Frame origin.
        c: Vec3,
        /// Turn about the vertical.
        yaw: Yaw,
        /// Bounding planes.
        planes: HullPlanes,
        /// Local bounding box, low corner (for the acceleration structure).
        lo: Vec3,
        /// Local bounding box, high corner.
        hi: Vec3,
    },
}

/// Where a ray meets a shape.
#[derive(Debug, Clone, Copy)]
pub struct ShapeHit {
    /// Distance along the ray.
    pub t: f32,
    /// Unit outward normal in world space.
    pub n: Vec3,
}

impl Shape {
    /// A hull from planes in its own frame (at most [`MAX_PLANES`]), inside the local box
    /// `lo`..`hi`. Tight bounds matter: big loose boxes make every ray test the hull.
    pub(crate) fn hull(c: Vec3, yaw: Yaw, planes: &[Plane], lo: Vec3, hi: Vec3) -> Shape {
        assert!(
            planes.len() <= MAX_PLANES,
            "a hull has at most {MAX_PLANES} planes"
        );
        Shape::Hull {
            c,
            yaw,
            planes: HullPlanes::new(planes),
            lo,
            hi,
        }
    }

    /// An ellipsoid with centre `c`, radii `r` and turn `yaw`.
    pub(crate) fn ellipsoid(c: Vec3, r: Vec3, yaw: Yaw) -> Shape {
        Shape::Ellipsoid {
            c,
            r,
            inv: Vec3::new(1.0 / r.x, 1.0 / r.y, 1.0 / r.z),
            yaw,
        }
    }

    /// The world-space bounding box.
    pub fn bounds(&self) -> Aabb {
        match *self {
            Shape::Box { c, h, yaw } => {
                let (ex, ez) = yaw.extents(h.x, h.z);
                let e = Vec3::new(ex, h.y, ez);
                Aabb {
                    lo: c - e,
                    hi: c + e,
                }
            }
            Shape::Ellipsoid { c, r, yaw, .. } => {
                let (ex, ez) = yaw.extents(r.x, r.z);
                let e = Vec3::new(ex, r.y, ez);
                Aabb {
                    lo: c - e,
                    hi: c + e,
                }
            }
            Shape::Cylinder { base, r, h } | Shape::Cone { base, r, h } => Aabb {
                lo: Vec3::new(base.x - r, base.y, base.z - r),
                hi: Vec3::new(base.x + r, base.y + h, base.z + r),
            },
            Shape::Hull { c, yaw, lo, hi, .. } => {
                let half = (hi - lo) * 0.5;
                let mid = c + yaw.to_world((lo + hi) * 0.5);
                let (ex, ez) = yaw.extents(half.x, half.z);
                let e = Vec3::new(ex, half.y, ez);
                Aabb {
                    lo: mid - e,
                    hi: mid + e,
                }
            }
        }
    }

    /// World boxes that together hold the shape, for the acceleration structure. A hull is
    /// cut into slabs about `piece` metres thick along its longer horizontal axis and each
    /// slab gets the box of its cut polytope's corners: a long sloping hull turned off the
    /// axes (a mountain slope, a roof) fills a small part of its one box, so without this
    /// most rays that test it miss. Other shapes get [`Shape::bounds`], slightly padded.
    pub fn pieces(&self, piece: f32) -> Vec<Aabb> {
        let Shape::Hull {
            c,
            yaw,
            ref planes,
            lo,
            hi,
        } = *self
        else {
            // Padded: a box's f32 entry distance can round a step above the shape's own
            // hit distance on a face that lies in the box's face, and the tree would then
            // skip a shape that ties exactly with the nearest hit.
            let b = self.bounds();
            let lo = [b.lo.x, b.lo.y, b.lo.z].map(f64::from);
            let hi = [b.hi.x, b.hi.y, b.hi.z].map(f64::from);
            return vec![padded_box(lo, hi, 1e-4, 1e-6)];
        };
        let ext = hi - lo;
        let axis = if ext.x >= ext.z { 0 } else { 2 };
        let n = ((ext.axis(axis) / piece).ceil() as usize).clamp(1, 8);
        let hull: Vec<([f64; 3], f64)> = (0..PLANE_SLOTS)
            .map(|i| planes.plane(i))
            .filter(|p| p.n != Vec3::splat(0.0))
            .map(|p| ([p.n.x as f64, p.n.y as f64, p.n.z as f64], p.d as f64))
            .collect();
        let span = |k: usize| lo.axis(axis) as f64 + ext.axis(axis) as f64 * k as f64 / n as f64;
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            let mut ps = hull.clone();
            for a in 0..3 {
                let (l, h) = if a == axis {
                    (span(k), span(k + 1))
                } else {
                    (lo.axis(a) as f64, hi.axis(a) as f64)
                };
                let mut e = [0.0; 3];
                e[a] = 1.0;
                ps.push((e, h));
                e[a] = -1.0;
                ps.push((e, -l));
            }
            let corners = polytope_corners(&ps);
            if corners.is_empty() {
                continue;
            }
            let (cs, sn) = (yaw.c as f64, yaw.s as f64);
            let mut b = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
            for v in corners {
                // `Yaw::to_world`, in f64.
                let w = [
                    c.x as f64 + cs * v[0] + sn * v[2],
                    c.y as f64 + v[1],
                    c.z as f64 - sn * v[0] + cs * v[2],
                ];
                for a in 0..3 {
                    b[0][a] = b[0][a].min(w[a]);
                    b[1][a] = b[1][a].max(w[a]);
                }
            }
            // A margin far above the f32 rounding of the ray tests, so every hit the shape
            // test finds lies inside some piece's box.
            out.push(padded_box(b[0], b[1], 1e-3, 1e-5));
        }
        if out.is_empty() {
            vec![self.bounds()]
        } else {
            out
        }
    }

    /// The nearest intersection with `r` in `(T_MIN, tmax)`.
    #[inline]
    pub fn intersect(&self, r: &Ray, tmax: f32) -> Option<ShapeHit> {
        match *self {
            Shape::Box { c, h, yaw } => {
                let o = yaw.to_local(r.o - c);
                let d = yaw.to_local(r.d);
                box_local(o, d, h, tmax).map(|(t, n)| ShapeHit {
                    t,
                    n: yaw.to_world(n),
                })
            }
            Shape::Ellipsoid { c, inv, yaw, .. } => {
                let o = yaw.to_local(r.o - c);
                let d = yaw.to_local(r.d);
                let os = o.mul_elem(inv);
                let ds = d.mul_elem(inv);
                let t = nearest_root(ds.dot(ds), 2.0 * os.dot(ds), os.dot(os) - 1.0, tmax)?;
                let p = o + d * t;
                let n = p.mul_elem(inv).mul_elem(inv).normalized();
                Some(ShapeHit {
                    t,
                    n: yaw.to_world(n),
                })
            }
            Shape::Cylinder { base, r: rad, h } => cylinder(r, base, rad, h, tmax),
            Shape::Cone { base, r: rad, h } => cone(r, base, rad, h, tmax),
            Shape::Hull {
                c, yaw, ref planes, ..
            } => {
                let o = yaw.to_local(r.o - c);
                let d = yaw.to_local(r.d);
                hull_local(o, d, planes, tmax).map(|(t, n)| ShapeHit {
                    t,
                    n: yaw.to_world(n),
                })
            }
        }
    }
}

impl Shape {
    /// Whether `r` meets the shape in `(T_MIN, tmax)`: exactly `intersect(r, tmax).is_some()`
    /// (same arithmetic for the distance) but without building a world-space normal, for
    /// shadow rays that only ask whether anything is in the way.
    #[inline]
    pub fn hits(&self, r: &Ray, tmax: f32) -> bool {
        match *self {
            Shape::Box { c, h, yaw } => {
                box_local(yaw.to_local(r.o - c), yaw.to_local(r.d), h, tmax).is_some()
            }
            Shape::Ellipsoid { c, inv, yaw, .. } => {
                let o = yaw.to_local(r.o - c);
                let d = yaw.to_local(r.d);
                let os = o.mul_elem(inv);
                let ds = d.mul_elem(inv);
                nearest_root(ds.dot(ds), 2.0 * os.dot(ds), os.dot(os) - 1.0, tmax).is_some()
            }
            Shape::Cylinder { base, r: rad, h } => cylinder(r, base, rad, h, tmax).is_some(),
            Shape::Cone { base, r: rad, h } => cone(r, base, rad, h, tmax).is_some(),
            Shape::Hull {
                c, yaw, ref planes, ..
            } => hull_local(yaw.to_local(r.o - c), yaw.to_local(r.d), planes, tmax).is_some(),
        }
    }
}

/// The box `lo..hi` grown on every side by `abs + rel·|coordinate|`.
fn padded_box(lo: [f64; 3], hi: [f64; 3], abs: f64, rel: f64) -> Aabb {
    let grow = |v: f64, dir: f64| (v + dir * (abs + rel * v.abs())) as f32;
    Aabb {
        lo: Vec3::new(grow(lo[0], -1.0), grow(lo[1], -1.0), grow(lo[2], -1.0)),
        hi: Vec3::new(grow(hi[0], 1.0), grow(hi[1], 1.0), grow(hi[2], 1.0)),
    }
}

/// The corners of the bounded polytope `n·p ≤ d` over `planes`: every point where three
/// planes meet that no plane excludes.
fn polytope_corners(planes: &[([f64; 3], f64)]) -> Vec<[f64; 3]> {
    let det = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
        a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0])
    };
    let mut out = Vec::new();
    for i in 0..planes.len() {
        for j in i + 1..planes.len() {
            for k in j + 1..planes.len() {
                let ((a, da), (b, db), (c, dc)) = (planes[i], planes[j], planes[k]);
                let m = det(a, b, c);
                if m.abs() < 1e-9 {
                    continue;
                }
                // Cramer's rule: column q replaced by the offsets.
                let col = |q: usize| {
                    let r = |mut p: [f64; 3], d: f64| {
                        p[q] = d;
                        p
                    };
                    det(r(a, da), r(b, db), r(c, dc)) / m
                };
                let v = [col(0), col(1), col(2)];
                let inside = planes.iter().all(|&(n, d)| {
                    n[0] * v[0] + n[1] * v[1] + n[2] * v[2] <= d + 1e-6 * (1.0 + d.abs())
                });
                if inside {
                    out.push(v);
                }
            }
        }
    }
    out
}

/// The smaller root of `a t² + b t + c` in `(T_MIN, tmax)`, else the larger one there.
#[inline]
fn nearest_root(a: f32, b: f32, c: f32, tmax: f32) -> Option<f32> {
    if a.abs() < 1e-12 {
        return None;
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    // The numerically stable form avoids cancellation for near-tangent rays.
    let q = -0.5 * (b + b.signum() * sq);
    let (mut t0, mut t1) = (q / a, if q != 0.0 { c / q } else { q / a });
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    if t0 > T_MIN && t0 < tmax {
        Some(t0)
    } else if t1 > T_MIN && t1 < tmax {
        Some(t1)
    } else {
        None
    }
}

/// Slab test against a box centred at the origin; returns the entry distance and normal.
#[inline]
fn box_local(o: Vec3, d: Vec3, h: Vec3, tmax: f32) -> Option<(f32, Vec3)> {
    let mut tn = f32::NEG_INFINITY;
    let mut tf = f32::INFINITY;
    let mut axis = 0;
    let mut sign = 1.0;
    for i in 0..3 {
        let (oi, di, hi) = (o.axis(i), d.axis(i), h.axis(i));
        if di.abs() < 1e-12 {
            if oi.abs() > hi {
                return None;
            }
            continue;
        }
        let inv = 1.0 / di;
        let mut t1 = (-hi - oi) * inv;
        let mut t2 = (hi - oi) * inv;
        let mut s = -1.0;
        if t1 > t2 {
            std::mem::swap(&mut t1, &mut t2);
            s = 1.0;
        }
        if t1 > tn {
            tn = t1;
            axis = i;
            sign = s;
        }
        tf = tf.min(t2);
    }
    if tn > tf || tn <= T_MIN || tn >= tmax {
        return None;
    }
    let mut n = Vec3::splat(0.0);
    match axis {
        0 => n.x = sign,
        1 => n.y = sign,
        _ => n.z = sign,
    }
    Some((tn, n))
}

#[inline]
fn cylinder(r: &Ray, base: Vec3, rad: f32, h: f32, tmax: f32) -> Option<ShapeHit> {
    let ox = r.o.x - base.x;
    let oz = r.o.z - base.z;
    let (dx, dz) = (r.d.x, r.d.z);
    let mut best: Option<ShapeHit> = None;
    let a = dx * dx + dz * dz;
    if a > 1e-12 {
        let b = 2.0 * (ox * dx + oz * dz);
        let c = ox * ox + oz * oz - rad * rad;
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            let t = (-b - disc.sqrt()) / (2.0 * a);
            let y = r.o.y + r.d.y * t - base.y;
            if t > T_MIN && t < tmax && (0.0..=h).contains(&y) {
                let n = Vec3::new(ox + dx * t, 0.0, oz + dz * t) * (1.0 / rad);
                best = Some(ShapeHit { t, n });
            }
        }
    }
    // Top cap (the bottom always rests on something).
    if r.d.y.abs() > 1e-12 {
        let t = (base.y + h - r.o.y) * r.inv.y;
        let lim = best.map_or(tmax, |b| b.t);
        if t > T_MIN && t < lim {
            let px = ox + dx * t;
            let pz = oz + dz * t;
            if px * px + pz * pz <= rad * rad {
                best = Some(ShapeHit {
                    t,
                    n: Vec3::new(0.0, 1.0, 0.0),
                });
            }
        }
    }
    best
}

#[inline]
fn cone(r: &Ray, base: Vec3, rad: f32, h: f32, tmax: f32) -> Option<ShapeHit> {
    let k = rad / h;
    let k2 = k * k;
    let ox = r.o.x - base.x;
    let oz = r.o.z - base.z;
    let top = base.y + h;
    let oy = top - r.o.y;
    let dy = -r.d.y;
    let (dx, dz) = (r.d.x, r.d.z);
    let a = dx * dx + dz * dz - k2 * dy * dy;
    let b = 2.0 * (ox * dx + oz * dz - k2 * oy * dy);
    let c = ox * ox + oz * oz - k2 * oy * oy;
    let mut best: Option<ShapeHit> = None;
    let disc = b * b - 4.0 * a * c;
    if disc >= 0.0 && a.abs() > 1e-12 {
        let sq = disc.sqrt();
        let mut roots = [(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)];
        if roots[0] > roots[1] {
            roots.swap(0, 1);
        }
        for t in roots {
            if t <= T_MIN || t >= tmax {
                continue;
            }
            let y = r.o.y + r.d.y * t;
            // The quadric is a double cone: keep the nappe below the apex.
            if y >= base.y && y <= top {
                let px = ox + dx * t;
                let pz = oz + dz * t;
                let n = Vec3::new(px, k2 * (top - y), pz).normalized();
                best = Some(ShapeHit { t, n });
                break;
            }
        }
    }
    if r.d.y.abs() > 1e-12 {
        let t = (base.y - r.o.y) * r.inv.y;
        let lim = best.map_or(tmax, |b| b.t);
        if t > T_MIN && t < lim {
            let px = ox + dx * t;
            let pz = oz + dz * t;
            if px * px + pz * pz <= rad * rad {
                best = Some(ShapeHit {
                    t,
                    n: Vec3::new(0.0, -1.0, 0.0),
                });
            }
        }
    }
    best
}

/// Clips the ray against every plane; the entry is where the last plane is crossed inward
/// (the first such plane on a tie), the exit where the first is crossed outward.
#[cfg(target_arch = "x86_64")]
#[inline]
fn hull_local(o: Vec3, d: Vec3, planes: &HullPlanes, tmax: f32) -> Option<(f32, Vec3)> {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of the x86_64 baseline; the aligned loads read 4 floats at
    // offsets 0 and 4 of 8-float arrays in a 16-byte-aligned struct.
    unsafe {
        let splat = _mm_set1_ps;
        let (ox, oy, oz) = (splat(o.x), splat(o.y), splat(o.z));
        let (dx, dy, dz) = (splat(d.x), splat(d.y), splat(d.z));
        let zero = _mm_setzero_ps();
        let abs = _mm_castsi128_ps(_mm_set1_epi32(0x7fff_ffff));
        let neg_inf = splat(f32::NEG_INFINITY);
        let pos_inf = splat(f32::INFINITY);
        let select =
            |m: __m128, a: __m128, b: __m128| _mm_or_ps(_mm_and_ps(m, a), _mm_andnot_ps(m, b));
        let mut tn4 = neg_inf;
        let mut tf4 = pos_inf;
        let mut ts = [zero; 2];
        let mut enters = [zero; 2];
        for g in 0..2 {
            let at = |a: &[f32; PLANE_SLOTS]| _mm_load_ps(a.as_ptr().add(4 * g));
            let (nx, ny, nz) = (at(&planes.nx), at(&planes.ny), at(&planes.nz));
            // Same operation order as `Vec3::dot`, so every lane equals the scalar value.
            let dot = |x: __m128, y: __m128, z: __m128| {
                _mm_add_ps(
                    _mm_add_ps(_mm_mul_ps(nx, x), _mm_mul_ps(ny, y)),
                    _mm_mul_ps(nz, z),
                )
            };
            let denom = dot(dx, dy, dz);
            let dist = _mm_sub_ps(at(&planes.d), dot(ox, oy, oz));
            let parallel = _mm_cmplt_ps(_mm_and_ps(denom, abs), splat(1e-12));
            if _mm_movemask_ps(_mm_and_ps(parallel, _mm_cmplt_ps(dist, zero))) != 0 {
                return None;
            }
            let t = _mm_div_ps(dist, denom);
            let enter = _mm_andnot_ps(parallel, _mm_cmplt_ps(denom, zero));
            let exit = _mm_andnot_ps(parallel, _mm_cmpge_ps(denom, zero));
            tn4 = _mm_max_ps(tn4, select(enter, t, neg_inf));
            tf4 = _mm_min_ps(tf4, select(exit, t, pos_inf));
            ts[g] = t;
            enters[g] = enter;
        }
        let tn4 = _mm_max_ps(tn4, _mm_movehl_ps(tn4, tn4));
        let tn = _mm_cvtss_f32(_mm_max_ss(tn4, _mm_shuffle_ps(tn4, tn4, 1)));
        let tf4 = _mm_min_ps(tf4, _mm_movehl_ps(tf4, tf4));
        let tf = _mm_cvtss_f32(_mm_min_ss(tf4, _mm_shuffle_ps(tf4, tf4, 1)));
        let tf = if tmax < tf { tmax } else { tf };
        if !(tn > T_MIN && tn <= tf) {
            return None;
        }
        for g in 0..2 {
            let m = _mm_movemask_ps(_mm_and_ps(enters[g], _mm_cmpeq_ps(ts[g], splat(tn))));
            if m != 0 {
                return Some((tn, planes.plane(4 * g + m.trailing_zeros() as usize).n));
            }
        }
        // Unreachable: `tn` is the largest entering lane's `t`, compared exactly.
        None
    }
}

/// Portable form of [`hull_local`], one plane at a time (also the SIMD form's oracle).
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
#[inline]
fn hull_local_scalar(o: Vec3, d: Vec3, planes: &HullPlanes, tmax: f32) -> Option<(f32, Vec3)> {
    let mut tn = f32::NEG_INFINITY;
    let mut tf = tmax;
    let mut n = Vec3::splat(0.0);
    for p in (0..PLANE_SLOTS).map(|i| planes.plane(i)) {
        let denom = p.n.dot(d);
        let dist = p.d - p.n.dot(o);
        if denom.abs() < 1e-12 {
            if dist < 0.0 {
                return None;
            }
            continue;
        }
        let t = dist / denom;
        if denom < 0.0 {
            if t > tn {
                tn = t;
                n = p.n;
            }
        } else if t < tf {
            tf = t;
        }
        if tn > tf {
            return None;
        }
    }
    (tn > T_MIN && tn <= tf).then_some((tn, n))
}

#[cfg(not(target_arch = "x86_64"))]
use hull_local_scalar as hull_local;

/// A test slope: a wedge 12 m wide (local x 0..12) rising to 5 m, 4 m long (z −2..2).
#[cfg(test)]
pub(crate) fn slope_planes() -> [Plane; 5] {
    [
        Plane::through(Vec3::new(0.0, -1.0, 0.0), Vec3::splat(0.0)),
        Plane::through(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, 2.0)),
        Plane::through(Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.0, 0.0, -2.0)),
        Plane::through(Vec3::new(1.0, 0.0, 0.0), Vec3::new(12.0, 0.0, 0.0)),
        Plane::through(Vec3::new(-5.0, 12.0, 0.0), Vec3::splat(0.0)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f32; 3], d: [f32; 3]) -> Ray {
        Ray::new(Vec3::new(o[0], o[1], o[2]), Vec3::new(d[0], d[1], d[2]))
    }

    #[test]
    fn box_face_distance_and_normal() {
        let b = Shape::Box {
            c: Vec3::new(0.0, 1.0, 5.0),
            h: Vec3::new(1.0, 1.0, 0.5),
            yaw: Yaw::ZERO,
        };
        let h = b
            .intersect(&ray([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]), 100.0)
            .unwrap();
        assert!((h.t - 4.5).abs() < 1e-5);
        assert_eq!(h.n, Vec3::new(0.0, 0.0, -1.0));
        assert!(
            b.intersect(&ray([0.0, 1.0, 0.0], [0.0, 0.0, -1.0]), 100.0)
                .is_none()
        );
        // A turned box: 45° puts a vertical edge towards the ray, √2·0.5 closer than the centre.
        let b = Shape::Box {
            c: Vec3::new(0.0, 1.0, 5.0),
            h: Vec3::new(0.5, 1.0, 0.5),
            yaw: Yaw::new(std::f32::consts::FRAC_PI_4),
        };
        let h = b
            .intersect(&ray([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]), 100.0)
            .unwrap();
        assert!((h.t - (5.0 - 0.5 * 2f32.sqrt())).abs() < 1e-4, "{}", h.t);
        let bb = b.bounds();
        assert!((bb.hi.x - 0.5 * 2f32.sqrt()).abs() < 1e-5);
    }

    #[test]
    fn round_shapes() {
        let s = Shape::ellipsoid(
            Vec3::new(0.0, 0.0, 10.0),
            Vec3::new(2.0, 1.0, 3.0),
            Yaw::ZERO,
        );
        let h = s
            .intersect(&ray([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]), 100.0)
            .unwrap();
        assert!((h.t - 7.0).abs() < 1e-4);
        let cyl = Shape::Cylinder {
            base: Vec3::new(0.0, 0.0, 4.0),
            r: 0.5,
            h: 2.0,
        };
        let h = cyl
            .intersect(&ray([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]), 100.0)
            .unwrap();
        assert!((h.t - 3.5).abs() < 1e-4);
        assert!(
            cyl.intersect(&ray([0.0, 2.5, 0.0], [0.0, 0.0, 1.0]), 100.0)
                .is_none()
        );
        let cone = Shape::Cone {
            base: Vec3::new(0.0, 0.0, 4.0),
            r: 1.0,
            h: 2.0,
        };
        // At height 1 the radius is 0.5.
        let h = cone
            .intersect(&ray([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]), 100.0)
            .unwrap();
        assert!((h.t - 3.5).abs() < 1e-4, "{}", h.t);
        assert!(
            cone.intersect(&ray([0.0, 2.5, 0.0], [0.0, 0.0, 1.0]), 100.0)
                .is_none()
        );
    }

    #[test]
    fn hull_test_four_planes_at_once_matches_one_at_a_time() {
        let mut rng = super::super::rng::Rng::new(11);
        let mut hits = 0;
        for _ in 0..400 {
            let count = rng.int(1, MAX_PLANES as u32) as usize;
            let planes: Vec<Plane> = (0..count)
                .map(|_| {
                    let n = Vec3::new(
                        rng.range(-1.0, 1.0),
                        rng.range(-1.0, 1.0),
                        rng.range(-1.0, 1.0),
                    );
                    // Some planes exactly level, so the level rays below run parallel to them.
                    let n = if rng.chance(0.3) {
                        Vec3::new(0.0, n.y, 0.0)
                    } else {
                        n
                    };
                    Plane::through(
                        n,
                        Vec3::new(
                            rng.range(-1.0, 1.0),
                            rng.range(0.0, 1.0),
                            rng.range(-1.0, 1.0),
                        ),
                    )
                })
                .collect();
            let hp = HullPlanes::new(&planes);
            for _ in 0..50 {
                let o = Vec3::new(
                    rng.range(-4.0, 4.0),
                    rng.range(-1.0, 3.0),
                    rng.range(-4.0, 4.0),
                );
                let mut d = Vec3::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                );
                if rng.chance(0.2) {
                    d.y = 0.0;
                }
                let d = d.normalized();
                let tmax = rng.range(0.5, 20.0);
                let fast = hull_local(o, d, &hp, tmax);
                let slow = hull_local_scalar(o, d, &hp, tmax);
                assert_eq!(
                    fast.map(|(t, n)| (t.to_bits(), n)),
                    slow.map(|(t, n)| (t.to_bits(), n))
                );
                hits += usize::from(fast.is_some());
            }
        }
        // Enough hits and misses that both paths were exercised.
        assert!((1000..19000).contains(&hits), "{hits}");
    }

    #[test]
    fn hull_pieces_hold_the_hull_and_are_tighter() {
        // A turned mountain-slope wedge: 12 m wide, rising to 5 m, 4 m long.
        let planes = slope_planes();
        let (lo, hi) = (Vec3::new(0.0, 0.0, -2.0), Vec3::new(12.0, 5.0, 2.0));
        let yaw = Yaw::new(0.7);
        let c = Vec3::new(3.0, 0.0, 9.0);
        let w = Shape::hull(c, yaw, &planes, lo, hi);
        let pieces = w.pieces(2.0);
        assert_eq!(pieces.len(), 6);
        let volume = |b: &Aabb| {
            let e = b.hi - b.lo;
            e.x * e.y * e.z
        };
        let total: f32 = pieces.iter().map(volume).sum();
        assert!(
            total < 0.5 * volume(&w.bounds()),
            "{total} vs {}",
            volume(&w.bounds())
        );
        let mut rng = super::super::rng::Rng::new(2);
        let mut inside = 0;
        while inside < 3000 {
            let p = Vec3::new(
                rng.range(0.0, 12.0),
                rng.range(0.0, 5.0),
                rng.range(-2.0, 2.0),
            );
            if planes.iter().any(|q| q.n.dot(p) > q.d) {
                continue;
            }
            inside += 1;
            let wp = c + yaw.to_world(p);
            let held = pieces
                .iter()
                .any(|b| (0..3).all(|a| b.lo.axis(a) <= wp.axis(a) && wp.axis(a) <= b.hi.axis(a)));
            assert!(held, "{p:?} → {wp:?} is in no piece");
        }
        // Other shapes keep their one box, a little larger.
        let b = Shape::Box {
            c,
            h: Vec3::splat(1.0),
            yaw,
        };
        let (one, bounds) = (b.pieces(2.0), b.bounds());
        assert_eq!(one.len(), 1);
        assert!((0..3).all(|a| one[0].lo.axis(a) < bounds.lo.axis(a)
            && one[0].hi.axis(a) > bounds.hi.axis(a)
            && one[0].hi.axis(a) - bounds.hi.axis(a) < 1e-3));
    }

    #[test]
    fn hull_wedge() {
        // A ramp rising along +z from height 0 at z=0 to 1 at z=2, 1 m wide.
        let planes = [
            Plane::through(Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.5, 0.0, 0.0)),
            Plane::through(Vec3::new(-1.0, 0.0, 0.0), Vec3::new(-0.5, 0.0, 0.0)),
            Plane::through(Vec3::new(0.0, -1.0, 0.0), Vec3::splat(0.0)),
            Plane::through(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.0, 0.0, 2.0)),
            Plane::through(Vec3::new(0.0, 2.0, -1.0), Vec3::splat(0.0)),
        ];
        let w = Shape::hull(
            Vec3::new(0.0, 0.0, 3.0),
            Yaw::ZERO,
            &planes,
            Vec3::new(-0.5, 0.0, 0.0),
            Vec3::new(0.5, 1.0, 2.0),
        );
        let h = w
            .intersect(&ray([0.0, 0.5, 0.0], [0.0, 0.0, 1.0]), 100.0)
            .unwrap();
        // The slope is at height 0.5 where z = 1 (local), i.e. 4 m from the ray origin.
        assert!((h.t - 4.0).abs() < 1e-4, "{}", h.t);
        assert!(h.n.y > 0.0 && h.n.z < 0.0);
    }
}

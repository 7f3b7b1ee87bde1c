//! The scene model: shapes with materials, the ground plane, sky and sun, and the queries
//! the renderer asks of them (nearest hit, sunlight blocked or not).

use super::bvh::Bvh;
use super::class::{ObjectClass, Tag};
use super::geometry::{Ray, Shape};
use super::material::vnoise_flat;
use super::material::{Material, srgb};
use super::math::{Vec3, smoothstep};

/// Rays stop here: beyond it everything is sky (and fog has long hidden it).
pub(crate) const FAR: f32 = 400.0;

/// Thickness of the slabs a hull is cut into for the acceleration structure (metres).
const PIECE: f32 = 2.0;

/// One object: a shape and an index into the scene's materials.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// Geometry.
    pub shape: Shape,
    /// Material index.
    pub(crate) material: u16,
}

/// The ground plane `y = 0`: two blended surface colours and a worn path along the route.
#[derive(Debug, Clone, PartialEq)]
pub struct Ground {
    /// Main colour (linear).
    pub base: Vec3,
    /// Second colour, blended in large patches.
    pub patches: Vec3,
    /// Size of the patches in metres.
    pub(crate) patch_size: f32,
    /// Colour of the path.
    pub path: Vec3,
    /// Half width of the path in metres (0: no path).
    pub(crate) path_half: f32,
    /// The path's centre line (x, z), in order.
    pub(crate) path_line: Vec<(f32, f32)>,
    /// Gravel or clod speckle strength, 0 to 1.
    pub(crate) grain: f32,
    /// Spacing of soil furrows parallel to the first path leg (0: none).
    pub(crate) furrows: f32,
}

impl Ground {
    /// A plain ground of one colour.
    pub fn plain(c: Vec3) -> Ground {
        Ground {
            base: c,
            patches: c,
            patch_size: 4.0,
            path: c,
            path_half: 0.0,
            path_line: Vec::new(),
            grain: 0.0,
            furrows: 0.0,
        }
    }

    /// Distance from (x, z) to the path's centre line.
    pub(crate) fn path_distance(&self, x: f32, z: f32) -> f32 {
        // Squared distances, one square root at the end: sqrt is monotonic and correctly
        // rounded, so the minimum is the same.
        let mut best = f32::INFINITY;
        for w in self.path_line.windows(2) {
            let (ax, az) = w[0];
            let (bx, bz) = w[1];
            let (dx, dz) = (bx - ax, bz - az);
            let l2 = dx * dx + dz * dz;
            let t = if l2 > 0.0 {
                (((x - ax) * dx + (z - az) * dz) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (px, pz) = (ax + dx * t - x, az + dz * t - z);
            best = best.min(px * px + pz * pz);
        }
        if self.path_line.len() == 1 {
            let (ax, az) = self.path_line[0];
            best = (x - ax).powi(2) + (z - az).powi(2);
        }
        best.sqrt()
    }

    /// Ground colour at (x, z) seen from `dist` metres.
    pub(crate) fn albedo(&self, x: f32, z: f32, dist: f32) -> Vec3 {
        let fine = 1.0 - smoothstep(3.0, 12.0, dist);
        let k = 1.0 / self.patch_size;
        let m = smoothstep(0.35, 0.65, vnoise_flat(x * k, z * k));
        let mut c = self.base.lerp(self.patches, m);
        c = c * (0.85 + 0.3 * vnoise_flat(x * 0.9, z * 0.9));
        if self.furrows > 0.0 && self.path_line.len() >= 2 {
            let (ax, az) = self.path_line[0];
            let (bx, bz) = self.path_line[1];
            let len = ((bx - ax).powi(2) + (bz - az).powi(2)).sqrt().max(1e-6);
            let lateral = ((x - ax) * (bz - az) - (z - az) * (bx - ax)) / len;
            let f = (lateral / self.furrows).rem_euclid(1.0);
            let ridge = 0.5 + 0.5 * (f * std::f32::consts::TAU).cos();
            c = c
                * (0.8
                    + 0.3 * (1.0 - smoothstep(6.0, 25.0, dist)) * ridge
                    + 0.15 * smoothstep(6.0, 25.0, dist));
        }
        if self.path_half > 0.0 {
            let d = self.path_distance(x, z);
            let edge = vnoise_flat(x * 1.5, z * 1.5) * 0.35;
            let w = 1.0
                - smoothstep(
                    self.path_half - 0.15 + edge,
                    self.path_half + 0.25 + edge,
                    d,
                );
            c = c.lerp(self.path * (0.9 + 0.2 * vnoise_flat(x * 2.5, z * 2.5)), w);
        }
        if self.grain > 0.0 && fine > 0.0 {
            let g = vnoise_flat(x * 14.0, z * 14.0) - 0.5;
            c = c * (1.0 + self.grain * fine * g);
        }
        c
    }
}

/// Sky colours, sun and haze.
#[derive(Debug, Clone, PartialEq)]
pub struct Sky {
    /// Colour overhead (linear).
    pub(crate) zenith: Vec3,
    /// Colour at the horizon; also the fog colour.
    pub horizon: Vec3,
    /// Unit vector towards the sun.
    pub sun: Vec3,
    /// Sunlight colour and strength.
    pub(crate) sun_color: Vec3,
    /// Skylight (ambient) colour and strength.
    pub(crate) ambient: Vec3,
    /// Cloud cover 0 to 1.
    pub(crate) clouds: f32,
    /// Fog density per metre (fraction of light lost ≈ 1 − exp(−density·distance)).
    pub(crate) fog: f32,
}

impl Default for Sky {
    fn default() -> Self {
        Sky {
            zenith: srgb(0.36, 0.56, 0.86),
            horizon: srgb(0.78, 0.85, 0.92),
            sun: Vec3::new(0.45, 0.7, 0.35).normalized(),
            sun_color: Vec3::new(1.05, 0.98, 0.88),
            ambient: Vec3::new(0.42, 0.46, 0.52),
            clouds: 0.4,
            fog: 0.008,
        }
    }
}

impl Sky {
    /// The sky colour seen along unit direction `d`.
    pub fn color(&self, d: Vec3) -> Vec3 {
        let up = d.y.max(0.0);
        let mut c = self
            .horizon
            .lerp(self.zenith, smoothstep(0.0, 0.55, up).sqrt());
        if self.clouds > 0.0 && d.y > 0.02 {
            // Clouds on a plane 1 km up, seen in perspective.
            let s = 1.0 / d.y;
            let q = Vec3::new(d.x * s * 0.6, 0.0, d.z * s * 0.6);
            let v = 0.65 * vnoise_flat(q.x, q.z) + 0.35 * vnoise_flat(q.x * 2.7, q.z * 2.7);
            let cover = smoothstep(1.0 - self.clouds, 1.05 - self.clouds * 0.6, v)
                * smoothstep(0.02, 0.2, d.y);
            c = c.lerp(srgb(0.97, 0.97, 0.98), cover * 0.9);
        }
        let glow = d.dot(self.sun).max(0.0);
        let g2 = glow * glow;
        let g8 = g2 * g2 * g2 * g2;
        c + self.sun_color * (0.25 * g8 * g8)
    }
}

/// Everything the renderer needs.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Objects, indexed by the BVH.
    pub objects: Vec<Object>,
    /// Materials, indexed by `Object::material`.
    pub(crate) materials: Vec<Material>,
    /// Ground plane.
    pub ground: Ground,
    /// Sky and lighting.
    pub sky: Sky,
    /// Class and target flag of each object, by index (label maps).
    pub tags: Vec<Tag>,
    /// Built at the first ray: a reader that needs the episode's text or cached frames
    /// only (the misalignment finder on a summarised run) never pays for it.
    accel: std::sync::OnceLock<Accel>,
}

/// The acceleration structure, and the objects' shapes in BVH leaf order, so a leaf's
/// shapes sit side by side in memory.
#[derive(Debug, Clone)]
struct Accel {
    bvh: Bvh,
    packed: Vec<Packed>,
}

/// A shape as traversal reads it: its index in `Scene::objects` and whether its material
/// casts shadows (saving a material lookup per shadow-ray test).
#[derive(Debug, Clone)]
struct Packed {
    shape: Shape,
    index: u32,
    casts_shadow: bool,
}

/// What a ray met.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Surface {
    /// An object, by index.
    Object(u32),
    /// The ground plane.
    Ground,
}

/// A ray's nearest hit.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Distance along the (unit) ray.
    pub t: f32,
    /// Unit normal.
    pub n: Vec3,
    /// What was hit.
    pub surface: Surface,
}

impl Scene {
    /// A scene of `objects`; its acceleration structure is built at the first ray.
    pub fn new(objects: Vec<Object>, materials: Vec<Material>, ground: Ground, sky: Sky) -> Scene {
        Scene {
            tags: vec![Tag::default(); objects.len()],
            objects,
            materials,
            ground,
            sky,
            accel: std::sync::OnceLock::new(),
        }
    }

    fn accel(&self) -> &Accel {
        self.accel.get_or_init(|| self.build())
    }

    fn build(&self) -> Accel {
        let (objects, materials) = (&self.objects, &self.materials);
        // One entry per piece: a shape cut into several tight boxes is listed once per box
        // (testing it twice finds the same distance, and only a nearer hit or a tie with a
        // higher index replaces the best).
        let (owner, bounds): (Vec<u32>, Vec<_>) = objects
            .iter()
            .enumerate()
            .flat_map(|(i, o)| {
                o.shape
                    .pieces(PIECE)
                    .into_iter()
                    .map(move |b| (i as u32, b))
            })
            .unzip();
        let bvh = Bvh::build(&bounds);
        let packed = bvh
            .order()
            .iter()
            .map(|&k| {
                let i = owner[k as usize];
                let o = &objects[i as usize];
                Packed {
                    shape: o.shape.clone(),
                    index: i,
                    casts_shadow: materials[o.material as usize].casts_shadow,
                }
            })
            .collect();
        Accel { bvh, packed }
    }

    /// The nearest surface along `r` within `FAR`, if any (the ground counts).
    #[inline]
    pub fn intersect(&self, r: &Ray) -> Option<Hit> {
        let mut tmax = FAR;
        let mut ground = false;
        if r.d.y < -1e-7 && r.o.y > 0.0 {
            let tg = -r.o.y / r.d.y;
            if tg < tmax {
                tmax = tg;
                ground = true;
            }
        }
        let mut best: Option<(u32, Vec3)> = None;
        let Accel { bvh, packed } = self.accel();
        let t = bvh.traverse(r, tmax, |k, tmax| {
            let o = &packed[k as usize];
            // Hits at exactly `tmax` count too: an exact tie (coincident faces) goes to the
            // lower object index, so a frame does not depend on the order the tree visits
            // shapes in. An object never wins a tie with the ground.
            if let Some(h) = o.shape.intersect(r, just_above(tmax))
                && (h.t < tmax || (h.t == tmax && best.is_some_and(|(i, _)| o.index < i)))
            {
                best = Some((o.index, h.n));
                return Some(h.t);
            }
            Some(tmax)
        });
        match best {
            Some((i, n)) => Some(Hit {
                t,
                n,
                surface: Surface::Object(i),
            }),
            None if ground => Some(Hit {
                t: tmax,
                n: Vec3::new(0.0, 1.0, 0.0),
                surface: Surface::Ground,
            }),
            None => None,
        }
    }

    /// True when a shadow-casting object lies along `r` within `tmax`.
    #[inline]
    pub fn occluded(&self, r: &Ray, tmax: f32) -> bool {
        let mut hit = false;
        let Accel { bvh, packed } = self.accel();
        bvh.traverse(r, tmax, |k, tmax| {
            let o = &packed[k as usize];
            if o.casts_shadow && o.shape.hits(r, tmax) {
                hit = true;
                None
            } else {
                Some(tmax)
            }
        });
        hit
    }
}

/// The next float above a positive finite `t` (`f32::next_up`, newer than our MSRV).
#[inline]
fn just_above(t: f32) -> f32 {
    f32::from_bits(t.to_bits() + 1)
}

/// Collects materials and objects while a scene generator runs.
#[derive(Debug, Default)]
pub(crate) struct SceneBuilder {
    /// Objects so far.
    pub objects: Vec<Object>,
    /// Materials so far.
    pub(crate) materials: Vec<Material>,
    /// Tags of the objects so far (classed after they are added, so classing never
    /// touches geometry, materials or the random draws: frames stay byte for byte).
    pub tags: Vec<Tag>,
}

impl SceneBuilder {
    /// Registers a material and returns its index.
    pub(crate) fn material(&mut self, m: Material) -> u16 {
        self.materials.push(m);
        (self.materials.len() - 1) as u16
    }

    /// Adds an object.
    pub fn add(&mut self, shape: Shape, material: u16) {
        self.objects.push(Object { shape, material });
        self.tags.push(Tag::default());
    }

    /// The number of objects so far: where the next one's index starts.
    pub fn mark(&self) -> usize {
        self.objects.len()
    }

    /// Classes the objects added since `start`.
    pub(crate) fn class_from(&mut self, start: usize, class: ObjectClass) {
        for t in self.tags.iter_mut().skip(start) {
            t.class = class;
        }
    }

    /// Marks the objects added since `start` as the instruction's target.
    pub(crate) fn target_from(&mut self, start: usize) {
        for t in self.tags.iter_mut().skip(start) {
            t.target = true;
        }
    }

    /// Finishes the scene.
    pub fn finish(self, ground: Ground, sky: Sky) -> Scene {
        let mut scene = Scene::new(self.objects, self.materials, ground, sky);
        scene.tags = self.tags;
        scene
    }
}

#[cfg(test)]
mod tests {
    use super::super::geometry::Yaw;
    use super::super::rng::Rng;
    use super::*;

    /// Many boxes, some in exactly coincident pairs, and turned sloping hulls (cut into
    /// pieces for the tree).
    fn crowded() -> Scene {
        let mut rng = Rng::new(21);
        let mut b = SceneBuilder::default();
        let m = b.material(Material::new(
            srgb(0.5, 0.5, 0.5),
            super::super::material::Tex::Plain,
        ));
        for _ in 0..150 {
            let c = Vec3::new(
                rng.range(-15.0, 15.0),
                rng.range(0.2, 2.0),
                rng.range(2.0, 40.0),
            );
            let h = Vec3::splat(rng.range(0.1, 0.7));
            let yaw = Yaw::new(rng.range(0.0, 3.0));
            b.add(Shape::Box { c, h, yaw }, m);
        }
        for k in 0..40 {
            // A box, then a smaller one (nearer centre, so the tree tends to visit it first)
            // whose front face lies in the same plane z = z0: rays from z = 0 meet both at
            // exactly t = z0 / d.z, and the first (lower index) must win.
            let z0 = (4 + k % 20) as f32;
            let (x, y) = (rng.range(-6.0, 6.0), rng.range(0.6, 1.5));
            let h = Vec3::new(0.6, 0.5, 0.5);
            b.add(
                Shape::Box {
                    c: Vec3::new(x, y, z0 + 0.5),
                    h,
                    yaw: Yaw::ZERO,
                },
                m,
            );
            b.add(
                Shape::Box {
                    c: Vec3::new(x, y, z0 + 0.25),
                    h: h * 0.5,
                    yaw: Yaw::ZERO,
                },
                m,
            );
        }
        for k in 0..6 {
            let planes = super::super::geometry::slope_planes();
            b.add(
                Shape::hull(
                    Vec3::new(3.0 * k as f32 - 8.0, 0.0, 10.0 + 4.0 * k as f32),
                    Yaw::new(0.3 + 0.4 * k as f32),
                    &planes,
                    Vec3::new(0.0, 0.0, -2.0),
                    Vec3::new(12.0, 5.0, 2.0),
                ),
                m,
            );
        }
        b.finish(Ground::plain(srgb(0.4, 0.4, 0.4)), Sky::default())
    }

    /// The nearest hit by testing every object: ties to the lowest index, never over the
    /// ground.
    fn brute(scene: &Scene, r: &Ray) -> Option<(f32, Surface)> {
        let ground = (r.d.y < -1e-7 && r.o.y > 0.0).then(|| -r.o.y / r.d.y);
        let mut best: Option<(f32, Surface)> =
            ground.filter(|&t| t < FAR).map(|t| (t, Surface::Ground));
        let limit = best.map_or(FAR, |(t, _)| t);
        for (i, o) in scene.objects.iter().enumerate() {
            if let Some(h) = o.shape.intersect(r, limit)
                && best.is_none_or(|(t, _)| h.t < t)
            {
                best = Some((h.t, Surface::Object(i as u32)));
            }
        }
        best
    }

    #[test]
    fn nearest_hits_and_ties_do_not_depend_on_the_tree() {
        let scene = crowded();
        let mut rng = Rng::new(5);
        let (mut objects, mut twins) = (0, 0);
        for _ in 0..4000 {
            let o = Vec3::new(rng.range(-3.0, 3.0), rng.range(0.3, 4.0), 0.0);
            let d = Vec3::new(rng.range(-0.8, 0.8), rng.range(-0.4, 0.3), 1.0);
            let r = Ray::new(o, d);
            let want = brute(&scene, &r);
            let got = scene.intersect(&r).map(|h| (h.t, h.surface));
            assert_eq!(got, want, "ray {o:?} {d:?}");
            if let Some((t, Surface::Object(i))) = got {
                objects += 1;
                // A pair's first box won a tie with the second.
                let second = scene.objects.get(i as usize + 1);
                twins += usize::from(
                    second.is_some_and(|o| o.shape.intersect(&r, FAR).is_some_and(|h| h.t == t)),
                );
            }
        }
        // The rays met objects, and exact ties (the lower index must win) among them.
        assert!(objects > 1000 && twins > 50, "{objects} {twins}");
    }
}

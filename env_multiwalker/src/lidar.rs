//! The 10-ray lidar (reference 2.8): rays from the hull origin, fixed in the
//! world frame from straight down (k = 0) to 1.35 rad toward +x, reporting
//! the nearest hit's fraction of `LIDAR_RANGE`, 1 when nothing is hit.
//!
//! Box2D's ray cast skips the package (category 4) and any polygon that
//! contains the ray's start, and sees the terrain and every walker's parts,
//! its own legs included. The rays are cast shape by shape rather than
//! through rapier's broad phase, whose tree is only refreshed inside a step
//! (the reset observation comes before any step); the terrain is a grid in
//! x, so only the segments under a ray are tried, with parry's segment cast
//! inlined ([`segment_hit`]), and a walker's own hull, which holds the rays'
//! start, is not tried at all. Every reading is parry's, bit for bit.

use rapier2d::prelude::*;

use crate::consts::{LIDAR_RANGE, N_LIDAR, TERRAIN_STEP};
use crate::physics;

/// How far a walker's parts reach from its hull origin: the hull's half
/// width (1.13 m) or the legs' length below the hip (2.27 m), with margin.
const WALKER_REACH: f64 = 3.5;

/// Ray k's direction, its full length `LIDAR_RANGE`.
pub fn direction(k: usize) -> (f64, f64) {
    DIRECTIONS.get_or_init(|| std::array::from_fn(computed_direction))[k]
}

/// The directions, worked out once: every step's scans take 33 of them.
static DIRECTIONS: std::sync::OnceLock<[(f64, f64); N_LIDAR]> = std::sync::OnceLock::new();

fn computed_direction(k: usize) -> (f64, f64) {
    let a = 1.5 * k as f64 / 10.0;
    (a.sin() * LIDAR_RANGE, -a.cos() * LIDAR_RANGE)
}

/// One walker's last scan: where its rays started and how far along each
/// the nearest hit lies. The renderer draws the rays from it, as the
/// reference draws its callbacks' `p1` and `p2` from the last observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scan {
    pub origin: (f64, f64),
    pub fractions: [f64; N_LIDAR],
}

impl Scan {
    /// Where ray k ends: its hit, or its full length when it hit nothing.
    pub fn end(&self, k: usize) -> (f64, f64) {
        let (dx, dy) = direction(k);
        let f = self.fractions[k];
        (self.origin.0 + f * dx, self.origin.1 + f * dy)
    }
}

/// What the rays can hit: the terrain segments (segment i from point i to
/// i + 1, in world coordinates: their body sits at the origin) and the
/// parts of the walkers still in the world ([`walker_parts`]).
pub struct Scene<'a> {
    pub terrain: &'a [Segment],
    pub walkers: &'a [Part<'a>],
}

/// One walker part as this step's rays see it: its shape where it is, its
/// box (a ray that misses the box misses the shape, and the box test is
/// far cheaper than the shape's cast), its walker and that walker's hull x
/// (for culling whole walkers).
pub struct Part<'a> {
    pub hull_x: f64,
    walker: usize,
    shape: PartShape<'a>,
    pose: Pose,
    bounds: Aabb,
}

/// A part's shape, the boxes (the legs) kept concrete so that their cast
/// is parry's own box cast without the dynamic dispatch.
enum PartShape<'a> {
    /// A walker's hull: a polygon around its own hull origin, so its own
    /// rays start inside it and never report it.
    Hull(&'a dyn Shape),
    Cuboid(Cuboid),
    Other(&'a dyn Shape),
}

/// How much a part's box is widened: enough that rounding in the box test
/// cannot reject a ray the shape's own cast would report.
const BOUNDS_MARGIN: f32 = 1e-3;

/// Every part of the given walkers (each with its index and its hull's x,
/// the hull's collider first), posed once for all the scans of a step.
pub fn walker_parts<'a>(
    world: &'a PhysicsWorld,
    walkers: impl IntoIterator<Item = (usize, f64, [ColliderHandle; 5])>,
) -> Vec<Part<'a>> {
    walkers
        .into_iter()
        .flat_map(|(walker, hull_x, colliders)| {
            colliders
                .into_iter()
                .enumerate()
                .map(move |(k, h)| (walker, hull_x, k == 0, h))
        })
        .filter_map(|(walker, hull_x, is_hull, h)| {
            let collider = world.colliders.get(h)?;
            let pose = physics::collider_pose(world, collider)?;
            let shape = collider.shape();
            let bounds = shape.compute_aabb(&pose).loosened(BOUNDS_MARGIN);
            let shape = match shape.as_cuboid() {
                _ if is_hull => PartShape::Hull(shape),
                Some(cuboid) => PartShape::Cuboid(*cuboid),
                None => PartShape::Other(shape),
            };
            Some(Part {
                hull_x,
                walker,
                shape,
                pose,
                bounds,
            })
        })
        .collect()
}

/// One ray with what the box test wants of it precomputed: its reciprocal
/// direction and its own bounding box.
struct Beam {
    ray: Ray,
    inv_dir: Vector,
    mins: Vector,
    maxs: Vector,
}

impl Beam {
    fn new(ray: Ray) -> Beam {
        let end = ray.origin + ray.dir;
        Beam {
            inv_dir: Vector::new(1.0 / ray.dir.x, 1.0 / ray.dir.y),
            mins: ray.origin.min(end),
            maxs: ray.origin.max(end),
            ray,
        }
    }

    /// Whether the ray (its full length) can meet `aabb`: the slab test
    /// with the divisions done once per ray. It only culls, so rounding
    /// need not match parry's; the boxes carry `BOUNDS_MARGIN` for it.
    fn may_hit(&self, aabb: &Aabb) -> bool {
        if self.mins.x > aabb.maxs.x
            || self.maxs.x < aabb.mins.x
            || self.mins.y > aabb.maxs.y
            || self.maxs.y < aabb.mins.y
        {
            return false;
        }
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        for (o, inv, lo, hi) in [
            (self.ray.origin.x, self.inv_dir.x, aabb.mins.x, aabb.maxs.x),
            (self.ray.origin.y, self.inv_dir.y, aabb.mins.y, aabb.maxs.y),
        ] {
            // A zero direction component (the vertical ray's x) gives an
            // infinite reciprocal; the bounding boxes above already
            // decided that axis.
            if inv.is_finite() {
                let (a, b) = ((lo - o) * inv, (hi - o) * inv);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
        }
        t0 <= t1
    }
}

fn part_hit(part: &Part<'_>, own: usize, beam: &Beam) -> Option<f32> {
    // A walker's rays start inside its own hull, which the solid cast
    // below would read as 0, a hit Box2D does not report.
    if matches!(part.shape, PartShape::Hull(_)) && part.walker == own {
        return None;
    }
    if !beam.may_hit(&part.bounds) {
        return None;
    }
    let ray = &beam.ray;
    let toi = match part.shape {
        PartShape::Cuboid(cuboid) => cuboid.cast_ray(&part.pose, ray, 1.0, true)?,
        PartShape::Hull(shape) | PartShape::Other(shape) => {
            shape.cast_ray(&part.pose, ray, 1.0, true)?
        }
    };
    // solid: a start inside a shape reads 0, which Box2D does not report.
    (toi > 0.0).then_some(toi)
}

/// Parry's 2-D ray-segment cast (`Segment::cast_local_ray`, solid, up to
/// the ray's full length) with the same operations in the same order, so
/// the same bits, but without the normal it normalizes and then drops. Rays
/// near parallel to the segment (where parry's collinearity tests decide)
/// go to parry's own cast.
pub fn segment_hit(segment: &Segment, ray: &Ray) -> Option<f32> {
    let d = segment.b - segment.a;
    let r = ray.origin - segment.a;
    let a = ray.dir.length_squared();
    let e = d.length_squared();
    let b = ray.dir.dot(d);
    let (ae, bb) = (a * e, b * b);
    let denom = ae - bb;
    // Far from parallel: parry's `denom <= eps || ulps_eq!(ae, bb)` is false
    // and it takes the general branch below.
    if !(a > NEAR_PARALLEL && e > NEAR_PARALLEL && denom > NEAR_PARALLEL * ae) {
        let toi = segment.cast_local_ray(ray, 1.0, true)?;
        return (toi > 0.0).then_some(toi);
    }
    let f = d.dot(r);
    let c = ray.dir.dot(r);
    let s = (b * f - c * e) / denom;
    if !(0.0..=1.0).contains(&s) {
        return None;
    }
    let t = (b * s + f) / e;
    // s = 0 (a start on the segment) reads as no hit, as for every shape.
    ((0.0..=1.0).contains(&t) && s > 0.0).then_some(s)
}

/// Where [`segment_hit`] leaves the ray to parry: `sin^2` of the angle
/// between ray and segment below this, or either of them this short
/// (squared). Far above parry's own thresholds (`f32::EPSILON`, 4 ulps).
const NEAR_PARALLEL: f32 = 1e-4;

/// The segments a ray spanning `[x0, x1]` in x can hit: those whose x range
/// overlaps it, with a margin far above rounding.
fn terrain_under(terrain: &[Segment], x0: f64, x1: f64) -> &[Segment] {
    const MARGIN: f64 = 1e-3;
    let first = ((x0 - MARGIN) / TERRAIN_STEP).floor().max(0.0) as usize;
    let last = ((x1 + MARGIN) / TERRAIN_STEP).floor().max(0.0) as usize;
    terrain
        .get(first.min(terrain.len())..(last + 1).min(terrain.len()))
        .unwrap_or(&[])
}

/// The 10 fractions for walker `own`'s rays, started at `origin` (its hull
/// origin).
pub fn scan(scene: &Scene<'_>, own: usize, origin: (f64, f64)) -> [f64; N_LIDAR] {
    let mut out = [1.0f64; N_LIDAR];
    let far_x = origin.0 + direction(N_LIDAR - 1).0;
    let near =
        |p: &&Part<'_>| p.hull_x > origin.0 - WALKER_REACH && p.hull_x < far_x + WALKER_REACH;
    for (k, fraction) in out.iter_mut().enumerate() {
        let (dx, dy) = direction(k);
        let ray = Ray::new(
            Vector::new(origin.0 as f32, origin.1 as f32),
            Vector::new(dx as f32, dy as f32),
        );
        let (x0, x1) = (origin.0.min(origin.0 + dx), origin.0.max(origin.0 + dx));
        let ground = terrain_under(scene.terrain, x0, x1)
            .iter()
            .filter_map(|s| segment_hit(s, &ray));
        let beam = Beam::new(ray);
        let walkers = scene
            .walkers
            .iter()
            .filter(near)
            .filter_map(|p| part_hit(p, own, &beam));
        *fraction = f64::from(ground.chain(walkers).fold(1.0f32, f32::min));
    }
    out
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    use super::*;

    /// Parry's cast as the scan used it: the reference for [`segment_hit`].
    fn parry_hit(segment: &Segment, ray: &Ray) -> Option<f32> {
        let toi = segment.cast_local_ray(ray, 1.0, true)?;
        (toi > 0.0).then_some(toi)
    }

    /// The inlined segment cast reads what parry's does, bit for bit, over
    /// rays of every lidar direction against terrain-like segments around
    /// them, near-parallel and endpoint cases included.
    #[test]
    fn the_inlined_segment_cast_is_parrys() {
        let mut rng = Pcg64::seed_from_u64(7);
        let (mut hits, mut near_parallel) = (0, 0);
        for case in 0..200_000 {
            let k = rng.random_range(0..N_LIDAR);
            let (dx, dy) = direction(k);
            let origin = Vector::new(rng.random_range(0.0..90.0), rng.random_range(3.0..8.0));
            let ray = Ray::new(origin, Vector::new(dx as f32, dy as f32));
            let along = rng.random_range(-0.2f32..1.2);
            let hit = origin + ray.dir * along;
            let a = Vector::new(
                hit.x - rng.random_range(0.0..TERRAIN_STEP as f32),
                hit.y + rng.random_range(-1.0..1.0),
            );
            let mut b = Vector::new(a.x + TERRAIN_STEP as f32, a.y + rng.random_range(-1.5..1.5));
            if case % 10 == 0 {
                // Along the ray, to within a tiny angle.
                let t = rng.random_range(-1e-3f32..1e-3);
                b = a + Vector::new(ray.dir.x + t * ray.dir.y, ray.dir.y - t * ray.dir.x) * 0.1;
                near_parallel += 1;
            }
            if case % 97 == 0 {
                b = a; // degenerate
            }
            let segment = Segment::new(a, b);
            let expected = parry_hit(&segment, &ray);
            assert_eq!(
                segment_hit(&segment, &ray).map(f32::to_bits),
                expected.map(f32::to_bits),
                "case {case}: {segment:?} {ray:?}"
            );
            hits += usize::from(expected.is_some());
        }
        assert!(hits > 50_000 && near_parallel > 10_000, "{hits} hits");
    }

    /// The box test never rejects a box parry's ray-box test accepts, once
    /// widened by `BOUNDS_MARGIN` as the parts' boxes are.
    #[test]
    fn the_box_test_keeps_every_box_parry_hits() {
        let mut rng = Pcg64::seed_from_u64(3);
        let mut kept = 0;
        for case in 0..200_000 {
            let (dx, dy) = direction(case % N_LIDAR);
            let origin = Vector::new(rng.random_range(0.0..90.0), rng.random_range(3.0..8.0));
            let ray = Ray::new(origin, Vector::new(dx as f32, dy as f32));
            let centre = origin
                + ray.dir * rng.random_range(-0.3f32..1.3)
                + Vector::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let half = Vector::new(rng.random_range(0.0..1.2), rng.random_range(0.0..1.2));
            let aabb = Aabb::new(centre - half, centre + half);
            if aabb.intersects_local_ray(&ray, 1.0) {
                assert!(
                    Beam::new(ray).may_hit(&aabb.loosened(BOUNDS_MARGIN)),
                    "case {case}: {aabb:?} {ray:?}"
                );
                kept += 1;
            }
        }
        assert!(kept > 50_000, "{kept}");
    }
}

//! The 10-ray lidar (reference 2.8): rays from the hull origin, fixed in the
//! world frame from straight down (k = 0) to 1.35 rad toward +x, reporting
//! the nearest hit's fraction of `LIDAR_RANGE`, 1 when nothing is hit.
//!
//! Box2D's ray cast skips the package (category 4) and any polygon that
//! contains the ray's start, and sees the terrain and every walker's parts,
//! its own legs included. The rays are cast shape by shape with parry rather
//! than through rapier's broad phase, whose tree is only refreshed inside a
//! step (the reset observation comes before any step); the terrain is a grid
//! in x, so only the segments under a ray are tried.

use rapier2d::prelude::*;

use crate::consts::{LIDAR_RANGE, N_LIDAR, TERRAIN_STEP};
use crate::physics;

/// How far a walker's parts reach from its hull origin: the hull's half
/// width (1.13 m) or the legs' length below the hip (2.27 m), with margin.
const WALKER_REACH: f64 = 3.5;

/// Ray k's direction, its full length `LIDAR_RANGE`.
pub fn direction(k: usize) -> (f64, f64) {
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
/// i + 1, on a fixed body at the origin, so in world coordinates) and the
/// parts of the walkers still in the world ([`walker_parts`]).
pub struct Scene<'a> {
    pub world: &'a PhysicsWorld,
    pub terrain: &'a [ColliderHandle],
    pub walkers: &'a [Part<'a>],
}

/// One walker part as this step's rays see it: its shape where it is, its
/// box (a ray that misses the box misses the shape, and the box test is
/// far cheaper than the polygon's GJK ray cast), and its walker's hull x
/// (for culling whole walkers).
pub struct Part<'a> {
    pub hull_x: f64,
    shape: &'a dyn Shape,
    pose: Pose,
    bounds: Aabb,
}

/// How much a part's box is widened: enough that rounding in the box test
/// cannot reject a ray the shape's own cast would report.
const BOUNDS_MARGIN: f32 = 1e-3;

/// Every part of the given walkers (each with its hull's x), posed once
/// for all the scans of a step.
pub fn walker_parts<'a>(
    world: &'a PhysicsWorld,
    walkers: impl IntoIterator<Item = (f64, [ColliderHandle; 5])>,
) -> Vec<Part<'a>> {
    walkers
        .into_iter()
        .flat_map(|(hull_x, colliders)| colliders.map(move |h| (hull_x, h)))
        .filter_map(|(hull_x, h)| {
            let collider = world.colliders.get(h)?;
            let pose = physics::collider_pose(world, collider)?;
            let shape = collider.shape();
            let bounds = shape.compute_aabb(&pose).loosened(BOUNDS_MARGIN);
            Some(Part {
                hull_x,
                shape,
                pose,
                bounds,
            })
        })
        .collect()
}

fn part_hit(part: &Part<'_>, ray: &Ray) -> Option<f32> {
    if !part.bounds.intersects_local_ray(ray, 1.0) {
        return None;
    }
    // solid: a start inside a shape reads 0, which Box2D does not report.
    let toi = part.shape.cast_ray(&part.pose, ray, 1.0, true)?;
    (toi > 0.0).then_some(toi)
}

fn terrain_hit(world: &PhysicsWorld, handle: ColliderHandle, ray: &Ray) -> Option<f32> {
    let collider = world.colliders.get(handle)?;
    // The terrain's segments are in world coordinates (its body sits at the
    // origin), so the ray needs no transform; any other shape is posed.
    let toi = match collider.shape().as_segment() {
        Some(segment) => segment.cast_local_ray(ray, 1.0, true)?,
        None => {
            let pose = physics::collider_pose(world, collider)?;
            collider.shape().cast_ray(&pose, ray, 1.0, true)?
        }
    };
    (toi > 0.0).then_some(toi)
}

/// The 10 fractions for a ray start at `origin`.
pub fn scan(scene: &Scene<'_>, origin: (f64, f64)) -> [f64; N_LIDAR] {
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
        let first = ((x0 / TERRAIN_STEP).floor() - 1.0).max(0.0) as usize;
        let last = ((x1 / TERRAIN_STEP).ceil() + 1.0).max(0.0) as usize;
        let terrain = scene
            .terrain
            .get(first.min(scene.terrain.len())..(last + 1).min(scene.terrain.len()))
            .unwrap_or(&[]);
        let ground = terrain
            .iter()
            .filter_map(|&h| terrain_hit(scene.world, h, &ray));
        let walkers = scene
            .walkers
            .iter()
            .filter(near)
            .filter_map(|p| part_hit(p, &ray));
        *fraction = f64::from(ground.chain(walkers).fold(1.0f32, f32::min));
    }
    out
}

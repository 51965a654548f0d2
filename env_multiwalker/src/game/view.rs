//! The game as the renderer sees it: every body's outline at its pose, the
//! terrain, the clouds, the last lidar scans and the reference's scroll.

use rapier2d::prelude::*;

use super::Game;
use crate::physics;
use crate::render::{self, Body, Part, View};

/// A collider's outline in world metres: a cuboid's four corners or a
/// convex polygon's points, at the collider's pose. `None` for the shapes
/// no body here has (the terrain's segments are drawn from `terrain_y`).
fn outline(world: &PhysicsWorld, handle: ColliderHandle) -> Option<Vec<(f64, f64)>> {
    let collider = world.colliders.get(handle)?;
    let pose = physics::collider_pose(world, collider)?;
    let shape = collider.shape();
    let local: Vec<Vector> = if let Some(cuboid) = shape.as_cuboid() {
        let h = cuboid.half_extents;
        vec![
            Vector::new(-h.x, -h.y),
            Vector::new(h.x, -h.y),
            Vector::new(h.x, h.y),
            Vector::new(-h.x, h.y),
        ]
    } else {
        shape.as_convex_polygon()?.points().to_vec()
    };
    let world_point = |v: Vector| {
        let p = pose.transform_point(v);
        (f64::from(p.x), f64::from(p.y))
    };
    Some(local.into_iter().map(world_point).collect())
}

impl Game {
    /// What a frame of this state shows, bodies in the reference's draw
    /// order: the package, then each walker's legs (`legs` order) and hull.
    pub fn view(&self) -> View<'_> {
        let mut bodies = Vec::with_capacity(1 + 5 * self.walkers.len());
        let mut add = |part: Part, handle: ColliderHandle| {
            if let Some(outline) = outline(&self.world, handle) {
                bodies.push(Body { part, outline });
            }
        };
        if let Some(package) = self.world.bodies.get(self.package) {
            for &handle in package.colliders() {
                add(Part::Package, handle);
            }
        }
        for walker in self.walkers.iter().flatten() {
            let [hull, legs @ ..] = walker.colliders;
            for (k, handle) in legs.into_iter().enumerate() {
                add(Part::Leg { side: k / 2 }, handle);
            }
            add(Part::Hull, hull);
        }
        View {
            scroll: self.scroll_x,
            scale: render::scale(self.config.package_scale()),
            frames: self.frames,
            terrain_y: &self.terrain_y,
            clouds: &self.clouds,
            scans: &self.scans,
            bodies,
        }
    }
}

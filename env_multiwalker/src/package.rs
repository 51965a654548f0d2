//! The package the team carries (reference 2.4): a thin dynamic box whose
//! length grows with the team, over the middle walker.

use rapier2d::prelude::*;

use crate::consts::{LEG_H, PACKAGE_HALF_PX, SCALE, TERRAIN_HEIGHT};
use crate::physics::{SKIN, Tag};

/// The package's start: over the mean walker x, `TERRAIN_HEIGHT + 3 LEG_H` up.
pub fn start(start_xs: &[f64]) -> (f64, f64) {
    let x = start_xs.iter().sum::<f64>() / start_xs.len().max(1) as f64;
    (x, TERRAIN_HEIGHT + 3.0 * LEG_H)
}

/// Adds the package at rest at `(x, y)`.
pub fn build(world: &mut PhysicsWorld, package_scale: f64, (x, y): (f64, f64)) -> RigidBodyHandle {
    let body = RigidBodyBuilder::dynamic()
        .translation(Vector::new(x as f32, y as f32))
        .can_sleep(false)
        .ccd_enabled(true);
    let collider = ColliderBuilder::cuboid(
        (PACKAGE_HALF_PX.0 * package_scale / SCALE) as f32,
        (PACKAGE_HALF_PX.1 / SCALE) as f32,
    )
    .density(1.0)
    .friction(0.5)
    .friction_combine_rule(CoefficientCombineRule::GeometricMean)
    .restitution(0.0)
    .contact_skin(SKIN)
    .user_data(Tag::Package.encode())
    .active_events(ActiveEvents::COLLISION_EVENTS);
    world.insert(body, collider).0
}

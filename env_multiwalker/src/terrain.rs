//! The grass terrain (reference 2.5): the height profile drawn from the env
//! RNG exactly as `_generate_terrain` draws it, then one static segment per
//! pair of neighbouring points.

use rapier2d::prelude::*;

use crate::consts::{
    FRICTION, SCALE, TERRAIN_GRASS, TERRAIN_HEIGHT, TERRAIN_STARTPAD, TERRAIN_STEP, VIEWPORT_H,
};
use crate::physics::{SKIN, Tag};
use crate::rng::NumpyRng;

/// numpy's `sign` (0 at 0).
fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// `terrain_y` for `length` points, drawing from `rng` as the reference
/// does (so the stream continues where the reference's would).
pub fn heights(rng: &mut NumpyRng, length: usize) -> Vec<f64> {
    let mut y = TERRAIN_HEIGHT;
    let mut velocity = 0.0;
    let mut counter = TERRAIN_STARTPAD as i64;
    let mut oneshot = false;
    let mut ys = Vec::with_capacity(length);
    for i in 0..length {
        if !oneshot {
            velocity = 0.8 * velocity + 0.01 * sign(TERRAIN_HEIGHT - y);
            if i > TERRAIN_STARTPAD {
                velocity += rng.uniform(-1.0, 1.0) / SCALE;
            }
            y += velocity;
        }
        oneshot = false;
        ys.push(y);
        counter -= 1;
        if counter == 0 {
            counter = rng.integers(TERRAIN_GRASS as i64 / 2, TERRAIN_GRASS as i64);
            oneshot = true;
        }
    }
    ys
}

/// The reference writes its clouds' angles with 3.14, not pi.
#[allow(clippy::approx_constant)]
const REFERENCE_PI: f64 = 3.14;

/// One cloud of the reference's backdrop: five points, in metres.
pub type Cloud = [(f64, f64); 5];

/// The reference's `_generate_clouds`: one cloud per 20 points, 11 uniforms
/// each (the cloud's x, then each point's x and y jitter), in its order.
/// Only the renderer draws them, but the draws shift the noise stream that
/// follows, so every reset makes them.
pub fn clouds(rng: &mut NumpyRng, length: usize) -> Vec<Cloud> {
    let y = VIEWPORT_H / SCALE * 3.0 / 4.0;
    (0..length / 20)
        .map(|_| {
            let x = rng.uniform(0.0, length as f64) * TERRAIN_STEP;
            let mut cloud = [(0.0, 0.0); 5];
            for (a, point) in cloud.iter_mut().enumerate() {
                let angle = REFERENCE_PI * 2.0 * a as f64 / 5.0;
                let px =
                    x + 15.0 * TERRAIN_STEP * angle.sin() + rng.uniform(0.0, 5.0 * TERRAIN_STEP);
                let py =
                    y + 5.0 * TERRAIN_STEP * angle.cos() + rng.uniform(0.0, 5.0 * TERRAIN_STEP);
                *point = (px, py);
            }
            cloud
        })
        .collect()
}

/// Point i's x.
pub fn x(i: usize) -> f64 {
    i as f64 * TERRAIN_STEP
}

/// Adds one fixed body holding a segment per neighbouring pair of points
/// (separate segments, as the reference's separate edge bodies: no smoothing
/// over the joints). Returns the segments' colliders, segment i at index i.
pub fn build(world: &mut PhysicsWorld, ys: &[f64]) -> Vec<ColliderHandle> {
    let body = world.insert_body(RigidBodyBuilder::fixed());
    ys.windows(2)
        .enumerate()
        .map(|(i, w)| {
            let a = Vector::new(x(i) as f32, w[0] as f32);
            let b = Vector::new(x(i + 1) as f32, w[1] as f32);
            let collider = ColliderBuilder::segment(a, b)
                .friction(FRICTION as f32)
                .friction_combine_rule(CoefficientCombineRule::GeometricMean)
                .restitution(0.0)
                .contact_skin(SKIN)
                .user_data(Tag::Terrain.encode());
            world.insert_collider(collider, Some(body))
        })
        .collect()
}

/// The terrain's height at `x`, between the points around it (the first or
/// last point's height outside them).
pub fn height_at(ys: &[f64], x: f64) -> f64 {
    let Some(&last) = ys.last() else {
        return 0.0;
    };
    let t = x / TERRAIN_STEP;
    if t.is_nan() || t < 0.0 {
        return ys[0];
    }
    let i = t.floor() as usize;
    if i + 1 >= ys.len() {
        return last;
    }
    let f = t - i as f64;
    ys[i] + (ys[i + 1] - ys[i]) * f
}

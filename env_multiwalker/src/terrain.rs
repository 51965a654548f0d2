//! The grass terrain (reference 2.5): the height profile drawn from the env
//! RNG exactly as `_generate_terrain` draws it, then one static segment per
//! pair of neighbouring points.

use rapier2d::prelude::*;

use crate::consts::{
    FRICTION, SCALE, TERRAIN_GRASS, TERRAIN_HEIGHT, TERRAIN_STARTPAD, TERRAIN_STEP,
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

/// Consumes the uniforms the reference's `_generate_clouds` draws (11 per
/// cloud, one cloud per 20 points), which only feed its renderer but shift
/// the noise stream that follows.
pub fn skip_clouds(rng: &mut NumpyRng, length: usize) {
    for _ in 0..(length / 20) * 11 {
        rng.uniform(0.0, 1.0);
    }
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

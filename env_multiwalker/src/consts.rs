//! The reference's constants (multiwalker_base.py; reference section 2.1), in
//! Box2D metres, seconds and radians with y up. Kept in f64 because the
//! reference computes in Python floats; the physics converts to f32.

pub const FPS: f64 = 50.0;
pub const SCALE: f64 = 30.0;
pub const MOTORS_TORQUE: f64 = 80.0;
pub const SPEED_HIP: f64 = 4.0;
pub const SPEED_KNEE: f64 = 6.0;
pub const LIDAR_RANGE: f64 = 160.0 / SCALE;
pub const INITIAL_RANDOM: f64 = 5.0;
pub const LEG_DOWN: f64 = -8.0 / SCALE;
pub const LEG_W: f64 = 8.0 / SCALE;
pub const LEG_H: f64 = 34.0 / SCALE;
pub const VIEWPORT_W: f64 = 600.0;
pub const VIEWPORT_H: f64 = 400.0;
pub const TERRAIN_STEP: f64 = 14.0 / SCALE;
pub const TERRAIN_HEIGHT: f64 = VIEWPORT_H / SCALE / 4.0;
pub const TERRAIN_GRASS: usize = 10;
pub const TERRAIN_STARTPAD: usize = 20;
pub const FRICTION: f64 = 2.5;
pub const WALKER_SEPARATION: f64 = 10.0;
pub const PACKAGE_LENGTH: f64 = 240.0;
/// The hull polygon in pixels (divide by `SCALE`).
pub const HULL_POLY: [(f64, f64); 5] = [
    (-30.0, 9.0),
    (6.0, 9.0),
    (34.0, 1.0),
    (34.0, -8.0),
    (-30.0, -8.0),
];
/// Half extents of the package in pixels before `package_scale`.
pub const PACKAGE_HALF_PX: (f64, f64) = (120.0, 5.0);
/// Lidar rays per walker.
pub const N_LIDAR: usize = 10;
/// Floats in one walker's observation.
pub const OBS_DIM: usize = 31;
/// Floats in one walker's action.
pub const ACT_DIM: usize = 4;
/// Hull origin height at reset.
pub const INIT_Y: f64 = TERRAIN_HEIGHT + 2.0 * LEG_H;

/// Walker i's start x: `TERRAIN_STEP * TERRAIN_STARTPAD / 2 + WALKER_SEPARATION * i * TERRAIN_STEP`.
pub fn start_x(i: usize) -> f64 {
    TERRAIN_STEP * TERRAIN_STARTPAD as f64 / 2.0 + WALKER_SEPARATION * i as f64 * TERRAIN_STEP
}

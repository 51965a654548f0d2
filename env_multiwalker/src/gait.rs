//! A scripted gait: a fixed rhythm of joint targets that each walker tracks
//! with a clipped proportional controller on its own joint angles. It is no
//! good walker; it is a policy whose logic is simple enough to run the same
//! in Python on the reference (`scripts/multiwalker_probe/gait.py`), so the
//! two environments can be compared under motion that uses the motors.

use crate::consts::OBS_DIM;

/// Steps per gait cycle (0.64 s).
pub const PERIOD: u32 = 32;
/// Proportional gain: action per radian of error.
pub const GAIN: f64 = 3.0;

/// The four joint targets `[hip(-1), knee(-1), hip(+1), knee(+1)]` at step
/// `t` of the episode (0 for the first action): the hips swing ±0.5 rad
/// around 0.1 in antiphase, the knees ±0.4 around -0.7, a quarter cycle
/// ahead.
pub fn targets(t: u32) -> [f64; 4] {
    let phase = std::f64::consts::TAU * f64::from(t % PERIOD) / f64::from(PERIOD);
    let (s, c) = phase.sin_cos();
    [0.1 + 0.5 * s, -0.7 + 0.4 * c, 0.1 - 0.5 * s, -0.7 - 0.4 * c]
}

/// One walker's action from its observation (31 floats; entries 4, 6, 9 and
/// 11 are the hip angle, knee angle + 1, hip angle, knee angle + 1) at step
/// `t`: `clip(GAIN (target - angle), -1, 1)` per joint.
pub fn action(obs: &[f32], t: u32) -> [f32; 4] {
    debug_assert!(obs.len() >= OBS_DIM);
    let q = [
        f64::from(obs[4]),
        f64::from(obs[6]) - 1.0,
        f64::from(obs[9]),
        f64::from(obs[11]) - 1.0,
    ];
    let target = targets(t);
    [0, 1, 2, 3].map(|k| (GAIN * (target[k] - q[k])).clamp(-1.0, 1.0) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_are_clipped_and_push_towards_the_targets() {
        let mut obs = [0.0f32; OBS_DIM];
        // At t = 0 the targets are (0.1, -0.3, 0.1, -1.1).
        obs[4] = 0.1;
        obs[6] = 1.0 - 0.3 + 0.1; // knee 0.1 above its target
        obs[9] = -1.0;
        obs[11] = 1.0 - 1.1;
        let a = action(&obs, 0);
        assert!(a[0].abs() < 1e-6, "{a:?}");
        assert!((a[1] + 0.3).abs() < 1e-5, "{a:?}");
        assert_eq!(a[2], 1.0);
        assert!(a[3].abs() < 1e-5, "{a:?}");
        assert_eq!(targets(PERIOD), targets(0));
        let quarter = targets(PERIOD / 4);
        assert!((quarter[0] - 0.6).abs() < 1e-12 && (quarter[1] + 0.7).abs() < 1e-12);
    }
}

//! The 31-float observation per walker (reference 1.3): 24 of its own
//! (`BipedalWalker.get_observation`) and 7 about its neighbours and the
//! package (`scroll_subroutine`), with the reference's scales and noise.

use crate::config::Config;
use crate::consts::{FPS, N_LIDAR, OBS_DIM, SCALE, SPEED_HIP, SPEED_KNEE, VIEWPORT_H, VIEWPORT_W};
use crate::rng::NumpyRng;

/// What a walker's own entries are made of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// `hull.angle`, unwrapped as Box2D's.
    pub angle: f64,
    pub angular_velocity: f64,
    /// The hull's centre-of-mass velocity.
    pub velocity: (f64, f64),
    /// `[hip(-1), knee(-1), hip(+1), knee(+1)]`.
    pub joint_angles: [f64; 4],
    pub joint_speeds: [f64; 4],
    /// The lower legs' contact flags, `[legs[1], legs[3]]`.
    pub contacts: [bool; 2],
    pub lidar: [f64; N_LIDAR],
}

/// Entries 0-23.
pub fn own(r: &Reading) -> [f64; 24] {
    let flag = |c: bool| if c { 1.0 } else { 0.0 };
    let mut o = [0.0; 24];
    o[0] = r.angle;
    o[1] = 2.0 * r.angular_velocity / FPS;
    o[2] = 0.3 * r.velocity.0 * (VIEWPORT_W / SCALE) / FPS;
    o[3] = 0.3 * r.velocity.1 * (VIEWPORT_H / SCALE) / FPS;
    for (leg, base) in [(0, 4), (1, 9)] {
        o[base] = r.joint_angles[2 * leg];
        o[base + 1] = r.joint_speeds[2 * leg] / SPEED_HIP;
        o[base + 2] = r.joint_angles[2 * leg + 1] + 1.0;
        o[base + 3] = r.joint_speeds[2 * leg + 1] / SPEED_KNEE;
        o[base + 4] = flag(r.contacts[leg]);
    }
    o[14..24].copy_from_slice(&r.lidar);
    o
}

/// Entries 24-30 for walker `i`: the left and right neighbours' hull offsets
/// and the package's, in package lengths, and the package angle, each drawn
/// around its value with the configured noise. `hulls[j]` is `None` for a
/// removed walker; a missing neighbour reads 0, 0 and draws nothing.
pub fn team(
    config: &Config,
    rng: &mut NumpyRng,
    i: usize,
    hulls: &[Option<(f64, f64)>],
    package: (f64, f64, f64),
) -> [f64; 7] {
    let mut o = [0.0; 7];
    let Some((x, y)) = hulls[i] else {
        return o;
    };
    let length = config.package_length();
    let sigma = config.position_noise;
    let neighbours = [i.checked_sub(1), Some(i + 1)];
    for (slot, j) in neighbours.into_iter().enumerate() {
        if let Some((xj, yj)) = j.and_then(|j| hulls.get(j).copied().flatten()) {
            o[2 * slot] = rng.normal((xj - x) / length, sigma);
            o[2 * slot + 1] = rng.normal((yj - y) / length, sigma);
        }
    }
    o[4] = rng.normal((package.0 - x) / length, sigma);
    o[5] = rng.normal((package.1 - y) / length, sigma);
    o[6] = rng.normal(package.2, config.angle_noise);
    o
}

/// Writes one walker's 31 entries as f32 (the reference's cast in `observe`).
pub fn write(out: &mut [f32], own: &[f64; 24], team: &[f64; 7]) {
    debug_assert_eq!(out.len(), OBS_DIM);
    for (o, v) in out.iter_mut().zip(own.iter().chain(team)) {
        *o = *v as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_entries_have_the_reference_order_and_scales() {
        let r = Reading {
            angle: 0.3,
            angular_velocity: 2.0,
            velocity: (1.5, -2.0),
            joint_angles: [0.1, -0.5, -0.2, -1.2],
            joint_speeds: [4.0, -6.0, 2.0, 3.0],
            contacts: [true, false],
            lidar: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
        };
        let o = own(&r);
        let expected = [
            0.3, 0.08, 0.18, -0.16, 0.1, 1.0, 0.5, -1.0, 1.0, -0.2, 0.5, -0.2, 0.5, 0.0, 0.1, 0.2,
            0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0,
        ];
        for (k, (a, b)) in o.iter().zip(expected).enumerate() {
            assert!((a - b).abs() < 1e-12, "entry {k}: {a} vs {b}");
        }
    }

    #[test]
    fn team_entries_are_offsets_in_package_lengths_and_skip_missing_neighbours() {
        let config = Config {
            position_noise: 0.0,
            angle_noise: 0.0,
            ..Config::default()
        };
        let l = config.package_length();
        let hulls = [Some((1.0, 5.0)), Some((3.0, 5.5)), None];
        let mut rng = NumpyRng::new(0);
        let o = team(&config, &mut rng, 1, &hulls, (2.0, 6.0, 0.25));
        let expected = [-2.0 / l, -0.5 / l, 0.0, 0.0, -1.0 / l, 0.5 / l, 0.25];
        for (k, (a, b)) in o.iter().zip(expected).enumerate() {
            assert!((a - b).abs() < 1e-12, "entry {}: {a} vs {b}", 24 + k);
        }
        assert_eq!(
            team(&config, &mut rng, 2, &hulls, (2.0, 6.0, 0.25)),
            [0.0; 7]
        );
    }

    #[test]
    fn noise_draws_follow_the_reference_count() {
        // 5 + 7 (n - 2) + 5 draws per step for n >= 2, each normal taking
        // two uniforms here.
        let config = Config::default();
        let hulls = [Some((1.0, 5.0)), Some((3.0, 5.0)), Some((5.0, 5.0))];
        let mut a = NumpyRng::new(4);
        for i in 0..3 {
            team(&config, &mut a, i, &hulls, (3.0, 6.0, 0.0));
        }
        let mut b = NumpyRng::new(4);
        for _ in 0..17 * 2 {
            b.next_u64();
        }
        assert_eq!(a.next_u64(), b.next_u64());
    }
}

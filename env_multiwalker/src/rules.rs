//! Rewards and episode ends (reference 1.6, 1.7), from the state after a
//! physics step; `scroll_subroutine`'s bookkeeping without the physics, so
//! each rule can be tried on a constructed situation.

use crate::config::Config;
use crate::consts::SCALE;

/// What the rules carry from one step to the next.
#[derive(Clone, Debug, PartialEq)]
pub struct Shaping {
    prev: Vec<f64>,
    prev_package: f64,
}

impl Shaping {
    /// The reset state, before the reset's own scroll sets the baselines.
    pub fn new(n_walkers: usize) -> Shaping {
        Shaping {
            prev: vec![0.0; n_walkers],
            prev_package: 0.0,
        }
    }
}

/// The state the rules read.
#[derive(Clone, Copy, Debug)]
pub struct Situation<'a> {
    /// Each walker's `hull.angle`; `None` once its bodies were removed.
    pub hull_angles: &'a [Option<f64>],
    pub package_x: f64,
    /// Walkers whose hull ever touched something other than the package.
    pub fallen: &'a [bool],
    /// The package ever touched something other than a hull.
    pub game_over: bool,
}

/// How an episode ended on this step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    /// A fall (with `terminate_on_fall`), the package down, or the package
    /// behind the start: `terminate_reward` to all.
    Failure,
    /// The package passed the goal.
    Success,
}

/// One step's rule outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Per walker, before mixing (the reference's `rewards` array).
    pub raw: Vec<f64>,
    /// Per walker: done on this step (all of them on an ending).
    pub done: Vec<bool>,
    pub ending: Option<Ending>,
}

/// The reference's `scroll_subroutine` rules on `s`, updating `shaping`.
pub fn scroll(config: &Config, shaping: &mut Shaping, s: &Situation<'_>) -> Outcome {
    let n = config.n_walkers;
    let mut raw = vec![0.0; n];
    for (i, angle) in s.hull_angles.iter().enumerate() {
        if let Some(angle) = angle {
            let value = -5.0 * angle.abs();
            raw[i] = value - shaping.prev[i];
            shaping.prev[i] = value;
        }
    }
    let package = config.forward_reward * 130.0 * s.package_x / SCALE;
    for r in &mut raw {
        *r += package - shaping.prev_package;
    }
    shaping.prev_package = package;
    let mut done = vec![false; n];
    for (i, &fallen) in s.fallen.iter().enumerate() {
        if fallen {
            raw[i] += config.fall_reward;
            if !config.terminate_on_fall {
                raw[i] += config.terminate_reward;
            }
            done[i] = true;
        }
    }
    let any_fallen = s.fallen.iter().any(|&f| f);
    let ending = if (config.terminate_on_fall && any_fallen) || s.game_over || s.package_x < 0.0 {
        for r in &mut raw {
            *r += config.terminate_reward;
        }
        Some(Ending::Failure)
    } else if s.package_x > config.goal_x() {
        Some(Ending::Success)
    } else {
        None
    };
    if ending.is_some() {
        done.fill(true);
    }
    Outcome { raw, done, ending }
}

/// The reward each agent receives: the mean with `shared_reward`, its own
/// otherwise (`mean * (1 - lr) + r * lr * lr`, `lr = 1 - shared_reward`).
pub fn mix(config: &Config, raw: &[f64]) -> Vec<f64> {
    let local_ratio = if config.shared_reward { 0.0 } else { 1.0 };
    let mean = raw.iter().sum::<f64>() / raw.len().max(1) as f64;
    raw.iter()
        .map(|r| mean * (1.0 - local_ratio) + r * local_ratio * local_ratio)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const PROGRESS: f64 = 130.0 / 30.0;

    fn situation<'a>(
        angles: &'a [Option<f64>],
        x: f64,
        fallen: &'a [bool],
        game_over: bool,
    ) -> Situation<'a> {
        Situation {
            hull_angles: angles,
            package_x: x,
            fallen,
            game_over,
        }
    }

    /// The baselines a reset scroll leaves: hulls level, package at `x`.
    fn after_reset(config: &Config, x: f64) -> Shaping {
        let mut s = Shaping::new(config.n_walkers);
        let angles = vec![Some(0.0); config.n_walkers];
        let fallen = vec![false; config.n_walkers];
        let out = scroll(config, &mut s, &situation(&angles, x, &fallen, false));
        assert_eq!(out.ending, None);
        s
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn progress_and_posture_are_differences_from_the_last_step() {
        let c = Config::default();
        let mut s = after_reset(&c, 9.0);
        let angles = [Some(0.1), Some(-0.2), Some(0.0)];
        let out = scroll(&c, &mut s, &situation(&angles, 10.0, &[false; 3], false));
        assert_eq!(out.ending, None);
        assert_eq!(out.done, vec![false; 3]);
        assert!(close(out.raw[0], -0.5 + PROGRESS));
        assert!(close(out.raw[1], -1.0 + PROGRESS));
        assert!(close(out.raw[2], PROGRESS));
        // Holding still earns nothing: both terms are differences.
        let out = scroll(&c, &mut s, &situation(&angles, 10.0, &[false; 3], false));
        assert!(out.raw.iter().all(|r| close(*r, 0.0)), "{:?}", out.raw);
        let shared = mix(&c, &[1.0, 2.0, 6.0]);
        assert_eq!(shared, vec![3.0; 3]);
        let own = mix(
            &Config {
                shared_reward: false,
                ..c
            },
            &[1.0, 2.0, 6.0],
        );
        assert_eq!(own, vec![1.0, 2.0, 6.0]);
    }

    #[test]
    fn a_fall_ends_the_episode_for_all_with_the_fall_and_terminate_rewards() {
        let c = Config::default();
        let mut s = after_reset(&c, 9.0);
        let angles = [Some(0.0); 3];
        let out = scroll(
            &c,
            &mut s,
            &situation(&angles, 9.0, &[false, true, false], false),
        );
        assert_eq!(out.ending, Some(Ending::Failure));
        assert_eq!(out.done, vec![true; 3]);
        assert!(
            close(out.raw[0], -100.0) && close(out.raw[1], -110.0) && close(out.raw[2], -100.0)
        );
        assert!(close(mix(&c, &out.raw)[0], -310.0 / 3.0));
    }

    #[test]
    fn without_terminate_on_fall_only_the_fallen_walker_is_done_and_keeps_paying() {
        let c = Config {
            terminate_on_fall: false,
            ..Config::default()
        };
        let mut s = after_reset(&c, 9.0);
        let fallen = [true, false, false];
        let angles = [Some(0.0); 3];
        let out = scroll(&c, &mut s, &situation(&angles, 9.0, &fallen, false));
        assert_eq!(out.ending, None);
        assert_eq!(out.done, vec![true, false, false]);
        assert!(close(out.raw[0], -110.0) && close(out.raw[1], 0.0));
        // The flag is never cleared and the removed hull has no angle: the
        // slot pays again (the reference's quirk, section 1.8).
        let angles = [None, Some(0.0), Some(0.0)];
        let out = scroll(&c, &mut s, &situation(&angles, 9.0, &fallen, false));
        assert!(close(out.raw[0], -110.0));
        assert!(close(mix(&c, &out.raw)[1], -110.0 / 3.0));
    }

    #[test]
    fn the_package_down_or_behind_the_start_fails_and_past_the_goal_succeeds() {
        let c = Config::default();
        let angles = [Some(0.0); 3];
        let mut s = after_reset(&c, 9.0);
        let out = scroll(&c, &mut s, &situation(&angles, 9.0, &[false; 3], true));
        assert_eq!(out.ending, Some(Ending::Failure));
        assert!(out.raw.iter().all(|r| close(*r, -100.0)));

        let mut s = after_reset(&c, 0.5);
        let out = scroll(&c, &mut s, &situation(&angles, -0.01, &[false; 3], false));
        assert_eq!(out.ending, Some(Ending::Failure));
        assert!(out.raw.iter().all(|r| close(*r, -100.0 - 0.51 * PROGRESS)));

        let goal = c.goal_x();
        let mut s = after_reset(&c, goal - 0.1);
        let out = scroll(
            &c,
            &mut s,
            &situation(&angles, goal + 0.1, &[false; 3], false),
        );
        assert_eq!(out.ending, Some(Ending::Success));
        assert_eq!(out.done, vec![true; 3]);
        assert!(
            out.raw.iter().all(|r| close(*r, 0.2 * PROGRESS)),
            "{:?}",
            out.raw
        );

        // A failure on the goal step wins (the goal test is an elif).
        let mut s = after_reset(&c, goal - 0.1);
        let out = scroll(
            &c,
            &mut s,
            &situation(&angles, goal + 0.1, &[true, false, false], false),
        );
        assert_eq!(out.ending, Some(Ending::Failure));
    }
}

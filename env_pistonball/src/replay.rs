//! Open-loop replay of reference episodes: start a `Game` in a recorded state, feed it
//! the recorded joint actions, and compare the ball's path with the recorded one.
//!
//! The input is the JSON trace format of the reference harness (documented in
//! `docs/spec/pistonball-reference.md`, section 8): `{"n_pistons", "random_rotate",
//! "ball_fields", "episodes": [{"seed", "init": {"piston_y", "ball_x", "ball_y",
//! "ball_angvel"}, "actions": [[a_0, .., a_{n-1}], ..], "ball": [[x, y, vx, vy, angle,
//! angvel], ..], ..}]}`. Unknown keys are ignored; `ball` may be absent (nothing to
//! compare then).

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::game::{Game, StartState};

/// The order of a ball state in the traces.
pub const BALL_FIELDS: [&str; 6] = ["x", "y", "vx", "vy", "angle", "angvel"];

#[derive(Debug, Deserialize)]
pub struct TraceFile {
    pub n_pistons: usize,
    pub random_rotate: bool,
    #[serde(default)]
    pub ball_fields: Option<Vec<String>>,
    pub episodes: Vec<TraceEpisode>,
}

#[derive(Debug, Deserialize)]
pub struct TraceEpisode {
    #[serde(default)]
    pub seed: Option<u64>,
    pub init: TraceInit,
    pub actions: Vec<Vec<f64>>,
    #[serde(default)]
    pub ball: Vec<[f64; 6]>,
}

#[derive(Debug, Deserialize)]
pub struct TraceInit {
    pub piston_y: Vec<f64>,
    pub ball_x: f64,
    pub ball_y: f64,
    pub ball_angvel: f64,
}

/// One replayed episode, in the reference's units (`Game::ball_state`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Replayed {
    /// The ball after every cycle: `[x, y, vx, vy, angle, angvel]`.
    pub ball: Vec<[f32; 6]>,
    /// The mean reward per piston of every cycle.
    pub reward_mean: Vec<f32>,
    pub length: usize,
    pub terminated: bool,
}

/// Bad trace input; the message names the episode and the field.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("{0}")]
    Invalid(String),
}

fn invalid(msg: String) -> anyhow::Error {
    TraceError::Invalid(msg).into()
}

impl TraceFile {
    /// Parses and checks a trace file's text: piston count, ball fields, every
    /// episode's start state and actions.
    pub fn parse(text: &str) -> anyhow::Result<TraceFile> {
        let file: TraceFile =
            serde_json::from_str(text).map_err(|e| invalid(format!("not a trace file: {e}")))?;
        file.config()?;
        if let Some(fields) = &file.ball_fields
            && fields.iter().map(String::as_str).ne(BALL_FIELDS)
        {
            return Err(invalid(format!(
                "`ball_fields` is {fields:?}; this reader takes {BALL_FIELDS:?}"
            )));
        }
        if file.episodes.is_empty() {
            return Err(invalid("`episodes` is empty: nothing to replay".into()));
        }
        for (e, episode) in file.episodes.iter().enumerate() {
            episode
                .start_state()
                .check(file.n_pistons)
                .map_err(|err| invalid(format!("episode {e}: init: {err}")))?;
            if episode.actions.is_empty() {
                // Zero steps replay nothing, and every error would read 0.
                return Err(invalid(format!(
                    "episode {e}: `actions` is empty: an episode needs at least one step to replay"
                )));
            }
            for (t, joint) in episode.actions.iter().enumerate() {
                if joint.len() != file.n_pistons {
                    return Err(invalid(format!(
                        "episode {e}: `actions[{t}]` has {} actions, the file has {} pistons",
                        joint.len(),
                        file.n_pistons
                    )));
                }
                for (i, &a) in joint.iter().enumerate() {
                    if !(a == 0.0 || a == 1.0 || a == 2.0) {
                        return Err(invalid(format!(
                            "episode {e}: `actions[{t}][{i}]` = {a} is not a discrete action \
                             (0 = down, 1 = hold, 2 = up)"
                        )));
                    }
                }
            }
        }
        Ok(file)
    }

    /// The reference's paper settings with this file's piston count and rotation.
    pub fn config(&self) -> anyhow::Result<Config> {
        let mut config = Config::paper();
        config
            .set("n_pistons", &self.n_pistons.to_string())
            .map_err(|e| invalid(format!("`n_pistons`: {e}")))?;
        config.random_rotate = self.random_rotate;
        Ok(config)
    }
}

impl TraceEpisode {
    pub fn start_state(&self) -> StartState {
        StartState {
            piston_y: self.init.piston_y.iter().map(|&y| y as f32).collect(),
            ball_x: self.init.ball_x as f32,
            ball_y: self.init.ball_y as f32,
            ball_angvel: self.init.ball_angvel as f32,
        }
    }
}

/// Replays one checked episode on `game` (whose config fits the file).
pub fn replay(game: &mut Game, episode: &TraceEpisode) -> anyhow::Result<Replayed> {
    game.reset_to(&episode.start_state())
        .map_err(|e| invalid(format!("init: {e}")))?;
    let n = game.n_pistons();
    let mut actions = vec![0.0f32; n];
    let mut rewards = vec![0.0f32; n];
    let mut out = Replayed {
        ball: Vec::with_capacity(episode.actions.len()),
        reward_mean: Vec::with_capacity(episode.actions.len()),
        length: 0,
        terminated: false,
    };
    for joint in &episode.actions {
        for (a, &b) in actions.iter_mut().zip(joint) {
            *a = b as f32;
        }
        let step = game.step(&actions, &mut rewards);
        out.ball.push(game.ball_state().to_array());
        out.reward_mean
            .push((rewards.iter().map(|&r| f64::from(r)).sum::<f64>() / n as f64) as f32);
        out.length += 1;
        if step.terminated || step.truncated {
            out.terminated = step.terminated;
            break;
        }
    }
    Ok(out)
}

/// Replays every episode of a checked file.
pub fn replay_file(file: &TraceFile) -> anyhow::Result<Vec<Replayed>> {
    let config = file.config()?;
    let mut game = Game::new(&config, 0);
    file.episodes
        .iter()
        .enumerate()
        .map(|(e, ep)| replay(&mut game, ep).map_err(|err| invalid(format!("episode {e}: {err}"))))
        .collect()
}

/// Median and 90th percentile of |error| of one ball field after one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorRow {
    pub cycle: usize,
    /// Episodes with a reference and a replayed state at this cycle.
    pub episodes: usize,
    pub median: f64,
    pub p90: f64,
}

/// Nearest-rank percentile of sorted values (q in [0, 1]).
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

/// |replayed - reference| of ball field `field` after each of `cycles`, over the
/// episodes that have both states. Cycles no episode reaches are left out.
pub fn error_table(
    file: &TraceFile,
    replayed: &[Replayed],
    field: usize,
    cycles: &[usize],
) -> Vec<ErrorRow> {
    let mut rows = Vec::new();
    for &cycle in cycles {
        let mut errs: Vec<f64> = file
            .episodes
            .iter()
            .zip(replayed)
            .filter_map(|(reference, ours)| {
                let r = reference.ball.get(cycle - 1)?;
                let o = ours.ball.get(cycle - 1)?;
                Some((f64::from(o[field]) - r[field]).abs())
            })
            .collect();
        if errs.is_empty() {
            continue;
        }
        errs.sort_by(f64::total_cmp);
        rows.push(ErrorRow {
            cycle,
            episodes: errs.len(),
            median: percentile(&errs, 0.5),
            p90: percentile(&errs, 0.9),
        });
    }
    rows
}

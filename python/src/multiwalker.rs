//! `MultiwalkerCore`: one `env_multiwalker` game for the `cliplab_multiwalker`
//! package's PettingZoo `ParallelEnv` (python/cliplab_multiwalker).
//!
//! As in lib.rs, every input is checked here before it reaches
//! `env_multiwalker` and every entry point runs under `catch_unwind`.
//! Observations cross as flat float32 arrays (`n_walkers * 31`), which the
//! Python side reshapes; rewards as float32, one per walker; rendered frames
//! as flat uint8 arrays (400 x 600 x 3) from `env_multiwalker::render`, which
//! needs none of env_multiwalker's features (no png or gif).

use env_multiwalker::config::{Config, ConfigError};
use env_multiwalker::consts::{ACT_DIM, OBS_DIM};
use env_multiwalker::game::{ActionError, Game};
use env_multiwalker::render::{self, Frame, Lidar};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::guarded_in;

const PACKAGE: &str = "cliplab_multiwalker";

/// `multiwalker_v9`'s constructor arguments (less `render_mode`) and
/// `max_cycles_truncates`, as one dict whose value types the Python side
/// (`cliplab_multiwalker._config.core_args`) has checked.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
pub(crate) struct MultiwalkerArgs {
    n_walkers: i64,
    position_noise: f64,
    angle_noise: f64,
    forward_reward: f64,
    terminate_reward: f64,
    fall_reward: f64,
    shared_reward: bool,
    terminate_on_fall: bool,
    remove_on_fall: bool,
    terrain_length: i64,
    max_cycles: i64,
    max_cycles_truncates: bool,
}

/// The configuration from the arguments, range-checked by `Config::validate`
/// (so the rules are `env-multiwalker --set`'s), with the error naming the
/// argument, the value given and the values allowed.
///
/// All fields are set before the one validation, so that the check of
/// `terrain_length` (whose minimum depends on `n_walkers`) sees the
/// `n_walkers` given, whatever the order. An integer that does not fit its
/// field (a negative count, a `max_cycles` past `u32`) is put in as 0, which
/// the validation refuses for each of the three, and its message then shows
/// the value given.
fn build_config(args: &MultiwalkerArgs) -> PyResult<Config> {
    let mut given: Vec<(&'static str, i64)> = Vec::new();
    let mut fit = |field: &'static str, value: i64| -> usize {
        usize::try_from(value).unwrap_or_else(|_| {
            given.push((field, value));
            0
        })
    };
    let n_walkers = fit("n_walkers", args.n_walkers);
    let terrain_length = fit("terrain_length", args.terrain_length);
    let max_cycles = u32::try_from(args.max_cycles).unwrap_or_else(|_| {
        given.push(("max_cycles", args.max_cycles));
        0
    });
    let config = Config {
        n_walkers,
        position_noise: args.position_noise,
        angle_noise: args.angle_noise,
        forward_reward: args.forward_reward,
        terminate_reward: args.terminate_reward,
        fall_reward: args.fall_reward,
        shared_reward: args.shared_reward,
        terminate_on_fall: args.terminate_on_fall,
        remove_on_fall: args.remove_on_fall,
        terrain_length,
        max_cycles,
        max_cycles_truncates: args.max_cycles_truncates,
    };
    match config.validate() {
        Ok(()) => Ok(config),
        Err(ConfigError::OutOfRange {
            field,
            value,
            allowed,
        }) => {
            let value = given
                .iter()
                .find(|(f, _)| *f == field)
                .map_or(value, |(_, v)| v.to_string());
            Err(PyValueError::new_err(format!(
                "invalid value {value} for `{field}`: allowed {allowed}"
            )))
        }
        Err(e) => Err(PyValueError::new_err(e.to_string())),
    }
}

/// Checks one step's actions (`n_walkers * 4` floats): the first NaN, named
/// by walker and entry. Other values are clipped to [-1, 1] by the game, as
/// the reference's ClipOutOfBoundsWrapper clips them.
fn check_actions(actions: &[f32], n_walkers: usize) -> PyResult<()> {
    if actions.len() != n_walkers * ACT_DIM {
        return Err(PyValueError::new_err(format!(
            "got {} action floats for {n_walkers} walkers; give {ACT_DIM} per walker \
             (an array of shape ({n_walkers}, {ACT_DIM}))",
            actions.len()
        )));
    }
    if let Some(i) = actions.iter().position(|a| a.is_nan()) {
        return Err(PyValueError::new_err(format!(
            "the action for walker_{} is NaN at entry {}; actions are 4 numbers, \
             clipped to [-1, 1]",
            i / ACT_DIM,
            i % ACT_DIM
        )));
    }
    Ok(())
}

/// What `step` returns: observations (flat), rewards, terminated, truncated,
/// and each walker's done flag after the step.
type StepResult<'py> = (
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<f32>>,
    bool,
    bool,
    Vec<bool>,
);

/// One Multiwalker environment.
#[pyclass(module = "cliplab_pistonball._core")]
pub(crate) struct MultiwalkerCore {
    config: Config,
    /// `None` until the first `reset`.
    game: Option<Game>,
    obs: Vec<f32>,
    rewards: Vec<f32>,
    /// The frame that `render()` paints from scratch (created on first use).
    render_frame: Option<Frame>,
    /// The reference's `lidar_render`: 0 at each reset, + 1 (mod 100) at
    /// each `render()`, and it picks the lidar ray that render shows.
    lidar_render: u32,
    broken: bool,
}

impl MultiwalkerCore {
    fn game(&self) -> PyResult<&Game> {
        self.game
            .as_ref()
            .ok_or_else(|| PyValueError::new_err("call reset() before using the environment"))
    }
}

#[pymethods]
impl MultiwalkerCore {
    #[new]
    fn new(config: MultiwalkerArgs) -> PyResult<MultiwalkerCore> {
        let config = build_config(&config)?;
        let mut broken = false;
        guarded_in(PACKAGE, "the constructor", &mut broken, || {
            let n = config.n_walkers;
            Ok(MultiwalkerCore {
                obs: vec![0.0; n * OBS_DIM],
                rewards: vec![0.0; n],
                config,
                game: None,
                render_frame: None,
                lidar_render: 0,
                broken: false,
            })
        })
    }

    /// Starts an episode and returns every walker's observation (flat).
    /// With a seed: the reference's `reset(seed=seed)` (its terrain, reset
    /// push and first observation). Without: the next episode of the stream.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let mut broken = self.broken;
        let result = guarded_in(PACKAGE, "reset", &mut broken, || {
            let obs = &mut self.obs;
            match (seed, self.game.as_mut()) {
                (Some(seed), Some(game)) => game.reset_with_seed(seed, obs),
                (Some(seed), None) => {
                    // A new game is already reset on `seed`; the reset
                    // again gives its first observation (the same episode).
                    let mut game = Game::new(&self.config, seed);
                    game.reset_with_seed(seed, obs);
                    self.game = Some(game);
                }
                (None, Some(game)) => game.reset(obs),
                (None, None) => {
                    return Err(PyValueError::new_err(
                        "the first reset() needs a seed (the Python wrapper draws one)",
                    ));
                }
            }
            self.lidar_render = 0;
            Ok(PyArray1::from_slice(py, &self.obs))
        });
        self.broken = broken;
        result
    }

    /// One step of every walker: (observations, rewards, terminated,
    /// truncated, done per walker). `actions`: `n_walkers * 4` float32,
    /// walker-major; a done walker's are ignored. Does not reset.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<StepResult<'py>> {
        let mut broken = self.broken;
        let result = guarded_in(PACKAGE, "step", &mut broken, || {
            let actions = actions
                .as_slice()
                .map_err(|e| PyValueError::new_err(format!("actions: {e}")))?;
            check_actions(actions, self.config.n_walkers)?;
            let Some(game) = self.game.as_mut() else {
                return Err(PyValueError::new_err(
                    "call reset() before step(): there is no episode yet",
                ));
            };
            // Copied, so that no Python thread can change them while the
            // interpreter is released below.
            let actions = actions.to_vec();
            let (obs, rewards) = (&mut self.obs, &mut self.rewards);
            let status = py
                .detach(|| game.step(&actions, obs, rewards))
                .map_err(|e| match e {
                    ActionError::NaN { walker, joint, .. } => PyValueError::new_err(format!(
                        "the action for walker_{walker} is NaN at entry {joint}"
                    )),
                    other => PyValueError::new_err(other.to_string()),
                })?;
            let done = game.agent_done().to_vec();
            Ok((
                PyArray1::from_slice(py, &self.obs),
                PyArray1::from_slice(py, &self.rewards),
                status.terminated,
                status.truncated,
                done,
            ))
        });
        self.broken = broken;
        result
    }

    /// The frame of the present state (400 x 600 x 3 bytes, flat), as the
    /// reference's `render()` draws it: painted from scratch, with the lidar
    /// ray of the reference's sweep, which moves on at each call (as its
    /// `lidar_render` does), not at each step.
    fn render<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u8>>> {
        let mut broken = self.broken;
        let result = guarded_in(PACKAGE, "render", &mut broken, || {
            let game = self.game.as_ref().ok_or_else(|| {
                PyValueError::new_err("call reset() before render(): there is no episode yet")
            })?;
            self.lidar_render = (self.lidar_render + 1) % 100;
            let mut view = game.view();
            // `Lidar::Sweep` draws the ray of render number `frames + 1`
            // (`render::scene::sweep_ray`): this is render `lidar_render`.
            view.frames = (self.lidar_render + 99) % 100;
            let frame = self.render_frame.get_or_insert_with(Frame::new);
            frame.draw(&view, Lidar::Sweep);
            Ok(PyArray1::from_slice(py, &frame.rgb))
        });
        self.broken = broken;
        result
    }

    /// (height, width) of a rendered frame: the reference's (VIEWPORT_H,
    /// VIEWPORT_W).
    #[getter]
    fn frame_size(&self) -> (usize, usize) {
        (render::HEIGHT, render::WIDTH)
    }

    /// The package's (x, y, angle): metres, y up, radians.
    fn package_pose(&self) -> PyResult<(f64, f64, f64)> {
        Ok(self.game()?.package_pose())
    }

    /// Each walker's hull (x, y) in metres, `None` once removed.
    fn hull_positions(&self) -> PyResult<Vec<Option<(f64, f64)>>> {
        let game = self.game()?;
        Ok((0..game.n_walkers())
            .map(|i| game.hull_position(i))
            .collect())
    }

    /// Walkers that fell this episode.
    fn fallen(&self) -> PyResult<Vec<bool>> {
        Ok(self.game()?.fallen().to_vec())
    }

    /// Steps done in this episode; 0 before the first reset, as the
    /// reference's `frames`.
    #[getter]
    fn frames(&self) -> u32 {
        self.game.as_ref().map_or(0, Game::frames)
    }

    #[getter]
    fn n_walkers(&self) -> usize {
        self.config.n_walkers
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        OBS_DIM
    }

    #[getter]
    fn act_dim(&self) -> usize {
        ACT_DIM
    }

    /// The configuration in `env-multiwalker`'s TOML form (`--config FILE`).
    #[getter]
    fn config_toml(&self) -> String {
        self.config.to_toml_string()
    }
}

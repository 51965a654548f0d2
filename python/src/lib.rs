//! Python bindings of `env_pistonball` (the `cliplab_pistonball._core` module).
//!
//! Two classes, both thin: `Core` is one environment (a `Game` and its
//! `Observer`) for the PettingZoo `ParallelEnv` written in Python, and
//! `VecCore` is a `BatchEnv` that steps into numpy arrays it owns, which the
//! Python `VectorPistonball` hands to the caller as typed views (zero-copy).
//!
//! Observations cross the boundary as flat `uint8` arrays; the Python side
//! views them with the mode's dtype and shape (`obs_dtype`, `obs_shape`, both
//! from `Config::obs_layout`), so an observation mode added to
//! `env_pistonball` needs no change here: `obs_mode` is parsed by
//! `Config::set`, exactly as `env-pistonball --set obs_mode=...` parses it.
//!
//! Every input from Python is checked here before it reaches `env_pistonball`
//! (whose size checks are assertions), and each entry point runs under
//! `catch_unwind`, so a bug surfaces as a `RuntimeError`, never as a panic
//! crossing into the interpreter.
//!
//! The same module also holds `MultiwalkerCore` (`multiwalker.rs`), one
//! `env_multiwalker` game for the `cliplab_multiwalker` package's
//! `ParallelEnv`, so that one wheel and one extension carry both games.

mod multiwalker;

use std::panic::{AssertUnwindSafe, catch_unwind};

use env_pistonball::batch::{BatchEnv, EpisodeStats, StepBuffers};
use env_pistonball::config::{Config, ObsDtype};
use env_pistonball::game::{Game, piston_body_x};
use env_pistonball::observe::Observer;
use env_pistonball::render::Frame;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// Runs `f`, turning a panic (a bug in this crate or in `env_pistonball`) into
/// a `RuntimeError` that says so. `broken` is set so the object refuses later
/// calls: its state is unknown after a panic.
fn guarded<T>(what: &str, broken: &mut bool, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    guarded_in("cliplab_pistonball", what, broken, f)
}

/// [`guarded`] for the Python package `package` (whose name the messages give).
pub(crate) fn guarded_in<T>(
    package: &str,
    what: &str,
    broken: &mut bool,
    f: impl FnOnce() -> PyResult<T>,
) -> PyResult<T> {
    if *broken {
        return Err(PyRuntimeError::new_err(format!(
            "{package}: {what}: this environment hit an internal error earlier \
             and cannot be used any more; create a new one"
        )));
    }
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(payload) => {
            *broken = true;
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(PyRuntimeError::new_err(format!(
                "{package}: internal error in {what}: {message} (this is a bug; \
                 please report it with the arguments that caused it)"
            )))
        }
    }
}

/// `pistonball_v6`'s constructor arguments and `obs_mode`, as both classes
/// take them: one dict, its values type-checked by the Python side
/// (`_config.core_args`).
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct ConfigArgs {
    n_pistons: i64,
    time_penalty: f64,
    continuous: bool,
    random_drop: bool,
    random_rotate: bool,
    ball_mass: f64,
    ball_friction: f64,
    ball_elasticity: f64,
    max_cycles: i64,
    obs_mode: String,
}

/// The environment configuration from the constructor arguments, each set
/// through `Config::set` so that values are parsed and range-checked exactly
/// as on the `env-pistonball` command line, and the error names the argument
/// and its allowed values.
fn build_config(args: &ConfigArgs) -> PyResult<Config> {
    let mut config = Config::default();
    let fields: [(&str, String); 10] = [
        ("n_pistons", args.n_pistons.to_string()),
        ("time_penalty", args.time_penalty.to_string()),
        ("continuous", args.continuous.to_string()),
        ("random_drop", args.random_drop.to_string()),
        ("random_rotate", args.random_rotate.to_string()),
        ("ball_mass", args.ball_mass.to_string()),
        ("ball_friction", args.ball_friction.to_string()),
        ("ball_elasticity", args.ball_elasticity.to_string()),
        ("max_cycles", args.max_cycles.to_string()),
        ("obs_mode", args.obs_mode.clone()),
    ];
    for (field, value) in &fields {
        config
            .set(field, value)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
    }
    Ok(config)
}

/// Checks one environment's actions: `Err((agent, reason))` for the first bad one.
/// Discrete actions must be exactly 0, 1 or 2 (the caller has already refused
/// non-integer dtypes); continuous ones any number but NaN (they are clipped
/// to [-1, 1], as the reference's ClipOutOfBoundsWrapper does, and NaN is an
/// error there too).
fn check_actions(actions: &[f32], continuous: bool) -> Result<(), (usize, String)> {
    for (i, &a) in actions.iter().enumerate() {
        if continuous {
            if a.is_nan() {
                return Err((
                    i,
                    "is NaN; continuous actions are numbers, clipped to [-1, 1]".to_string(),
                ));
            }
        } else if !(a == 0.0 || a == 1.0 || a == 2.0) {
            return Err((
                i,
                format!("is {a}; discrete actions are 0 (down), 1 (hold) or 2 (up)"),
            ));
        }
    }
    Ok(())
}

fn dtype_name(dtype: ObsDtype) -> &'static str {
    match dtype {
        ObsDtype::U8 => "uint8",
        ObsDtype::F32 => "float32",
    }
}

/// A zeroed `uint8` array of `len` bytes. (Zeroed rather than uninitialised:
/// the cost is small next to a step, and no Rust reference to uninitialised
/// memory is ever made.)
fn new_bytes(py: Python<'_>, len: usize) -> Bound<'_, PyArray1<u8>> {
    PyArray1::<u8>::zeros(py, [len], false)
}

pub(crate) fn not_writeable(what: &str, e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!(
        "cannot write the {what} array ({e}); do not make the environment's arrays \
         read-only or hold a Rust borrow of them"
    ))
}

/// What `Core.step` returns: observations (flat bytes), rewards, terminated, truncated.
type StepResult<'py> = (
    Bound<'py, PyArray1<u8>>,
    Bound<'py, PyArray1<f32>>,
    bool,
    bool,
);

/// One Pistonball environment.
#[pyclass(module = "cliplab_pistonball._core")]
struct Core {
    config: Config,
    /// `None` until the first `reset`.
    game: Option<Game>,
    observer: Observer,
    /// The frame that `render()` paints from scratch (created on first use).
    render_frame: Option<Frame>,
    rewards: Vec<f32>,
    broken: bool,
}

impl Core {
    fn game(&self) -> PyResult<&Game> {
        self.game
            .as_ref()
            .ok_or_else(|| PyValueError::new_err("call reset() before using the environment"))
    }

    fn observe<'py>(&self, py: Python<'py>, game: &Game) -> PyResult<Bound<'py, PyArray1<u8>>> {
        let bytes = self.config.n_pistons * self.config.obs_layout().bytes_per_agent;
        let out = new_bytes(py, bytes);
        {
            let mut rw = out
                .try_readwrite()
                .map_err(|e| not_writeable("observation", e))?;
            let slice = rw
                .as_slice_mut()
                .map_err(|e| not_writeable("observation", e))?;
            self.observer.write(game, slice);
        }
        Ok(out)
    }

    fn frame_to_numpy<'py>(py: Python<'py>, frame: &Frame) -> Bound<'py, PyArray1<u8>> {
        PyArray1::from_slice(py, &frame.rgb)
    }
}

#[pymethods]
impl Core {
    #[new]
    fn new(config: ConfigArgs) -> PyResult<Core> {
        let config = build_config(&config)?;
        let mut broken = false;
        guarded("the constructor", &mut broken, || {
            Ok(Core {
                observer: Observer::new(&config),
                rewards: vec![0.0; config.n_pistons],
                config,
                game: None,
                render_frame: None,
                broken: false,
            })
        })
    }

    /// Starts an episode and returns every agent's observation (flat bytes).
    /// With a seed: the first episode of the stream that seed starts (the
    /// episode `env-pistonball rollout --seed SEED` starts with). Without:
    /// the next episode of the current stream.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray1<u8>>> {
        let mut broken = self.broken;
        let result = guarded("reset", &mut broken, || {
            let game = match (seed, self.game.take()) {
                (Some(seed), _) => Game::new(&self.config, seed),
                (None, Some(mut game)) => {
                    game.reset();
                    game
                }
                (None, None) => {
                    return Err(PyValueError::new_err(
                        "the first reset() needs a seed (the Python wrapper draws one)",
                    ));
                }
            };
            self.observer.on_reset(&game);
            self.game = Some(game);
            let game = self.game()?;
            self.observe(py, game)
        });
        self.broken = broken;
        result
    }

    /// One cycle: (observations as flat bytes, rewards, terminated, truncated).
    /// `actions` has one float32 per piston. Does not reset.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<StepResult<'py>> {
        let mut broken = self.broken;
        let result = guarded("step", &mut broken, || {
            let actions = actions
                .as_slice()
                .map_err(|e| PyValueError::new_err(format!("actions: {e}")))?;
            let n = self.config.n_pistons;
            if actions.len() != n {
                return Err(PyValueError::new_err(format!(
                    "got {} actions for {n} pistons; give one per piston",
                    actions.len()
                )));
            }
            check_actions(actions, self.config.continuous).map_err(|(i, reason)| {
                PyValueError::new_err(format!("the action for piston_{i} {reason}"))
            })?;
            let Some(game) = self.game.as_mut() else {
                return Err(PyValueError::new_err(
                    "call reset() before step(): there is no episode yet",
                ));
            };
            // Copied, so that no Python thread can change them while the
            // interpreter is released below.
            let actions = actions.to_vec();
            let observer = &mut self.observer;
            let rewards = &mut self.rewards;
            // The physics and the painting touch no Python object: let other
            // Python threads run meanwhile.
            let outcome = py.detach(|| {
                let outcome = game.step(&actions, rewards);
                observer.on_step(game);
                outcome
            });
            let game = self.game()?;
            let obs = self.observe(py, game)?;
            let rewards = PyArray1::from_slice(py, &self.rewards);
            Ok((obs, rewards, outcome.terminated, outcome.truncated))
        });
        self.broken = broken;
        result
    }

    /// The full frame (H x W x 3 bytes, flat) painted from scratch for the
    /// current state, as the reference's `render()` repaints the background.
    fn render<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u8>>> {
        let mut broken = self.broken;
        let result = guarded("render", &mut broken, || {
            let game = self.game.as_ref().ok_or_else(|| {
                PyValueError::new_err("call reset() before render(): there is no episode yet")
            })?;
            let frame = self
                .render_frame
                .get_or_insert_with(|| Frame::new(self.config.n_pistons));
            frame.draw_reset(&game.frame_view());
            Ok(Core::frame_to_numpy(py, frame))
        });
        self.broken = broken;
        result
    }

    /// The frame the pixel observations are cropped from (in the vector
    /// mode, which keeps none, the frame `render()` paints).
    fn state<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u8>>> {
        if let Some(frame) = self.observer.frame() {
            self.game()?;
            return Ok(Core::frame_to_numpy(py, frame));
        }
        self.render(py)
    }

    /// The ball: (x, y, vx, vy, angle, angular velocity), screen pixels with
    /// y down, px/s, radians and rad/s (pymunk's conventions).
    fn ball(&self) -> PyResult<(f32, f32, f32, f32, f32, f32)> {
        let game = self.game()?;
        let (x, y) = game.ball_position();
        let (vx, vy) = game.ball_velocity();
        Ok((x, y, vx, vy, game.ball_angle(), game.ball_angvel()))
    }

    /// Each piston's body y in px (its top surface is y - 5).
    fn piston_y(&self) -> PyResult<Vec<f32>> {
        Ok(self.game()?.piston_y().to_vec())
    }

    /// Each piston's body point (x, y) in px, as the reference's
    /// `pistonList[i].position`: x is the capsule's left end, 45 + 40 i.
    fn piston_positions(&self) -> PyResult<Vec<(f32, f32)>> {
        let game = self.game()?;
        let positions = game.piston_y().iter().enumerate();
        Ok(positions.map(|(i, &y)| (piston_body_x(i), y)).collect())
    }

    /// Cycles done in this episode; 0 before the first reset, as the
    /// reference's `frames` (set in its constructor).
    #[getter]
    fn frames(&self) -> u32 {
        self.game.as_ref().map_or(0, Game::frames)
    }

    /// (height, width) of the full frame.
    #[getter]
    fn frame_size(&self) -> (usize, usize) {
        let frame_width = Frame::width_for(self.config.n_pistons);
        (env_pistonball::render::FRAME_HEIGHT, frame_width)
    }
}

/// A batch of environments stepped together into arrays this object owns.
#[pyclass(module = "cliplab_pistonball._core")]
struct VecCore {
    config: Config,
    batch: BatchEnv,
    // The arrays the batch writes in place, each readable from Python as
    // `<name>_buffer` (pyo3's getter hands out the array itself, not a copy).
    #[pyo3(get, name = "obs_buffer")]
    obs: Py<PyArray1<u8>>,
    #[pyo3(get, name = "final_obs_buffer")]
    final_obs: Py<PyArray1<u8>>,
    #[pyo3(get, name = "reward_buffer")]
    rewards: Py<PyArray1<f32>>,
    #[pyo3(get, name = "terminated_buffer")]
    terminated: Py<PyArray1<u8>>,
    #[pyo3(get, name = "truncated_buffer")]
    truncated: Py<PyArray1<u8>>,
    /// Per environment, the last finished episode: return (mean over agents),
    /// length, success. Written for the environments that finished this step.
    #[pyo3(get, name = "episode_return_buffer")]
    episode_return: Py<PyArray1<f32>>,
    #[pyo3(get, name = "episode_length_buffer")]
    episode_length: Py<PyArray1<u32>>,
    #[pyo3(get, name = "episode_success_buffer")]
    episode_success: Py<PyArray1<u8>>,
    finished: Vec<EpisodeStats>,
    broken: bool,
}

fn seeds_for(base: u64, n_envs: usize) -> Vec<u64> {
    (0..n_envs as u64).map(|i| base.wrapping_add(i)).collect()
}

impl VecCore {
    /// Runs `f` on the batch with every buffer borrowed mutably.
    fn with_buffers<R>(
        &mut self,
        py: Python<'_>,
        f: impl FnOnce(&mut BatchEnv, StepBuffers<'_>, &mut Vec<EpisodeStats>) -> R,
    ) -> PyResult<R> {
        let obs = self.obs.bind(py);
        let final_obs = self.final_obs.bind(py);
        let rewards = self.rewards.bind(py);
        let terminated = self.terminated.bind(py);
        let truncated = self.truncated.bind(py);
        let mut obs = obs
            .try_readwrite()
            .map_err(|e| not_writeable("observation", e))?;
        let mut final_obs = final_obs
            .try_readwrite()
            .map_err(|e| not_writeable("final observation", e))?;
        let mut rewards = rewards
            .try_readwrite()
            .map_err(|e| not_writeable("reward", e))?;
        let mut terminated = terminated
            .try_readwrite()
            .map_err(|e| not_writeable("termination", e))?;
        let mut truncated = truncated
            .try_readwrite()
            .map_err(|e| not_writeable("truncation", e))?;
        let buffers = StepBuffers {
            obs: obs
                .as_slice_mut()
                .map_err(|e| not_writeable("observation", e))?,
            final_obs: final_obs
                .as_slice_mut()
                .map_err(|e| not_writeable("final observation", e))?,
            rewards: rewards
                .as_slice_mut()
                .map_err(|e| not_writeable("reward", e))?,
            terminated: terminated
                .as_slice_mut()
                .map_err(|e| not_writeable("termination", e))?,
            truncated: truncated
                .as_slice_mut()
                .map_err(|e| not_writeable("truncation", e))?,
        };
        Ok(f(&mut self.batch, buffers, &mut self.finished))
    }

    fn record_episodes(&mut self, py: Python<'_>) -> PyResult<()> {
        if self.finished.is_empty() {
            return Ok(());
        }
        let ret = self.episode_return.bind(py);
        let len = self.episode_length.bind(py);
        let success = self.episode_success.bind(py);
        let mut ret = ret
            .try_readwrite()
            .map_err(|e| not_writeable("episode", e))?;
        let mut len = len
            .try_readwrite()
            .map_err(|e| not_writeable("episode", e))?;
        let mut success = success
            .try_readwrite()
            .map_err(|e| not_writeable("episode", e))?;
        let ret = ret
            .as_slice_mut()
            .map_err(|e| not_writeable("episode", e))?;
        let len = len
            .as_slice_mut()
            .map_err(|e| not_writeable("episode", e))?;
        let success = success
            .as_slice_mut()
            .map_err(|e| not_writeable("episode", e))?;
        for stats in self.finished.drain(..) {
            ret[stats.env] = stats.ret;
            len[stats.env] = stats.length;
            success[stats.env] = u8::from(stats.success);
        }
        Ok(())
    }
}

#[pymethods]
impl VecCore {
    #[new]
    fn new(py: Python<'_>, num_envs: i64, seed: u64, config: ConfigArgs) -> PyResult<VecCore> {
        // A bound keeps the buffers of a sane size (4096 pixel environments
        // of 20 pistons are already 13 GB of observations).
        const MAX_ENVS: i64 = 4096;
        if !(1..=MAX_ENVS).contains(&num_envs) {
            return Err(PyValueError::new_err(format!(
                "invalid value {num_envs} for `num_envs`: allowed an integer in 1..={MAX_ENVS}"
            )));
        }
        let n_envs = num_envs as usize;
        let config = build_config(&config)?;
        let mut broken = false;
        guarded("the constructor", &mut broken, || {
            let batch = BatchEnv::new(&config, &seeds_for(seed, n_envs))
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            let agents = n_envs * config.n_pistons;
            let obs_bytes = agents * batch.bytes_per_agent();
            Ok(VecCore {
                obs: new_bytes(py, obs_bytes).unbind(),
                final_obs: new_bytes(py, obs_bytes).unbind(),
                rewards: PyArray1::<f32>::zeros(py, [agents], false).unbind(),
                terminated: new_bytes(py, n_envs).unbind(),
                truncated: new_bytes(py, n_envs).unbind(),
                episode_return: PyArray1::<f32>::zeros(py, [n_envs], false).unbind(),
                episode_length: PyArray1::<u32>::zeros(py, [n_envs], false).unbind(),
                episode_success: new_bytes(py, n_envs).unbind(),
                finished: Vec::with_capacity(n_envs),
                batch,
                config,
                broken: false,
            })
        })
    }

    /// Starts a new episode in every environment. With a seed, environment i
    /// restarts on the stream of `seed + i`; without, each goes on to the next
    /// episode of its stream.
    #[pyo3(signature = (seed=None))]
    fn reset(&mut self, py: Python<'_>, seed: Option<u64>) -> PyResult<()> {
        let mut broken = self.broken;
        let result = guarded("reset", &mut broken, || {
            if let Some(seed) = seed {
                let seeds = seeds_for(seed, self.batch.n_envs());
                self.batch = BatchEnv::new(&self.config, &seeds)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?;
            }
            self.with_buffers(py, |batch, buffers, _| batch.reset(buffers))
        });
        self.broken = broken;
        result
    }

    /// One cycle of every environment. `actions`: n_envs * n_pistons float32,
    /// env-major. Finished environments reset automatically.
    fn step(&mut self, py: Python<'_>, actions: PyReadonlyArray1<'_, f32>) -> PyResult<()> {
        let mut broken = self.broken;
        let result = guarded("step", &mut broken, || {
            let actions = actions
                .as_slice()
                .map_err(|e| PyValueError::new_err(format!("actions: {e}")))?;
            let n = self.config.n_pistons;
            let n_envs = self.batch.n_envs();
            if actions.len() != n_envs * n {
                return Err(PyValueError::new_err(format!(
                    "got {} actions for {n_envs} environments of {n} pistons; \
                     give an array of shape ({n_envs}, {n})",
                    actions.len()
                )));
            }
            check_actions(actions, self.config.continuous).map_err(|(i, reason)| {
                PyValueError::new_err(format!(
                    "the action of environment {}, piston_{} {reason}",
                    i / n,
                    i % n
                ))
            })?;
            self.with_buffers(py, |batch, buffers, finished| {
                batch.step(actions, buffers, finished)
            })?;
            self.record_episodes(py)
        });
        self.broken = broken;
        result
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.n_envs()
    }

    /// The ball of environment `env` (as `Core.ball`), for scripted policies.
    fn ball(&self, env: usize) -> PyResult<(f32, f32, f32, f32, f32, f32)> {
        if env >= self.batch.n_envs() {
            return Err(PyValueError::new_err(format!(
                "environment {env} is not in the batch of {}",
                self.batch.n_envs()
            )));
        }
        let game = self.batch.game(env);
        let (x, y) = game.ball_position();
        let (vx, vy) = game.ball_velocity();
        Ok((x, y, vx, vy, game.ball_angle(), game.ball_angvel()))
    }
}

/// The getters `Core` and `VecCore` share, read from the class's `config`:
/// one definition for both (a second `#[pymethods]` block per class, which
/// pyo3's `multiple-pymethods` feature allows).
macro_rules! config_getters {
    ($class:ty) => {
        #[pymethods]
        impl $class {
            #[getter]
            fn n_pistons(&self) -> usize {
                self.config.n_pistons
            }

            #[getter]
            fn obs_mode(&self) -> &'static str {
                self.config.obs_mode.name()
            }

            #[getter]
            fn obs_shape(&self) -> Vec<usize> {
                self.config.obs_layout().shape
            }

            #[getter]
            fn obs_dtype(&self) -> &'static str {
                dtype_name(self.config.obs_layout().dtype)
            }

            /// The configuration in `env-pistonball`'s TOML form (`--config FILE`).
            #[getter]
            fn config_toml(&self) -> String {
                self.config.to_toml_string()
            }
        }
    };
}

config_getters!(Core);
config_getters!(VecCore);

#[pymodule]
#[pyo3(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Core>()?;
    m.add_class::<VecCore>()?;
    m.add("MAX_PISTONS", env_pistonball::config::MAX_PISTONS)?;
    m.add_class::<multiwalker::MultiwalkerCore>()?;
    m.add("MAX_WALKERS", env_multiwalker::config::MAX_WALKERS)?;
    m.add(
        "MAX_TERRAIN_LENGTH",
        env_multiwalker::config::MAX_TERRAIN_LENGTH,
    )?;
    Ok(())
}

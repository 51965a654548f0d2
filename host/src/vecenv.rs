//! The trainer's view of a batch of environments.
//!
//! Two implementations: the shared-memory pool of environment processes
//! (`pool::Pool`, the default) and an in-process batch (`pool::local::LocalVecEnv`,
//! for tests and baselines). The trainer is written against this trait only.
//!
//! Conventions (both implementations follow them exactly):
//! - Environments are numbered 0..n_envs; agents 0..n_agents within
//!   an environment. Every per-agent array is env-major: index `env * n_agents + agent`.
//! - Observations are bytes: `ObsDtype::U8` pixels, or `ObsDtype::F32` features
//!   stored little-endian (read them with `f32::from_le_bytes`; the slices need
//!   not be 4-byte aligned).
//! - Auto-reset: after a step in which environment e terminated or was
//!   truncated, `obs` of e is already the first observation of its next
//!   episode, and `final_obs` of e holds the last observation of the episode
//!   that ended (for bootstrapping a truncated episode's value). `final_obs` of
//!   an environment that did not finish is unspecified.
//! - A worker crash: the environments that were in flight are reported with
//!   `truncated = 1`, `EpisodeEnd::interrupted = true` and reward 0; their
//!   `obs` is the first observation of a fresh episode. Their `final_obs` is
//!   zeros, not an observation: the pool has released the shared memory of
//!   the previous step by then (see `pool::link`), so a caller that
//!   bootstraps an interrupted episode uses the observation it chose the
//!   lost step's actions on, which it holds (the trainer's collector does). No data from a dead
//!   worker is ever returned after its death. The replacement runs its
//!   environments on new seeds, listed in `StepView::restarts`;
//!   `VecEnv::restart` does the same to a healthy batch, which is how a
//!   resumed run replays the crash.

use std::ops::Range;

pub use abi::ObsDtype;
pub use abi::wire::AnnouncedActions;
use abi::wire::Announcement;

/// Static description of a batch: what its workers announced.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvSpec {
    /// The environment's name, e.g. `pistonball`.
    pub name: String,
    pub n_envs: usize,
    pub n_agents: usize,
    /// Shape of one agent's observation, e.g. `[4, 64, 64]` or `[F]`.
    pub obs_shape: Vec<usize>,
    pub obs_dtype: ObsDtype,
    /// One agent's action space: `n` discrete actions (sent as the index),
    /// or a box of continuous ones (one float per coordinate).
    pub actions: AnnouncedActions,
    /// The longest episode in steps (0: no limit).
    pub max_episode_steps: usize,
}

impl EnvSpec {
    /// The spec of `n_envs` environments of what `announcement` describes.
    pub fn from_announcement(
        announcement: &Announcement,
        n_envs: usize,
    ) -> Result<EnvSpec, abi::wire::WireError> {
        Ok(EnvSpec {
            name: announcement.name(),
            n_envs,
            n_agents: announcement.agents()?,
            obs_shape: announcement.obs_shape()?,
            obs_dtype: announcement.obs_dtype()?,
            actions: announcement.actions()?,
            max_episode_steps: announcement.max_episode_steps as usize,
        })
    }

    /// The same environments, `n_envs` of them.
    pub fn n_envs(&self, n_envs: usize) -> EnvSpec {
        EnvSpec {
            n_envs,
            ..self.clone()
        }
    }

    /// Floats of one agent's action in [`VecEnv::step`].
    pub fn action_floats(&self) -> usize {
        self.actions.floats()
    }

    /// One environment as a line of text, for errors that compare two.
    pub fn describe(&self) -> String {
        let limit = match self.max_episode_steps {
            0 => "no episode limit".to_string(),
            n => format!("episodes of at most {n} steps"),
        };
        format!(
            "{}: {} agents, observations {:?} of {:?}, {}, {limit}",
            self.name, self.n_agents, self.obs_shape, self.obs_dtype, self.actions
        )
    }

    /// Elements in one agent's observation.
    pub fn obs_len(&self) -> usize {
        self.obs_shape.iter().product()
    }
    /// Bytes in one agent's observation.
    pub fn obs_bytes(&self) -> usize {
        self.obs_len() * self.obs_dtype.size()
    }
}

/// An episode that ended in the last step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeEnd {
    pub env: usize,
    /// Environment steps in the episode.
    pub length: u32,
    /// Mean over agents of the undiscounted sum of rewards.
    pub ret: f32,
    /// The episode reached its goal (Pistonball: the ball reached the left
    /// wall; terminated, not truncated).
    pub success: bool,
    /// Cut short by a worker crash; not a real episode end.
    pub interrupted: bool,
}

/// Consecutive environments whose data sit in one buffer (one worker's shared
/// memory sample for the pool).
#[derive(Clone, Copy, Debug)]
pub struct Chunk<'a> {
    pub first_env: usize,
    pub n_envs: usize,
    /// `n_envs * n_agents * obs_bytes` bytes.
    pub obs: &'a [u8],
    /// Same layout as `obs`; see the module docs.
    pub final_obs: &'a [u8],
    /// `n_envs * n_agents`.
    pub rewards: &'a [f32],
    /// `n_envs`, 0 or 1.
    pub terminated: &'a [u8],
    /// `n_envs`, 0 or 1.
    pub truncated: &'a [u8],
}

/// An environment that was restarted on a new seed (its worker was
/// replaced): its next episode is the first of the stream seeded by `seed`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Restart {
    pub env: usize,
    pub seed: u64,
}

/// One step's results, borrowed from the environments until the next call.
#[derive(Debug)]
pub struct StepView<'a> {
    /// In environment order, covering 0..n_envs without gaps.
    pub chunks: Vec<Chunk<'a>>,
    /// Episodes that ended in this step.
    pub episodes: Vec<EpisodeEnd>,
    /// Environments restarted on new seeds in this step (a worker crash).
    pub restarts: Vec<Restart>,
}

/// A batch of environments stepped in lock step.
pub trait VecEnv {
    fn spec(&self) -> &EnvSpec;
    /// Resets every environment and returns the first observations
    /// (rewards 0, no flags set).
    fn reset(&mut self) -> anyhow::Result<StepView<'_>>;
    /// `actions` has `n_envs * n_agents * spec().action_floats()` entries:
    /// an index as a float per agent for discrete actions, the box's
    /// coordinates per agent for continuous ones.
    fn step(&mut self, actions: &[f32]) -> anyhow::Result<StepView<'_>>;
    /// Restarts environments on the given seeds, as a crash's replacement
    /// worker did (`StepView::restarts`): a resumed run replays the recorded
    /// actions and, at the step where the crash happened, these restarts.
    /// Returns every environment's current observation (the restarted ones'
    /// first of their new episode); its other fields are unspecified.
    fn restart(&mut self, restarts: &[Restart]) -> anyhow::Result<StepView<'_>>;

    /// Double buffering: how many groups of environments can step while the
    /// caller works on another group (1: the batch steps only as a whole).
    fn n_groups(&self) -> usize {
        1
    }
    /// The environments of group `group` (consecutive; the groups in order
    /// cover 0..n_envs).
    fn group_envs(&self, group: usize) -> Range<usize> {
        let _ = group;
        0..self.spec().n_envs
    }
    /// Whether a batch of one group (`n_groups() == 1`) steps in the
    /// background all the same: `begin_step(0, ..)` sends the whole batch
    /// its actions and returns, `finish_step(0)` waits. A seed group's
    /// collection steps every seed's batch so, one seed's while the host
    /// chooses another's actions.
    fn steps_in_background(&self) -> bool {
        false
    }
    /// Sends group `group` its actions (`group_envs(group).len() * n_agents`
    /// of them) and returns while it steps.
    fn begin_step(&mut self, group: usize, actions: &[f32]) -> anyhow::Result<()> {
        let _ = (group, actions);
        anyhow::bail!("this batch of environments cannot step a group on its own (n_groups = 1)")
    }
    /// Waits for group `group`'s step and returns its data: chunks for the
    /// group's environments only (the other groups' data are not touched);
    /// episodes and restarts of the group.
    fn finish_step(&mut self, group: usize) -> anyhow::Result<StepView<'_>> {
        let _ = group;
        anyhow::bail!("this batch of environments cannot step a group on its own (n_groups = 1)")
    }
    /// Worker processes lost so far: (crashed, timed out and killed).
    /// In-process environments lose none.
    fn workers_lost(&self) -> (u64, u64) {
        (0, 0)
    }
}

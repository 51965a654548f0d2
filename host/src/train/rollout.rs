//! Rollout collection through a `VecEnv`: inference on the current
//! observations, host-side sampling (seeded, so runs are reproducible on any
//! backend), stepping, and bookkeeping of rewards, episode ends and the
//! bootstrap values of truncated episodes.

use std::ops::Range;

use anyhow::{Context, anyhow, bail};
use burn::tensor::{Device, Tensor, TensorData};
use rand_pcg::Pcg64;

use super::action::{ActionHead, ActionSpace, Actions};
use super::categorical::log_prob;
use super::model::ActorCritic;
use super::returns::ValueNorm;
use crate::rundir::actions::ActionCodec;
use crate::vecenv::{EpisodeEnd, ObsDtype, Restart, StepView, VecEnv};
use policy::Policy;

pub mod policy;
mod steps;
pub use steps::{Rollout, RolloutArgs};

/// Observations of many agents, stored as the environment sends them (u8
/// pixels stay u8 until they are batched, a quarter of the memory).
#[derive(Clone, Debug)]
pub enum ObsRows {
    F32(Vec<f32>),
    U8(Vec<u8>),
}

impl ObsRows {
    pub fn new(dtype: ObsDtype) -> Self {
        match dtype {
            ObsDtype::F32 => ObsRows::F32(Vec::new()),
            ObsDtype::U8 => ObsRows::U8(Vec::new()),
        }
    }

    pub fn clear(&mut self) {
        match self {
            ObsRows::F32(v) => v.clear(),
            ObsRows::U8(v) => v.clear(),
        }
    }

    pub fn dtype(&self) -> ObsDtype {
        match self {
            ObsRows::F32(_) => ObsDtype::F32,
            ObsRows::U8(_) => ObsDtype::U8,
        }
    }

    /// Keeps the first `rows` rows.
    pub fn truncate_rows(&mut self, rows: usize, len: usize) {
        match self {
            ObsRows::F32(v) => v.truncate(rows * len),
            ObsRows::U8(v) => v.truncate(rows * len),
        }
    }

    /// Overwrites the rows from `first_row` on (rows of `len` elements) with
    /// observation bytes, read as `push_bytes` reads them; the rows must exist.
    pub fn overwrite_rows(&mut self, first_row: usize, len: usize, bytes: &[u8]) {
        let start = first_row * len;
        match self {
            ObsRows::F32(v) => {
                for (x, b) in v[start..start + bytes.len() / 4]
                    .iter_mut()
                    .zip(bytes.chunks_exact(4))
                {
                    *x = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                }
            }
            ObsRows::U8(v) => v[start..start + bytes.len()].copy_from_slice(bytes),
        }
    }

    /// Appends observation bytes (F32: little-endian, any alignment).
    pub fn push_bytes(&mut self, bytes: &[u8]) {
        match self {
            ObsRows::F32(v) => v.extend(
                bytes
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            ),
            ObsRows::U8(v) => v.extend_from_slice(bytes),
        }
    }

    /// Appends the `len` elements of row `row`, as f32 (pixels / 255).
    pub fn row_into(&self, row: usize, len: usize, out: &mut Vec<f32>) {
        let range = row * len..(row + 1) * len;
        match self {
            ObsRows::F32(v) => out.extend_from_slice(&v[range]),
            ObsRows::U8(v) => out.extend(v[range].iter().map(|&p| f32::from(p) / 255.0)),
        }
    }

    pub fn rows(&self, len: usize) -> usize {
        match self {
            ObsRows::F32(v) => v.len() / len,
            ObsRows::U8(v) => v.len() / len,
        }
    }

    /// Appends rows `first..first + n` of `other`.
    pub fn extend_rows(&mut self, other: &ObsRows, first: usize, n: usize, len: usize) {
        let range = first * len..(first + n) * len;
        match (self, other) {
            (ObsRows::F32(a), ObsRows::F32(b)) => a.extend_from_slice(&b[range]),
            (ObsRows::U8(a), ObsRows::U8(b)) => a.extend_from_slice(&b[range]),
            _ => {}
        }
    }

    /// The rows `rows` (of `len` elements), as f32 (pixels / 255).
    pub fn rows_f32(&self, rows: Range<usize>, len: usize) -> Vec<f32> {
        let range = rows.start * len..rows.end * len;
        match self {
            ObsRows::F32(v) => v[range].to_vec(),
            ObsRows::U8(v) => v[range].iter().map(|&p| f32::from(p) / 255.0).collect(),
        }
    }
}

/// Logits `[n, 3]` and (normalised) values `[n]` of observation rows, on the
/// inference device.
pub fn infer(
    model: &ActorCritic,
    obs: &ObsRows,
    obs_len: usize,
    dev: &Device,
) -> anyhow::Result<(Vec<f32>, Vec<f32>)> {
    infer_rows(model, obs, 0..obs.rows(obs_len), obs_len, dev)
}

/// Per sample of a collected batch: log pi(a | s) of `model` for the
/// recorded (discrete) actions, and its (normalised) values, on the
/// inference device; no gradients (MP-MAPPO scores its paths with it).
pub fn evaluate(
    model: &ActorCritic,
    buf: &RolloutBuffer,
    idev: &Device,
) -> anyhow::Result<(Vec<f32>, Vec<f32>)> {
    let (logits, values) = infer(model, &buf.obs, buf.obs_len, idev)?;
    let n_actions = logits.len() / buf.actions.len().max(1);
    if n_actions < 2 || logits.len() != buf.actions.len() * n_actions {
        return Err(anyhow!(
            "internal: {} logits for {} samples",
            logits.len(),
            buf.actions.len()
        ));
    }
    let Some(actions) = buf.actions.discrete() else {
        return Err(anyhow!(
            "internal: MP-MAPPO's paths are scored on discrete actions only"
        ));
    };
    let logp = actions
        .iter()
        .enumerate()
        .map(|(i, &a)| log_prob(&logits[i * n_actions..(i + 1) * n_actions], a as usize) as f32)
        .collect();
    Ok((logp, values))
}

/// As [`infer`], for the rows `rows` of `obs` only.
pub fn infer_rows(
    model: &ActorCritic,
    obs: &ObsRows,
    rows: Range<usize>,
    obs_len: usize,
    dev: &Device,
) -> anyhow::Result<(Vec<f32>, Vec<f32>)> {
    let n = rows.len();
    if n == 0 {
        return Ok((Vec::new(), Vec::new()));
    }
    let x = Tensor::<2>::from_data(
        TensorData::new(obs.rows_f32(rows, obs_len), [n, obs_len]),
        dev,
    );
    let (logits, values) = model.forward(x);
    let logits = logits
        .into_data()
        .try_into_vec::<f32>()
        .map_err(|e| anyhow!("reading logits: {e:?}"))?;
    let values = values
        .into_data()
        .try_into_vec::<f32>()
        .map_err(|e| anyhow!("reading values: {e:?}"))?;
    Ok((logits, values))
}

/// One update's worth of samples, time-major (`t * streams + s`).
pub struct RolloutBuffer {
    pub streams: usize,
    pub obs_len: usize,
    pub obs: ObsRows,
    pub actions: Actions,
    pub logp: Vec<f32>,
    /// Network outputs at collection time (normalised units).
    pub values_norm: Vec<f32>,
    pub rewards: Vec<f32>,
    pub terminated: Vec<u8>,
    pub truncated: Vec<u8>,
    /// V(final_obs), denormalised, where truncated.
    pub truncated_values: Vec<f32>,
    /// V of the observation after the last step, denormalised.
    pub last_values: Vec<f32>,
}

impl RolloutBuffer {
    fn with_capacity(
        streams: usize,
        obs_len: usize,
        dtype: ObsDtype,
        space: &ActionSpace,
        steps: usize,
    ) -> Self {
        let n = steps * streams;
        RolloutBuffer {
            streams,
            obs_len,
            obs: ObsRows::new(dtype),
            actions: space.actions_with_capacity(n),
            logp: Vec::with_capacity(n),
            values_norm: Vec::with_capacity(n),
            rewards: Vec::with_capacity(n),
            terminated: Vec::with_capacity(n),
            truncated: Vec::with_capacity(n),
            truncated_values: Vec::with_capacity(n),
            last_values: Vec::new(),
        }
    }

    pub fn steps(&self) -> usize {
        self.actions.len() / self.streams.max(1)
    }

    /// Drops everything past the first `steps` steps (choices made for a
    /// step that was never completed).
    fn keep_steps(&mut self, steps: usize) {
        let n = steps * self.streams;
        self.obs.truncate_rows(n, self.obs_len);
        self.actions.truncate(n);
        self.logp.truncate(n);
        self.values_norm.truncate(n);
        self.rewards.truncate(n);
        self.terminated.truncate(n);
        self.truncated.truncate(n);
        self.truncated_values.truncate(n);
    }
}

/// Keeps the current observations between steps and fills rollout buffers.
pub struct Collector {
    pub n_envs: usize,
    pub n_agents: usize,
    pub obs_len: usize,
    obs_bytes: usize,
    current: ObsRows,
    /// The policy's (and the environments') action space.
    space: ActionSpace,
}

/// What one environment step produced, for the caller's logs.
#[derive(Debug, Default)]
pub struct StepOutcome {
    /// Real episode ends (crash-interrupted ones left out), in env order.
    pub episodes: Vec<EpisodeEnd>,
    /// Episodes cut short by a worker crash.
    pub interrupted: usize,
    /// Environments restarted on new seeds by that crash (to record for resume).
    pub restarts: Vec<Restart>,
}

impl Collector {
    /// Resets the environments and reads the first observations; refuses
    /// environments whose actions are not of `space`, the policy's.
    pub fn start(env: &mut dyn VecEnv, space: &ActionSpace) -> anyhow::Result<Collector> {
        let spec = env.spec().clone();
        if ActionSpace::of_announced(&spec.actions)? != *space {
            bail!(
                "the policy acts in {}, but the environments ({}) announce {}; \
                 the config's action space must be the environment's (Pistonball: env.continuous)",
                space.announced(),
                spec.name,
                spec.actions
            );
        }
        let mut c = Collector {
            space: space.clone(),
            n_envs: spec.n_envs,
            n_agents: spec.n_agents,
            obs_len: spec.obs_len(),
            obs_bytes: spec.obs_bytes(),
            current: ObsRows::new(spec.obs_dtype),
        };
        let view = env.reset().context("resetting the environments")?;
        c.read_obs(&view);
        Ok(c)
    }

    fn streams(&self) -> usize {
        self.n_envs * self.n_agents
    }

    fn read_obs(&mut self, view: &StepView) {
        self.current.clear();
        for chunk in &view.chunks {
            self.current.push_bytes(chunk.obs);
        }
    }

    /// How the run directory records this collector's actions.
    pub fn action_codec(&self) -> ActionCodec {
        match &self.space {
            ActionSpace::Discrete { .. } => ActionCodec::Index,
            ActionSpace::Continuous(bounds) => ActionCodec::Floats { dim: bounds.dim() },
        }
    }

    /// Bytes of one step's record in the run directory's action log.
    pub fn action_record_bytes(&self) -> usize {
        self.action_codec().step_bytes(self.streams())
    }

    /// Replays a recorded run (resume): steps the environments with the
    /// recorded actions (records of [`Collector::action_record_bytes`]),
    /// without inference, and after step `i` restarts the environments
    /// that a worker crash restarted then (`restarts` holds `(i, restart)`
    /// pairs). This leaves them exactly where the recorded run left them,
    /// crashes included.
    pub fn replay(
        &mut self,
        env: &mut dyn VecEnv,
        actions: &[u8],
        restarts: &[(u64, Restart)],
    ) -> anyhow::Result<()> {
        let codec = self.action_codec();
        let mut a = Vec::new();
        for (i, step) in actions.chunks_exact(self.action_record_bytes()).enumerate() {
            codec.decode(step, &mut a);
            let view = env.step(&a).context("replaying recorded actions")?;
            self.read_obs(&view);
            let due: Vec<Restart> = restarts
                .iter()
                .filter(|(at, _)| *at == i as u64)
                .map(|(_, r)| *r)
                .collect();
            if !due.is_empty() {
                let view = env
                    .restart(&due)
                    .with_context(|| format!("replaying the worker crash of step {i}"))?;
                self.read_obs(&view);
            }
        }
        Ok(())
    }

    /// Collects up to `steps` steps. `on_step` gets each step's outcome and
    /// the actions taken, and returns false to stop early (the training
    /// target was reached, or Ctrl-C); the buffer then holds fewer steps.
    /// With `until_episode_end` the rollout ends with its episode, and an
    /// episode that ended is a whole rollout even where `on_step` stops.
    ///
    /// With `double_buffer` and an environment batch of two or more groups
    /// (the pool's two halves of its workers), each group steps while the
    /// policy chooses the other group's actions; otherwise the whole batch
    /// steps at once. Both give the same actions from the same RNG stream
    /// (groups are sampled in environment order, step by step); only the
    /// network's rounding may differ, as it runs on half batches. A batch
    /// that steps in the background (`VecEnv::steps_in_background`, the
    /// pool) is sent each step as soon as its actions are chosen, and
    /// waited for when its data are needed; the same numbers either way.
    /// The steps themselves: [`Collector::begin`], [`Collector::advance`].
    pub fn collect(
        &mut self,
        env: &mut dyn VecEnv,
        args: CollectArgs,
        on_step: &mut dyn FnMut(&StepOutcome, &[f32]) -> anyhow::Result<bool>,
    ) -> anyhow::Result<(RolloutBuffer, bool)> {
        let CollectArgs {
            model,
            fused,
            norm,
            dev,
            steps,
            until_episode_end,
            double_buffer,
            rng,
            timing,
        } = args;
        let args = RolloutArgs {
            model,
            fused,
            norm: norm.clone(),
            steps,
            until_episode_end,
            double_buffer,
            rng: rng.clone(),
        };
        let mut rollout = self.begin(env, args, dev, timing)?;
        while !self.advance(env, &mut rollout, dev, timing, on_step)? {}
        let (buf, stopped, used) = self.end(rollout, dev, timing)?;
        *rng = used;
        Ok((buf, stopped))
    }

    /// Chooses the actions of the environments `envs` from their current
    /// observations and records the choice (observation, action, its
    /// log-probability, the value) in `buf`. Returns the actions.
    fn choose(
        &self,
        envs: Range<usize>,
        buf: &mut RolloutBuffer,
        ctx: &mut StepCtx,
    ) -> anyhow::Result<Vec<f32>> {
        let started = std::time::Instant::now();
        let rows = envs.start * self.n_agents..envs.end * self.n_agents;
        let (outputs, values) =
            ctx.model
                .infer(&self.current, rows.clone(), self.obs_len, ctx.dev)?;
        let k = ctx.head.outputs();
        if let Some(i) = outputs.iter().chain(&values).position(|x| !x.is_finite()) {
            // Index i runs over the actor's outputs (k per row), then the values.
            let row = if i < outputs.len() {
                i / k
            } else {
                i - outputs.len()
            };
            bail!(
                "non-finite network output during collection (agent {})",
                (rows.start + row) % self.n_agents
            );
        }
        let mut actions = Vec::with_capacity(rows.len() * k);
        for row in outputs.chunks_exact(k) {
            let logp = ctx
                .head
                .choose(row, false, ctx.rng, &mut actions, Some(&mut buf.actions));
            buf.logp.push(logp as f32);
        }
        buf.values_norm.extend_from_slice(&values);
        buf.obs
            .extend_rows(&self.current, rows.start, rows.len(), self.obs_len);
        ctx.timing.inference_s += started.elapsed().as_secs_f64();
        Ok(actions)
    }

    /// Takes in one group's step: rewards and flags into `buf`, the bootstrap
    /// values of its truncated episodes into `trunc_values`, its episode ends
    /// into `outcome`, and its new observations as current.
    fn absorb(
        &mut self,
        view: &StepView,
        buf: &mut RolloutBuffer,
        trunc_values: &mut [f32],
        outcome: &mut StepOutcome,
        ctx: &mut StepCtx,
    ) -> anyhow::Result<()> {
        // Rewards and flags (per env -> per agent).
        let mut ended_truncated = Vec::new();
        for chunk in &view.chunks {
            buf.rewards.extend_from_slice(chunk.rewards);
            for e in 0..chunk.n_envs {
                let term = chunk.terminated[e];
                let trunc = u8::from(chunk.truncated[e] != 0 && term == 0);
                for _ in 0..self.n_agents {
                    buf.terminated.push(term);
                    buf.truncated.push(trunc);
                }
                if trunc != 0 {
                    ended_truncated.push((chunk.first_env + e, chunk, e));
                }
            }
        }
        // Bootstrap values of truncated episodes from their final observations.
        if !ended_truncated.is_empty() {
            let mut finals = ObsRows::new(self.current.dtype());
            let per_env = self.n_agents * self.obs_bytes;
            for &(env_index, chunk, e) in &ended_truncated {
                let crashed = view
                    .episodes
                    .iter()
                    .any(|ep| ep.interrupted && ep.env == env_index);
                if crashed {
                    // A worker crash cut the episode at the observation the
                    // lost step's actions were chosen on: `current` still
                    // holds it (the pool has none to give, see `vecenv`).
                    let first_row = env_index * self.n_agents;
                    finals.extend_rows(&self.current, first_row, self.n_agents, self.obs_len);
                } else {
                    finals.push_bytes(&chunk.final_obs[e * per_env..(e + 1) * per_env]);
                }
            }
            let all = 0..finals.rows(self.obs_len);
            let (_, v) = ctx.model.infer(&finals, all, self.obs_len, ctx.dev)?;
            for (k, &(env_index, _, _)) in ended_truncated.iter().enumerate() {
                for a in 0..self.n_agents {
                    trunc_values[env_index * self.n_agents + a] =
                        ctx.norm.denormalize(v[k * self.n_agents + a]);
                }
            }
        }
        outcome.interrupted += view.episodes.iter().filter(|e| e.interrupted).count();
        outcome
            .episodes
            .extend(view.episodes.iter().filter(|e| !e.interrupted).copied());
        outcome.restarts.extend_from_slice(&view.restarts);
        for chunk in &view.chunks {
            self.current
                .overwrite_rows(chunk.first_env * self.n_agents, self.obs_len, chunk.obs);
        }
        Ok(())
    }
}

/// What one collection works with.
pub struct CollectArgs<'a> {
    /// The policy (inference runs on its `valid()` copy, or its flat copy).
    pub model: &'a ActorCritic,
    /// Infer with the fused learner's forward pass (`TrainConfig::fused_inference`).
    pub fused: bool,
    pub norm: &'a ValueNorm,
    /// The inference device.
    pub dev: &'a Device,
    /// Steps per environment (at most, with `until_episode_end`).
    pub steps: usize,
    /// Stop after the step that ends an episode (`rollout.unit =
    /// episode`: one environment, whose episode is the whole rollout).
    pub until_episode_end: bool,
    /// Step the environments' groups in turn (see [`Collector::collect`]).
    pub double_buffer: bool,
    /// Action sampling.
    pub rng: &'a mut Pcg64,
    pub timing: &'a mut CollectTiming,
}

/// What choosing and absorbing need besides the collector.
struct StepCtx<'a> {
    model: &'a Policy,
    head: &'a ActionHead,
    norm: &'a ValueNorm,
    dev: &'a Device,
    rng: &'a mut Pcg64,
    timing: &'a mut CollectTiming,
}

/// Seconds spent in the parts of collection (the benchmark's breakdown).
#[derive(Clone, Copy, Debug, Default)]
pub struct CollectTiming {
    pub env_s: f64,
    pub inference_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::Module;
    use rand::SeedableRng;

    use env_pistonball::batch::OwnedBuffers;

    use crate::pool::local::whole_batch_view;
    use crate::vecenv::EnvSpec;

    #[test]
    fn environments_of_another_action_space_are_refused_naming_both() {
        use crate::pool::LocalVecEnv;
        for continuous in [false, true] {
            let env_cfg = env_pistonball::config::Config {
                continuous,
                n_pistons: 4,
                ..env_pistonball::config::Config::default()
            };
            let mut env = LocalVecEnv::new(&env_cfg, &[1]).unwrap();
            let policy = ActionSpace::pistonball(!continuous);
            let err = Collector::start(&mut env, &policy)
                .err()
                .unwrap()
                .to_string();
            let (wants, has) = if continuous {
                ("3 discrete actions", "a continuous box of 1 in [-1, 1]")
            } else {
                ("a continuous box of 1 in [-1, 1]", "3 discrete actions")
            };
            assert!(
                err.contains(&format!("acts in {wants}"))
                    && err.contains(&format!("(pistonball) announce {has}")),
                "{err}"
            );
            assert!(Collector::start(&mut env, &ActionSpace::pistonball(continuous)).is_ok());
        }
    }

    #[test]
    fn f32_observations_decode_from_unaligned_bytes() {
        let mut bytes = vec![0u8];
        for x in [1.5f32, -2.0, 0.25] {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        let mut rows = ObsRows::new(ObsDtype::F32);
        rows.push_bytes(&bytes[1..]);
        let mut out = Vec::new();
        rows.row_into(0, 3, &mut out);
        assert_eq!(out, vec![1.5, -2.0, 0.25]);
        let mut px = ObsRows::new(ObsDtype::U8);
        px.push_bytes(&[0, 255, 51]);
        assert_eq!(px.rows_f32(0..3, 1), vec![0.0, 1.0, 0.2]);
        assert_eq!(px.rows_f32(1..3, 1), vec![1.0, 0.2]);
    }

    /// Two environments of two agents with 3 features; its one step ends
    /// environment 0's episode by a worker crash (final_obs zeros, as the
    /// pool reports it) and truncates environment 1's at a real final
    /// observation.
    struct CrashOnFirstStep {
        spec: EnvSpec,
        bufs: OwnedBuffers,
    }

    fn f32_bytes(xs: &[f32]) -> Vec<u8> {
        xs.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    /// Distinct, non-zero features for agent row `row` in step `t`.
    fn features(t: usize, row: usize) -> [f32; 3] {
        let base = (t * 10 + row) as f32;
        [0.1 * base + 0.3, -0.05 * base, 0.2]
    }

    fn rows_at(t: usize) -> Vec<f32> {
        (0..4).flat_map(|row| features(t, row)).collect()
    }

    /// `n_envs` environments of two agents with 3 features.
    fn two_agent_spec(n_envs: usize) -> EnvSpec {
        EnvSpec {
            n_envs,
            n_agents: 2,
            obs_shape: vec![3],
            obs_dtype: ObsDtype::F32,
            actions: crate::vecenv::AnnouncedActions::Discrete {
                n: crate::train::categorical::N_ACTIONS,
            },
            name: "two-agent test".to_string(),
            max_episode_steps: 0,
        }
    }

    /// The cpu preset's MLP for 3 features, and its device.
    fn test_model() -> (ActorCritic, Device) {
        let dev = Device::flex();
        let cfg = super::super::config::Preset::Cpu.config().model;
        let model = ActorCritic::new(
            super::super::config::ModelKind::Mlp,
            &cfg,
            3,
            &mut Pcg64::seed_from_u64(3),
            &dev,
        );
        (model, dev)
    }

    /// One collection of at most `steps` steps from `env` with `model`;
    /// `go_on` answers each step (false: the run stops there).
    fn collect_with(
        (model, dev): (&ActorCritic, &Device),
        env: &mut dyn VecEnv,
        (steps, until_episode_end): (usize, bool),
        go_on: &dyn Fn(&StepOutcome) -> bool,
    ) -> (RolloutBuffer, bool) {
        let norm = ValueNorm::identity();
        let mut collector = Collector::start(env, &ActionSpace::pistonball(false)).unwrap();
        let mut rng = Pcg64::seed_from_u64(4);
        let mut timing = CollectTiming::default();
        let args = CollectArgs {
            model,
            fused: false,
            norm: &norm,
            dev,
            steps,
            until_episode_end,
            double_buffer: false,
            rng: &mut rng,
            timing: &mut timing,
        };
        collector
            .collect(env, args, &mut |outcome, _| Ok(go_on(outcome)))
            .unwrap()
    }

    impl CrashOnFirstStep {
        fn new() -> Self {
            let spec = two_agent_spec(2);
            let bufs = OwnedBuffers {
                obs: f32_bytes(&rows_at(0)),
                final_obs: vec![0; 4 * 12],
                rewards: vec![0.0; 4],
                terminated: vec![0; 2],
                truncated: vec![0; 2],
            };
            CrashOnFirstStep { spec, bufs }
        }
    }

    impl VecEnv for CrashOnFirstStep {
        fn spec(&self) -> &EnvSpec {
            &self.spec
        }
        fn reset(&mut self) -> anyhow::Result<StepView<'_>> {
            Ok(whole_batch_view(&self.bufs, 2, Vec::new()))
        }
        fn step(&mut self, _actions: &[f32]) -> anyhow::Result<StepView<'_>> {
            self.bufs.truncated = vec![1, 1];
            self.bufs.final_obs = vec![0; 2 * 12];
            // Environment 1's real final observation: step 1's features.
            self.bufs.final_obs.extend(f32_bytes(&rows_at(1)[6..]));
            self.bufs.obs = f32_bytes(&rows_at(2));
            let end = |env, interrupted| EpisodeEnd {
                env,
                length: 1,
                ret: 0.0,
                success: false,
                interrupted,
            };
            Ok(whole_batch_view(
                &self.bufs,
                2,
                vec![end(0, true), end(1, false)],
            ))
        }
        fn restart(&mut self, _: &[Restart]) -> anyhow::Result<StepView<'_>> {
            bail!("not used")
        }
    }

    #[test]
    fn a_crash_interrupted_episode_bootstraps_from_the_observation_it_acted_on() {
        let (model, dev) = test_model();
        let mut env = CrashOnFirstStep::new();
        let (buf, _) = collect_with((&model, &dev), &mut env, (1, false), &|_| true);
        let value_of = |rows: Vec<f32>| {
            let mut obs = ObsRows::new(ObsDtype::F32);
            obs.push_bytes(&f32_bytes(&rows));
            infer(&model.valid(), &obs, 3, &dev).unwrap().1
        };
        let acted_on = value_of(rows_at(0)[..6].to_vec());
        let real_final = value_of(rows_at(1)[6..].to_vec());
        let zeros = value_of(vec![0.0; 6]);
        assert_eq!(buf.truncated, vec![1; 4]);
        assert_eq!(buf.truncated_values[..2], acted_on[..]);
        assert_eq!(buf.truncated_values[2..], real_final[..]);
        assert_ne!(buf.truncated_values[..2], zeros[..]);
    }

    /// One environment of two agents whose episodes terminate every `len`
    /// steps; counts the steps it is asked for.
    struct EpisodesOf {
        spec: EnvSpec,
        bufs: OwnedBuffers,
        len: usize,
        t: usize,
        stepped: usize,
    }

    impl EpisodesOf {
        fn new(len: usize) -> Self {
            let spec = two_agent_spec(1);
            let bufs = OwnedBuffers {
                obs: f32_bytes(&rows_at(0)[..6]),
                final_obs: vec![0; 24],
                rewards: vec![0.0; 2],
                terminated: vec![0],
                truncated: vec![0],
            };
            EpisodesOf {
                spec,
                bufs,
                len,
                t: 0,
                stepped: 0,
            }
        }
    }

    impl VecEnv for EpisodesOf {
        fn spec(&self) -> &EnvSpec {
            &self.spec
        }
        fn reset(&mut self) -> anyhow::Result<StepView<'_>> {
            Ok(whole_batch_view(&self.bufs, 1, Vec::new()))
        }
        fn step(&mut self, _actions: &[f32]) -> anyhow::Result<StepView<'_>> {
            self.stepped += 1;
            self.t += 1;
            let ends = self.t == self.len;
            self.bufs.terminated = vec![u8::from(ends)];
            self.bufs.obs = f32_bytes(&rows_at(self.stepped)[..6]);
            let episodes = if ends {
                self.t = 0;
                vec![EpisodeEnd {
                    env: 0,
                    length: self.len as u32,
                    ret: 1.0,
                    success: true,
                    interrupted: false,
                }]
            } else {
                Vec::new()
            };
            Ok(whole_batch_view(&self.bufs, 1, episodes))
        }
        fn restart(&mut self, _: &[Restart]) -> anyhow::Result<StepView<'_>> {
            bail!("not used")
        }
    }

    /// Collects from a fresh [`EpisodesOf`] `len` with at most `steps`
    /// steps; `go_on` answers each step (false: the run stops there).
    /// Returns (steps in the buffer, stopped, steps the environment took).
    fn collect_episodes(
        len: usize,
        steps: usize,
        until_episode_end: bool,
        go_on: &dyn Fn(&StepOutcome) -> bool,
    ) -> (usize, bool, usize) {
        let (model, dev) = test_model();
        let mut env = EpisodesOf::new(len);
        let (buf, stopped) =
            collect_with((&model, &dev), &mut env, (steps, until_episode_end), go_on);
        (buf.steps(), stopped, env.stepped)
    }

    #[test]
    fn an_episode_rollout_is_the_episode_whole_even_where_the_run_stops() {
        let always = |_: &StepOutcome| true;
        let until_an_episode_ends = |o: &StepOutcome| o.episodes.is_empty();
        let never = |_: &StepOutcome| false;
        // Steps: 10 across the episode that ends at step 3.
        assert_eq!(collect_episodes(3, 10, false, &always), (10, false, 10));
        // One episode: 3 steps, and the environment stepped no further.
        assert_eq!(collect_episodes(3, 10, true, &always), (3, false, 3));
        // The run stops at the episode's last step (its target): the
        // episode is still a whole rollout to learn from; by steps the
        // same stop leaves a partial rollout.
        let target = until_an_episode_ends;
        assert_eq!(collect_episodes(3, 10, true, &target), (3, false, 3));
        assert_eq!(collect_episodes(3, 10, false, &target), (3, true, 3));
        // Stopped mid-episode (Ctrl-C): a partial rollout, as before.
        assert_eq!(collect_episodes(30, 10, true, &never), (1, true, 1));
    }
}

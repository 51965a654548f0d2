//! Rollout collection through a `VecEnv`: inference on the current
//! observations, host-side sampling (seeded, so runs are reproducible on any
//! backend), stepping, and bookkeeping of rewards, episode ends and the
//! bootstrap values of truncated episodes.

use anyhow::{Context, anyhow, bail};
use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use rand::Rng;
use rand_pcg::Pcg64;

use super::model::{ActorCritic, N_ACTIONS};
use super::returns::ValueNorm;
use crate::vecenv::{EpisodeEnd, ObsDtype, StepView, VecEnv};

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

    /// Every row, as f32.
    pub fn to_f32(&self) -> Vec<f32> {
        match self {
            ObsRows::F32(v) => v.clone(),
            ObsRows::U8(v) => v.iter().map(|&p| f32::from(p) / 255.0).collect(),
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
    let n = obs.rows(obs_len);
    if n == 0 {
        return Ok((Vec::new(), Vec::new()));
    }
    let x = Tensor::<2>::from_data(TensorData::new(obs.to_f32(), [n, obs_len]), dev);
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

/// log-softmax of one row of logits, in f64.
pub fn log_probs(logits: &[f32]) -> [f64; N_ACTIONS] {
    let max = logits
        .iter()
        .fold(f64::NEG_INFINITY, |m, &x| m.max(f64::from(x)));
    let lse = logits
        .iter()
        .map(|&x| (f64::from(x) - max).exp())
        .sum::<f64>()
        .ln()
        + max;
    let mut out = [0.0; N_ACTIONS];
    for (o, &x) in out.iter_mut().zip(logits) {
        *o = f64::from(x) - lse;
    }
    out
}

/// Samples an action from log-probabilities (inverse CDF), or takes the most
/// likely one when `greedy`.
pub fn choose(lp: &[f64; N_ACTIONS], greedy: bool, rng: &mut Pcg64) -> usize {
    if greedy {
        let mut best = 0;
        for a in 1..N_ACTIONS {
            if lp[a] > lp[best] {
                best = a;
            }
        }
        return best;
    }
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for (a, l) in lp.iter().enumerate() {
        acc += l.exp();
        if u < acc {
            return a;
        }
    }
    N_ACTIONS - 1
}

/// One update's worth of samples, time-major (`t * streams + s`).
pub struct RolloutBuffer {
    pub streams: usize,
    pub obs_len: usize,
    pub obs: ObsRows,
    pub actions: Vec<i64>,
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
    pub fn steps(&self) -> usize {
        self.actions.len() / self.streams.max(1)
    }
}

/// Keeps the current observations between steps and fills rollout buffers.
pub struct Collector {
    pub n_envs: usize,
    pub n_agents: usize,
    pub obs_len: usize,
    obs_bytes: usize,
    current: ObsRows,
}

/// What one environment step produced, for the caller's logs.
pub struct StepOutcome {
    /// Real episode ends (crash-interrupted ones left out), in env order.
    pub episodes: Vec<EpisodeEnd>,
    /// Episodes cut short by a worker crash.
    pub interrupted: usize,
}

impl Collector {
    /// Resets the environments and reads the first observations.
    pub fn start(env: &mut dyn VecEnv) -> anyhow::Result<Collector> {
        let spec = env.spec().clone();
        if spec.continuous || spec.n_actions != N_ACTIONS {
            bail!(
                "the trainer needs discrete Pistonball (3 actions); the environments report {} actions",
                spec.n_actions
            );
        }
        let mut c = Collector {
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

    /// Replays recorded actions (resume): steps the environments without
    /// inference, leaving them where the recorded run left them.
    pub fn replay(&mut self, env: &mut dyn VecEnv, actions: &[u8]) -> anyhow::Result<()> {
        let s = self.streams();
        let mut a = vec![0.0f32; s];
        for step in actions.chunks_exact(s) {
            for (x, &b) in a.iter_mut().zip(step) {
                *x = f32::from(b);
            }
            let view = env.step(&a).context("replaying recorded actions")?;
            self.current.clear();
            for chunk in &view.chunks {
                self.current.push_bytes(chunk.obs);
            }
        }
        Ok(())
    }

    /// Collects up to `steps` steps. `on_step` gets each step's outcome and
    /// the actions taken, and returns false to stop early (the training
    /// target was reached, or Ctrl-C); the buffer then holds fewer steps.
    #[allow(clippy::too_many_arguments)]
    pub fn collect(
        &mut self,
        env: &mut dyn VecEnv,
        model: &ActorCritic,
        norm: &ValueNorm,
        steps: usize,
        rng: &mut Pcg64,
        dev: &Device,
        timing: &mut CollectTiming,
        on_step: &mut dyn FnMut(&StepOutcome, &[u8]) -> anyhow::Result<bool>,
    ) -> anyhow::Result<(RolloutBuffer, bool)> {
        let s = self.streams();
        let mut buf = RolloutBuffer {
            streams: s,
            obs_len: self.obs_len,
            obs: ObsRows::new(match self.current {
                ObsRows::F32(_) => ObsDtype::F32,
                ObsRows::U8(_) => ObsDtype::U8,
            }),
            actions: Vec::with_capacity(steps * s),
            logp: Vec::with_capacity(steps * s),
            values_norm: Vec::with_capacity(steps * s),
            rewards: Vec::with_capacity(steps * s),
            terminated: Vec::with_capacity(steps * s),
            truncated: Vec::with_capacity(steps * s),
            truncated_values: Vec::with_capacity(steps * s),
            last_values: Vec::new(),
        };
        let infer_model = model.valid();
        let mut actions_f = vec![0.0f32; s];
        let mut actions_u8 = vec![0u8; s];
        let mut finals = ObsRows::new(ObsDtype::F32);
        let mut stopped = false;
        for _ in 0..steps {
            let t0 = std::time::Instant::now();
            let (logits, values) = infer(&infer_model, &self.current, self.obs_len, dev)?;
            if let Some(i) = logits.iter().chain(&values).position(|x| !x.is_finite()) {
                bail!(
                    "non-finite network output during collection (agent {})",
                    i % s
                );
            }
            for i in 0..s {
                let lp = log_probs(&logits[i * N_ACTIONS..(i + 1) * N_ACTIONS]);
                let a = choose(&lp, false, rng);
                actions_f[i] = a as f32;
                actions_u8[i] = a as u8;
                buf.actions.push(a as i64);
                buf.logp.push(lp[a] as f32);
            }
            buf.values_norm.extend_from_slice(&values);
            buf.obs.extend_rows(&self.current, 0, s, self.obs_len);
            let t1 = std::time::Instant::now();
            let view = env.step(&actions_f).context("stepping the environments")?;
            let t2 = std::time::Instant::now();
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
            let mut trunc_values = vec![0.0f32; s];
            if !ended_truncated.is_empty() {
                finals = ObsRows::new(match self.current {
                    ObsRows::F32(_) => ObsDtype::F32,
                    ObsRows::U8(_) => ObsDtype::U8,
                });
                let per_env = self.n_agents * self.obs_bytes;
                for &(_, chunk, e) in &ended_truncated {
                    finals.push_bytes(&chunk.final_obs[e * per_env..(e + 1) * per_env]);
                }
                let (_, v) = infer(&infer_model, &finals, self.obs_len, dev)?;
                for (k, &(env_index, _, _)) in ended_truncated.iter().enumerate() {
                    for a in 0..self.n_agents {
                        trunc_values[env_index * self.n_agents + a] =
                            norm.denormalize(v[k * self.n_agents + a]);
                    }
                }
            }
            buf.truncated_values.extend_from_slice(&trunc_values);
            let interrupted = view.episodes.iter().filter(|e| e.interrupted).count();
            let episodes: Vec<EpisodeEnd> = view
                .episodes
                .iter()
                .filter(|e| !e.interrupted)
                .copied()
                .collect();
            self.read_obs(&view);
            let t3 = std::time::Instant::now();
            timing.inference_s += (t1 - t0).as_secs_f64() + (t3 - t2).as_secs_f64();
            timing.env_s += (t2 - t1).as_secs_f64();
            if !on_step(
                &StepOutcome {
                    episodes,
                    interrupted,
                },
                &actions_u8,
            )? {
                stopped = true;
                break;
            }
        }
        drop(finals);
        let t0 = std::time::Instant::now();
        let (_, last) = infer(&infer_model, &self.current, self.obs_len, dev)?;
        buf.last_values = last.iter().map(|&v| norm.denormalize(v)).collect();
        timing.inference_s += t0.elapsed().as_secs_f64();
        Ok((buf, stopped))
    }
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
    use rand::SeedableRng;

    #[test]
    fn sampling_follows_the_probabilities_and_greedy_takes_the_mode() {
        let lp = log_probs(&[0.0, (7.0f32).ln(), (2.0f32).ln()]);
        let total: f64 = lp.iter().map(|l| l.exp()).sum();
        assert!((total - 1.0).abs() < 1e-12);
        let mut rng = Pcg64::seed_from_u64(1);
        let mut counts = [0usize; 3];
        for _ in 0..20000 {
            counts[choose(&lp, false, &mut rng)] += 1;
        }
        let freq: Vec<f64> = counts.iter().map(|&c| c as f64 / 20000.0).collect();
        for (f, p) in freq.iter().zip([0.1, 0.7, 0.2]) {
            assert!((f - p).abs() < 0.015, "{freq:?}");
        }
        assert_eq!(choose(&lp, true, &mut rng), 1);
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
        assert_eq!(px.to_f32(), vec![0.0, 1.0, 0.2]);
    }
}

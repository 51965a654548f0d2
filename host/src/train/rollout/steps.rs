//! A rollout as a sequence of steps the caller drives: [`Collector::begin`]
//! chooses the first actions and sends them, each [`Collector::advance`]
//! takes in one group's step and sends its next, [`Collector::end`] adds
//! the bootstrap values. A single run drives one rollout to its end
//! ([`Collector::collect`]); a seed group drives its seeds' rollouts in
//! turn, one group-step each, so that every seed's environments step while
//! the host chooses the other seeds' actions.

use std::ops::Range;
use std::time::Instant;

use anyhow::Context;
use burn::tensor::Device;
use rand_pcg::Pcg64;

use super::policy::Policy;
use super::{CollectTiming, Collector, RolloutBuffer, StepCtx, StepOutcome};
use crate::train::action::ActionHead;
use crate::train::model::ActorCritic;
use crate::train::returns::ValueNorm;
use crate::vecenv::{StepView, VecEnv};

/// What a rollout is collected with; it owns what it keeps between steps.
pub struct RolloutArgs<'a> {
    /// The policy (inference runs on its `valid()` copy, or its flat copy).
    pub model: &'a ActorCritic,
    /// Infer with the fused learner's forward pass.
    pub fused: bool,
    pub norm: ValueNorm,
    /// Steps per environment (at most, with `until_episode_end`).
    pub steps: usize,
    /// Stop after the step that ends an episode (`rollout.unit = episode`).
    pub until_episode_end: bool,
    /// Step the environments' groups in turn (see [`Collector::collect`]).
    pub double_buffer: bool,
    /// Action sampling.
    pub rng: Pcg64,
}

/// A rollout under way (see the module docs).
pub struct Rollout {
    buf: RolloutBuffer,
    policy: Policy,
    head: ActionHead,
    norm: ValueNorm,
    rng: Pcg64,
    groups: Vec<Range<usize>>,
    group_steps: GroupSteps,
    steps: usize,
    until_episode_end: bool,
    trunc_values: Vec<f32>,
    outcome: StepOutcome,
    /// The step's actions as the environments executed them.
    taken: Vec<f32>,
    /// The step being taken in, and the next of its groups to finish.
    t: usize,
    next: usize,
    /// The step being taken in ended the rollout's episode.
    episode_over: bool,
    /// Some(stopped early) once the rollout is over.
    over: Option<bool>,
}

impl Rollout {
    /// Whether the rollout is over ([`Collector::end`] next).
    pub fn is_over(&self) -> bool {
        self.over.is_some()
    }
}

impl Collector {
    /// Starts a rollout: every group's first actions are chosen and sent.
    pub fn begin(
        &mut self,
        env: &mut dyn VecEnv,
        args: RolloutArgs,
        dev: &Device,
        timing: &mut CollectTiming,
    ) -> anyhow::Result<Rollout> {
        let s = self.streams();
        let groups = step_groups(env, args.double_buffer, self.n_envs);
        let mut r = Rollout {
            buf: RolloutBuffer::with_capacity(
                s,
                self.obs_len,
                self.current.dtype(),
                &self.space,
                args.steps,
            ),
            policy: Policy::new(args.model, args.fused)?,
            head: ActionHead::of(args.model.log_std(), &self.space)?,
            norm: args.norm,
            rng: args.rng,
            group_steps: GroupSteps {
                background: groups.len() > 1 || (env.n_groups() == 1 && env.steps_in_background()),
                pending: vec![None; groups.len()],
            },
            groups,
            steps: args.steps,
            until_episode_end: args.until_episode_end,
            trunc_values: vec![0.0; s],
            outcome: StepOutcome::default(),
            taken: Vec::with_capacity(s * self.space.head_outputs()),
            t: 0,
            next: 0,
            episode_over: false,
            over: (args.steps == 0).then_some(false),
        };
        if r.is_over() {
            return Ok(r);
        }
        // Every group is started on step 0, then each group, as soon as its
        // step t is back, is started on step t + 1: while one group's
        // actions are chosen, the other groups (and other seeds) step.
        let Rollout {
            buf,
            policy,
            head,
            norm,
            rng,
            groups,
            group_steps,
            ..
        } = &mut r;
        let mut ctx = StepCtx {
            model: policy,
            head,
            norm,
            dev,
            rng,
            timing,
        };
        for (g, envs) in groups.iter().enumerate() {
            let actions = self.choose(envs.clone(), buf, &mut ctx)?;
            group_steps.begin(env, g, actions, ctx.timing)?;
        }
        Ok(r)
    }

    /// Takes in the next group's step (waiting for it) and sends that
    /// group its next actions; after a step's last group, books the step
    /// through `on_step` (which returns false to stop early: the training
    /// target was reached, or Ctrl-C). Returns whether the rollout is over.
    pub fn advance(
        &mut self,
        env: &mut dyn VecEnv,
        r: &mut Rollout,
        dev: &Device,
        timing: &mut CollectTiming,
        on_step: &mut dyn FnMut(&StepOutcome, &[f32]) -> anyhow::Result<bool>,
    ) -> anyhow::Result<bool> {
        if r.is_over() {
            return Ok(true);
        }
        let (g, t, steps, until_episode_end) = (r.next, r.t, r.steps, r.until_episode_end);
        let Rollout {
            buf,
            policy,
            head,
            norm,
            rng,
            groups,
            group_steps,
            trunc_values,
            outcome,
            ..
        } = &mut *r;
        let waited = Instant::now();
        let view = group_steps
            .finish(env, g)
            .context("stepping the environments")?;
        let absorbed = Instant::now();
        timing.env_s += (absorbed - waited).as_secs_f64();
        let mut ctx = StepCtx {
            model: policy,
            head,
            norm,
            dev,
            rng,
            timing,
        };
        self.absorb(&view, buf, trunc_values, outcome, &mut ctx)?;
        drop(view);
        ctx.timing.inference_s += absorbed.elapsed().as_secs_f64();
        // With `until_episode_end` (one environment, one group): the step
        // that ends its episode is the rollout's last.
        let episode_over =
            until_episode_end && (!outcome.episodes.is_empty() || outcome.interrupted > 0);
        if t + 1 < steps && !episode_over {
            let actions = self.choose(groups[g].clone(), buf, &mut ctx)?;
            group_steps.begin(env, g, actions, ctx.timing)?;
        }
        r.episode_over = episode_over;
        r.next += 1;
        if r.next < r.groups.len() {
            return Ok(false);
        }
        // Step t is complete in every group.
        let s = self.streams();
        r.next = 0;
        r.t += 1;
        r.buf.truncated_values.extend_from_slice(&r.trunc_values);
        r.trunc_values.fill(0.0);
        r.taken.clear();
        r.head
            .executed(&r.buf.actions, t * s..(t + 1) * s, &mut r.taken);
        let go_on = on_step(&std::mem::take(&mut r.outcome), &r.taken)?;
        if r.episode_over {
            // The episode is whole: it is learnt from even when the run
            // stops here (its last episode, or Ctrl-C), as the paper's
            // Algorithm 1 updates after every episode.
            r.over = Some(false);
        } else if !go_on {
            r.group_steps.drain(env)?;
            r.buf.keep_steps(t + 1);
            r.over = Some(true);
        } else if r.t == r.steps {
            r.over = Some(false);
        }
        Ok(r.is_over())
    }

    /// The finished rollout with the values of its last observations:
    /// (buffer, stopped early, the action RNG as the rollout left it).
    pub fn end(
        &mut self,
        r: Rollout,
        dev: &Device,
        timing: &mut CollectTiming,
    ) -> anyhow::Result<(RolloutBuffer, bool, Pcg64)> {
        let stopped = r.over.unwrap_or(true);
        let t0 = Instant::now();
        let all = 0..self.current.rows(self.obs_len);
        let (_, last) = r.policy.infer(&self.current, all, self.obs_len, dev)?;
        let mut buf = r.buf;
        buf.last_values = last.iter().map(|&v| r.norm.denormalize(v)).collect();
        timing.inference_s += t0.elapsed().as_secs_f64();
        Ok((buf, stopped, r.rng))
    }
}

/// The environment groups stepped in turn: the environments' own groups
/// when double buffering over two or more, else the whole batch.
fn step_groups(env: &dyn VecEnv, double_buffer: bool, n_envs: usize) -> Vec<Range<usize>> {
    if double_buffer && env.n_groups() >= 2 {
        (0..env.n_groups()).map(|g| env.group_envs(g)).collect()
    } else {
        std::iter::once(0..n_envs).collect()
    }
}

/// Sends and receives one group's step: in the background through the
/// environments' own groups (or, for a batch that is one group and steps
/// in the background, group 0), else by holding the actions until the step
/// is asked for and then stepping the whole batch.
struct GroupSteps {
    background: bool,
    /// Per group: the actions of its step in flight (held, or sent).
    pending: Vec<Option<Vec<f32>>>,
}

impl GroupSteps {
    fn begin(
        &mut self,
        env: &mut dyn VecEnv,
        group: usize,
        actions: Vec<f32>,
        timing: &mut CollectTiming,
    ) -> anyhow::Result<()> {
        if self.background {
            // Sending is part of the environments' round trip.
            let sent = Instant::now();
            env.begin_step(group, &actions)?;
            timing.env_s += sent.elapsed().as_secs_f64();
        }
        self.pending[group] = Some(actions);
        Ok(())
    }

    /// After an early stop: groups already sent their next step finish it;
    /// its data are dropped with the actions chosen for it. Held actions
    /// are dropped unsent.
    fn drain(&mut self, env: &mut dyn VecEnv) -> anyhow::Result<()> {
        for g in 0..self.pending.len() {
            if self.pending[g].is_some() {
                if self.background {
                    self.finish(env, g)?;
                } else {
                    self.pending[g] = None;
                }
            }
        }
        Ok(())
    }

    fn finish<'e>(
        &mut self,
        env: &'e mut dyn VecEnv,
        group: usize,
    ) -> anyhow::Result<StepView<'e>> {
        let actions = self.pending[group]
            .take()
            .context("internal: a group finished without a step in flight")?;
        if self.background {
            env.finish_step(group)
        } else {
            env.step(&actions)
        }
    }
}

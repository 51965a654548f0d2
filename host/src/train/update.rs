//! One PPO update: several epochs of shuffled minibatches, each one gradient
//! step with one call of the clipping objective.
//!
//! The loss of a minibatch (eq. 24):
//!
//! ```text
//! loss = -mean(detach(dL/dr) * r) + c1 * L_value - c2 * entropy
//! ```
//!
//! The objective (a plugin) returns L and dL/dr for the host-computed ratios
//! r = exp(logp_new - logp_old); `-mean(detach(g) * r)` has the gradient of
//! `-mean(L)`, so no plugin code runs inside the autodiff graph. L_value is the
//! clipped value loss of eq. 20. Gradients are clipped by their global L2
//! norm (burn's own `GradientClipping::Norm` clips each tensor separately).

use std::time::Instant;

use anyhow::anyhow;
use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::activation::{log_softmax, softmax};
use burn::tensor::{Device, Int, Tensor, TensorData};
use rand::seq::SliceRandom;
use rand_pcg::Pcg64;

use super::action::Actions;
use super::config::PpoConfig;
use super::error::StepError;
use super::fault_injection;
use super::finite;
use super::gaussian;
use super::model::ActorCritic;
use super::objective::ClipObjective;
use super::returns::normalize_in_place;

/// One minibatch, host side. `obs` is `[n, obs_len]` row-major, pixels
/// already scaled to [0, 1]; values and targets are in normalised units.
pub struct Minibatch {
    pub obs: Vec<f32>,
    pub obs_len: usize,
    pub actions: Actions,
    pub old_logp: Vec<f32>,
    pub adv: Vec<f32>,
    pub old_values: Vec<f32>,
    pub targets: Vec<f32>,
}

impl Minibatch {
    /// Row i of the observations appended to `out`: the minibatch as the
    /// observation source of a [`Batch`] (tests).
    #[cfg(test)]
    pub(crate) fn obs_rows(&self) -> impl Fn(usize, &mut Vec<f32>) + '_ {
        move |i, out| out.extend_from_slice(&self.obs[i * self.obs_len..(i + 1) * self.obs_len])
    }

    /// The minibatch as a whole update's batch, `obs` from [`Minibatch::obs_rows`] (tests).
    #[cfg(test)]
    pub(crate) fn as_batch<'a>(&'a self, obs: &'a dyn Fn(usize, &mut Vec<f32>)) -> Batch<'a> {
        Batch {
            obs,
            obs_len: self.obs_len,
            actions: &self.actions,
            logp: &self.old_logp,
            adv: &self.adv,
            values: &self.old_values,
            targets: &self.targets,
        }
    }

    pub fn len(&self) -> usize {
        self.actions.len()
    }
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }
}

/// What one minibatch's loss measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MinibatchStats {
    pub n: usize,
    /// mean(L) from the objective.
    pub policy_objective: f64,
    pub value_loss: f64,
    pub entropy: f64,
    /// mean((r - 1) - log r).
    pub approx_kl: f64,
    /// mean(|r - 1| > e).
    pub clip_fraction: f64,
    /// mean(active flag from the objective).
    pub active_clip_fraction: f64,
    pub ratio_min: f64,
    pub ratio_max: f64,
    /// Seconds spent in the objective's eval (the benchmark's breakdown).
    pub objective_s: f64,
}

/// An update's statistics, as its metrics row records them (the run
/// directory defines the row; [`UpdateStats::from_sums`] below fills it).
pub use crate::rundir::metrics::UpdateStats;

fn host_vec(t: Tensor<1>, what: &str) -> anyhow::Result<Vec<f32>> {
    t.into_data()
        .try_into_vec::<f32>()
        .map_err(|e| anyhow!("reading {what} back from the device: {e:?}"))
}

fn scalar(t: Tensor<1>) -> f64 {
    f64::from(t.into_scalar::<f32>())
}

/// Builds the minibatch loss on `dev` (an autodiff device when training).
/// A non-finite number is a [`StepError::NonFinite`] naming the first
/// non-finite quantity ("ratio", "objective output", "value loss", ...); the
/// caller adds the update number.
pub fn minibatch_loss(
    model: &ActorCritic,
    mb: &Minibatch,
    objective: &dyn ClipObjective,
    cfg: &PpoConfig,
    dev: &Device,
) -> Result<(Tensor<1>, MinibatchStats), StepError> {
    let n = mb.len();
    let obs = Tensor::<2>::from_data(TensorData::new(mb.obs.clone(), [n, mb.obs_len]), dev);
    let old_logp = Tensor::<1>::from_data(TensorData::new(mb.old_logp.clone(), [n]), dev);
    let (head, values) = model.forward(obs);
    let (logp, entropy) = policy_terms(head, model.log_std(), &mb.actions, dev)?;
    let ratio = (logp - old_logp).exp();

    // The objective runs on the host, outside the graph: one call per minibatch.
    let mut r_host = host_vec(ratio.clone().detach(), "ratios")?;
    let (out, objective_s) = checked_objective(objective, &mut r_host, &mb.adv)?;
    let g = Tensor::<1>::from_data(TensorData::new(out.g.clone(), [n]), dev).detach();
    let policy_term = (g * ratio).mean().neg();
    let value_loss = value_loss(values, mb, cfg.value_clip, dev);
    let loss = policy_term + value_loss.clone().mul_scalar(cfg.value_coef)
        - entropy.clone().mul_scalar(cfg.entropy_coef);
    let mut stats = minibatch_stats(&r_host, &out, objective.clip_range());
    stats.value_loss = scalar(value_loss.detach());
    stats.entropy = scalar(entropy.detach());
    stats.objective_s = objective_s;
    finite::loss_terms(&mut stats.value_loss, &mut stats.entropy)?;
    Ok((loss, stats))
}

/// The log-probabilities `[n]` of the minibatch's actions under the policy
/// whose actor head gave `head` (`[n, k]`), and the policy's mean entropy
/// (`[1]`): a categorical over k logits, or (with `log_std`) a diagonal
/// Gaussian of k means. Either way the ratio built from them is all the
/// objective sees.
pub(crate) fn policy_terms(
    head: Tensor<2>,
    log_std: Option<Tensor<1>>,
    actions: &Actions,
    dev: &Device,
) -> Result<(Tensor<1>, Tensor<1>), StepError> {
    let n = actions.len();
    match (actions, log_std) {
        (Actions::Discrete(a), None) => {
            let a = Tensor::<2, Int>::from_data(TensorData::new(a.clone(), [n, 1]), dev);
            let logp_all = log_softmax(head.clone(), 1);
            let logp: Tensor<1> = logp_all.clone().gather(1, a).reshape([n]);
            let entropy = (softmax(head, 1) * logp_all).sum_dim(1).neg().mean();
            Ok((logp, entropy))
        }
        (Actions::Continuous { values, dim }, Some(log_std)) => {
            let a = Tensor::<2>::from_data(TensorData::new(values.clone(), [n, *dim]), dev);
            let logp = gaussian::log_prob_tensor(head, log_std.clone(), a);
            Ok((logp, gaussian::entropy_tensor(log_std)))
        }
        (Actions::Discrete(_), Some(_)) | (Actions::Continuous { .. }, None) => {
            Err(StepError::Failed(anyhow!(
                "internal: {} actions for a {} policy",
                if actions.discrete().is_some() {
                    "discrete"
                } else {
                    "continuous"
                },
                if actions.discrete().is_some() {
                    "Gaussian"
                } else {
                    "categorical"
                }
            )))
        }
    }
}

/// The objective's call on a minibatch's ratios and advantages, between the
/// non-finite checks of its input ("ratio") and of its output ("objective
/// output"), each naming the first bad sample; both learners call it.
/// Returns the outputs and the seconds the call took.
pub(crate) fn checked_objective(
    objective: &dyn ClipObjective,
    ratio: &mut [f32],
    adv: &[f32],
) -> Result<(ObjectiveOut, f64), StepError> {
    let n = ratio.len();
    finite::ratios(ratio)?;
    let mut out = ObjectiveOut::new(n);
    let t_objective = std::time::Instant::now();
    objective
        .eval(ratio, adv, &mut out.l, &mut out.g, &mut out.active)
        .map_err(|e| e.context(|| format!("objective `{}`", objective.name())))?;
    let objective_s = t_objective.elapsed().as_secs_f64();
    finite::objective_output(&mut out.l, &out.g)?;
    Ok((out, objective_s))
}

/// What the objective wrote for a minibatch.
pub(crate) struct ObjectiveOut {
    pub(crate) l: Vec<f32>,
    pub(crate) g: Vec<f32>,
    pub(crate) active: Vec<u8>,
}

impl ObjectiveOut {
    pub(crate) fn new(n: usize) -> Self {
        ObjectiveOut {
            l: vec![0.0; n],
            g: vec![0.0; n],
            active: vec![0; n],
        }
    }
}

/// The clipped value loss of eq. 20 (plain squared error for `clip = 0`),
/// as a tensor.
fn value_loss(values: Tensor<1>, mb: &Minibatch, clip: f64, dev: &Device) -> Tensor<1> {
    let n = mb.len();
    let targets = Tensor::<1>::from_data(TensorData::new(mb.targets.clone(), [n]), dev);
    if clip > 0.0 {
        let old_v = Tensor::<1>::from_data(TensorData::new(mb.old_values.clone(), [n]), dev);
        let e = clip as f32;
        let clipped = old_v.clone() + (values.clone() - old_v).clamp(-e, e);
        let plain = (values - targets.clone()).powi_scalar(2);
        plain.max_pair((clipped - targets).powi_scalar(2)).mean()
    } else {
        (values - targets).powi_scalar(2).mean()
    }
}

/// The policy side of a minibatch's statistics, from its ratios and the
/// objective's outputs; `e` is the clip range of the clip fraction.
pub(crate) fn minibatch_stats(r_host: &[f32], out: &ObjectiveOut, e: f64) -> MinibatchStats {
    let n = r_host.len();
    let nf = n as f64;
    let approx_kl = r_host
        .iter()
        .map(|&r| f64::from(r) - 1.0 - f64::from(r).ln())
        .sum::<f64>()
        / nf;
    MinibatchStats {
        n,
        policy_objective: out.l.iter().map(|&x| f64::from(x)).sum::<f64>() / nf,
        approx_kl: approx_kl.max(0.0),
        clip_fraction: r_host
            .iter()
            .filter(|&&r| (f64::from(r) - 1.0).abs() > e)
            .count() as f64
            / nf,
        active_clip_fraction: out.active.iter().filter(|&&a| a != 0).count() as f64 / nf,
        ratio_min: r_host
            .iter()
            .fold(f64::INFINITY, |m, &r| m.min(f64::from(r))),
        ratio_max: r_host
            .iter()
            .fold(f64::NEG_INFINITY, |m, &r| m.max(f64::from(r))),
        ..Default::default()
    }
}

/// The global L2 norm of every float gradient of `model`.
pub fn global_grad_norm(model: &ActorCritic, grads: &GradientsParams) -> f64 {
    struct SumSquares<'a> {
        grads: &'a GradientsParams,
        sum: f64,
    }
    impl ModuleVisitor for SumSquares<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.get::<D>(param.id) {
                self.sum += f64::from(g.powi_scalar(2).sum().into_scalar::<f32>());
            }
        }
    }
    let mut v = SumSquares { grads, sum: 0.0 };
    model.visit(&mut v);
    v.sum.sqrt()
}

/// Scales every gradient by `factor`.
pub fn scale_grads(model: &ActorCritic, grads: &mut GradientsParams, factor: f64) {
    struct Scale<'a> {
        grads: &'a mut GradientsParams,
        factor: f64,
    }
    impl ModuleVisitor for Scale<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.remove::<D>(param.id) {
                self.grads
                    .register::<D>(param.id, g.mul_scalar(self.factor));
            }
        }
    }
    model.visit(&mut Scale { grads, factor });
}

/// Every float parameter's gradient, flattened, in visiting order; `None`
/// where a parameter got no gradient (tests).
pub fn collect_grads(model: &ActorCritic, grads: &GradientsParams) -> Vec<Option<Vec<f32>>> {
    struct Collect<'a> {
        grads: &'a GradientsParams,
        out: Vec<Option<Vec<f32>>>,
    }
    impl ModuleVisitor for Collect<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            let g = self.grads.get::<D>(param.id);
            self.out
                .push(g.map(|g| g.into_data().try_into_vec::<f32>().unwrap_or_default()));
        }
    }
    let mut c = Collect {
        grads,
        out: Vec::new(),
    };
    model.visit(&mut c);
    c.out
}

impl UpdateStats {
    /// An update's statistics from its minibatches' running sums
    /// ([`accumulate`]): per-sample means, the ratio range, the mean
    /// gradient norm.
    pub fn from_sums(acc: &MinibatchStats, grad_norm_sum: f64, minibatches: usize) -> Self {
        let total = acc.n.max(1) as f64;
        UpdateStats {
            policy_objective: acc.policy_objective / total,
            value_loss: acc.value_loss / total,
            entropy: acc.entropy / total,
            approx_kl: acc.approx_kl / total,
            clip_fraction: acc.clip_fraction / total,
            active_clip_fraction: acc.active_clip_fraction / total,
            ratio_min: acc.ratio_min,
            ratio_max: acc.ratio_max,
            grad_norm: grad_norm_sum / minibatches.max(1) as f64,
            minibatches,
        }
    }
}

/// Samples an update learns from, host side; all per-sample arrays have the
/// same length. Values and targets are normalised.
pub struct Batch<'a> {
    /// Returns sample i's observation, scaled, appended to `out`.
    pub obs: &'a dyn Fn(usize, &mut Vec<f32>),
    pub obs_len: usize,
    pub actions: &'a Actions,
    pub logp: &'a [f32],
    pub adv: &'a [f32],
    pub values: &'a [f32],
    pub targets: &'a [f32],
}

/// Timing of an update's parts, in seconds (the training benchmark's breakdown).
#[derive(Clone, Copy, Debug, Default)]
pub struct UpdateTiming {
    pub forward_s: f64,
    pub objective_s: f64,
    pub backward_s: f64,
    pub optimizer_s: f64,
}

/// The clock of one gradient step: started before the forward pass,
/// marked after it and after the backward pass (with clipping), booked
/// into an [`UpdateTiming`] after the optimiser's step.
pub(crate) struct StepClock {
    started: Instant,
    forward: Instant,
    backward: Instant,
}

impl StepClock {
    pub(crate) fn start() -> StepClock {
        let now = Instant::now();
        StepClock {
            started: now,
            forward: now,
            backward: now,
        }
    }

    pub(crate) fn forward_done(&mut self) {
        self.forward = Instant::now();
    }

    pub(crate) fn backward_done(&mut self) {
        self.backward = Instant::now();
    }

    /// Adds the step to `timing`; `objective_s` of its forward pass were
    /// the objective's calls.
    pub(crate) fn book(self, timing: &mut UpdateTiming, objective_s: f64) {
        let applied = Instant::now();
        timing.forward_s += (self.forward - self.started).as_secs_f64() - objective_s;
        timing.objective_s += objective_s;
        timing.backward_s += (self.backward - self.forward).as_secs_f64();
        timing.optimizer_s += (applied - self.backward).as_secs_f64();
    }
}

/// What an update learns with.
pub struct UpdateArgs<'a> {
    pub objective: &'a dyn ClipObjective,
    pub cfg: &'a PpoConfig,
    /// The training (autodiff) device.
    pub dev: &'a Device,
    /// The update's number (1 for the first), for messages.
    pub index: u64,
    /// The update's learning rate (`PpoConfig::lr_after`: `cfg.lr` unless
    /// it anneals).
    pub lr: f64,
}

/// One learner's gradient step on a minibatch, in the order an update
/// takes it; [`run_epochs`] drives either learner (burn's below, the fused
/// one in `super::fused`) through the same epochs, checks and statistics.
pub(crate) trait GradientStep {
    /// The minibatch's loss and statistics (the forward pass and the
    /// objective's call).
    fn loss(&mut self, mb: &Minibatch) -> Result<(f64, MinibatchStats), StepError>;
    /// The global L2 norm of the loss's gradient (burn takes its backward
    /// pass here).
    fn grad_norm(&mut self) -> Result<f64, StepError>;
    /// Scales the gradient by `factor` (global-norm clipping).
    fn scale_grads(&mut self, factor: f64);
    /// The optimiser's step along the gradient.
    fn apply(&mut self, lr: f64) -> Result<(), StepError>;
}

/// `cfg.epochs` passes of shuffled minibatches, each one gradient step of
/// `learner` between the non-finite checks of its loss and its gradient.
pub(crate) fn run_epochs(
    learner: &mut dyn GradientStep,
    batch: &Batch,
    args: &UpdateArgs,
    rng: &mut Pcg64,
    timing: &mut UpdateTiming,
) -> Result<UpdateStats, StepError> {
    fault_injection::enter_update(args.index);
    let cfg = args.cfg;
    let n = batch.actions.len();
    let mut order: Vec<usize> = (0..n).collect();
    let mut acc = MinibatchStats {
        ratio_min: f64::INFINITY,
        ratio_max: f64::NEG_INFINITY,
        ..Default::default()
    };
    let mut grad_norm_sum = 0.0;
    let mut minibatches = 0usize;
    let in_update = |e: StepError| e.in_update(args.index);
    for _epoch in 0..cfg.epochs {
        order.shuffle(rng);
        let mut pass = MinibatchStats::default();
        for idx in order.chunks(cfg.minibatch_size) {
            let mut clock = StepClock::start();
            let mb = gather(batch, idx, cfg.normalize_advantages);
            let (mut loss, stats) = learner.loss(&mb).map_err(in_update)?;
            clock.forward_done();
            finite::quantity("loss", &mut loss).map_err(in_update)?;
            let mut norm = learner.grad_norm().map_err(in_update)?;
            finite::quantity("gradient", &mut norm).map_err(in_update)?;
            if cfg.max_grad_norm > 0.0 && norm > cfg.max_grad_norm {
                learner.scale_grads(cfg.max_grad_norm / (norm + 1e-6));
            }
            clock.backward_done();
            learner.apply(args.lr).map_err(in_update)?;
            clock.book(timing, stats.objective_s);
            accumulate(&mut acc, &stats);
            accumulate(&mut pass, &stats);
            grad_norm_sum += norm;
            minibatches += 1;
        }
        let pass_kl = pass.approx_kl / pass.n.max(1) as f64;
        if cfg.target_kl > 0.0 && pass_kl > cfg.target_kl {
            break;
        }
    }
    Ok(UpdateStats::from_sums(&acc, grad_norm_sum, minibatches))
}

/// burn's learner: autodiff on the training device, burn's Adam.
struct BurnStep<'a> {
    model: Option<ActorCritic>,
    optim: &'a mut ModuleOptimizer,
    args: &'a UpdateArgs<'a>,
    loss: Option<Tensor<1>>,
    grads: Option<GradientsParams>,
}

impl BurnStep<'_> {
    fn model(&self) -> Result<&ActorCritic, StepError> {
        self.model
            .as_ref()
            .ok_or_else(|| StepError::Failed(anyhow!("internal: the model was lost")))
    }
}

impl GradientStep for BurnStep<'_> {
    fn loss(&mut self, mb: &Minibatch) -> Result<(f64, MinibatchStats), StepError> {
        let a = self.args;
        let (loss, stats) = minibatch_loss(self.model()?, mb, a.objective, a.cfg, a.dev)?;
        let value = f64::from(loss.clone().detach().into_scalar::<f32>());
        self.loss = Some(loss);
        Ok((value, stats))
    }

    fn grad_norm(&mut self) -> Result<f64, StepError> {
        let loss = self
            .loss
            .take()
            .ok_or_else(|| StepError::Failed(anyhow!("internal: no loss to differentiate")))?;
        let model = self.model()?;
        let grads = GradientsParams::from_grads(loss.backward(), model);
        let norm = global_grad_norm(model, &grads);
        self.grads = Some(grads);
        Ok(norm)
    }

    fn scale_grads(&mut self, factor: f64) {
        if let (Some(model), Some(grads)) = (&self.model, &mut self.grads) {
            scale_grads(model, grads, factor);
        }
    }

    fn apply(&mut self, lr: f64) -> Result<(), StepError> {
        let lost = || StepError::Failed(anyhow!("internal: the model or its gradient was lost"));
        let model = self.model.take().ok_or_else(lost)?;
        let grads = self.grads.take().ok_or_else(lost)?;
        self.model = Some(self.optim.step(lr, model, grads));
        Ok(())
    }
}

/// Runs `cfg.epochs` passes of shuffled minibatches. Returns the new model and
/// the statistics; on a non-finite number returns [`StepError::NonFinite`]
/// (the caller still holds the pre-update model and optimiser to save).
pub fn update(
    model: ActorCritic,
    optim: &mut ModuleOptimizer,
    batch: &Batch,
    args: &UpdateArgs,
    rng: &mut Pcg64,
    timing: &mut UpdateTiming,
) -> Result<(ActorCritic, UpdateStats), StepError> {
    let mut learner = BurnStep {
        model: Some(model),
        optim,
        args,
        loss: None,
        grads: None,
    };
    let stats = run_epochs(&mut learner, batch, args, rng, timing)?;
    let model = learner
        .model
        .take()
        .ok_or_else(|| StepError::Failed(anyhow!("internal: the model was lost in the update")))?;
    Ok((model, stats))
}

pub(crate) fn accumulate(acc: &mut MinibatchStats, s: &MinibatchStats) {
    let w = s.n as f64;
    acc.n += s.n;
    acc.policy_objective += s.policy_objective * w;
    acc.value_loss += s.value_loss * w;
    acc.entropy += s.entropy * w;
    acc.approx_kl += s.approx_kl * w;
    acc.clip_fraction += s.clip_fraction * w;
    acc.active_clip_fraction += s.active_clip_fraction * w;
    acc.ratio_min = acc.ratio_min.min(s.ratio_min);
    acc.ratio_max = acc.ratio_max.max(s.ratio_max);
}

/// Copies the samples `idx` out of the batch, normalising their advantages.
pub fn gather(batch: &Batch, idx: &[usize], normalize_advantages: bool) -> Minibatch {
    let mut obs = Vec::with_capacity(idx.len() * batch.obs_len);
    for &i in idx {
        (batch.obs)(i, &mut obs);
    }
    let pick_f = |xs: &[f32]| idx.iter().map(|&i| xs[i]).collect::<Vec<f32>>();
    let mut adv = pick_f(batch.adv);
    if normalize_advantages && adv.len() > 1 {
        normalize_in_place(&mut adv);
    }
    Minibatch {
        obs,
        obs_len: batch.obs_len,
        actions: batch.actions.pick(idx),
        old_logp: pick_f(batch.logp),
        adv,
        old_values: pick_f(batch.values),
        targets: pick_f(batch.targets),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::config::{ModelKind, Torso, TrainConfig};
    use super::super::objective::InlinePpoClip;
    use super::super::returns::clipped_value_loss;
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A fresh MLP on an autodiff device and a minibatch of `n` random
    /// samples for it whose ratios spread over both sides of the clip range.
    pub(crate) fn setup(n: usize, seed: u64) -> (ActorCritic, Minibatch, Device) {
        setup_with(n, seed, Torso::Separate)
    }

    /// [`setup`] for an MLP with the torso `torso`.
    pub(crate) fn setup_with(
        n: usize,
        seed: u64,
        torso: Torso,
    ) -> (ActorCritic, Minibatch, Device) {
        let dev = Device::flex().autodiff();
        let mut cfg = TrainConfig::default();
        cfg.model.torso = torso;
        let mut rng = Pcg64::seed_from_u64(seed);
        let obs_len = 15;
        let model = ActorCritic::new(ModelKind::Mlp, &cfg.model, obs_len, &mut rng, &dev);
        let obs: Vec<f32> = (0..n * obs_len)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let actions: Vec<i64> = (0..n).map(|_| rng.random_range(0..3)).collect();
        // Old log-probs: the current ones shifted by up to +-0.5, so ratios
        // spread over both sides of the clip range.
        let obs_t = Tensor::<2>::from_data(
            TensorData::new(obs.clone(), [n, obs_len]),
            &dev.clone().inner(),
        );
        let (logits, _) = model.valid().forward(obs_t);
        let lp = log_softmax(logits, 1)
            .into_data()
            .try_into_vec::<f32>()
            .unwrap();
        let old_logp = (0..n)
            .map(|i| lp[i * 3 + actions[i] as usize] + rng.random_range(-0.5..0.5))
            .collect();
        let adv = (0..n)
            .map(|i| {
                if i % 17 == 0 {
                    0.0
                } else {
                    rng.random_range(-2.0..2.0)
                }
            })
            .collect();
        let old_values = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let targets = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        (
            model,
            Minibatch {
                obs,
                obs_len,
                actions: Actions::Discrete(actions),
                old_logp,
                adv,
                old_values,
                targets,
            },
            dev,
        )
    }

    /// As [`setup`], for a Gaussian policy over `dim` continuous actions in
    /// [-1, 1]: actions drawn around the means (some outside the bounds,
    /// as unclipped draws are), log standard deviations moved off 0 so
    /// their gradient is not a special case.
    pub(crate) fn setup_continuous(
        n: usize,
        dim: usize,
        seed: u64,
    ) -> (ActorCritic, Minibatch, Device) {
        use super::super::action::ActionSpace;
        use super::super::gaussian::ActionBounds;
        let dev = Device::flex().autodiff();
        let cfg = TrainConfig::default();
        let mut rng = Pcg64::seed_from_u64(seed);
        let obs_len = 15;
        let bounds = ActionBounds::new(vec![-1.0; dim], vec![1.0; dim]).unwrap();
        let space = ActionSpace::Continuous(bounds);
        let mut model =
            ActorCritic::for_actions(ModelKind::Mlp, &cfg.model, obs_len, &space, &mut rng, &dev);
        let ActorCritic::Mlp(mlp) = &mut model else {
            unreachable!("asked for the MLP")
        };
        let shifted: Vec<f32> = (0..dim).map(|k| -0.3 + 0.2 * k as f32).collect();
        mlp.set_log_std_for_tests(&shifted, &dev);
        let obs: Vec<f32> = (0..n * obs_len)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let actions: Vec<f32> = (0..n * dim).map(|_| rng.random_range(-1.5..1.5)).collect();
        let obs_t = Tensor::<2>::from_data(
            TensorData::new(obs.clone(), [n, obs_len]),
            &dev.clone().inner(),
        );
        let valid = model.valid();
        let (mean, _) = valid.forward(obs_t);
        let mean = mean.into_data().try_into_vec::<f32>().unwrap();
        let old_logp = (0..n)
            .map(|i| {
                let lp = gaussian::log_prob(
                    &mean[i * dim..(i + 1) * dim],
                    &shifted,
                    &actions[i * dim..(i + 1) * dim],
                );
                lp as f32 + rng.random_range(-0.5..0.5)
            })
            .collect();
        let adv = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        let old_values = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let targets = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        (
            model,
            Minibatch {
                obs,
                obs_len,
                actions: Actions::Continuous {
                    values: actions,
                    dim,
                },
                old_logp,
                adv,
                old_values,
                targets,
            },
            dev,
        )
    }

    /// The PPO clip loss written directly in burn (autodiff through
    /// min/clamp), the log-probability written out for either head.
    fn direct_ppo_loss(model: &ActorCritic, mb: &Minibatch, eps: f32, dev: &Device) -> Tensor<1> {
        let n = mb.len();
        let obs = Tensor::<2>::from_data(TensorData::new(mb.obs.clone(), [n, mb.obs_len]), dev);
        let old = Tensor::<1>::from_data(TensorData::new(mb.old_logp.clone(), [n]), dev);
        let adv = Tensor::<1>::from_data(TensorData::new(mb.adv.clone(), [n]), dev);
        let (head, _) = model.forward(obs);
        let logp: Tensor<1> = match (&mb.actions, model.log_std()) {
            (Actions::Discrete(a), None) => {
                let a = Tensor::<2, Int>::from_data(TensorData::new(a.clone(), [n, 1]), dev);
                log_softmax(head, 1).gather(1, a).reshape([n])
            }
            (Actions::Continuous { values, dim }, Some(log_std)) => {
                // sum_k -((a_k - m_k) / sigma_k)^2 / 2 - ln sigma_k - ln(2 pi) / 2
                let d = *dim;
                let a = Tensor::<2>::from_data(TensorData::new(values.clone(), [n, d]), dev);
                let ln_sigma = log_std.unsqueeze::<2>().expand([n, d]);
                let z = (a - head) / ln_sigma.clone().exp();
                let per_dim = (z.clone() * z).mul_scalar(-0.5) - ln_sigma;
                per_dim
                    .sum_dim(1)
                    .reshape([n])
                    .sub_scalar(d as f64 * 0.5 * (2.0 * std::f64::consts::PI).ln())
            }
            _ => panic!("actions and head disagree"),
        };
        let ratio = (logp - old).exp();
        let unclipped = ratio.clone() * adv.clone();
        let clipped = ratio.clamp(1.0 - eps, 1.0 + eps) * adv;
        unclipped.min_pair(clipped).mean().neg()
    }

    /// The loss with the objective's gradient injected has the gradient of
    /// the PPO clip loss written directly, parameter by parameter; returns
    /// how many parameters got a gradient from both.
    fn assert_injected_matches_direct(model: &ActorCritic, mb: &Minibatch, dev: &Device) -> usize {
        let eps = 0.2;
        let objective = InlinePpoClip { eps };
        // Policy term only: value and entropy weights 0.
        let cfg = PpoConfig {
            value_coef: 0.0,
            entropy_coef: 0.0,
            ..TrainConfig::default().ppo
        };
        let (loss, stats) = minibatch_loss(model, mb, &objective, &cfg, dev).unwrap();
        assert!(
            stats.active_clip_fraction > 0.05,
            "the test must exercise clipped samples: {stats:?}"
        );
        assert!(stats.clip_fraction > stats.active_clip_fraction);
        let injected = collect_grads(model, &GradientsParams::from_grads(loss.backward(), model));
        let direct_loss = direct_ppo_loss(model, mb, eps, dev);
        // The objective value agrees too.
        let direct_value = f64::from(direct_loss.clone().into_scalar::<f32>());
        assert!(
            (direct_value + stats.policy_objective).abs() < 1e-5,
            "{direct_value} vs {}",
            stats.policy_objective
        );
        let direct = collect_grads(
            model,
            &GradientsParams::from_grads(direct_loss.backward(), model),
        );
        // Same parameters in the same order; the critic gets no gradient from
        // the direct loss and an exactly zero one from the injected loss
        // (whose value and entropy terms are weighted 0).
        assert_eq!(injected.len(), direct.len());
        let mut max_diff = 0.0f32;
        let mut max_abs = 0.0f32;
        let mut compared = 0;
        for (a, b) in injected.iter().zip(&direct) {
            match (a, b) {
                (Some(a), Some(b)) => {
                    assert_eq!(a.len(), b.len());
                    compared += 1;
                    for (x, y) in a.iter().zip(b) {
                        max_diff = max_diff.max((x - y).abs());
                        max_abs = max_abs.max(y.abs());
                    }
                }
                (Some(a), None) => assert!(
                    a.iter().all(|&x| x == 0.0),
                    "a parameter outside the policy moved"
                ),
                (None, Some(_)) => {
                    panic!("the injected loss misses a parameter the direct loss reaches")
                }
                (None, None) => {}
            }
        }
        assert!(max_abs > 1e-3, "gradients must be non-trivial: {max_abs}");
        assert!(max_diff <= 1e-5, "max abs difference {max_diff}");
        compared
    }

    #[test]
    fn injected_gradient_equals_the_direct_ppo_gradient() {
        let (model, mb, dev) = setup(512, 11);
        assert_eq!(
            assert_injected_matches_direct(&model, &mb, &dev),
            6,
            "the actor torso (2 layers) and head: 3 weights + 3 biases"
        );
    }

    #[test]
    fn injected_gradient_equals_the_direct_ppo_gradient_for_a_gaussian_policy() {
        for dim in [1, 3] {
            let (model, mb, dev) = setup_continuous(512, dim, 12);
            assert_eq!(
                assert_injected_matches_direct(&model, &mb, &dev),
                7,
                "dim {dim}: the actor torso and head (3 weights + 3 biases) and the log std"
            );
        }
    }

    #[test]
    fn a_gaussian_policys_entropy_bonus_is_its_closed_form_and_moves_only_the_log_std() {
        let (model, mb, dev) = setup_continuous(64, 2, 3);
        // Entropy term only.
        let cfg = PpoConfig {
            value_coef: 0.0,
            entropy_coef: 1.0,
            ..TrainConfig::default().ppo
        };
        let zero_adv = Minibatch {
            adv: vec![0.0; mb.len()],
            ..mb
        };
        let (loss, stats) =
            minibatch_loss(&model, &zero_adv, &InlinePpoClip { eps: 0.2 }, &cfg, &dev).unwrap();
        let log_std = [-0.3f64, -0.1];
        let closed: f64 = log_std
            .iter()
            .map(|ls| ls + 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln())
            .sum();
        assert!(
            (stats.entropy - closed).abs() < 1e-6,
            "{} vs {closed}",
            stats.entropy
        );
        let grads = collect_grads(
            &model,
            &GradientsParams::from_grads(loss.backward(), &model),
        );
        let log_std_grad = grads
            .last()
            .cloned()
            .flatten()
            .expect("the log std's gradient");
        // d(-entropy)/d log_std_k = -1 for every k.
        assert_eq!(log_std_grad, vec![-1.0, -1.0]);
        for g in grads[..grads.len() - 1].iter().flatten() {
            assert!(
                g.iter().all(|&x| x == 0.0),
                "a layer moved with the entropy alone"
            );
        }
    }

    #[test]
    fn value_loss_tensor_matches_the_host_formula() {
        let (model, mb, dev) = setup(64, 5);
        let cfg = PpoConfig {
            value_clip: 0.2,
            ..TrainConfig::default().ppo
        };
        let (_, stats) =
            minibatch_loss(&model, &mb, &InlinePpoClip { eps: 0.2 }, &cfg, &dev).unwrap();
        let obs = Tensor::<2>::from_data(
            TensorData::new(mb.obs.clone(), [mb.len(), mb.obs_len]),
            &dev,
        );
        let v = model
            .forward(obs)
            .1
            .into_data()
            .try_into_vec::<f32>()
            .unwrap();
        let want: f64 = (0..mb.len())
            .map(|i| {
                f64::from(clipped_value_loss(
                    v[i],
                    mb.old_values[i],
                    mb.targets[i],
                    0.2,
                ))
            })
            .sum::<f64>()
            / mb.len() as f64;
        assert!(
            (stats.value_loss - want).abs() < 1e-5,
            "{} vs {want}",
            stats.value_loss
        );
    }

    #[test]
    fn global_norm_clipping_scales_every_tensor_by_one_factor() {
        let (model, mb, dev) = setup(128, 2);
        let cfg = TrainConfig::default().ppo;
        let (loss, _) =
            minibatch_loss(&model, &mb, &InlinePpoClip { eps: 0.2 }, &cfg, &dev).unwrap();
        let mut grads = GradientsParams::from_grads(loss.backward(), &model);
        let before = collect_grads(&model, &grads);
        let norm = global_grad_norm(&model, &grads);
        let by_hand = before
            .iter()
            .flatten()
            .flatten()
            .map(|&x| f64::from(x).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((norm - by_hand).abs() < 1e-4 * by_hand.max(1.0));
        scale_grads(&model, &mut grads, 0.5 / norm);
        assert!((global_grad_norm(&model, &grads) - 0.5).abs() < 1e-4);
        let after = collect_grads(&model, &grads);
        for (a, b) in before.iter().flatten().zip(after.iter().flatten()) {
            for (x, y) in a.iter().zip(b) {
                assert!((f64::from(*x) * 0.5 / norm - f64::from(*y)).abs() < 1e-6);
            }
        }
    }

    pub(crate) struct NanObjective;
    impl ClipObjective for NanObjective {
        fn name(&self) -> String {
            "nan".into()
        }
        fn clip_range(&self) -> f64 {
            0.2
        }
        fn eval(
            &self,
            _: &[f32],
            _: &[f32],
            l: &mut [f32],
            g: &mut [f32],
            _: &mut [u8],
        ) -> Result<(), StepError> {
            l.fill(0.0);
            g.fill(0.0);
            g[3] = f32::NAN;
            Ok(())
        }
    }

    #[test]
    fn non_finite_objective_output_names_where_and_the_update() {
        let (model, mb, dev) = setup(32, 1);
        let cfg = TrainConfig::default().ppo;
        let mut optim = burn::optim::AdamConfig::new().init();
        let n = mb.len();
        let obs = mb.obs_rows();
        let batch = mb.as_batch(&obs);
        let cfg = PpoConfig {
            minibatch_size: n,
            ..cfg
        };
        let mut rng = Pcg64::seed_from_u64(0);
        let args = UpdateArgs {
            objective: &NanObjective,
            cfg: &cfg,
            dev: &dev,
            index: 7,
            lr: cfg.lr,
        };
        let err = update(
            model,
            &mut optim,
            &batch,
            &args,
            &mut rng,
            &mut Default::default(),
        )
        .err()
        .unwrap();
        let StepError::NonFinite { what, update } = err else {
            panic!("a NonFinite error: {err}");
        };
        assert_eq!(update, Some(7));
        assert!(what.contains("objective output"), "{what}");
    }

    fn flat_params(model: &ActorCritic) -> Vec<f32> {
        crate::train::fused::net::FlatMlp::from_model(model)
            .unwrap()
            .params
    }

    /// One update of `cfg` at `lr` on the `setup` batch: (stats, parameters after).
    fn one_update(cfg: &PpoConfig, lr: f64) -> (UpdateStats, Vec<f32>) {
        let (model, mb, dev) = setup(64, 3);
        let mut optim = burn::optim::AdamConfig::new().init();
        let obs = mb.obs_rows();
        let batch = mb.as_batch(&obs);
        let args = UpdateArgs {
            objective: &InlinePpoClip { eps: 0.2 },
            cfg,
            dev: &dev,
            index: 1,
            lr,
        };
        let mut rng = Pcg64::seed_from_u64(5);
        let (model, stats) = update(
            model,
            &mut optim,
            &batch,
            &args,
            &mut rng,
            &mut Default::default(),
        )
        .unwrap();
        (stats, flat_params(&model))
    }

    #[test]
    fn target_kl_stops_the_passes_after_the_first_that_exceeds_it() {
        let base = PpoConfig {
            minibatch_size: 16,
            epochs: 4,
            lr: 1e-2,
            ..TrainConfig::default().ppo
        };
        let (all, _) = one_update(&base, base.lr);
        assert_eq!(all.minibatches, 4 * 4, "4 passes of 4 minibatches");
        let tiny = PpoConfig {
            target_kl: 1e-12,
            ..base.clone()
        };
        let (stopped, _) = one_update(&tiny, tiny.lr);
        assert_eq!(
            stopped.minibatches, 4,
            "one pass, then its KL is above 1e-12"
        );
        let huge = PpoConfig {
            target_kl: 1e6,
            ..base.clone()
        };
        assert_eq!(one_update(&huge, huge.lr).0.minibatches, 16);
    }

    #[test]
    fn an_update_steps_with_the_learning_rate_it_is_given() {
        let cfg = PpoConfig {
            minibatch_size: 64,
            epochs: 1,
            ..TrainConfig::default().ppo
        };
        let before = flat_params(&setup(64, 3).0);
        let (_, at_zero) = one_update(&cfg, 0.0);
        let (_, stepped) = one_update(&cfg, cfg.lr);
        assert_eq!(at_zero, before, "lr 0 moves nothing");
        assert_ne!(stepped, before);
    }

    #[test]
    fn the_annealed_rate_falls_linearly_to_zero_over_the_episodes() {
        let mut cfg = TrainConfig::default().ppo;
        cfg.lr = 1e-3;
        assert_eq!(cfg.lr_after(50, 100), 1e-3, "off: constant");
        cfg.anneal_lr = true;
        assert_eq!(cfg.lr_after(0, 100), 1e-3);
        assert!((cfg.lr_after(25, 100) - 0.75e-3).abs() < 1e-18);
        assert_eq!(cfg.lr_after(100, 100), 0.0);
        assert_eq!(cfg.lr_after(150, 100), 0.0, "a resume past the target");
    }
}

//! The PPO update of [`crate::train::update`] on the fused MLP: the same
//! epochs, shuffles, minibatches, loss (eq. 24), plugin call, non-finite
//! checks, global gradient-norm clipping and Adam, with the network's
//! forward and backward passes written out instead of taped by autodiff.
//!
//! The loss's gradient w.r.t. the network's outputs, per sample i of a
//! minibatch of n (p = softmax(logits), lp = log p, a the action taken,
//! g the objective's dL/dr, H_i the entropy):
//!
//! ```text
//! policy  -mean(g r):   d/dlogits_ij = -(g_i r_i / n) (1[j = a_i] - p_ij)
//! entropy -c2 mean(H):  d/dlogits_ij =  (c2 / n) p_ij (lp_ij + H_i)
//! value   c1 L_value:   d/dv_i = (c1 / n) 2 (v_i - t_i) where the unclipped
//!                       error is the larger (or the clipped value is v
//!                       itself), else 0 (the clipped branch is flat in v)
//! ```

use burn::optim::ModuleOptimizer;
use rand_pcg::Pcg64;

use super::adam::FlatAdam;
use super::kernels::{scale, sum_of_squares};
use super::net::{FlatMlp, Workspace};
use crate::train::config::PpoConfig;
use crate::train::error::StepError;
use crate::train::finite;
use crate::train::model::ActorCritic;
use crate::train::objective::ClipObjective;
use crate::train::update::{
    Batch, GradientStep, Minibatch, MinibatchStats, UpdateArgs, UpdateStats, UpdateTiming,
    checked_objective, minibatch_stats, run_epochs,
};

/// A network and its optimiser state, flat, for a whole update.
pub struct FusedLearner {
    pub net: FlatMlp,
    pub adam: FlatAdam,
    ws: Workspace,
    grads: Vec<f32>,
    d_logits: Vec<f32>,
    d_values: Vec<f32>,
}

impl FusedLearner {
    pub fn new(net: FlatMlp, adam: FlatAdam) -> Self {
        let grads = vec![0.0; net.params.len()];
        FusedLearner {
            net,
            adam,
            ws: Workspace::default(),
            grads,
            d_logits: Vec::new(),
            d_values: Vec::new(),
        }
    }

    /// From burn's network and optimiser.
    pub fn from_burn(
        model: &ActorCritic,
        optim: &ModuleOptimizer,
        cfg: &PpoConfig,
    ) -> anyhow::Result<Self> {
        let net = FlatMlp::from_model(model)?;
        let adam = FlatAdam::from_burn(optim, model, cfg.adam_eps as f32, net.params.len())?;
        Ok(FusedLearner::new(net, adam))
    }

    /// Back into burn's network and optimiser, under `model`'s parameter ids.
    pub fn to_burn(
        &self,
        model: &ActorCritic,
        fresh: ModuleOptimizer,
    ) -> anyhow::Result<(ActorCritic, ModuleOptimizer)> {
        Ok((
            self.net.write_into(model)?,
            self.adam.to_burn(model, fresh)?,
        ))
    }

    /// The loss of one minibatch and its gradient in `self.grads`
    /// (overwritten). Returns the loss and the minibatch's statistics.
    pub fn loss_and_grads(
        &mut self,
        mb: &Minibatch,
        objective: &dyn ClipObjective,
        cfg: &PpoConfig,
    ) -> Result<(f64, MinibatchStats), StepError> {
        let n = mb.len();
        let a_n = self.net.n_actions();
        // Configuration refuses the fused learner for continuous actions
        // (`TrainConfig::fused_learner`); its head is a categorical one.
        let actions = mb.actions.discrete().ok_or_else(|| {
            StepError::Failed(anyhow::anyhow!(
                "internal: the fused learner was given continuous actions"
            ))
        })?;
        self.net.forward(&mb.obs, n, &mut self.ws);
        let mut policy = policy_terms(&self.ws.out[0], a_n, actions, &mb.old_logp)?;

        // The objective, on the host, once per minibatch.
        let (out, objective_s) = checked_objective(objective, &mut policy.ratio, &mb.adv)?;

        let terms = self.loss_gradients(mb, actions, &policy, &out.g, cfg);
        let (c1, c2) = (cfg.value_coef as f32, cfg.entropy_coef as f32);
        let loss = terms.policy + terms.value_loss * c1 - terms.entropy * c2;

        let mut stats = minibatch_stats(&policy.ratio, &out, objective.clip_range());
        stats.value_loss = f64::from(terms.value_loss);
        stats.entropy = f64::from(terms.entropy);
        stats.objective_s = objective_s;
        finite::loss_terms(&mut stats.value_loss, &mut stats.entropy)?;

        self.grads.fill(0.0);
        self.net.backward(
            &mb.obs,
            n,
            [&self.d_logits, &self.d_values],
            &mut self.ws,
            &mut self.grads,
        );
        Ok((f64::from(loss), stats))
    }

    /// The loss terms of the minibatch and their gradients w.r.t. the
    /// logits and the values (into `d_logits`, `d_values`), given the
    /// objective's `g` = dL/dr.
    fn loss_gradients(
        &mut self,
        mb: &Minibatch,
        actions: &[i64],
        policy: &PolicyTerms,
        g: &[f32],
        cfg: &PpoConfig,
    ) -> LossTerms {
        let n = mb.len();
        let a_n = self.net.n_actions();
        let values = &self.ws.out[1];
        let nf = n as f32;
        let (c1, c2) = (cfg.value_coef as f32, cfg.entropy_coef as f32);
        let clip = cfg.value_clip as f32;
        self.d_logits.clear();
        self.d_logits.resize(n * a_n, 0.0);
        self.d_values.clear();
        self.d_values.resize(n, 0.0);
        let mut policy_sum = 0.0f32;
        let mut value_sum = 0.0f32;
        for i in 0..n {
            let gr = g[i] * policy.ratio[i];
            policy_sum += gr;
            let d_logp = -gr / nf;
            let a = actions[i] as usize;
            for j in 0..a_n {
                let l = policy.lp[i * a_n + j];
                let p = l.exp();
                let onehot = if j == a { 1.0 } else { 0.0 };
                self.d_logits[i * a_n + j] =
                    d_logp * (onehot - p) + (c2 / nf) * p * (l + policy.entropy[i]);
            }
            let (loss_i, d_v) =
                value_loss_and_grad(values[i], mb.targets[i], mb.old_values[i], clip);
            value_sum += loss_i;
            self.d_values[i] = c1 * d_v / nf;
        }
        LossTerms {
            policy: -policy_sum / nf,
            value_loss: value_sum / nf,
            entropy: policy.entropy.iter().sum::<f32>() / nf,
        }
    }

    /// The gradient of the last [`FusedLearner::loss_and_grads`], laid out
    /// as the parameters.
    pub fn gradients(&self) -> &[f32] {
        &self.grads
    }

    /// The global L2 norm of the gradient.
    pub fn grad_norm(&self) -> f64 {
        sum_of_squares(&self.grads).sqrt()
    }

    /// `cfg.epochs` passes of shuffled minibatches, as
    /// [`crate::train::update::update`] makes them.
    pub fn update(
        &mut self,
        batch: &Batch,
        args: &UpdateArgs,
        rng: &mut Pcg64,
        timing: &mut UpdateTiming,
    ) -> Result<UpdateStats, StepError> {
        let mut step = FusedStep {
            learner: self,
            args,
        };
        run_epochs(&mut step, batch, args, rng, timing)
    }
}

/// Per sample of a minibatch: the log-softmax of its logits (`a_n` per
/// row), the policy's entropy, and the ratio of the taken action's
/// probability to the behaviour policy's (burn's order of operations:
/// x - max - ln sum exp(x - max)).
struct PolicyTerms {
    lp: Vec<f32>,
    entropy: Vec<f32>,
    ratio: Vec<f32>,
}

fn policy_terms(
    logits: &[f32],
    a_n: usize,
    actions: &[i64],
    old_logp: &[f32],
) -> Result<PolicyTerms, StepError> {
    let n = actions.len();
    let mut lp = vec![0.0f32; n * a_n];
    let mut entropy = vec![0.0f32; n];
    let mut ratio = vec![0.0f32; n];
    for i in 0..n {
        let row = &logits[i * a_n..(i + 1) * a_n];
        let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let sum: f32 = row.iter().map(|&x| (x - max).exp()).sum();
        let log_sum = sum.ln();
        let lpi = &mut lp[i * a_n..(i + 1) * a_n];
        for (o, &x) in lpi.iter_mut().zip(row) {
            *o = x - max - log_sum;
        }
        entropy[i] = -lpi.iter().map(|&l| l.exp() * l).sum::<f32>();
        let a = usize::try_from(actions[i]).unwrap_or(usize::MAX);
        let logp = lpi.get(a).copied().ok_or_else(|| {
            StepError::Failed(anyhow::anyhow!(
                "internal: action {} outside the {a_n} actions",
                actions[i]
            ))
        })?;
        ratio[i] = (logp - old_logp[i]).exp();
    }
    Ok(PolicyTerms { lp, entropy, ratio })
}

/// A minibatch's policy term -mean(g r), value loss and mean entropy.
struct LossTerms {
    policy: f32,
    value_loss: f32,
    entropy: f32,
}

/// One sample's value loss (clipped around the value it was collected
/// with when `clip` > 0, eq. 20) and its derivative in the value `v`.
fn value_loss_and_grad(v: f32, target: f32, old: f32, clip: f32) -> (f32, f32) {
    let t = target;
    let plain = (v - t) * (v - t);
    if clip > 0.0 {
        let clipped = old + (v - old).clamp(-clip, clip);
        let clipped_loss = (clipped - t) * (clipped - t);
        if plain >= clipped_loss {
            (plain, 2.0 * (v - t))
        } else {
            // The clipped branch: flat in v where the clamp bites.
            let inside = (v - old).abs() < clip;
            (clipped_loss, if inside { 2.0 * (clipped - t) } else { 0.0 })
        }
    } else {
        (plain, 2.0 * (v - t))
    }
}

/// The fused learner as [`run_epochs`] drives it. Its forward and backward
/// passes run in one call ([`GradientStep::loss`]), so the update's
/// "backward" time is the norm and clipping only.
struct FusedStep<'a> {
    learner: &'a mut FusedLearner,
    args: &'a UpdateArgs<'a>,
}

impl GradientStep for FusedStep<'_> {
    fn loss(&mut self, mb: &Minibatch) -> Result<(f64, MinibatchStats), StepError> {
        self.learner
            .loss_and_grads(mb, self.args.objective, self.args.cfg)
    }

    fn grad_norm(&mut self) -> Result<f64, StepError> {
        Ok(self.learner.grad_norm())
    }

    fn scale_grads(&mut self, factor: f64) {
        scale(&mut self.learner.grads, factor as f32);
    }

    fn apply(&mut self, lr: f64) -> Result<(), StepError> {
        let l = &mut *self.learner;
        l.adam.step(&mut l.net.params, &l.grads, lr);
        Ok(())
    }
}

/// [`crate::train::update::update`] on the fused learner: the same
/// arguments, the network and Adam state moved out of burn for the update
/// and back after it (`fresh`: a new optimiser of the run's configuration).
/// On a non-finite number the caller's network and optimiser are untouched.
pub fn update(
    model: ActorCritic,
    optim: &mut ModuleOptimizer,
    fresh: ModuleOptimizer,
    batch: &Batch,
    args: &UpdateArgs,
    rng: &mut Pcg64,
    timing: &mut UpdateTiming,
) -> Result<(ActorCritic, UpdateStats), StepError> {
    let mut learner = FusedLearner::from_burn(&model, optim, args.cfg)?;
    let stats = learner.update(batch, args, rng, timing)?;
    let (model, new_optim) = learner.to_burn(&model, fresh)?;
    *optim = new_optim;
    Ok((model, stats))
}

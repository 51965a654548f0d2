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
use crate::train::fault_injection;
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
        let logits = &self.ws.out[0];
        let values = &self.ws.out[1];
        // log-softmax, softmax, entropy and ratio per sample (burn's order
        // of operations: x - max - ln sum exp(x - max)).
        let mut lp = vec![0.0f32; n * a_n];
        let mut entropy_i = vec![0.0f32; n];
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
            entropy_i[i] = -lpi.iter().map(|&l| l.exp() * l).sum::<f32>();
            let a = usize::try_from(actions[i]).unwrap_or(usize::MAX);
            let logp = lpi.get(a).copied().ok_or_else(|| {
                StepError::Failed(anyhow::anyhow!(
                    "internal: action {} outside the {a_n} actions",
                    actions[i]
                ))
            })?;
            ratio[i] = (logp - mb.old_logp[i]).exp();
        }

        // The objective, on the host, once per minibatch.
        let (out, objective_s) = checked_objective(objective, &mut ratio, &mb.adv)?;

        // Loss terms and their gradients w.r.t. logits and values.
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
            let gr = out.g[i] * ratio[i];
            policy_sum += gr;
            let d_logp = -gr / nf;
            let a = actions[i] as usize;
            for j in 0..a_n {
                let l = lp[i * a_n + j];
                let p = l.exp();
                let onehot = if j == a { 1.0 } else { 0.0 };
                self.d_logits[i * a_n + j] =
                    d_logp * (onehot - p) + (c2 / nf) * p * (l + entropy_i[i]);
            }
            let (v, t) = (values[i], mb.targets[i]);
            let plain = (v - t) * (v - t);
            let (loss_i, d_v) = if clip > 0.0 {
                let old = mb.old_values[i];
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
            };
            value_sum += loss_i;
            self.d_values[i] = c1 * d_v / nf;
        }
        let policy_term = -policy_sum / nf;
        let value_loss = value_sum / nf;
        let entropy = entropy_i.iter().sum::<f32>() / nf;
        let loss = policy_term + value_loss * c1 - entropy * c2;

        let mut stats = minibatch_stats(&ratio, &out, objective.clip_range());
        stats.value_loss = f64::from(value_loss);
        stats.entropy = f64::from(entropy);
        fault_injection::poison("value_loss", &mut stats.value_loss);
        fault_injection::poison("entropy", &mut stats.entropy);
        stats.objective_s = objective_s;
        for (what, v) in [("value loss", stats.value_loss), ("entropy", stats.entropy)] {
            if !v.is_finite() {
                return Err(StepError::non_finite(what));
            }
        }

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

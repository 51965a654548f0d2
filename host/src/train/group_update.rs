//! A seed group's PPO update: the epochs and minibatches of
//! [`super::update::update`] for every seed in lock step, each seed with its
//! own shuffles (its own update stream), its own advantage normalisation
//! per minibatch, its own global gradient-norm clipping, and Adam on the
//! stacked parameters (per element, so per seed). One backward pass and one
//! optimiser step per minibatch for the whole group.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use rand::seq::SliceRandom;
use rand_pcg::Pcg64;

use super::config::PpoConfig;
use super::error::StepError;
use super::fault_injection;
use super::group_loss::{GroupError, LossArgs, group_loss};
use super::group_model::GroupMlp;
use super::objective::ClipObjective;
use super::update::{Batch, MinibatchStats, UpdateStats, UpdateTiming, accumulate, gather};

/// One seed's part of a group update.
pub struct SeedBatch<'a> {
    pub batch: Batch<'a>,
    /// Its shuffling stream (a single run's for that seed and update).
    pub rng: Pcg64,
    pub seed: u64,
}

/// What a group update learns with.
pub struct GroupArgs<'a> {
    pub objective: &'a dyn ClipObjective,
    pub cfg: &'a PpoConfig,
    pub dev: &'a Device,
    /// The update's number (1 for the first), for messages.
    pub index: u64,
}

/// Per seed, the running sums of an update's statistics.
struct SeedAcc {
    acc: MinibatchStats,
    grad_norm_sum: f64,
    minibatches: usize,
}

/// Runs `cfg.epochs` passes for every seed. Returns the group's new network
/// and each seed's statistics; a seed's non-finite value is
/// [`GroupError::Seed`] (the caller drops it and reruns the rest).
pub fn group_update(
    mut model: GroupMlp,
    optim: &mut ModuleOptimizer,
    seeds: &mut [SeedBatch],
    args: &GroupArgs,
    timing: &mut UpdateTiming,
) -> Result<(GroupMlp, Vec<UpdateStats>), GroupError> {
    fault_injection::enter_update(args.index);
    let cfg = args.cfg;
    let n = seeds[0].batch.actions.len();
    if seeds.iter().any(|s| s.batch.actions.len() != n) {
        return Err(anyhow::anyhow!(
            "internal: the seeds of a group collected batches of different sizes"
        )
        .into());
    }
    let seed_ids: Vec<u64> = seeds.iter().map(|s| s.seed).collect();
    let mut orders: Vec<Vec<usize>> = seeds.iter().map(|_| (0..n).collect()).collect();
    let mut accs: Vec<SeedAcc> = seeds.iter().map(|_| SeedAcc::new()).collect();
    let in_update = |e: GroupError| match e {
        GroupError::Seed { member, error } => GroupError::Seed {
            member,
            error: error.in_update(args.index),
        },
        failed => failed,
    };
    for _epoch in 0..cfg.epochs {
        for (order, s) in orders.iter_mut().zip(seeds.iter_mut()) {
            order.shuffle(&mut s.rng);
        }
        for start in (0..n).step_by(cfg.minibatch_size.max(1)) {
            let end = (start + cfg.minibatch_size).min(n);
            let t0 = std::time::Instant::now();
            let mbs: Vec<_> = seeds
                .iter()
                .zip(&orders)
                .map(|(s, o)| gather(&s.batch, &o[start..end], cfg.normalize_advantages))
                .collect();
            let loss_args = LossArgs {
                objective: args.objective,
                cfg,
                dev: args.dev,
                seeds: &seed_ids,
            };
            let (losses, stats) = group_loss(&model, &mbs, &loss_args).map_err(in_update)?;
            let t1 = std::time::Instant::now();
            check_losses(&losses, &seed_ids).map_err(in_update)?;
            let mut grads = GradientsParams::from_grads(losses.sum().backward(), &model);
            let norms = seed_grad_norms(&model, &grads, seed_ids.len());
            let norms = check_norms(norms, &seed_ids).map_err(in_update)?;
            clip_per_seed(&model, &mut grads, &norms, cfg.max_grad_norm);
            let t2 = std::time::Instant::now();
            model = optim.step(cfg.lr, model, grads);
            let t3 = std::time::Instant::now();
            let objective_s: f64 = stats.iter().map(|s| s.objective_s).sum();
            timing.forward_s += (t1 - t0).as_secs_f64() - objective_s;
            timing.objective_s += objective_s;
            timing.backward_s += (t2 - t1).as_secs_f64();
            timing.optimizer_s += (t3 - t2).as_secs_f64();
            for ((a, st), norm) in accs.iter_mut().zip(&stats).zip(&norms) {
                accumulate(&mut a.acc, st);
                a.grad_norm_sum += norm;
                a.minibatches += 1;
            }
        }
    }
    Ok((model, accs.iter().map(SeedAcc::stats).collect()))
}

impl SeedAcc {
    fn new() -> Self {
        SeedAcc {
            acc: MinibatchStats {
                ratio_min: f64::INFINITY,
                ratio_max: f64::NEG_INFINITY,
                ..Default::default()
            },
            grad_norm_sum: 0.0,
            minibatches: 0,
        }
    }

    fn stats(&self) -> UpdateStats {
        let acc = &self.acc;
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
            grad_norm: self.grad_norm_sum / self.minibatches.max(1) as f64,
            minibatches: self.minibatches,
        }
    }
}

fn check_losses(losses: &Tensor<1>, seeds: &[u64]) -> Result<(), GroupError> {
    let values = losses
        .clone()
        .detach()
        .into_data()
        .try_into_vec::<f32>()
        .map_err(|e| anyhow::anyhow!("reading the losses back: {e:?}"))?;
    for (k, (&v, &seed)) in values.iter().zip(seeds).enumerate() {
        let mut v = f64::from(v);
        fault_injection::enter_seed(seed);
        fault_injection::poison("loss", &mut v);
        if !v.is_finite() {
            return Err(GroupError::Seed {
                member: k,
                error: StepError::non_finite("loss"),
            });
        }
    }
    Ok(())
}

fn check_norms(mut norms: Vec<f64>, seeds: &[u64]) -> Result<Vec<f64>, GroupError> {
    for (k, (norm, &seed)) in norms.iter_mut().zip(seeds).enumerate() {
        fault_injection::enter_seed(seed);
        fault_injection::poison("gradient", norm);
        if !norm.is_finite() {
            return Err(GroupError::Seed {
                member: k,
                error: StepError::non_finite("gradient"),
            });
        }
    }
    Ok(norms)
}

/// Each seed's global L2 gradient norm: per parameter, the f32 sum of
/// squares of the seed's slice, summed in f64 in visiting order (as
/// [`super::update::global_grad_norm`] does for one seed).
pub fn seed_grad_norms(model: &GroupMlp, grads: &GradientsParams, seeds: usize) -> Vec<f64> {
    struct SumSquares<'a> {
        grads: &'a GradientsParams,
        sums: Vec<f64>,
    }
    impl ModuleVisitor for SumSquares<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.get::<D>(param.id) {
                let s = self.sums.len();
                let per_seed: Tensor<2> = g.powi_scalar(2).reshape([s as i32, -1]).sum_dim(1);
                let v = per_seed
                    .into_data()
                    .try_into_vec::<f32>()
                    .unwrap_or_default();
                for (sum, x) in self.sums.iter_mut().zip(v) {
                    *sum += f64::from(x);
                }
            }
        }
    }
    let mut v = SumSquares {
        grads,
        sums: vec![0.0; seeds],
    };
    model.visit(&mut v);
    v.sums.into_iter().map(f64::sqrt).collect()
}

/// Scales seed s's gradients by `max / (norm_s + 1e-6)` where its norm is
/// above `max` (0: no clipping), leaving the other seeds' untouched.
fn clip_per_seed(model: &GroupMlp, grads: &mut GradientsParams, norms: &[f64], max: f64) {
    if max <= 0.0 || norms.iter().all(|&n| n <= max) {
        return;
    }
    struct Scale<'a> {
        grads: &'a mut GradientsParams,
        factors: Vec<f32>,
    }
    impl ModuleVisitor for Scale<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.remove::<D>(param.id) {
                let mut shape = [1usize; D];
                shape[0] = self.factors.len();
                let data = TensorData::new(self.factors.clone(), shape);
                let f = Tensor::<D>::from_data(data, &g.device());
                self.grads.register::<D>(param.id, g * f);
            }
        }
    }
    // As the single-seed clip: the factor is an f32 scalar per seed, and
    // 1.0 (exact) for the seeds under the limit.
    let factors = norms
        .iter()
        .map(|&n| {
            if n > max {
                (max / (n + 1e-6)) as f32
            } else {
                1.0
            }
        })
        .collect();
    model.visit(&mut Scale { grads, factors });
}

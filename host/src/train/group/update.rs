//! A seed group's PPO update: the epochs and minibatches of
//! [`crate::train::update::update`] for every seed in lock step, each seed with its
//! own shuffles (its own update stream), its own advantage normalisation
//! per minibatch, its own global gradient-norm clipping, and Adam on the
//! stacked parameters (per element, so per seed). One backward pass and one
//! optimiser step per minibatch for the whole group.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Tensor, TensorData};
use rand::seq::SliceRandom;
use rand_pcg::Pcg64;

use super::loss::{GroupError, LossArgs, group_loss};
use super::model::GroupMlp;
use crate::train::fault_injection;
use crate::train::finite;
use crate::train::update::{
    Batch, MinibatchStats, StepClock, UpdateArgs, UpdateStats, UpdateTiming, accumulate, gather,
};

/// One seed's part of a group update.
pub struct SeedBatch<'a> {
    pub batch: Batch<'a>,
    /// Its shuffling stream (a single run's for that seed and update).
    pub rng: Pcg64,
    pub seed: u64,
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
    args: &UpdateArgs,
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
            let mut clock = StepClock::start();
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
            clock.forward_done();
            check_losses(&losses, &seed_ids).map_err(in_update)?;
            let mut grads = GradientsParams::from_grads(losses.sum().backward(), &model);
            let norms = seed_grad_norms(&model, &grads, seed_ids.len());
            let norms = check_norms(norms, &seed_ids).map_err(in_update)?;
            clip_per_seed(&model, &mut grads, &norms, cfg.max_grad_norm);
            clock.backward_done();
            model = optim.step(args.lr, model, grads);
            clock.book(timing, stats.iter().map(|s| s.objective_s).sum());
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
        UpdateStats::from_sums(&self.acc, self.grad_norm_sum, self.minibatches)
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
        finite::for_seed(seed, || finite::quantity("loss", &mut v))
            .map_err(|error| GroupError::Seed { member: k, error })?;
    }
    Ok(())
}

fn check_norms(mut norms: Vec<f64>, seeds: &[u64]) -> Result<Vec<f64>, GroupError> {
    for (k, (norm, &seed)) in norms.iter_mut().zip(seeds).enumerate() {
        finite::for_seed(seed, || finite::quantity("gradient", norm))
            .map_err(|error| GroupError::Seed { member: k, error })?;
    }
    Ok(norms)
}

/// Each seed's global L2 gradient norm: per parameter, the f32 sum of
/// squares of the seed's slice, summed in f64 in visiting order (as
/// [`crate::train::update::global_grad_norm`] does for one seed).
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

#[cfg(test)]
mod tests {
    use super::super::{model as group_model, optim as group_optim};
    use super::*;
    use crate::train::action::Actions;
    use crate::train::config::TrainConfig;
    use crate::train::model::ActorCritic;
    use crate::train::objective::InlinePpoClip;
    use crate::train::optim_record::param_ids;
    use crate::train::setup::{RNG_INIT, RNG_UPDATE, fresh_model_from, fresh_optim, rng_for};
    use crate::train::update::update;
    use burn::tensor::Device;
    use rand::{Rng, SeedableRng};

    const N: usize = 64;
    const OBS: usize = 15;

    /// A seed's samples; `adv_scale` sets how large its gradient is.
    struct Data {
        obs: Vec<f32>,
        actions: Actions,
        logp: Vec<f32>,
        adv: Vec<f32>,
        values: Vec<f32>,
        targets: Vec<f32>,
    }

    fn data(seed: u64, adv_scale: f32) -> Data {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut v = |n: usize, lo: f32, hi: f32| -> Vec<f32> {
            (0..n).map(|_| rng.random_range(lo..hi)).collect()
        };
        let obs = v(N * OBS, -1.0, 1.0);
        let adv = v(N, -adv_scale, adv_scale);
        let values = v(N, -0.01, 0.01);
        let targets = values.iter().map(|x| x * adv_scale).collect();
        let logp = vec![(1.0f32 / 3.0).ln(); N];
        let actions = Actions::Discrete((0..N as i64).map(|i| i % 3).collect());
        Data {
            obs,
            actions,
            logp,
            adv,
            values,
            targets,
        }
    }

    /// `d`'s observation rows, for [`Batch::obs`].
    fn obs_rows(d: &Data) -> impl Fn(usize, &mut Vec<f32>) + '_ {
        move |i: usize, out: &mut Vec<f32>| out.extend_from_slice(&d.obs[i * OBS..(i + 1) * OBS])
    }

    fn batch<'a>(d: &'a Data, obs: &'a dyn Fn(usize, &mut Vec<f32>)) -> Batch<'a> {
        Batch {
            obs,
            obs_len: OBS,
            actions: &d.actions,
            logp: &d.logp,
            adv: &d.adv,
            values: &d.values,
            targets: &d.targets,
        }
    }

    fn with_batch<R>(d: &Data, f: impl FnOnce(Batch) -> R) -> R {
        let obs = obs_rows(d);
        f(batch(d, &obs))
    }

    fn config() -> TrainConfig {
        let mut cfg = TrainConfig::default();
        cfg.ppo.minibatch_size = 16;
        cfg.ppo.epochs = 2;
        cfg.ppo.max_grad_norm = 2.0;
        // Raw advantages, so a seed's scale sets its gradient's size.
        cfg.ppo.normalize_advantages = false;
        cfg.model.hidden = 16;
        cfg
    }

    fn weights(m: &ActorCritic) -> Vec<f32> {
        let mut out = Vec::new();
        struct W<'a>(&'a mut Vec<f32>);
        impl ModuleVisitor for W<'_> {
            fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
                self.0
                    .extend(p.val().into_data().try_into_vec::<f32>().unwrap());
            }
        }
        m.visit(&mut W(&mut out));
        out
    }

    /// Two updates of each seed alone: (weights, statistics) per update.
    fn alone(cfg: &TrainConfig, seed: u64, d: &Data) -> Vec<(Vec<f32>, UpdateStats)> {
        let dev = Device::flex().autodiff();
        let (mut model, mut optim) =
            fresh_model_from(cfg, OBS, &dev, &mut rng_for(seed, RNG_INIT, 0));
        let objective = InlinePpoClip { eps: 0.2 };
        (0..2u64)
            .map(|u| {
                let args = crate::train::update::UpdateArgs {
                    objective: &objective,
                    cfg: &cfg.ppo,
                    dev: &dev,
                    index: u + 1,
                    lr: cfg.ppo.lr,
                };
                let mut rng = rng_for(seed, RNG_UPDATE, u);
                let (m, stats) = with_batch(d, |b| {
                    update(
                        model.clone(),
                        &mut optim,
                        &b,
                        &args,
                        &mut rng,
                        &mut Default::default(),
                    )
                })
                .unwrap();
                model = m;
                (weights(&model), stats)
            })
            .collect()
    }

    /// The same two updates with the seeds as one group, going through the
    /// per-seed record between updates as the trainer does.
    fn grouped(cfg: &TrainConfig, seeds: &[u64], ds: &[Data]) -> Vec<Vec<(Vec<f32>, UpdateStats)>> {
        let dev = Device::flex().autodiff();
        let mut learners: Vec<_> = seeds
            .iter()
            .map(|&s| fresh_model_from(cfg, OBS, &dev, &mut rng_for(s, RNG_INIT, 0)))
            .collect();
        let objective = InlinePpoClip { eps: 0.2 };
        let mut out = vec![Vec::new(); seeds.len()];
        for u in 0..2u64 {
            let models: Vec<&ActorCritic> = learners.iter().map(|l| &l.0).collect();
            let group = group_model::stack(&models).unwrap();
            let gids = param_ids(&group);
            let ids: Vec<_> = models.iter().map(|m| param_ids(*m)).collect();
            let optims: Vec<_> = learners
                .iter()
                .zip(&ids)
                .map(|(l, i)| (&l.1, i.as_slice()))
                .collect();
            let mut optim = group_optim::stack(&optims, &gids, fresh_optim(cfg)).unwrap();
            let obs_fns: Vec<_> = ds.iter().map(obs_rows).collect();
            let mut batches: Vec<SeedBatch> = ds
                .iter()
                .zip(&obs_fns)
                .zip(seeds)
                .map(|((d, f), &seed)| SeedBatch {
                    batch: batch(d, f),
                    rng: rng_for(seed, RNG_UPDATE, u),
                    seed,
                })
                .collect();
            let args = UpdateArgs {
                objective: &objective,
                cfg: &cfg.ppo,
                dev: &dev,
                index: u + 1,
                lr: cfg.ppo.lr,
            };
            let (group, stats) = group_update(
                group,
                &mut optim,
                &mut batches,
                &args,
                &mut Default::default(),
            )
            .unwrap();
            let new_models = group_model::unstack(&group, &models).unwrap();
            let mut next = Vec::new();
            for (k, model) in new_models.into_iter().enumerate() {
                let o = group_optim::unstack(&optim, &gids, k, &ids[k], fresh_optim(cfg)).unwrap();
                out[k].push((weights(&model), stats[k]));
                next.push((model, o));
            }
            learners = next;
        }
        out
    }

    fn assert_close(a: &[(Vec<f32>, UpdateStats)], b: &[(Vec<f32>, UpdateStats)], what: &str) {
        for (u, ((wa, sa), (wb, sb))) in a.iter().zip(b).enumerate() {
            assert_eq!(wa.len(), wb.len());
            let worst = wa
                .iter()
                .zip(wb)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0f32, f32::max);
            assert!(
                worst <= 1e-6,
                "{what}, update {}: weights differ by {worst}",
                u + 1
            );
            for (x, y) in [
                (sa.policy_objective, sb.policy_objective),
                (sa.value_loss, sb.value_loss),
                (sa.entropy, sb.entropy),
                (sa.grad_norm, sb.grad_norm),
            ] {
                assert!(
                    (x - y).abs() <= 1e-6 * y.abs().max(1.0),
                    "{what}, update {}: {x} vs {y}",
                    u + 1
                );
            }
        }
    }

    #[test]
    fn a_group_update_is_each_seeds_own_update_with_per_seed_clipping() {
        let cfg = config();
        // Seed 7's gradients are far above the clip norm, seed 8's far below:
        // a clip over the group (one factor) would scale seed 8 too.
        let ds = [data(1, 50.0), data(2, 0.001)];
        let seeds = [7, 8];
        let group = grouped(&cfg, &seeds, &ds);
        for (k, (&seed, d)) in seeds.iter().zip(&ds).enumerate() {
            let own = alone(&cfg, seed, d);
            assert_close(&group[k], &own, &format!("seed {seed}"));
        }
        let norms: Vec<f64> = group.iter().map(|g| g[0].1.grad_norm).collect();
        assert!(
            norms[0] > 2.0 * cfg.ppo.max_grad_norm,
            "seed 7 not clipped: {norms:?}"
        );
        assert!(
            norms[1] < 0.5 * cfg.ppo.max_grad_norm,
            "seed 8 clipped: {norms:?}"
        );
    }

    #[test]
    fn one_seeds_data_changes_no_other_seeds_weights() {
        let cfg = config();
        let a = grouped(
            &cfg,
            &[0, 1, 2],
            &[data(10, 1.0), data(11, 1.0), data(12, 1.0)],
        );
        let b = grouped(
            &cfg,
            &[0, 1, 2],
            &[data(10, 1.0), data(11, 1.0), data(99, 30.0)],
        );
        for k in 0..2 {
            for u in 0..2 {
                assert_eq!(a[k][u].0, b[k][u].0, "seed {k}, update {}", u + 1);
            }
        }
        assert_ne!(a[2][1].0, b[2][1].0, "seed 2's new data changed nothing");
    }
}

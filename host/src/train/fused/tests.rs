//! The fused learner against burn's (the reference): the loss and every
//! gradient of a minibatch, a whole update's parameters and Adam state,
//! inference, and the non-finite checks.

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::tensor::{Tensor, TensorData};
use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::net::FlatMlp;
use super::update::{self as fused_update, FusedLearner};
use crate::train::action::ActionSpace;
use crate::train::config::{ModelKind, Torso};
use crate::train::config::{PpoConfig, TrainConfig};
use crate::train::error::StepError;
use crate::train::gaussian::ActionBounds;
use crate::train::model::ActorCritic;
use crate::train::objective::InlinePpoClip;
use crate::train::optim_record::{param_ids, read_moments};
use crate::train::rollout::policy::Policy;
use crate::train::rollout::{ObsRows, infer};
use crate::train::setup::fresh_optim;
use crate::train::update::tests::{NanObjective, setup, setup_with};
use crate::train::update::{Minibatch, UpdateArgs, collect_grads, minibatch_loss, update};

/// Every parameter of `model`, flat, in visiting order.
fn flat(model: &ActorCritic) -> Vec<f32> {
    FlatMlp::from_model(model).unwrap().params
}

fn assert_close(what: &str, a: &[f32], b: &[f32], tol: f32) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let (i, worst) = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / (1.0 + y.abs()))
        .enumerate()
        .fold((0, 0.0f32), |m, (i, d)| if d > m.1 { (i, d) } else { m });
    assert!(
        worst <= tol,
        "{what}: element {i} differs by {worst} ({} vs {})",
        a[i],
        b[i]
    );
}

/// Value clip on, every loss term weighted, so every branch of the
/// gradient is exercised.
fn full_cfg() -> PpoConfig {
    PpoConfig {
        value_coef: 0.5,
        entropy_coef: 0.1,
        value_clip: 0.2,
        ..TrainConfig::default().ppo
    }
}

const TORSOS: [Torso; 2] = [Torso::Separate, Torso::Shared];

#[test]
fn loss_and_every_gradient_match_burn() {
    let cases = [(11, 0.2), (12, 0.0), (13, 0.05)];
    for ((seed, value_clip), torso) in cases.into_iter().flat_map(|c| TORSOS.map(|t| (c, t))) {
        let (model, mb, dev) = setup_with(256, seed, torso);
        let cfg = PpoConfig {
            value_clip,
            ..full_cfg()
        };
        let objective = InlinePpoClip { eps: 0.2 };
        let (loss, stats) = minibatch_loss(&model, &mb, &objective, &cfg, &dev).unwrap();
        assert!(stats.active_clip_fraction > 0.05, "{stats:?}");
        let want_loss = f64::from(loss.clone().detach().into_scalar::<f32>());
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        let want: Vec<f32> = collect_grads(&model, &grads)
            .into_iter()
            .flat_map(|g| g.expect("every parameter gets a gradient"))
            .collect();

        let mut fused =
            FusedLearner::from_burn(&model, &fresh_optim(&TrainConfig::default()), &cfg).unwrap();
        let (got_loss, got_stats) = fused.loss_and_grads(&mb, &objective, &cfg).unwrap();
        assert!(
            (got_loss - want_loss).abs() <= 1e-5 * (1.0 + want_loss.abs()),
            "loss {got_loss} vs {want_loss}"
        );
        for (what, a, b) in [
            ("value loss", got_stats.value_loss, stats.value_loss),
            ("entropy", got_stats.entropy, stats.entropy),
            (
                "objective",
                got_stats.policy_objective,
                stats.policy_objective,
            ),
            (
                "clip fraction",
                got_stats.clip_fraction,
                stats.clip_fraction,
            ),
        ] {
            assert!((a - b).abs() <= 1e-5, "{what}: {a} vs {b}");
        }
        assert!(
            want.iter().any(|g| g.abs() > 1e-3),
            "gradients must be non-trivial"
        );
        assert_close(
            &format!("gradient ({torso:?} torso, value clip {value_clip})"),
            fused.gradients(),
            &want,
            1e-5,
        );
    }
}

/// An update of 3 epochs of minibatches of 32 on both learners, from the
/// same network, optimiser state and shuffling stream.
fn both_updates(
    model: &ActorCritic,
    optim: &burn::optim::ModuleOptimizer,
    mb: &Minibatch,
    dev: &burn::tensor::Device,
    index: u64,
) -> [(ActorCritic, burn::optim::ModuleOptimizer, f64); 2] {
    let cfg = PpoConfig {
        minibatch_size: 32,
        epochs: 3,
        ..full_cfg()
    };
    let obs = mb.obs_rows();
    let batch = mb.as_batch(&obs);
    let objective = InlinePpoClip { eps: 0.2 };
    let args = UpdateArgs {
        objective: &objective,
        cfg: &cfg,
        dev,
        index,
        lr: cfg.lr,
    };
    let mut runs = Vec::new();
    for fused in [false, true] {
        let mut o = optim.clone();
        let mut rng = Pcg64::seed_from_u64(index);
        let (m, stats) = if fused {
            let fresh = fresh_optim(&TrainConfig::default());
            fused_update::update(
                model.clone(),
                &mut o,
                fresh,
                &batch,
                &args,
                &mut rng,
                &mut Default::default(),
            )
        } else {
            update(
                model.clone(),
                &mut o,
                &batch,
                &args,
                &mut rng,
                &mut Default::default(),
            )
        }
        .unwrap();
        assert_eq!(stats.minibatches, 3 * mb.len().div_ceil(32));
        runs.push((m, o, stats.value_loss));
    }
    let fused = runs.pop().unwrap();
    [runs.pop().unwrap(), fused]
}

/// After one update, and after a second one from each learner's state
/// (the burn learner resuming a fused learner's checkpoint), the networks
/// and Adam's moments agree.
#[test]
fn updates_match_burn_and_leave_state_burn_can_continue() {
    for torso in TORSOS {
        updates_match_burn(torso);
    }
}

fn updates_match_burn(torso: Torso) {
    let (model, mb, dev) = setup_with(256, 21, torso);
    let optim = fresh_optim(&TrainConfig::default());
    let [(burn_m, burn_o, burn_v), (fused_m, fused_o, fused_v)] =
        both_updates(&model, &optim, &mb, &dev, 1);
    assert!((burn_v - fused_v).abs() < 1e-5, "{burn_v} vs {fused_v}");
    let moved = flat(&burn_m)
        .iter()
        .zip(flat(&model))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(moved > 1e-3, "the update must move the network: {moved}");
    assert_close(
        "parameters after one update",
        &flat(&fused_m),
        &flat(&burn_m),
        1e-5,
    );
    let moments = |o, m: &ActorCritic| read_moments(o, &param_ids(m)).unwrap().unwrap();
    let (bm, fm) = (moments(&burn_o, &burn_m), moments(&fused_o, &fused_m));
    assert_eq!((bm.time, fm.time), (24, 24));
    assert_close("first moments", &fm.moment_1, &bm.moment_1, 1e-5);
    assert_close("second moments", &fm.moment_2, &bm.moment_2, 1e-5);
    // Each learner continues from the fused learner's state as from burn's.
    let [(b2, _, _), _] = both_updates(&fused_m, &fused_o, &mb, &dev, 2);
    let [(b_ref, _, _), (f2, _, _)] = both_updates(&burn_m, &burn_o, &mb, &dev, 2);
    assert_close("burn after fused", &flat(&b2), &flat(&b_ref), 1e-5);
    assert_close("fused after burn", &flat(&f2), &flat(&b_ref), 1e-5);
}

#[test]
fn the_same_update_is_bit_identical_run_to_run() {
    let (model, mb, dev) = setup(128, 4);
    let optim = fresh_optim(&TrainConfig::default());
    let [_, (a, _, _)] = both_updates(&model, &optim, &mb, &dev, 1);
    let [_, (b, _, _)] = both_updates(&model, &optim, &mb, &dev, 1);
    assert_eq!(flat(&a), flat(&b));
}

#[test]
fn inference_matches_burn() {
    for torso in TORSOS {
        inference_matches_burn_with(torso);
    }
}

fn inference_matches_burn_with(torso: Torso) {
    let (model, mb, _) = setup_with(40, 8, torso);
    let idev = burn::tensor::Device::flex();
    let valid = model.valid();
    let obs = ObsRows::F32(mb.obs.clone());
    let (want_logits, want_values) = infer(&valid, &obs, mb.obs_len, &idev).unwrap();
    let policy = Policy::new(&model, true).unwrap();
    let (logits, values) = policy.infer(&obs, 0..40, mb.obs_len, &idev).unwrap();
    assert_close("logits", &logits, &want_logits, 1e-6);
    assert_close("values", &values, &want_values, 1e-6);
    // A row range is those rows only.
    let (part, _) = policy.infer(&obs, 5..9, mb.obs_len, &idev).unwrap();
    assert_close("rows 5..9", &part, &logits[15..27], 0.0);
}

/// A Gaussian head's means are the actor head's outputs, on the flat
/// forward pass as on burn's; its log standard deviations stay outside
/// the layers, so the flat copy holds the layers alone.
#[test]
fn inference_of_a_gaussian_head_matches_burn() {
    let bounds = ActionBounds::new(vec![-1.0; 4], vec![1.0; 4]).unwrap();
    let space = ActionSpace::Continuous(bounds);
    for torso in TORSOS {
        let cfg = crate::train::config::ModelConfig {
            torso,
            ..TrainConfig::default().model
        };
        let dev = burn::tensor::Device::flex();
        let mut rng = Pcg64::seed_from_u64(3);
        let model = ActorCritic::for_actions(ModelKind::Mlp, &cfg, 7, &space, &mut rng, &dev);
        let obs: Vec<f32> = (0..7 * 12)
            .map(|i| ((i * 37 % 19) as f32 - 9.0) / 7.0)
            .collect();
        let obs = ObsRows::F32(obs);
        let (want_means, want_values) = infer(&model.valid(), &obs, 7, &dev).unwrap();
        let policy = Policy::new(&model, true).unwrap();
        let (means, values) = policy.infer(&obs, 0..12, 7, &dev).unwrap();
        assert_eq!(means.len(), 12 * 4, "{torso:?}: four means per row");
        assert_close("means", &means, &want_means, 1e-6);
        assert_close("values", &values, &want_values, 1e-6);
    }
}

#[test]
fn writing_back_keeps_parameter_ids_and_values() {
    let (model, _, dev) = setup(8, 3);
    let mut net = FlatMlp::from_model(&model).unwrap();
    net.params.iter_mut().for_each(|p| *p += 0.25);
    let back = net.write_into(&model).unwrap();
    assert_eq!(param_ids(&back), param_ids(&model));
    assert_eq!(flat(&back), net.params);
    // Still a training network: gradients reach every parameter.
    let x = Tensor::<2>::from_data(TensorData::new(vec![0.1f32; 15], [1, 15]), &dev);
    let (l, v) = back.forward(x);
    let grads = GradientsParams::from_grads((l.sum() + v.sum()).backward(), &back);
    assert!(collect_grads(&back, &grads).iter().all(Option::is_some));
}

#[test]
fn non_finite_objective_output_names_where_and_the_update() {
    let (model, mb, dev) = setup(32, 1);
    let cfg = PpoConfig {
        minibatch_size: 32,
        ..TrainConfig::default().ppo
    };
    let obs = mb.obs_rows();
    let batch = mb.as_batch(&obs);
    let args = UpdateArgs {
        objective: &NanObjective,
        cfg: &cfg,
        dev: &dev,
        index: 7,
        lr: cfg.lr,
    };
    let mut optim = fresh_optim(&TrainConfig::default());
    let before = flat(&model);
    let err = fused_update::update(
        model.clone(),
        &mut optim,
        fresh_optim(&TrainConfig::default()),
        &batch,
        &args,
        &mut Pcg64::seed_from_u64(0),
        &mut Default::default(),
    )
    .err()
    .unwrap();
    let StepError::NonFinite { what, update } = err else {
        panic!("a NonFinite error: {err}");
    };
    assert_eq!(update, Some(7));
    assert!(what.contains("objective output (sample 3)"), "{what}");
    assert_eq!(flat(&model), before);
}

#[test]
fn the_cnn_is_refused_with_the_setting_to_use() {
    let cfg = TrainConfig::default();
    let dev = burn::tensor::Device::flex();
    let mut rng = Pcg64::seed_from_u64(0);
    let cnn = ActorCritic::new(
        crate::train::config::ModelKind::Cnn,
        &cfg.model,
        4 * 64 * 64,
        &mut rng,
        &dev,
    );
    let err = FlatMlp::from_model(&cnn).unwrap_err().to_string();
    assert!(err.contains("model.learner = \"burn\""), "{err}");
}

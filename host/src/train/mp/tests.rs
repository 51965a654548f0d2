//! MP-MAPPO's paths inside the trainer: their initial networks, the
//! surrogate score against hand values, and the objective calls an update
//! costs with `mp.update = picked` and `all`.

use std::sync::atomic::{AtomicUsize, Ordering};

use burn::tensor::{Tensor, TensorData};

use super::paths::score;
use crate::train::config::TrainConfig;
use crate::train::error::StepError;
use crate::train::objective::{ClipObjective, InlinePpoClip};
use crate::train::request::{BenchStop, TrainRequest};
use crate::train::setup::{RNG_INIT, fresh_model_from, fresh_paths, obs_len, rng_for};
use crate::train::trainer::train;

fn outputs(
    model: &crate::train::model::ActorCritic,
    n_obs: usize,
    dev: &burn::tensor::Device,
) -> Vec<f32> {
    let x: Vec<f32> = (0..2 * n_obs).map(|i| (i as f32 * 0.37).sin()).collect();
    let (logits, values) =
        model.forward(Tensor::<2>::from_data(TensorData::new(x, [2, n_obs]), dev));
    let mut out = logits.into_data().try_into_vec::<f32>().unwrap();
    out.extend(values.into_data().try_into_vec::<f32>().unwrap());
    out
}

#[test]
fn paths_start_different_and_each_is_the_initialiser_of_its_own_stream() {
    let mut cfg = TrainConfig::default();
    cfg.set("mp.paths", "3").unwrap();
    let dev = cfg.device.train_device().unwrap();
    let n = obs_len(&cfg);
    let paths = fresh_paths(&cfg, n, &dev);
    assert_eq!(paths.len(), 3);
    let outs: Vec<Vec<f32>> = paths.iter().map(|p| outputs(&p.model, n, &dev)).collect();
    for (k, out) in outs.iter().enumerate() {
        let (own, _) = fresh_model_from(&cfg, n, &dev, &mut rng_for(cfg.seed, RNG_INIT, k as u64));
        assert_eq!(
            out,
            &outputs(&own, n, &dev),
            "path {k} is not its stream's network"
        );
    }
    assert_ne!(outs[0], outs[1]);
    assert_ne!(outs[1], outs[2]);
    // Path 0 is a plain run's network.
    let (plain, _) = crate::train::setup::fresh_model(&cfg, n, &dev);
    assert_eq!(outs[0], outputs(&plain, n, &dev));
}

#[test]
fn scores_match_hand_values() {
    let ppo = InlinePpoClip { eps: 0.2 };
    let adv = [1.0f32, -2.0, 0.5, 3.0];
    let behaviour = [-1.1f32, -0.4, -2.0, -0.7];
    // The behaviour path itself: r = 1, L(1, A) = A, so the score is mean(A).
    let s = score(&behaviour, &behaviour, &adv, &ppo).unwrap();
    assert!((s - 0.625).abs() < 1e-6, "{s}");
    // r = 1.5 everywhere: L = min(1.5 A, 1.2 A) = 1.2 A for A > 0, 1.5 A for A < 0.
    let up: Vec<f32> = behaviour.iter().map(|l| l + 1.5f32.ln()).collect();
    let s = score(&up, &behaviour, &adv, &ppo).unwrap();
    let hand = (1.2 * 1.0 + 1.5 * -2.0 + 1.2 * 0.5 + 1.2 * 3.0) / 4.0;
    assert!((s - hand).abs() < 1e-5, "{s} vs {hand}");
    // r = 0.5: L = min(0.5 A, 0.8 A) = 0.5 A for A > 0, 0.8 A for A < 0.
    let down: Vec<f32> = behaviour.iter().map(|l| l + 0.5f32.ln()).collect();
    let s = score(&down, &behaviour, &adv, &ppo).unwrap();
    let hand = (0.5 * 1.0 + 0.8 * -2.0 + 0.5 * 0.5 + 0.5 * 3.0) / 4.0;
    assert!((s - hand).abs() < 1e-5, "{s} vs {hand}");
}

/// PPO's clip, counting its calls.
struct Counting {
    inner: InlinePpoClip,
    calls: AtomicUsize,
}

impl ClipObjective for Counting {
    fn name(&self) -> String {
        "counting".into()
    }
    fn clip_range(&self) -> f64 {
        self.inner.clip_range()
    }
    fn eval(
        &self,
        ratio: &[f32],
        adv: &[f32],
        loss: &mut [f32],
        dloss_dr: &mut [f32],
        active: &mut [u8],
    ) -> Result<(), StepError> {
        self.calls.fetch_add(1, Ordering::SeqCst);
        self.inner.eval(ratio, adv, loss, dloss_dr, active)
    }
}

/// A tiny in-process run of two updates with `sets` on top of the base
/// settings, into `dir` (its final checkpoint is at update 2).
fn two_updates(sets: &[(&str, &str)], objective: &dyn ClipObjective, dir: &std::path::Path) {
    let mut cfg = tiny_config(sets);
    cfg.episodes = 1_000_000;
    let info = crate::rundir::config_file::ObjectiveInfo {
        name: "counting".into(),
        version: "0".into(),
        path: String::new(),
        given: String::new(),
        sha256: String::new(),
        outputs_sha256: String::new(),
        params: Vec::new(),
    };
    let result = train(TrainRequest {
        config: cfg,
        objective,
        info,
        run_dir: dir.to_path_buf(),
        quiet: true,
        resume: false,
        bench: Some(BenchStop { max_updates: 2 }),
    })
    .unwrap();
    assert_eq!(result.state.update, 2);
}

fn tiny_config(sets: &[(&str, &str)]) -> TrainConfig {
    let mut cfg = TrainConfig::default();
    let base = [
        ("env.max_cycles", "30"),
        ("rollout.backend", "local"),
        ("rollout.n_envs", "1"),
        ("rollout.n_workers", "1"),
        ("rollout.steps", "10"),
        ("ppo.epochs", "2"),
        ("ppo.minibatch_size", "50"),
        ("model.hidden", "8"),
        ("checkpoint_every", "0"),
    ];
    let all: Vec<(String, String)> = base
        .iter()
        .chain(sets)
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    cfg.set_many(&all).unwrap();
    cfg
}

/// Objective calls of two updates of a tiny in-process run.
fn calls_of_two_updates(sets: &[(&str, &str)]) -> usize {
    let objective = Counting {
        inner: InlinePpoClip { eps: 0.2 },
        calls: AtomicUsize::new(0),
    };
    let dir = tempfile::tempdir().unwrap();
    two_updates(sets, &objective, dir.path());
    objective.calls.load(Ordering::SeqCst)
}

/// Two PPO updates of a run with `sets`, then its latest checkpoint's paths
/// beside freshly initialised ones (what the paths were before training).
struct AfterTwoUpdates {
    cfg: TrainConfig,
    dev: burn::tensor::Device,
    n: usize,
    latest: std::path::PathBuf,
    saved: Vec<crate::train::setup::Learner>,
    update: u64,
    fresh: Vec<crate::train::setup::Learner>,
    /// The run directory; the loaded tensors read their checkpoint files
    /// lazily, so it must outlive them.
    dir: tempfile::TempDir,
}

fn after_two_updates(sets: &[(&str, &str)]) -> AfterTwoUpdates {
    let dir = tempfile::tempdir().unwrap();
    two_updates(sets, &InlinePpoClip { eps: 0.2 }, dir.path());
    let cfg = tiny_config(sets);
    let dev = cfg.device.train_device().unwrap();
    let n = obs_len(&cfg);
    let latest = crate::rundir::checkpoint::latest(dir.path()).unwrap();
    let (saved, state) =
        crate::train::checkpoint::load(&latest, fresh_paths(&cfg, n, &dev)).unwrap();
    let fresh = fresh_paths(&cfg, n, &dev);
    AfterTwoUpdates {
        cfg,
        dev,
        n,
        latest,
        saved,
        update: state.update,
        fresh,
        dir,
    }
}

/// `mp.pick = fixed`, two paths: after two updates the checkpoint's path 1
/// is its initial network and an optimiser that never stepped, byte for
/// byte, while path 0's both moved (so the comparison can fail).
#[test]
fn fixed_pick_leaves_path_1s_parameters_and_optimiser_state_untouched() {
    let sets = [
        ("mp.paths", "2"),
        ("mp.pick", "fixed"),
        ("mp.update", "picked"),
    ];
    let AfterTwoUpdates {
        dev,
        n,
        latest,
        saved,
        update,
        fresh,
        dir: _dir,
        ..
    } = after_two_updates(&sets);
    assert_eq!(update, 2);
    let optim_bytes = |l: &crate::train::setup::Learner| l.optim.into_bytes().unwrap().to_vec();

    assert_eq!(
        outputs(&saved[1].model, n, &dev),
        outputs(&fresh[1].model, n, &dev),
        "path 1's parameters changed"
    );
    assert_eq!(
        optim_bytes(&saved[1]),
        optim_bytes(&fresh[1]),
        "path 1's optimiser state changed"
    );
    let on_disk = std::fs::read(latest.join("optim-1.bpk")).unwrap();
    assert_eq!(
        on_disk,
        optim_bytes(&fresh[1]),
        "optim-1.bpk is not a fresh optimiser"
    );

    assert_ne!(
        outputs(&saved[0].model, n, &dev),
        outputs(&fresh[0].model, n, &dev),
        "path 0 did not learn"
    );
    assert_ne!(
        optim_bytes(&saved[0]),
        optim_bytes(&fresh[0]),
        "path 0's optimiser never stepped"
    );
}

/// The default (`mp.update = all`): after two updates every path has
/// learnt, so the surrogate pick compares trained paths. (With `picked`
/// the others stay at their initial networks and never win a pick.)
#[test]
fn by_default_every_path_learns_from_each_batch() {
    let AfterTwoUpdates {
        cfg,
        dev,
        n,
        saved,
        update,
        fresh,
        dir: _dir,
        ..
    } = after_two_updates(&[("mp.paths", "2")]);
    assert_eq!(cfg.mp.update, super::paths::MpUpdate::All);
    assert_eq!(update, 2);
    for k in 0..2 {
        assert_ne!(
            outputs(&saved[k].model, n, &dev),
            outputs(&fresh[k].model, n, &dev),
            "path {k} did not learn"
        );
    }
}

#[test]
fn objective_calls_per_update_for_picked_and_all() {
    // 10 steps x 1 env x 15 pistons = 150 samples: 3 minibatches of 50, 2 epochs.
    assert_eq!(calls_of_two_updates(&[]), 2 * 6);
    // Picked: the collector's 6 calls, then one scoring call per path.
    assert_eq!(
        calls_of_two_updates(&[("mp.paths", "2"), ("mp.update", "picked")]),
        2 * (6 + 2)
    );
    // All (the default): both paths learn (6 calls each), then the two
    // scoring calls.
    assert_eq!(calls_of_two_updates(&[("mp.paths", "2")]), 2 * (2 * 6 + 2));
    assert_eq!(
        calls_of_two_updates(&[("mp.paths", "3"), ("mp.update", "all")]),
        2 * (3 * 6 + 3)
    );
}

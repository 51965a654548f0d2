//! Rollout collection with value normalisation on: the bootstrap values
//! (`last_values`, and `truncated_values` where an episode was cut by the
//! time limit) are the critic's normalised outputs turned back into return
//! units with the normaliser's mean and standard deviation, while the stored
//! `values_norm` stay normalised. The trainer's other tests run with a
//! normaliser that is still near the identity, which cannot tell the two
//! apart.

use host::pool::LocalVecEnv;
use host::train::config::{EnvBackend, TrainConfig};
use host::train::device::Backend;
use host::train::returns::ValueNorm;
use host::train::rollout::{CollectArgs, CollectTiming, Collector, RolloutBuffer};
use host::train::setup::{fresh_model, obs_len, rng_for};

const STEPS: usize = 12;

fn config() -> TrainConfig {
    let mut cfg = TrainConfig::default();
    cfg.env.n_pistons = 4;
    // Episodes of 5 steps: several truncations within the rollout.
    cfg.env.max_cycles = 5;
    cfg.rollout.n_envs = 2;
    cfg.rollout.backend = EnvBackend::Local;
    cfg
}

fn collect(norm: &ValueNorm) -> RolloutBuffer {
    let cfg = config();
    let dev = Backend::Flex.inference_device().unwrap();
    let (model, _) = fresh_model(&cfg, obs_len(&cfg), &dev);
    let mut env = LocalVecEnv::new(&cfg.env, &[11, 12]).unwrap();
    let mut collector = Collector::start(&mut env, &cfg.action_space()).unwrap();
    let mut rng = rng_for(cfg.seed, 1, 0);
    let (buf, stopped) = collector
        .collect(
            &mut env,
            CollectArgs {
                model: &model,
                fused: cfg.fused_learner(),
                norm,
                dev: &dev,
                steps: STEPS,
                until_episode_end: false,
                double_buffer: false,
                rng: &mut rng,
                timing: &mut CollectTiming::default(),
            },
            &mut |_, _| Ok(true),
        )
        .unwrap();
    assert!(!stopped);
    buf
}

#[test]
fn bootstrap_values_are_denormalised_and_stored_values_are_not() {
    let identity = collect(&ValueNorm::identity());
    let norm = ValueNorm {
        mean: 3.0,
        var: 4.0,
        count: 100.0,
    };
    let scaled = collect(&norm);
    // The normaliser changes no choice: same actions, same normalised values.
    assert_eq!(identity.actions, scaled.actions);
    assert_eq!(identity.values_norm, scaled.values_norm);
    assert_eq!(identity.truncated, scaled.truncated);
    let truncations = identity.truncated.iter().filter(|&&t| t != 0).count();
    assert!(truncations > 0, "the rollout must cut episodes by time");

    // std = sqrt(var + 1e-8); written out, not taken from ValueNorm.
    let std = (4.0f64 + 1e-8).sqrt();
    let back = |v: f32| (f64::from(v) * std + 3.0) as f32;
    let close = |a: f32, b: f32| (a - b).abs() <= 1e-5 * b.abs().max(1.0);
    assert_eq!(identity.last_values.len(), scaled.last_values.len());
    for (i, (&raw, &got)) in identity
        .last_values
        .iter()
        .zip(&scaled.last_values)
        .enumerate()
    {
        assert!(
            close(got, back(raw)),
            "last value {i}: {got} vs {raw} * {std} + 3"
        );
    }
    let mut checked = 0;
    for (i, (&raw, &got)) in identity
        .truncated_values
        .iter()
        .zip(&scaled.truncated_values)
        .enumerate()
    {
        if identity.truncated[i] != 0 {
            assert!(
                close(got, back(raw)),
                "truncated value {i}: {got} vs {raw} * {std} + 3"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, truncations);
}

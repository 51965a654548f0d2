//! A seed group's pool (`host::pool::GroupPool`): each seed's part of the
//! one pool is the batch the seed's own pool would be, stepped only when
//! the seed steps it, and a worker SIGKILLed while the group steps costs
//! its seed only its running episodes: the other seed's environments are
//! untouched, and the victim's restart exactly as its own pool restarts
//! them (an in-process batch restarted on the reported seeds matches it).

#[path = "pool_support.rs"]
mod support;

use std::time::Duration;

use env_pistonball::config::ObsMode;
use host::pool::{GroupPool, LocalVecEnv, PoolConfig};
use host::vecenv::VecEnv;
use support::*;

#[test]
fn each_seed_steps_its_own_part_and_a_killed_worker_costs_only_its_seed() {
    let run = run_name("group-pool");
    let cfg = small_config(ObsMode::Vector);
    let seeds = [vec![11, 12], vec![21, 22]];
    let mut pool_cfg = PoolConfig::pistonball(&run, &cfg, Vec::new(), 1).unwrap();
    pool_cfg.step_timeout = Duration::from_secs(60);
    let mut group = GroupPool::start(pool_cfg, &seeds).unwrap();
    assert_eq!(group.len(), 2);
    assert_eq!(group.pool().worker_pids().len(), 2);
    let mut local: Vec<LocalVecEnv> = seeds
        .iter()
        .map(|s| LocalVecEnv::new(&cfg, s).unwrap())
        .collect();
    let env_obs = local[0].spec().n_agents * local[0].spec().obs_bytes();
    let n_act = 2 * cfg.n_pistons;
    for (k, own) in local.iter_mut().enumerate() {
        let mut part = group.seed_env(k);
        assert_eq!(part.spec().n_envs, 2);
        assert!(part.steps_in_background() && part.n_groups() == 1);
        let got = Owned::from_view(&part.reset().unwrap(), env_obs);
        assert_eq!(got, Owned::from_view(&own.reset().unwrap(), env_obs));
    }
    // Both seeds step in the background, then seed 0 alone: seed 1's
    // environments wait where they were.
    for t in 0..6 {
        let stepping: &[usize] = if t < 3 { &[0, 1] } else { &[0] };
        for &k in stepping {
            group
                .seed_env(k)
                .begin_step(0, &actions(n_act, t + k))
                .unwrap();
        }
        for &k in stepping {
            let got = Owned::from_view(&group.seed_env(k).finish_step(0).unwrap(), env_obs);
            let want = Owned::from_view(&local[k].step(&actions(n_act, t + k)).unwrap(), env_obs);
            assert_eq!(got, want, "seed {k}, step {t}");
        }
    }
    // Seed 1's worker is killed while seed 0's step is in flight, before
    // seed 1's is sent (so the step is surely lost, not answered first).
    let victim = group.pool().worker_pids()[1];
    group.seed_env(0).begin_step(0, &actions(n_act, 9)).unwrap();
    signal(victim, libc::SIGKILL);
    assert!(wait_gone(&[victim], Duration::from_secs(10)).is_some());
    group.seed_env(1).begin_step(0, &actions(n_act, 9)).unwrap();
    let got0 = Owned::from_view(&group.seed_env(0).finish_step(0).unwrap(), env_obs);
    assert_eq!(
        got0,
        Owned::from_view(&local[0].step(&actions(n_act, 9)).unwrap(), env_obs)
    );
    let (restarts, interrupted) = {
        let mut part = group.seed_env(1);
        let view = part.finish_step(0).unwrap();
        let interrupted: Vec<usize> = view
            .episodes
            .iter()
            .filter(|e| e.interrupted)
            .map(|e| e.env)
            .collect();
        (view.restarts.clone(), interrupted)
    };
    // Numbered as the seed's own pool numbers them, on new seeds.
    assert_eq!(interrupted, vec![0, 1]);
    assert_eq!(
        restarts.iter().map(|r| r.env).collect::<Vec<_>>(),
        vec![0, 1]
    );
    assert!(restarts.iter().all(|r| !seeds[1].contains(&r.seed)));
    assert_eq!(group.seed_env(0).workers_lost(), (0, 0));
    assert_eq!(group.seed_env(1).workers_lost(), (1, 0));
    assert_ne!(group.pool().worker_pids()[1], victim);
    // The victim's environments go on exactly as an in-process batch
    // restarted on the reported seeds; seed 0's as before.
    local[1].restart(&restarts).unwrap();
    for t in 10..16 {
        for (k, own) in local.iter_mut().enumerate() {
            let mut part = group.seed_env(k);
            let got = Owned::from_view(&part.step(&actions(n_act, t)).unwrap(), env_obs);
            let want = Owned::from_view(&own.step(&actions(n_act, t)).unwrap(), env_obs);
            assert_eq!(got, want, "seed {k}, step {t} after the crash");
        }
    }
    assert!(!running(victim));
    drop(group);
    assert_run_clean(&run);
}

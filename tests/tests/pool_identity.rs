//! The pool returns exactly what an in-process batch returns, in every
//! observation mode, and two pools run side by side without interfering.

#[path = "pool_support.rs"]
mod support;

use env_pistonball::config::ObsMode;
use host::pool::{LocalVecEnv, Pool, PoolConfig};
use host::vecenv::VecEnv;
use support::*;

const STEPS: usize = 25;

fn assert_same_as_local(mode: ObsMode, n_workers: usize, seeds: Vec<u64>, test: &str) {
    let run = run_name(test);
    let cfg = small_config(mode);
    let mut local = LocalVecEnv::new(&cfg, &seeds).unwrap();
    let mut pool =
        Pool::start(PoolConfig::pistonball(&run, &cfg, seeds, n_workers).unwrap()).unwrap();
    assert_eq!(pool.spec(), local.spec());
    let env_obs = local.spec().n_agents * local.spec().obs_bytes();
    let n_actions = local.spec().n_envs * local.spec().n_agents;
    let a = Owned::from_view(&local.reset().unwrap(), env_obs);
    let b = Owned::from_view(&pool.reset().unwrap(), env_obs);
    assert_eq!(a, b, "{mode:?}: reset differs");
    let mut episodes = 0;
    for t in 0..STEPS {
        let act = actions(n_actions, t);
        let a = Owned::from_view(&local.step(&act).unwrap(), env_obs);
        let b = Owned::from_view(&pool.step(&act).unwrap(), env_obs);
        assert!(a == b, "{mode:?}: step {t} differs");
        episodes += a.episodes.len();
    }
    // max_cycles 9 over 25 steps: every environment finished at least twice,
    // so final_obs and the episode statistics were compared too.
    assert!(
        episodes >= 2 * local.spec().n_envs,
        "only {episodes} episodes ended"
    );
    drop(pool);
    assert_run_clean(&run);
}

/// Run names up to the documented maximum work end to end (names of 25
/// characters used to fail when iceoryx2 made its event sockets).
#[test]
fn longest_run_name_works() {
    let prefix = run_name("long-");
    let run = format!(
        "{prefix}{}",
        "x".repeat(abi::wire::MAX_RUN_NAME_LEN - prefix.len())
    );
    assert_eq!(run.len(), abi::wire::MAX_RUN_NAME_LEN);
    let cfg = small_config(ObsMode::Vector);
    let mut pool = Pool::start(PoolConfig::pistonball(&run, &cfg, vec![1, 2], 1).unwrap()).unwrap();
    pool.reset().unwrap();
    pool.step(&actions(2 * pool.spec().n_agents, 0)).unwrap();
    drop(pool);
    assert_run_clean(&run);
}

#[test]
fn vector_obs_bit_identical_to_in_process() {
    assert_same_as_local(ObsMode::Vector, 2, vec![11, 12, 13], "ident-vector");
}

#[test]
fn pixels_obs_bit_identical_to_in_process() {
    assert_same_as_local(ObsMode::Pixels, 2, vec![21, 22, 23], "ident-pixels");
}

#[test]
fn pixels64_obs_bit_identical_to_in_process() {
    assert_same_as_local(ObsMode::Pixels64, 1, vec![31, 32], "ident-pixels64");
}

#[test]
fn two_pools_at_once_do_not_interfere() {
    let (run_a, run_b) = (run_name("two-a"), run_name("two-b"));
    let cfg_a = small_config(ObsMode::Vector);
    let mut cfg_b = small_config(ObsMode::Vector);
    cfg_b.n_pistons = 4;
    let (seeds_a, seeds_b) = (vec![1, 2], vec![3, 4, 5]);
    let mut pool_a =
        Pool::start(PoolConfig::pistonball(&run_a, &cfg_a, seeds_a.clone(), 2).unwrap()).unwrap();
    let mut pool_b =
        Pool::start(PoolConfig::pistonball(&run_b, &cfg_b, seeds_b.clone(), 2).unwrap()).unwrap();
    let mut local_a = LocalVecEnv::new(&cfg_a, &seeds_a).unwrap();
    let mut local_b = LocalVecEnv::new(&cfg_b, &seeds_b).unwrap();
    let obs_a = local_a.spec().n_agents * local_a.spec().obs_bytes();
    let obs_b = local_b.spec().n_agents * local_b.spec().obs_bytes();
    assert_eq!(
        Owned::from_view(&pool_a.reset().unwrap(), obs_a),
        Owned::from_view(&local_a.reset().unwrap(), obs_a)
    );
    assert_eq!(
        Owned::from_view(&pool_b.reset().unwrap(), obs_b),
        Owned::from_view(&local_b.reset().unwrap(), obs_b)
    );
    for t in 0..12 {
        let act_a = actions(2 * 3, t);
        let act_b = actions(3 * 4, t + 100);
        let pa = Owned::from_view(&pool_a.step(&act_a).unwrap(), obs_a);
        let pb = Owned::from_view(&pool_b.step(&act_b).unwrap(), obs_b);
        assert_eq!(
            pa,
            Owned::from_view(&local_a.step(&act_a).unwrap(), obs_a),
            "run a, step {t}"
        );
        assert_eq!(
            pb,
            Owned::from_view(&local_b.step(&act_b).unwrap(), obs_b),
            "run b, step {t}"
        );
    }
    // Each run's files carry only its own prefix.
    assert!(!abi::wire::run_shm_files(&run_a).is_empty());
    assert!(
        abi::wire::run_shm_files(&run_a)
            .iter()
            .all(|p| !p.to_string_lossy().contains(&run_b))
    );
    drop(pool_a);
    assert_run_clean(&run_a);
    // Dropping one pool leaves the other working.
    assert!(pool_b.step(&actions(12, 999)).is_ok());
    drop(pool_b);
    assert_run_clean(&run_b);
}

#[test]
fn attaches_to_a_worker_started_by_hand() {
    let run = run_name("attach");
    let cfg = small_config(ObsMode::Vector);
    let exe = host::pool::find_worker_exe(None, "env-pistonball").unwrap();
    let mut worker = std::process::Command::new(exe)
        .args([
            "serve",
            "--run-name",
            &run,
            "--worker-id",
            "0",
            "--n-envs",
            "2",
            "--config-toml",
        ])
        .arg(cfg.to_toml_string())
        .spawn()
        .unwrap();
    let mut pool_cfg = PoolConfig::pistonball(&run, &cfg, vec![7, 8], 1).unwrap();
    pool_cfg.mode = host::pool::WorkerMode::Attach;
    let mut pool = Pool::start(pool_cfg).unwrap();
    assert_eq!(pool.worker_pids(), vec![worker.id()]);
    let mut local = LocalVecEnv::new(&cfg, &[7, 8]).unwrap();
    let env_obs = local.spec().n_agents * local.spec().obs_bytes();
    assert_eq!(
        Owned::from_view(&pool.reset().unwrap(), env_obs),
        Owned::from_view(&local.reset().unwrap(), env_obs)
    );
    for t in 0..10 {
        let act = actions(6, t);
        assert_eq!(
            Owned::from_view(&pool.step(&act).unwrap(), env_obs),
            Owned::from_view(&local.step(&act).unwrap(), env_obs)
        );
    }
    drop(pool);
    // The pool asked the attached worker to shut down.
    let status = worker.wait().unwrap();
    assert!(status.success(), "worker exited with {status}");
    assert_run_clean(&run);
}

/// Double buffering: stepping the two halves of the workers one after the
/// other, each while the caller works, gives exactly the data of stepping
/// them all at once; misuse is refused with a clear error.
#[test]
fn group_steps_equal_whole_steps() {
    let run = run_name("groups");
    let cfg = small_config(ObsMode::Vector);
    let seeds = vec![41, 42, 43];
    let mut local = LocalVecEnv::new(&cfg, &seeds).unwrap();
    let mut pool = Pool::start(PoolConfig::pistonball(&run, &cfg, seeds, 3).unwrap()).unwrap();
    assert_eq!(local.n_groups(), 1);
    assert_eq!(pool.n_groups(), 2);
    // 3 workers of one environment each: the first group holds worker 0,
    // the second workers 1 and 2.
    assert_eq!(pool.group_envs(0), 0..1);
    assert_eq!(pool.group_envs(1), 1..3);
    let n_agents = local.spec().n_agents;
    let env_obs = n_agents * local.spec().obs_bytes();
    local.reset().unwrap();
    pool.reset().unwrap();
    let split = n_agents;
    let mut episodes = 0;
    for t in 0..STEPS {
        let act = actions(3 * n_agents, t);
        let want = Owned::from_view(&local.step(&act).unwrap(), env_obs);
        pool.begin_step(0, &act[..split]).unwrap();
        pool.begin_step(1, &act[split..]).unwrap();
        // The groups are finished in the other order on odd steps: each
        // group's data must not depend on when the other is read.
        let (first, second) = if t % 2 == 0 { (0, 1) } else { (1, 0) };
        let starts = [pool.group_envs(0).start, pool.group_envs(1).start];
        let a = Owned::from_view_at(&pool.finish_step(first).unwrap(), env_obs, starts[first]);
        let b = Owned::from_view_at(&pool.finish_step(second).unwrap(), env_obs, starts[second]);
        let (mut got, rest) = if first == 0 { (a, b) } else { (b, a) };
        got.append(rest);
        assert!(got == want, "step {t} differs");
        episodes += want.episodes.len();
    }
    assert!(episodes >= 3, "only {episodes} episodes ended");
    let msg = |r: anyhow::Result<()>| format!("{:#}", r.unwrap_err());
    let e = pool.finish_step(0).map(|_| ()).unwrap_err();
    assert!(format!("{e:#}").contains("no step in flight"), "{e:#}");
    pool.begin_step(0, &actions(n_agents, 0)).unwrap();
    let e = msg(pool.begin_step(0, &actions(n_agents, 0)));
    assert!(e.contains("still stepping"), "{e}");
    let e = msg(pool.step(&actions(3 * n_agents, 0)).map(|_| ()));
    assert!(e.contains("still stepping"), "{e}");
    pool.finish_step(0).unwrap();
    let e = msg(pool.begin_step(1, &actions(n_agents, 0)));
    assert!(e.contains("expected"), "{e}");
    let e = msg(pool.begin_step(2, &actions(n_agents, 0)));
    assert!(e.contains("does not exist"), "{e}");
    drop(pool);
    assert_run_clean(&run);
}

//! Faults: a worker SIGKILLed mid-rollout, a hung (SIGSTOPped) worker, the
//! host SIGKILLed, workers that cannot start, handshake mismatches.

#[path = "runtime_support.rs"]
mod runtime;
#[path = "pool_support.rs"]
mod support;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use env_pistonball::config::{Config, ObsMode};
use host::pool::{InjectedCrash, LocalVecEnv, Pool, PoolConfig, PoolEvent};
use host::vecenv::VecEnv;
use support::*;

#[test]
fn worker_killed_mid_rollout_is_replaced_and_its_episodes_marked_interrupted() {
    let run = run_name("kill-worker");
    let cfg = small_config(ObsMode::Vector);
    let seeds = vec![1, 2, 3, 4];
    let mut pool_cfg = PoolConfig::pistonball(&run, &cfg, seeds.clone(), 2).unwrap();
    // Long enough that no step, however loaded the machine, trips it: the
    // crash must be noticed as a death, not as a hang.
    pool_cfg.step_timeout = Duration::from_secs(60);
    let step_timeout = pool_cfg.step_timeout;
    let mut pool = Pool::start(pool_cfg).unwrap();
    // Worker 0 holds envs 0..2, which an in-process batch of seeds[0..2]
    // must keep matching through worker 1's crash.
    let mut local0 = LocalVecEnv::new(&cfg, &seeds[..2]).unwrap();
    let env_obs = pool.spec().n_agents * pool.spec().obs_bytes();
    let n_act = 4 * 3;
    pool.reset().unwrap();
    local0.reset().unwrap();
    let mut before = None;
    // Steps of each environment's running episode, to check what the
    // interrupted episodes report.
    let mut running_len = [0u32; 4];
    for t in 0..4 {
        let act = actions(n_act, t);
        let view = Owned::from_view(&pool.step(&act).unwrap(), env_obs);
        for (e, len) in running_len.iter_mut().enumerate() {
            let ended = view.terminated[e] != 0 || view.truncated[e] != 0;
            *len = if ended { 0 } else { *len + 1 };
        }
        before = Some(view);
        local0.step(&act[..6]).unwrap();
    }
    let before = before.unwrap();
    let victim = pool.worker_pids()[1];
    signal(victim, libc::SIGKILL);
    let act = actions(n_act, 4);
    let started = Instant::now();
    let after = Owned::from_view(&pool.step(&act).unwrap(), env_obs);
    let recovery = started.elapsed();
    let expected0 = Owned::from_view(&local0.step(&act[..6]).unwrap(), env_obs);

    // Noticed as a death (the hang timeout never ran out), then replaced, in
    // that order, and nothing else happened.
    assert!(
        recovery < step_timeout,
        "recovery took {recovery:?}: the death was only noticed by the timeout"
    );
    assert_eq!(pool.events().len(), 2, "{:?}", pool.events());
    assert!(
        matches!(pool.events()[0], PoolEvent::WorkerDied { worker: 1, pid, .. } if pid == victim)
    );
    assert!(
        matches!(pool.events()[1], PoolEvent::WorkerReplaced { worker: 1, old_pid, new_pid } if old_pid == victim && new_pid != victim)
    );
    assert_ne!(pool.worker_pids()[1], victim);
    // Worker 1's envs (2, 3): truncated, interrupted, reward 0, final_obs
    // zeros (the caller holds the observation the actions were chosen on;
    // the pool released it when it sent the step), nothing of the dead
    // worker's last sample.
    assert_eq!(after.truncated[2..], [1, 1]);
    assert_eq!(after.terminated[2..], [0, 0]);
    assert!(after.reward_bits[6..].iter().all(|&r| r == 0));
    assert!(after.final_obs[2 * env_obs..].iter().all(|&b| b == 0));
    assert!(before.obs[2 * env_obs..].iter().any(|&b| b != 0));
    let interrupted: Vec<_> = after
        .episodes
        .iter()
        .filter(|e| e.interrupted)
        .map(|e| e.env)
        .collect();
    assert_eq!(interrupted, vec![2, 3]);
    assert!(
        after
            .episodes
            .iter()
            .filter(|e| e.interrupted)
            .all(|e| e.length == running_len[e.env] && !e.success),
        "{:?}",
        after.episodes
    );
    // Worker 0's envs are untouched by the crash.
    assert_eq!(after.obs[..2 * env_obs], expected0.obs[..]);
    assert_eq!(after.reward_bits[..6], expected0.reward_bits[..]);
    assert_eq!(after.truncated[..2], expected0.truncated[..]);
    // Training goes on with the new worker.
    for t in 5..12 {
        let act = actions(n_act, t);
        let view = Owned::from_view(&pool.step(&act).unwrap(), env_obs);
        let expected0 = Owned::from_view(&local0.step(&act[..6]).unwrap(), env_obs);
        assert_eq!(view.obs[..2 * env_obs], expected0.obs[..]);
    }
    assert!(!running(victim));
    drop(pool);
    assert_run_clean(&run);
}

/// A worker SIGKILLed while a step request is in flight (sent, not yet
/// answered: the kill lands somewhere in the step, or after it). Whichever
/// it hit, the step comes back either whole or with the victim's
/// environments truncated, zeroed and marked interrupted; the other
/// worker's environments match an in-process batch; each death is noticed
/// and the worker replaced, in that order; the pool goes on.
#[test]
fn worker_killed_while_stepping_is_replaced_every_time() {
    let run = run_name("kill-stepping");
    // Pixels at 20 pistons: a worker's step renders 2 full frames (about a
    // millisecond), so a kill sent right after the request mostly lands
    // inside it.
    let cfg = Config {
        n_pistons: 20,
        max_cycles: 125,
        ..small_config(ObsMode::Pixels)
    };
    let seeds = vec![1, 2, 3, 4];
    let mut pool_cfg = PoolConfig::pistonball(&run, &cfg, seeds.clone(), 2).unwrap();
    pool_cfg.step_timeout = Duration::from_secs(60);
    let mut pool = Pool::start(pool_cfg).unwrap();
    assert_eq!(pool.n_groups(), 2);
    assert_eq!((pool.group_envs(0), pool.group_envs(1)), (0..2, 2..4));
    let mut local0 = LocalVecEnv::new(&cfg, &seeds[..2]).unwrap();
    let env_obs = pool.spec().n_agents * pool.spec().obs_bytes();
    let half = 2 * 20;
    pool.reset().unwrap();
    local0.reset().unwrap();
    let trials = 6;
    let (mut cut, mut whole) = (0, 0);
    let mut victims = Vec::new();
    for t in 0..trials {
        let act = actions(2 * half, t);
        pool.begin_step(0, &act[..half]).unwrap();
        pool.begin_step(1, &act[half..]).unwrap();
        // After a whole reply the dead worker is still in its slot (its
        // death shows at this request); kill only live replacements.
        let victim = pool.worker_pids()[1];
        if victims.last() != Some(&victim) {
            signal(victim, libc::SIGKILL);
            victims.push(victim);
        }
        let g0 = Owned::from_view_at(&pool.finish_step(0).unwrap(), env_obs, 0);
        let g1 = Owned::from_view_at(&pool.finish_step(1).unwrap(), env_obs, 2);
        let expected0 = Owned::from_view(&local0.step(&act[..half]).unwrap(), env_obs);
        assert_eq!(g0, expected0, "step {t}: worker 0's environments changed");
        let interrupted: Vec<usize> = g1
            .episodes
            .iter()
            .filter(|e| e.interrupted)
            .map(|e| e.env)
            .collect();
        if interrupted.is_empty() {
            // The step finished before the kill: its reply is whole, and
            // the death shows at the next request.
            whole += 1;
        } else {
            cut += 1;
            assert_eq!(interrupted, vec![2, 3], "step {t}");
            assert_eq!((g1.truncated, g1.terminated), (vec![1, 1], vec![0, 0]));
            assert!(g1.reward_bits.iter().all(|&r| r == 0), "step {t}");
            assert!(g1.final_obs.iter().all(|&b| b == 0), "step {t}");
        }
    }
    // One more step: a death not yet seen is seen now.
    pool.step(&actions(2 * half, trials)).unwrap();
    eprintln!("{cut} kills cut a step short, {whole} came after the reply");
    let events = pool.events();
    assert_eq!(events.len(), 2 * victims.len(), "{events:?}");
    assert!(victims.len() >= trials / 2, "{victims:?}");
    for (pair, victim) in events.chunks(2).zip(&victims) {
        assert!(
            matches!(pair[0], PoolEvent::WorkerDied { worker: 1, pid, .. } if pid == *victim),
            "{pair:?}"
        );
        assert!(
            matches!(pair[1], PoolEvent::WorkerReplaced { worker: 1, old_pid, .. } if old_pid == *victim),
            "{pair:?}"
        );
    }
    assert!(victims.iter().all(|&v| !running(v)));
    drop(pool);
    assert_run_clean(&run);
}

/// A worker lost in a reset round (the crash injected at its first reset)
/// is replaced by one reset on the same seeds: nothing was played since the
/// reset, so the batch is exactly the batch of a pool that lost nothing,
/// and there is no restart for the run to record.
#[test]
fn a_worker_lost_in_a_reset_is_replaced_on_its_own_seeds() {
    let run = run_name("reset-crash");
    let cfg = small_config(ObsMode::Vector);
    let seeds = vec![11, 12, 13, 14];
    let mut pool_cfg = PoolConfig::pistonball(&run, &cfg, seeds.clone(), 2).unwrap();
    pool_cfg.inject_crash = InjectedCrash::parse("1:0:reset");
    let mut pool = Pool::start(pool_cfg).unwrap();
    let mut local = LocalVecEnv::new(&cfg, &seeds).unwrap();
    let env_obs = pool.spec().n_agents * pool.spec().obs_bytes();
    let view = pool.reset().unwrap();
    assert!(view.restarts.is_empty(), "{:?}", view.restarts);
    assert_eq!(
        Owned::from_view(&view, env_obs),
        Owned::from_view(&local.reset().unwrap(), env_obs)
    );
    assert!(
        matches!(pool.events()[0], PoolEvent::WorkerDied { worker: 1, .. }),
        "the injected crash did not happen: {:?}",
        pool.events()
    );
    for t in 0..12 {
        let act = actions(4 * cfg.n_pistons, t);
        let view = pool.step(&act).unwrap();
        assert!(view.restarts.is_empty());
        assert_eq!(
            Owned::from_view(&view, env_obs),
            Owned::from_view(&local.step(&act).unwrap(), env_obs),
            "step {t}"
        );
    }
    drop(pool);
    assert_run_clean(&run);
}

#[test]
fn hung_worker_is_detected_killed_and_replaced() {
    let run = run_name("hang");
    let mut pool_cfg =
        PoolConfig::pistonball(&run, &small_config(ObsMode::Vector), vec![5, 6], 2).unwrap();
    // A healthy step of this config takes well under a millisecond; 5 s is
    // far beyond what load can add, so only the stopped worker trips it.
    pool_cfg.step_timeout = Duration::from_secs(5);
    pool_cfg.start_timeout = Duration::from_secs(60);
    let (step_timeout, start_timeout) = (pool_cfg.step_timeout, pool_cfg.start_timeout);
    let mut pool = Pool::start(pool_cfg).unwrap();
    pool.reset().unwrap();
    pool.step(&actions(6, 0)).unwrap();
    let victim = pool.worker_pids()[0];
    signal(victim, libc::SIGSTOP);
    let started = Instant::now();
    let view = pool.step(&actions(6, 1)).unwrap();
    assert_eq!(view.chunks[0].truncated, &[1]);
    assert!(view.episodes.iter().any(|e| e.env == 0 && e.interrupted));
    // Declared hung only after the configured timeout (the stopped worker
    // can never answer, so this bound is not a race), and replaced within
    // the time a new worker is given to start.
    let took = started.elapsed();
    assert!(
        took >= step_timeout && took < step_timeout + start_timeout,
        "took {took:?}"
    );
    assert_eq!(pool.events().len(), 2, "{:?}", pool.events());
    assert!(matches!(pool.events()[0], PoolEvent::WorkerHung { worker: 0, pid } if pid == victim));
    assert!(matches!(
        pool.events()[1],
        PoolEvent::WorkerReplaced { worker: 0, .. }
    ));
    // The pool SIGKILLed and reaped it; the limit only bounds a failure.
    assert!(
        wait_gone(&[victim], Duration::from_secs(30)).is_some(),
        "the hung worker still runs"
    );
    pool.step(&actions(6, 2)).unwrap();
    drop(pool);
    assert_run_clean(&run);
}

/// Not a test on its own: the small host process `host_killed_workers_exit_and_next_run_starts_cleanly`
/// starts and SIGKILLs. Starts a pool, prints its worker pids, then waits.
#[test]
#[ignore = "helper process for host_killed_workers_exit_and_next_run_starts_cleanly"]
fn host_process_helper() {
    let Ok(run) = std::env::var("CLIPLAB_POOL_HELPER_RUN") else {
        return;
    };
    let mut pool = Pool::start(
        PoolConfig::pistonball(&run, &small_config(ObsMode::Vector), vec![1, 2], 2).unwrap(),
    )
    .unwrap();
    pool.reset().unwrap();
    let pids: Vec<String> = pool.worker_pids().iter().map(u32::to_string).collect();
    println!("PIDS {}", pids.join(" "));
    // Wait to be killed (stdin closes only if the test itself dies).
    let _ = std::io::stdin().read_line(&mut String::new());
}

#[test]
fn host_killed_workers_exit_and_next_run_starts_cleanly() {
    if !runtime::in_private_runtime_dir("host_killed_workers_exit_and_next_run_starts_cleanly") {
        return;
    }
    let run = run_name("kill-host");
    let mut helper = Command::new(std::env::current_exe().unwrap())
        .args([
            "--ignored",
            "--exact",
            "host_process_helper",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env("CLIPLAB_POOL_HELPER_RUN", &run)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = BufReader::new(helper.stdout.take().unwrap());
    let pids: Vec<u32> = stdout
        .lines()
        .map_while(Result::ok)
        // The harness may print "test host_process_helper ... " on the same line.
        .find_map(|l| {
            l.split_once("PIDS ")
                .map(|(_, p)| p.split(' ').map(|x| x.parse().unwrap()).collect())
        })
        .expect("helper printed no worker pids");
    assert_eq!(pids.len(), 2);
    assert!(pids.iter().all(|&p| running(p)));
    helper.kill().unwrap(); // SIGKILL
    helper.wait().unwrap();
    let gone = wait_gone(&pids, Duration::from_secs(2));
    assert!(
        gone.is_some(),
        "workers {pids:?} still run 2 s after the host died"
    );
    // The dead run left files; a new pool of the same name removes them and works.
    assert!(abi::wire::run_root(&run).exists());
    let cfg = small_config(ObsMode::Vector);
    let mut pool = Pool::start(PoolConfig::pistonball(&run, &cfg, vec![1, 2], 2).unwrap()).unwrap();
    let mut local = LocalVecEnv::new(&cfg, &[1, 2]).unwrap();
    let env_obs = local.spec().n_agents * local.spec().obs_bytes();
    assert_eq!(
        Owned::from_view(&pool.reset().unwrap(), env_obs),
        Owned::from_view(&local.reset().unwrap(), env_obs)
    );
    let act = actions(6, 0);
    assert_eq!(
        Owned::from_view(&pool.step(&act).unwrap(), env_obs),
        Owned::from_view(&local.step(&act).unwrap(), env_obs)
    );
    drop(pool);
    assert_run_clean(&run);
}

fn start_err(test: &str, edit: impl FnOnce(&mut PoolConfig)) -> String {
    let run = run_name(test);
    let mut cfg =
        PoolConfig::pistonball(&run, &small_config(ObsMode::Vector), vec![1, 2], 1).unwrap();
    // Each failure must be seen for what it is (an exit, a bad hello), not
    // by waiting out the start timeout: it is made long, and the start must
    // fail before it runs out.
    cfg.start_timeout = Duration::from_secs(60);
    let start_timeout = cfg.start_timeout;
    edit(&mut cfg);
    let started = Instant::now();
    let err = match Pool::start(cfg) {
        Ok(_) => panic!("{test}: the pool started"),
        Err(e) => format!("{e:#}"),
    };
    assert!(
        started.elapsed() < start_timeout,
        "{test}: took {:?}, the failure was only noticed by the start timeout",
        started.elapsed()
    );
    assert_run_clean(&run);
    err
}

#[test]
fn bad_worker_path_is_a_clear_error() {
    let err = start_err("bad-exe", |c| {
        c.worker_exe = Some("/nonexistent/env-pistonball".into())
    });
    assert!(
        err.contains("/nonexistent/env-pistonball") && err.contains("does not exist"),
        "{err}"
    );
}

#[test]
fn worker_with_bad_config_is_a_clear_error() {
    let err = start_err("bad-config", |c| {
        c.extra_worker_args = vec!["--set".into(), "n_pistons=1".into()]
    });
    assert!(err.contains("exited") && err.contains("n_pistons"), "{err}");
}

#[test]
fn invalid_host_config_is_rejected_before_spawning() {
    let bad = Config {
        max_cycles: 0,
        ..small_config(ObsMode::Vector)
    };
    let err = match PoolConfig::pistonball(run_name("bad-host-config"), &bad, vec![1, 2], 1) {
        Ok(_) => panic!("a pool config of an invalid environment config was made"),
        Err(e) => format!("{e:#}"),
    };
    assert!(err.contains("max_cycles"), "{err}");
    let err = start_err("bad-workers", |c| c.n_workers = 3);
    assert!(err.contains("3 workers for 2 environments"), "{err}");
}

#[test]
fn protocol_version_mismatch_names_both_versions() {
    let err = start_err("proto", |c| {
        c.extra_worker_args = vec!["--announce-protocol-version".into(), "999".into()]
    });
    let ours = abi::wire::PROTOCOL_VERSION.to_string();
    assert!(
        err.contains("version 999") && err.contains(&format!("version {ours}")),
        "{err}"
    );
}

#[test]
fn config_mismatch_names_both_configs() {
    let err = start_err("config-mismatch", |c| {
        c.extra_worker_args = vec!["--set".into(), "max_cycles=77".into()]
    });
    assert!(err.contains("different environment config"), "{err}");
    assert!(
        err.contains("max_cycles = 77") && err.contains("max_cycles = 9"),
        "{err}"
    );
}

#[test]
fn a_live_run_name_is_not_taken_over() {
    let run = run_name("in-use");
    let pool = Pool::start(
        PoolConfig::pistonball(&run, &small_config(ObsMode::Vector), vec![1], 1).unwrap(),
    )
    .unwrap();
    let err = match Pool::start(
        PoolConfig::pistonball(&run, &small_config(ObsMode::Vector), vec![1], 1).unwrap(),
    ) {
        Ok(_) => panic!("a second pool took over a live run"),
        Err(e) => format!("{e:#}"),
    };
    assert!(err.contains("in use by live processes"), "{err}");
    drop(pool);
    assert_run_clean(&run);
}

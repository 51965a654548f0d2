//! A short training through real worker processes and a real plugin writes
//! every file of the run directory with finite metrics; the same seed gives
//! the same metrics; a resumed run gives the same metrics as an
//! uninterrupted one; Ctrl-C saves a checkpoint and exits cleanly.
//!
//! Needs the release build of the workspace (`host`, `env-pistonball` and
//! the plugins): `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::time::{Duration, Instant};

use support::{RUN_FILES, built, host, metrics_without_timing, ok, train};

#[test]
fn short_run_through_the_pool_writes_the_whole_run_directory() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = train(&run, &["--set", "episodes=3", "--param", "eps=0.1"]);
    ok(&out);
    for file in RUN_FILES {
        let path = run.join(file);
        assert!(
            path.is_file() && std::fs::metadata(&path).unwrap().len() > 0,
            "{file} missing or empty"
        );
    }
    assert!(run.join("checkpoints/latest").is_file());
    let latest = std::fs::read_to_string(run.join("checkpoints/latest")).unwrap();
    for f in ["model.bpk", "optim.bpk", "state.json"] {
        assert!(
            run.join("checkpoints")
                .join(latest.trim())
                .join(f)
                .is_file(),
            "{f}"
        );
    }

    let rows = metrics_without_timing(&run);
    let episodes: Vec<_> = rows.iter().filter(|r| r["type"] == "episode").collect();
    let updates: Vec<_> = rows.iter().filter(|r| r["type"] == "update").collect();
    assert_eq!(episodes.len(), 3, "exactly `episodes` episode rows");
    assert!(!updates.is_empty());
    for (i, e) in episodes.iter().enumerate() {
        assert_eq!(e["episode"], (i + 1) as u64);
        let len = e["length"].as_u64().unwrap();
        assert!((1..=30).contains(&len));
        assert!(e["return"].as_f64().unwrap().is_finite());
        assert!(e["success"].is_boolean());
    }
    let keys = [
        "policy_objective",
        "value_loss",
        "entropy",
        "approx_kl",
        "clip_fraction",
        "active_clip_fraction",
        "ratio_min",
        "ratio_max",
    ];
    for u in &updates {
        for k in keys {
            let v = u[k].as_f64().unwrap_or(f64::NAN);
            assert!(v.is_finite(), "update {} {k} = {}", u["update"], u[k]);
        }
        assert!(u["ratio_min"].as_f64().unwrap() <= 1.0 + 1e-6 || u["update"] != 1);
    }
    let csv = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        rows.len() + 1,
        "one CSV line per JSONL row plus the header"
    );
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .starts_with("type,episode,env_steps,length,return,success,update")
    );

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["completed"], true);
    assert_eq!(summary["episodes"], 3);
    assert_eq!(summary["n_pistons"], 15);
    assert_eq!(summary["n_agents"], 15);
    assert_eq!(summary["environment"], "pistonball");
    assert_eq!(summary["objective"]["name"], "alr");
    assert_eq!(summary["objective"]["params"]["eps"], 0.1);
    assert_eq!(summary["objective"]["sha256"].as_str().unwrap().len(), 64);
    let mean_len: f64 = episodes
        .iter()
        .map(|e| e["length"].as_f64().unwrap())
        .sum::<f64>()
        / 3.0;
    assert!((summary["whole_run"]["length_mean"].as_f64().unwrap() - mean_len).abs() < 1e-9);

    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    for needle in [
        "episodes = 3",
        "max_cycles = 30",
        "[objective]",
        "sha256",
        "eps = 0.1",
        "[cliplab]",
        "version",
    ] {
        assert!(
            config.contains(needle),
            "config.toml lacks {needle}:\n{config}"
        );
    }

    // The run's policy evaluates.
    let gif = dir.path().join("episode.gif");
    let eval = host()
        .args(["eval"])
        .arg(&run)
        .args(["--episodes", "4", "--n-envs", "2", "--record"])
        .arg(&gif)
        .output()
        .unwrap();
    ok(&eval);
    let text = String::from_utf8_lossy(&eval.stdout);
    assert!(
        text.contains("95% CI") && text.contains("success"),
        "{text}"
    );
}

#[test]
fn same_seed_same_metrics_and_resume_matches_an_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    let c = dir.path().join("c");
    ok(&train(&a, &["--set", "episodes=8", "--set", "seed=3"]));
    ok(&train(&b, &["--set", "episodes=8", "--set", "seed=3"]));
    let ma = metrics_without_timing(&a);
    assert_eq!(
        ma,
        metrics_without_timing(&b),
        "same seed, same config, different metrics"
    );
    assert!(ma.iter().filter(|r| r["type"] == "update").count() >= 4);

    // A different seed gives a different run (the comparison above can fail).
    let d = dir.path().join("d");
    ok(&train(&d, &["--set", "episodes=8", "--set", "seed=4"]));
    assert_ne!(ma, metrics_without_timing(&d));

    // Stop at 4 episodes, then resume to 8: the same metrics as the run to 8.
    ok(&train(&c, &["--set", "episodes=4", "--set", "seed=3"]));
    let resumed = host()
        .arg("--resume")
        .arg(&c)
        .args(["--set", "episodes=8", "--quiet"])
        .output()
        .unwrap();
    ok(&resumed);
    assert_eq!(
        ma,
        metrics_without_timing(&c),
        "resumed run differs from the uninterrupted one"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["episodes"], 8);
}

/// The run is far too long to finish on its own, so only the signal can
/// stop it: a handler that ignores SIGINT (or exits 0) fails the test.
#[test]
fn ctrl_c_saves_a_checkpoint_and_the_run_resumes_to_the_same_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    let cut = dir.path().join("cut");
    let common = ["--set", "seed=5", "--set", "checkpoint_every=1"];
    let mut child = host()
        .arg("--objective")
        .arg(built("libalr.so"))
        .args(support::SMALL)
        .args(common)
        .args(["--set", "episodes=1000000"])
        .arg("--out")
        .arg(&cut)
        .arg("--quiet")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Interrupt once the first checkpoint exists. The limits are far above
    // what a healthy run needs (well under a second each), so load cannot
    // trip them; they only keep a broken build from hanging the suite.
    let limit = Duration::from_secs(120);
    let start = Instant::now();
    while !cut.join("checkpoints/latest").exists() {
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("no checkpoint after {limit:?}");
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("host exited ({status}) before writing a checkpoint");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // SAFETY: sending SIGINT to our own child process by its pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let signalled = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if signalled.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("SIGINT did not stop training within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(
        status.code(),
        Some(130),
        "Ctrl-C should exit with 130 after saving ({status})"
    );
    assert!(
        !cut.join("summary.json").exists(),
        "an interrupted run must not look completed"
    );
    // Resume a few episodes past the saved state; an uninterrupted run to
    // the same count must give the same metrics.
    let latest = std::fs::read_to_string(cut.join("checkpoints/latest")).unwrap();
    let state: serde_json::Value = serde_json::from_slice(
        &std::fs::read(
            cut.join("checkpoints")
                .join(latest.trim())
                .join("state.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let saved = state["episodes"].as_u64().expect("episodes in state.json");
    let episodes = format!("episodes={}", saved + 6);
    let resumed = host()
        .arg("--resume")
        .arg(&cut)
        .args(["--set", &episodes, "--quiet"])
        .output()
        .unwrap();
    ok(&resumed);
    let mut args = common.to_vec();
    args.extend(["--set", &episodes]);
    ok(&train(&full, &args));
    assert_eq!(metrics_without_timing(&full), metrics_without_timing(&cut));
}

/// Double buffering changes when the workers step, not what they compute:
/// the same metrics as lock step, and as in-process environments.
#[test]
fn double_buffered_lock_step_and_in_process_runs_give_the_same_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, sets: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec!["--set", "episodes=6", "--set", "seed=2"];
        for s in sets {
            args.extend(["--set", s]);
        }
        ok(&train(&out, &args));
        metrics_without_timing(&out)
    };
    let double = run("double", &["rollout.double_buffer=true"]);
    let lock = run("lock", &["rollout.double_buffer=false"]);
    let local = run("local", &["rollout.backend=local"]);
    assert!(double.iter().filter(|r| r["type"] == "update").count() >= 2);
    assert_eq!(double, lock, "double buffering changed the metrics");
    assert_eq!(double, local, "the pool and in-process runs differ");
}

/// The kernel thread count changes how work is split, not the numbers: the
/// same metrics with 1 and 2 threads.
#[test]
fn one_and_two_kernel_threads_give_the_same_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, threads: &str| {
        let out = dir.path().join(name);
        ok(&train(
            &out,
            &["--set", "episodes=6", "--set", "seed=4", "--set", threads],
        ));
        metrics_without_timing(&out)
    };
    let one = run("one", "threads=1");
    let two = run("two", "threads=2");
    assert!(one.iter().filter(|r| r["type"] == "update").count() >= 2);
    assert_eq!(one, two, "threads = 1 and threads = 2 differ");
}

//! `host compare --group-seeds N`: cells that differ only in their seed train
//! as one `host train --seeds` process, each seed in its own cell folder.
//! A grouped study gives every cell the metrics of the ungrouped study; a
//! group killed mid-run records a crashed attempt for each of its cells and
//! resumes them from their checkpoints to the same metrics; a seed that
//! meets a non-finite value fails its own cell only; bad values are refused
//! and ungroupable configurations train one seed per process.
//!
//! Needs the release build of the workspace (the `host` binary and the
//! plugins next to it): `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use support::{TINY_SETS, attempt_command, built, metrics_without_timing};

/// Besides the tiny study's settings: short episodes, a checkpoint every 2
/// updates (so a killed group has checkpoints to resume).
const EXTRA_SETS: [&str; 2] = ["env.max_cycles=40", "checkpoint_every=2"];

/// `host compare` of ALR on 15 pistons, `seeds`, `episodes` per run.
fn compare_cmd(out: &Path, seeds: &str, episodes: u32, extra: &[&str]) -> Command {
    compare_cmd_of(&built("libalr.so"), out, seeds, episodes, extra)
}

/// `compare_cmd` of the plugin file `plugin`.
fn compare_cmd_of(
    plugin: &Path,
    out: &Path,
    seeds: &str,
    episodes: u32,
    extra: &[&str],
) -> Command {
    let mut cmd = Command::new(built("host"));
    cmd.arg("compare")
        .arg("--objectives")
        .arg(plugin)
        .args(["--seeds", seeds, "--n-pistons", "15", "--preset", "cpu"])
        .args(["--episodes", &episodes.to_string(), "--jobs", "1"]);
    for set in TINY_SETS.iter().chain(&EXTRA_SETS) {
        cmd.args(["--set", set]);
    }
    cmd.args(extra).arg("--out").arg(out);
    cmd
}

fn compare(out: &Path, seeds: &str, episodes: u32, extra: &[&str]) -> Output {
    compare_cmd(out, seeds, episodes, extra).output().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "host compare failed:\n{}",
        stderr(out)
    );
}

/// study.json's cells by id.
fn cells(study: &Path) -> serde_json::Map<String, serde_json::Value> {
    let text = std::fs::read_to_string(study.join("study.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| (c["id"].as_str().unwrap().to_string(), c.clone()))
        .collect()
}

fn attempts(cell: &serde_json::Value) -> Vec<serde_json::Value> {
    cell["attempts"].as_array().unwrap().clone()
}

fn cell_dir(study: &Path, id: &str) -> std::path::PathBuf {
    study.join("cells").join(id)
}

/// Every cell of `a` has the metrics (timing aside) of its cell in `b`.
fn assert_same_metrics(a: &Path, b: &Path, ids: &[&str]) {
    for id in ids {
        let (x, y) = (
            metrics_without_timing(&cell_dir(a, id)),
            metrics_without_timing(&cell_dir(b, id)),
        );
        assert!(x.len() > 4, "{id}: only {} rows", x.len());
        assert_eq!(
            x,
            y,
            "{id}: the metrics of {} and {} differ",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn a_grouped_study_gives_every_cell_its_ungrouped_metrics() {
    let tmp = tempfile::tempdir().unwrap();
    let (alone, grouped) = (tmp.path().join("alone"), tmp.path().join("grouped"));
    ok(&compare(&alone, "0..3", 6, &["--group-seeds", "1"]));
    let run = compare(&grouped, "0..3", 6, &["--group-seeds", "2"]);
    ok(&run);
    assert!(
        stderr(&run).contains("up to 2 seeds per process"),
        "{}",
        stderr(&run)
    );
    let ids = ["alr-n15-s0", "alr-n15-s1", "alr-n15-s2"];
    assert_same_metrics(&grouped, &alone, &ids);
    // The seeds differ (the comparison above can fail).
    assert_ne!(
        metrics_without_timing(&cell_dir(&grouped, ids[0])),
        metrics_without_timing(&cell_dir(&grouped, ids[1]))
    );
    // Each cell is a complete run of its own, trained by its group's process.
    let grouped_cells = cells(&grouped);
    let alone_cells = cells(&alone);
    for (id, seeds) in [(ids[0], "0,1"), (ids[1], "0,1"), (ids[2], "2")] {
        for file in [
            "config.toml",
            "metrics.jsonl",
            "summary.json",
            "checkpoints/latest",
        ] {
            assert!(
                cell_dir(&grouped, id).join(file).is_file(),
                "{id}: no {file}"
            );
        }
        assert!(
            grouped.join("logs").join(format!("{id}.stderr")).is_file(),
            "{id}: no log"
        );
        let cell = &grouped_cells[id];
        assert_eq!(cell["status"], "finished", "{id}");
        let attempts = attempts(cell);
        assert_eq!(attempts.len(), 1, "{id}");
        let cmd = attempt_command(&attempts[0]);
        assert!(cmd.contains(&format!("--seeds {seeds} ")), "{id}: {cmd}");
        assert!(cmd.contains("cells/alr-n15-s{seed}"), "{id}: {cmd}");
        assert!(!cmd.contains("--set seed="), "{id}: {cmd}");
        let alone_cmd = attempt_command(&attempts_of(&alone_cells, id)[0]);
        assert!(alone_cmd.contains("--set seed="), "{id}: {alone_cmd}");
    }
    assert!(grouped.join("report.md").is_file());
}

fn attempts_of(
    cells: &serde_json::Map<String, serde_json::Value>,
    id: &str,
) -> Vec<serde_json::Value> {
    attempts(&cells[id])
}

/// The pids of `parent`'s child processes (from /proc).
fn children(parent: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else {
            continue;
        };
        // `pid (comm) state ppid ...`; comm may hold spaces.
        let ppid = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(1))
            .and_then(|p| p.parse::<u32>().ok());
        if ppid == Some(parent) {
            out.push(pid);
        }
    }
    out
}

/// A run directory's latest checkpoint, if any.
fn latest_checkpoint(run: &Path) -> Option<String> {
    std::fs::read_to_string(run.join("checkpoints/latest"))
        .ok()
        .map(|l| l.trim().to_string())
}

/// Waits until every run of `runs` has a checkpoint other than its entry of
/// `before` and none has finished; panics if the study ends first.
fn wait_for_new_checkpoints(
    study: &mut Child,
    runs: &[std::path::PathBuf],
    before: &[Option<String>],
) {
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let now: Vec<Option<String>> = runs.iter().map(|r| latest_checkpoint(r)).collect();
        if now.iter().zip(before).all(|(n, b)| n.is_some() && n != b) {
            for run in runs {
                assert!(
                    !run.join("summary.json").exists(),
                    "{} finished before it could be killed: give it more episodes",
                    run.display()
                );
            }
            return;
        }
        if let Some(status) = study.try_wait().unwrap() {
            panic!("the study ended ({status}) before it could be killed mid-run");
        }
        assert!(Instant::now() < deadline, "no new checkpoints after 300 s");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Waits until process `pid` has ended (gone, or a zombie).
fn wait_gone(pid: u32) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        let state = stat
            .rsplit_once(')')
            .and_then(|(_, r)| r.split_whitespace().next());
        if state == Some("Z") {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "process {pid} still runs after SIGKILL"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn kill(pid: u32) {
    // SAFETY: sending a signal to a process this test started.
    let rc = unsafe { libc::kill(pid as i32, libc::SIGKILL) };
    assert_eq!(rc, 0, "cannot kill {pid}");
}

#[test]
fn a_grouped_study_killed_mid_run_resumes_its_cells_to_the_same_metrics() {
    const EPISODES: u32 = 30;
    let tmp = tempfile::tempdir().unwrap();
    let (alone, study) = (tmp.path().join("alone"), tmp.path().join("study"));
    let ids = ["alr-n15-s0", "alr-n15-s1", "alr-n15-s2"];
    let runs: Vec<_> = ids.iter().map(|id| cell_dir(&study, id)).collect();

    // 1. The group's trainer dies mid-run (the study goes on and records it).
    let mut run = compare_cmd(&study, "0..3", EPISODES, &["--group-seeds", "3"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_new_checkpoints(&mut run, &runs, &[None, None, None]);
    let trainers = children(run.id());
    assert_eq!(trainers.len(), 1, "one group process: {trainers:?}");
    kill(trainers[0]);
    let out = run.wait_with_output().unwrap();
    assert!(!out.status.success(), "a crashed cell must fail the study");
    assert!(stderr(&out).contains("crashed cells:"), "{}", stderr(&out));
    for id in ids {
        let a = attempts_of(&cells(&study), id);
        assert_eq!(a.len(), 1, "{id}");
        assert_eq!(a[0]["outcome"], "crashed", "{id}");
        assert!(
            a[0]["exit"].as_str().unwrap().contains("signal 9"),
            "{id}: {}",
            a[0]
        );
        assert!(!cell_dir(&study, id).join("summary.json").exists(), "{id}");
    }
    let points: Vec<Option<String>> = runs.iter().map(|r| latest_checkpoint(r)).collect();

    // 2. The study itself is killed mid-run, with its group.
    let mut run = compare_cmd(&study, "0..3", EPISODES, &["--group-seeds", "3"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_new_checkpoints(&mut run, &runs[..1], &points[..1]);
    let trainers = children(run.id());
    kill(run.id());
    trainers.iter().for_each(|&pid| kill(pid));
    run.wait().unwrap();
    for id in ids {
        let a = attempts_of(&cells(&study), id);
        assert_eq!(a.len(), 2, "{id}");
        assert_eq!(a[1]["outcome"], "running", "{id}");
        // The crashed cells resumed their checkpoints, as one group when
        // the kill left them all at one update.
        let cmd = attempt_command(&a[1]);
        assert!(cmd.contains("--resume"), "{id}: {cmd}");
        if points.iter().all(|p| *p == points[0]) {
            assert!(cmd.contains("--seeds 0,1,2"), "{id}: {cmd}");
        }
    }
    // The killed trainers hold their run directories' locks until they are gone.
    trainers.iter().for_each(|&pid| wait_gone(pid));

    // 3. Run again: the interrupted cells resume and finish.
    ok(&compare(&study, "0..3", EPISODES, &["--group-seeds", "3"]));
    let finished = cells(&study);
    for id in ids {
        let a = attempts_of(&finished, id);
        assert_eq!(a.len(), 3, "{id}");
        assert_eq!(a[1]["outcome"], "interrupted", "{id}");
        assert_eq!(a[2]["outcome"], "finished", "{id}");
        assert!(attempt_command(&a[2]).contains("--resume"), "{id}");
    }
    // Exactly the runs of the uninterrupted study, one seed per process.
    ok(&compare(&alone, "0..3", EPISODES, &["--group-seeds", "1"]));
    assert_same_metrics(&study, &alone, &ids);
}

#[test]
fn a_cell_trained_alone_resumes_its_checkpoint_with_a_rebuilt_plugin() {
    const EPISODES: u32 = 30;
    let tmp = tempfile::tempdir().unwrap();
    let (alone, study) = (tmp.path().join("alone"), tmp.path().join("study"));
    let plugin = tmp.path().join("plugin").join("libalr.so");
    std::fs::create_dir_all(plugin.parent().unwrap()).unwrap();
    std::fs::copy(built("libalr.so"), &plugin).unwrap();
    let id = "alr-n15-s0";
    let run_dir = cell_dir(&study, id);
    let alone_only = ["--group-seeds", "1"];

    // 1. The cell's trainer dies mid-run.
    let mut run = compare_cmd_of(&plugin, &study, "0..1", EPISODES, &alone_only)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_new_checkpoints(&mut run, std::slice::from_ref(&run_dir), &[None]);
    let trainers = children(run.id());
    assert_eq!(trainers.len(), 1, "one trainer: {trainers:?}");
    kill(trainers[0]);
    assert!(
        !run.wait().unwrap().success(),
        "a crashed cell must fail the study"
    );

    // 2. The plugin is rebuilt (another checkout, another machine): 16 bytes
    // appended, which the loader ignores; another sha256, the same numbers.
    let mut bytes = std::fs::read(&plugin).unwrap();
    bytes.extend_from_slice(&[0x5a; 16]);
    std::fs::write(&plugin, bytes).unwrap();

    // 3. The study continues the cell's checkpoint with the rebuild.
    ok(
        &compare_cmd_of(&plugin, &study, "0..1", EPISODES, &alone_only)
            .output()
            .unwrap(),
    );
    let a = attempts_of(&cells(&study), id);
    assert_eq!(a.len(), 2, "{a:?}");
    assert_eq!(a[0]["outcome"], "crashed");
    assert_eq!(a[1]["outcome"], "finished");
    let cmd = attempt_command(&a[1]);
    assert!(
        cmd.contains("--resume") && cmd.contains("--recorded-outputs"),
        "the cell did not continue its checkpoint: {cmd}"
    );

    // 4. To the metrics of the uninterrupted cell.
    ok(&compare(&alone, "0..1", EPISODES, &alone_only));
    assert_same_metrics(&study, &alone, &[id]);
}

#[test]
fn a_group_whose_study_died_still_saves_every_seed_on_ctrl_c() {
    // Where the signal lands in the trainer's loop varies, so a few rounds.
    for round in 0..4 {
        study_killed_then_group_interrupted(round);
    }
}

fn study_killed_then_group_interrupted(round: u32) {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("study");
    let ids = ["alr-n15-s0", "alr-n15-s1", "alr-n15-s2"];
    let runs: Vec<_> = ids.iter().map(|id| cell_dir(&study, id)).collect();
    // Periodic checkpoints every 7 updates: the save at the interrupt is
    // then seldom one of them, so a seed that missed it shows.
    let extra = ["--group-seeds", "3", "--set", "checkpoint_every=7"];
    let mut run = compare_cmd(&study, "0..3", 1000, &extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_new_checkpoints(&mut run, &runs, &[None, None, None]);
    let trainers = children(run.id());
    assert_eq!(trainers.len(), 1, "one group process: {trainers:?}");
    // The study dies first (a Ctrl-C kills it at once), then the group's
    // trainer gets its SIGINT, unless the study's death (whose parent-death
    // signal is SIGTERM, a trainer's Ctrl-C) has already stopped it: either
    // way every seed must have saved its last update.
    kill(run.id());
    run.wait().unwrap();
    // SAFETY: a signal to the trainer this test's study started; it may have
    // exited already (ESRCH), which is fine.
    unsafe { libc::kill(trainers[0] as i32, libc::SIGINT) };
    wait_gone(trainers[0]);
    for (id, run) in ids.iter().zip(&runs) {
        let last = last_update(run);
        assert_eq!(
            latest_checkpoint(run),
            Some(format!("update-{last:06}")),
            "round {round}, {id}: its last update ({last}) was not saved at the interrupt"
        );
    }
    let log = std::fs::read_to_string(study.join("logs").join("alr-n15-s2.stderr")).unwrap();
    assert!(
        !log.contains("panicked"),
        "round {round}: the trainer failed while stopping:\n{log}"
    );
}

/// The index of the last update row in a run's metrics.jsonl.
fn last_update(run: &Path) -> u64 {
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    text.lines()
        .rev()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|r| r["type"] == "update")
        .find_map(|r| r["update"].as_u64())
        .unwrap_or_else(|| panic!("{}: no update row", run.display()))
}

#[test]
fn a_non_finite_seed_fails_its_own_cell_only_and_reruns() {
    let tmp = tempfile::tempdir().unwrap();
    let study = tmp.path().join("study");
    let out = compare_cmd(&study, "0..3", 6, &["--group-seeds", "3"])
        .env("CLIPLAB_INJECT_NONFINITE", "loss@2#1")
        .output()
        .unwrap();
    assert!(!out.status.success(), "a failed cell must fail the study");
    let all = cells(&study);
    for (id, status) in [
        ("alr-n15-s0", "finished"),
        ("alr-n15-s1", "crashed"),
        ("alr-n15-s2", "finished"),
    ] {
        assert_eq!(all[id]["status"], status, "{id}");
    }
    let tail = attempts_of(&all, "alr-n15-s1")[0]["stderr_tail"]
        .as_str()
        .unwrap()
        .to_string();
    assert!(tail.contains("non-finite value in loss"), "{tail}");
    // Without the fault the failed cell trains again; the others are kept.
    ok(&compare(&study, "0..3", 6, &["--group-seeds", "3"]));
    let all = cells(&study);
    assert_eq!(all["alr-n15-s1"]["status"], "finished");
    assert_eq!(attempts_of(&all, "alr-n15-s1").len(), 2);
    assert_eq!(attempts_of(&all, "alr-n15-s0").len(), 1);
    assert_eq!(attempts_of(&all, "alr-n15-s2").len(), 1);
}

#[test]
fn bad_group_sizes_are_refused_and_ungroupable_cells_train_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let zero = compare(&tmp.path().join("zero"), "0..2", 4, &["--group-seeds", "0"]);
    assert!(!zero.status.success());
    assert!(
        stderr(&zero).contains("--group-seeds 0"),
        "{}",
        stderr(&zero)
    );
    assert!(!tmp.path().join("zero").join("study.json").exists());
    let plan = compare(
        &tmp.path().join("plan"),
        "0..2",
        4,
        &["--group-seeds", "2", "--plan"],
    );
    assert!(!plan.status.success());
    assert!(
        stderr(&plan).contains("drop --group-seeds"),
        "{}",
        stderr(&plan)
    );

    // MP-MAPPO whose collector alone learns cannot be grouped: its cells
    // train one per process, said once.
    let mp = tmp.path().join("mp");
    let run = compare(
        &mp,
        "0..2",
        4,
        &[
            "--group-seeds",
            "2",
            "--set",
            "mp.paths=2",
            "--set",
            "mp.update=picked",
        ],
    );
    ok(&run);
    let err = stderr(&run);
    assert_eq!(
        err.matches("train one seed per process").count(),
        1,
        "{err}"
    );
    assert!(err.contains("2 cells train one seed per process"), "{err}");
    assert!(err.contains("mp.update = all only"), "{err}");
    for (id, cell) in cells(&mp) {
        assert_eq!(cell["status"], "finished", "{id}");
        let cmd = attempt_command(&attempts(&cell)[0]);
        assert!(
            cmd.contains("--set seed=") && !cmd.contains("--seeds"),
            "{id}: {cmd}"
        );
    }
    // MP-MAPPO whose every path learns (the default) trains as seed groups.
    let mp_all = tmp.path().join("mp-all");
    let run = compare(
        &mp_all,
        "0..2",
        4,
        &["--group-seeds", "2", "--set", "mp.paths=2"],
    );
    ok(&run);
    let err = stderr(&run);
    assert!(!err.contains("train one seed per process"), "{err}");
    for (id, cell) in cells(&mp_all) {
        assert_eq!(cell["status"], "finished", "{id}");
        let cmd = attempt_command(&attempts(&cell)[0]);
        assert!(cmd.contains("--seeds 0,1"), "{id}: {cmd}");
    }
}

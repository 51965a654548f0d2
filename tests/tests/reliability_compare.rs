//! Issue #34's drill "a killed compare": `host compare` is SIGKILLed while
//! its trainers run, rerun, SIGKILLed again with its trainers as soon as a
//! cell finishes, and rerun to the end. Its trainers must die with it, and
//! the study must end with every cell whole: as many episodes in
//! metrics.jsonl as it was asked for, and no attempt left `running`.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "reliability_support.rs"]
mod reliability;
#[path = "train_support.rs"]
mod train_support;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use reliability::{PATIENCE, children_of};
use train_support::built;

const EPISODES: u64 = 300;

/// The issue's command: 2 objectives x 2 seeds at 15 pistons, 2 at a time.
fn compare(out: &Path, log: &Path) -> Command {
    let objectives = format!(
        "{},{}",
        built("libppo.so").display(),
        built("libalr.so").display()
    );
    let mut cmd = Command::new(built("host"));
    cmd.args(["compare", "--objectives", &objectives])
        .args(["--seeds", "0..2", "--n-pistons", "15", "--jobs", "2"])
        .args(["--episodes", &EPISODES.to_string(), "--out"])
        .arg(out)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(log).unwrap());
    cmd
}

fn sigkill(pid: u32) {
    // SAFETY: kill with a pid this test found running; at worst it is gone.
    unsafe { libc::kill(pid as i32, libc::SIGKILL) };
}

/// Whether `pid` is a live process (not gone, not a zombie).
fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
        let rest = stat.rfind(')').map_or("", |i| &stat[i + 1..]);
        rest.split_whitespace().next() != Some("Z")
    })
}

/// Waits for `ready`, failing the test if the study exits first.
fn wait_for(study: &mut Child, what: &str, log: &Path, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        if let Ok(Some(status)) = study.try_wait() {
            panic!(
                "the study exited ({status}) before {what}:\n{}",
                std::fs::read_to_string(log).unwrap_or_default()
            );
        }
        assert!(start.elapsed() < PATIENCE, "gave up waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn episodes_in(run_dir: &Path) -> u64 {
    std::fs::read_to_string(run_dir.join("metrics.jsonl"))
        .unwrap_or_default()
        .lines()
        .filter(|l| l.contains(r#""type":"episode""#))
        .count() as u64
}

#[test]
fn a_killed_compare_takes_its_trainers_and_a_rerun_trusts_only_whole_cells() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("S");
    let cells = out.join("cells");
    let log = tmp.path().join("compare.log");

    // Session A: killed while its two trainers train.
    let mut a = compare(&out, &log).spawn().unwrap();
    wait_for(&mut a, "a cell logged an episode", &log, || {
        std::fs::read_dir(&cells)
            .is_ok_and(|d| d.filter_map(Result::ok).any(|c| episodes_in(&c.path()) > 0))
    });
    let trainers = children_of(a.id());
    assert!(!trainers.is_empty(), "no trainer processes under the study");
    sigkill(a.id());
    a.wait().unwrap();
    let start = Instant::now();
    while trainers.iter().any(|&p| alive(p)) && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let orphans: Vec<u32> = trainers.iter().copied().filter(|&p| alive(p)).collect();
    // Clean up before failing, so no orphan outlives the test.
    orphans.iter().for_each(|&p| sigkill(p));
    assert!(
        orphans.is_empty(),
        "trainers {orphans:?} kept running after their study was SIGKILLed"
    );

    // Session B: killed, trainers and all, once a cell finished.
    let mut b = compare(&out, &log).spawn().unwrap();
    wait_for(&mut b, "a cell finished", &log, || {
        std::fs::read_dir(&cells).is_ok_and(|d| {
            d.filter_map(Result::ok)
                .any(|c| c.path().join("summary.json").is_file())
        })
    });
    let trainers = children_of(b.id());
    sigkill(b.id());
    trainers.iter().for_each(|&p| sigkill(p));
    b.wait().unwrap();

    // Session C: to the end.
    let c = compare(&out, &log).status().unwrap();
    let text = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(c.success(), "the last session failed:\n{text}");

    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("study.json")).unwrap()).unwrap();
    let study_cells = study["cells"].as_array().unwrap();
    assert_eq!(study_cells.len(), 4);
    for cell in study_cells {
        let id = cell["id"].as_str().unwrap();
        let run_dir = cells.join(id);
        assert_eq!(
            episodes_in(&run_dir),
            EPISODES,
            "{id}: metrics.jsonl is not the whole run its summary.json reports"
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["completed"], true, "{id}");
        assert_eq!(summary["episodes"], EPISODES, "{id}");
        for attempt in cell["attempts"].as_array().unwrap() {
            assert_ne!(attempt["outcome"], "running", "{id}: {attempt}");
        }
    }
}

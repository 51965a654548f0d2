//! Helpers of the reliability_* tests (included with `#[path]`): waiting
//! for a training to be under way, finding its run in the runtime folder,
//! stopping it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};

/// How long a test waits for something that takes seconds before it calls
/// the run stuck (a bound for a hang, not a timing measurement).
pub const PATIENCE: Duration = Duration::from_secs(180);

/// Polls `ready` until it is Some, panicking with `what` after PATIENCE or
/// when `child` exits first.
pub fn wait_for<T>(child: &mut Child, what: &str, mut ready: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(x) = ready() {
            return x;
        }
        if let Ok(Some(status)) = child.try_wait() {
            panic!("the training exited ({status}) before {what}");
        }
        assert!(start.elapsed() < PATIENCE, "gave up waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Some once `metrics.jsonl` in `run` holds an update row (the pool runs,
/// the run directory is locked, a checkpoint may exist).
pub fn has_update_row(run: &Path) -> Option<()> {
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).ok()?;
    text.lines()
        .any(|l| l.starts_with('{') && l.contains("\"type\":\"update\""))
        .then_some(())
}

/// The run name recorded in the owner file of the pool started by `pid`.
pub fn run_of_pid(pid: u32) -> Option<String> {
    let dir = abi::runtime_dir::user_dir();
    for entry in std::fs::read_dir(&dir).ok()?.filter_map(Result::ok) {
        let path = entry.path();
        if path.extension().and_then(|e| e.to_str()) != Some("owner") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        if text.lines().any(|l| l == format!("pid {pid}")) {
            return text
                .lines()
                .find_map(|l| l.strip_prefix("run "))
                .map(str::to_string);
        }
    }
    None
}

pub fn owner_file(run: &str) -> PathBuf {
    abi::wire::run_root(run).with_extension("owner")
}

/// Sends SIGINT (the trainer checkpoints and exits 130) and waits.
pub fn interrupt(child: &mut Child) -> std::process::ExitStatus {
    // SAFETY: kill with a pid this test started and has not reaped yet.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    child.wait().unwrap()
}

/// Every line of `metrics.jsonl` parses as JSON.
pub fn all_rows_parse(run: &Path) -> usize {
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    for (i, line) in text.lines().enumerate() {
        serde_json::from_str::<serde_json::Value>(line)
            .unwrap_or_else(|e| panic!("metrics.jsonl line {}: {e}: {line:?}", i + 1));
    }
    text.lines().count()
}

/// The pids of `pid`'s live child processes (from `/proc/*/stat`).
pub fn children_of(pid: u32) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .filter_map(Result::ok)
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .filter(|&child| {
            let stat = std::fs::read_to_string(format!("/proc/{child}/stat")).unwrap_or_default();
            // Fields after the command name: state, ppid, ...
            let rest = stat.rfind(')').map_or("", |i| &stat[i + 1..]);
            let mut fields = rest.split_whitespace();
            let state = fields.next();
            state != Some("Z") && fields.next() == Some(pid.to_string().as_str())
        })
        .collect()
}

/// The update rows of `run`'s metrics.jsonl (empty while there is none).
pub fn update_rows(run: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap_or_default();
    text.lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(|v| v["type"] == "update")
        .collect()
}

/// The sum of one counter column over `rows`.
pub fn column_sum(rows: &[serde_json::Value], column: &str) -> u64 {
    rows.iter().map(|r| r[column].as_u64().unwrap_or(0)).sum()
}

//! Shared memory: a SIGKILLed host's files are removed by the next run (and
//! `host clean`); every file of a live run is owner-only; a second user on
//! the same machine trains beside the first.
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "reliability_support.rs"]
mod rsupport;
#[path = "runtime_support.rs"]
mod runtime;
#[path = "train_support.rs"]
mod support;

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::Instant;

use rsupport::{PATIENCE, has_update_row, interrupt, owner_file, run_of_pid, wait_for};
use support::{built, ok, train, train_cmd};

/// Every pool start sweeps dead runs: the tests here run one at a time so
/// that one test's sweep cannot remove what another is about to check.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// A training into `run_dir` that runs until stopped, once it has done an
/// update; with its pool's run name.
fn start_endless_training(run_dir: &std::path::Path) -> (std::process::Child, String) {
    let mut child = train_cmd(run_dir, &["--set", "episodes=1000000"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id();
    let run = wait_for(&mut child, "the run's owner file", || run_of_pid(pid));
    wait_for(&mut child, "the first update", || has_update_row(run_dir));
    (child, run)
}

/// Case 4: after `kill -9` of a training host, the next run removes the
/// dead run's `/dev/shm` files, its iceoryx2 root folder and owner file.
#[test]
fn a_new_run_removes_what_a_killed_host_left() {
    if !runtime::in_private_runtime_dir("a_new_run_removes_what_a_killed_host_left") {
        return;
    }
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("killed");
    let (mut child, run) = start_endless_training(&run_dir);
    assert!(!abi::wire::run_shm_files(&run).is_empty());
    child.kill().unwrap();
    child.wait().unwrap();
    // Its workers follow within 2 s (parent-death signal).
    let start = Instant::now();
    while !abi::wire::alive_nodes_of_run(&run).unwrap().is_empty() {
        assert!(
            start.elapsed() < PATIENCE,
            "the killed host's workers live on"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(
        !abi::wire::run_shm_files(&run).is_empty() && abi::wire::run_root(&run).exists(),
        "the kill left nothing to clean (the test would prove nothing)"
    );

    ok(&train(&dir.path().join("next"), &["--set", "episodes=2"]));
    let left = abi::wire::run_shm_files(&run);
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
    assert!(!abi::wire::run_root(&run).exists());
    assert!(!owner_file(&run).exists());
}

/// Case 4: `host clean` removes a dead run's files and says which.
#[test]
fn host_clean_removes_a_dead_runs_files_and_names_them() {
    if !runtime::in_private_runtime_dir("host_clean_removes_a_dead_runs_files_and_names_them") {
        return;
    }
    let _serial = serial();
    // A dead run made by hand: files with the run's prefix and root folder,
    // and an owner file of a process that has exited.
    let run = format!("reliability-clean-{}", std::process::id());
    let exited = Command::new("true").spawn().unwrap();
    let dead_pid = exited.id();
    let mut exited = exited;
    exited.wait().unwrap();
    abi::runtime_dir::ensure().unwrap();
    let root = abi::wire::run_root(&run);
    std::fs::create_dir_all(root.join("nodes")).unwrap();
    let shm = std::path::Path::new(abi::wire::SHM_DIR)
        .join(format!("{}test.dynamic", abi::wire::shm_prefix(&run)));
    std::fs::write(&shm, b"x").unwrap();
    std::fs::write(
        owner_file(&run),
        format!("run {run}\npid {dead_pid}\nstart 1\n"),
    )
    .unwrap();

    let out = support::host().arg("clean").output().unwrap();
    ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains(&format!("removed run {run}")), "{text}");
    assert!(text.contains(&shm.display().to_string()), "{text}");
    // Every path it removes is printed, the owner file too (issue #34 point 5).
    for removed in [root.clone(), owner_file(&run)] {
        assert!(text.contains(&removed.display().to_string()), "{text}");
    }
    assert!(!shm.exists() && !root.exists() && !owner_file(&run).exists());
}

/// Case 6: every shared-memory file of a live run, and the runtime
/// folders, are owner-only.
#[test]
fn every_shared_memory_file_of_a_live_run_is_owner_only() {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("live");
    let (mut child, run) = start_endless_training(&run_dir);
    let files = abi::wire::run_shm_files(&run);
    let modes: Vec<(String, u32)> = files
        .iter()
        .filter_map(|f| {
            let mode = std::fs::metadata(f).ok()?.permissions().mode() & 0o777;
            Some((f.display().to_string(), mode))
        })
        .collect();
    let user_dir = abi::runtime_dir::user_dir();
    let user_dir_mode = std::fs::metadata(&user_dir).unwrap().permissions().mode() & 0o777;
    interrupt(&mut child);

    assert!(modes.len() >= 10, "too few files to check: {modes:?}");
    assert!(
        modes.iter().any(|(f, _)| f.ends_with(".global_mgmt")),
        "{modes:?}"
    );
    let open: Vec<_> = modes.iter().filter(|(_, m)| m & 0o077 != 0).collect();
    assert!(open.is_empty(), "readable or writable by others: {open:?}");
    assert_eq!(user_dir_mode, 0o700, "{}", user_dir.display());
}

const SECOND_USER: &str = "cliplab-rel2";

/// Case 6: a second user trains while the first user's runtime folder
/// exists; each gets its own folder. Needs root (to create and become the
/// user); elsewhere it says why it skips.
#[test]
fn a_second_user_trains_beside_the_first() {
    let _serial = serial();
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!(
            "SKIPPED a_second_user_trains_beside_the_first: not root, so it cannot create and switch to a second user"
        );
        return;
    }
    let exists = Command::new("id").arg(SECOND_USER).output().unwrap();
    if !exists.status.success() {
        let made = Command::new("useradd")
            .args(["--system", "--no-create-home", SECOND_USER])
            .output();
        match made {
            Ok(o) if o.status.success() => {}
            other => {
                eprintln!(
                    "SKIPPED a_second_user_trains_beside_the_first: `useradd {SECOND_USER}` failed: {other:?}"
                );
                return;
            }
        }
    }
    let id = |flag: &str| -> u32 {
        let out = Command::new("id")
            .args([flag, SECOND_USER])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).trim().parse().unwrap()
    };
    let (uid, gid) = (id("-u"), id("-g"));

    let dir = tempfile::tempdir().unwrap();
    std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
    // The first user (root) trains first, so its folders exist.
    ok(&train(&dir.path().join("first"), &["--set", "episodes=2"]));
    let second = dir.path().join("second");
    std::fs::create_dir(&second).unwrap();
    std::os::unix::fs::chown(&second, Some(uid), Some(gid)).unwrap();
    let out = train_cmd(&second.join("run"), &["--set", "episodes=2"])
        .uid(uid)
        .gid(gid)
        .env("HOME", &second)
        .env_remove("TMPDIR")
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    ok(&out);
    let folder = std::path::PathBuf::from(format!("/tmp/cliplab-{uid}"));
    let meta = std::fs::metadata(&folder).unwrap();
    assert_eq!(
        meta.uid(),
        uid,
        "{} is not the second user's",
        folder.display()
    );
    assert_eq!(meta.permissions().mode() & 0o777, 0o700);
    let _ = built("host");
}

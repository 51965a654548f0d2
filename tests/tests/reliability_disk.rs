//! A really full disk (a small tmpfs, not a simulated error): the training
//! stops with an error that names the file it could not write and says the
//! run can be resumed; after space is freed, `--resume` finishes the run.
//!
//! The tmpfs is mounted in a private mount namespace (`unshare -rm`, or
//! `unshare -m` as root), so the test needs no system changes and leaves
//! nothing mounted. Where namespaces or tmpfs mounts are not allowed (some
//! containers), it prints SKIPPED with the reason and passes.
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Command;

use support::built;

/// Runs `script` with `sh` in a new mount namespace (as root without a user
/// namespace, since CI runs as root and may refuse user namespaces).
fn in_mount_namespace(
    script: &str,
    args: &[&std::ffi::OsStr],
) -> std::io::Result<std::process::Output> {
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let mut cmd = Command::new("unshare");
    cmd.arg(if root { "-m" } else { "-rm" })
        .args(["--propagation", "private", "sh", "-c", script, "sh"])
        .args(args);
    cmd.output()
}

/// Why a tmpfs cannot be mounted here, or None when it can.
fn mount_refused(dir: &Path) -> Option<String> {
    let probe = dir.join("probe");
    std::fs::create_dir_all(&probe).unwrap();
    match in_mount_namespace(
        "mount -t tmpfs -o size=64k tmpfs \"$1\"",
        &[probe.as_os_str()],
    ) {
        Err(e) => Some(format!("cannot run unshare: {e}")),
        Ok(out) if !out.status.success() => Some(format!(
            "no private tmpfs mount here: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        )),
        Ok(_) => None,
    }
}

/// Inside the namespace: a 1 MiB tmpfs at $1 with a filler file that leaves
/// about 160 KiB, a long training into it (the rest of the arguments; it
/// stops on ENOSPC), the filler removed, the run resumed to 4 episodes more
/// than it logged. Each step's stderr and exit status, the files the first
/// left, and the episode target, land in $2 (outside the tmpfs); the run directory is copied there
/// before the namespace (and the tmpfs) goes away.
const SCRIPT: &str = r#"
set -u
mnt=$1; out=$2; shift 2
mount -t tmpfs -o size=1m,mode=0700 tmpfs "$mnt" || exit 90
head -c 880000 /dev/zero > "$mnt/filler" || exit 91
"$@" --out "$mnt/run" > "$out/first.stdout" 2> "$out/first.stderr"
echo $? > "$out/first.rc"
find "$mnt/run" > "$out/first.files"
rm "$mnt/filler"
episodes=$(( $(grep -c '"type":"episode"' "$mnt/run/metrics.jsonl") + 4 ))
echo $episodes > "$out/episodes"
"$1" train --quiet --resume "$mnt/run" --set "episodes=$episodes" \
    > "$out/resume.stdout" 2> "$out/resume.stderr"
echo $? > "$out/resume.rc"
cp -a "$mnt/run" "$out/run"
"#;

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_full_disk_names_the_file_and_the_run_resumes_after_space_is_freed() {
    let dir = tempfile::tempdir().unwrap();
    if let Some(why) = mount_refused(dir.path()) {
        eprintln!("SKIPPED: {why}");
        return;
    }
    let mnt = dir.path().join("mnt");
    let out = dir.path().join("out");
    std::fs::create_dir_all(&mnt).unwrap();
    std::fs::create_dir_all(&out).unwrap();
    // A tiny training that checkpoints every update and wants far more
    // episodes than 160 KiB can log.
    let host = built("host");
    let plugin = built("libalr.so");
    let mut train: Vec<&std::ffi::OsStr> = vec![host.as_os_str(), "train".as_ref()];
    train.extend(support::SMALL.iter().map(std::ffi::OsStr::new));
    for arg in [
        "--quiet",
        "--set",
        "episodes=100000",
        "--set",
        "checkpoint_every=1",
    ] {
        train.push(arg.as_ref());
    }
    train.extend(["--objective".as_ref(), plugin.as_os_str()]);
    let mut args = vec![mnt.as_os_str(), out.as_os_str()];
    args.extend(train);
    let ran = in_mount_namespace(SCRIPT, &args).unwrap();
    assert!(
        ran.status.success(),
        "the namespace script failed ({}): {}",
        ran.status,
        String::from_utf8_lossy(&ran.stderr)
    );

    let run = mnt.join("run");
    let first = read(&out.join("first.stderr"));
    assert_eq!(read(&out.join("first.rc")).trim(), "1", "{first}");
    assert!(first.contains("No space left on device"), "{first}");
    assert!(
        first.contains(&format!("continue the run with --resume {}", run.display())),
        "no resume hint: {first}"
    );
    assert!(
        first.contains(&format!("{}/", run.display())),
        "the file that could not be written is not named: {first}"
    );

    // Whichever write met the full disk, nothing half-written stays: no
    // `.tmp-update-*` folder, no `*.tmp` file of an atomic write.
    let files = read(&out.join("first.files"));
    let half_written = files.lines().filter(|line| {
        let name = line.rsplit('/').next().unwrap_or(line);
        name.starts_with(".tmp") || name.ends_with(".tmp")
    });
    assert_eq!(half_written.count(), 0, "left behind:\n{files}");

    let resume = read(&out.join("resume.stderr"));
    assert_eq!(read(&out.join("resume.rc")).trim(), "0", "{resume}");
    let episodes: u64 = read(&out.join("episodes")).trim().parse().unwrap();
    assert!(
        episodes > 4,
        "the first run logged no episode before the disk filled"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&read(&out.join("run").join("summary.json"))).unwrap();
    assert_eq!(summary["episodes"], episodes, "{summary}");
}

/// Inside the namespace: a 64 KiB tmpfs as the run's `checkpoints/` only
/// (room for two checkpoints of the tiny network, not for a third beside
/// them), so the disk fills while the checkpoint writer writes, and the
/// folder's listing afterwards.
const CHECKPOINT_SCRIPT: &str = r#"
set -u
run=$1; out=$2; shift 2
mkdir -p "$run/checkpoints"
mount -t tmpfs -o size=64k,mode=0700 tmpfs "$run/checkpoints" || exit 90
"$@" --out "$run" > "$out/first.stdout" 2> "$out/first.stderr"
echo $? > "$out/first.rc"
ls -a "$run/checkpoints" > "$out/ls"
"#;

#[test]
fn a_full_disk_in_the_checkpoint_writer_names_the_file_hints_and_leaves_no_tmp() {
    let dir = tempfile::tempdir().unwrap();
    if let Some(why) = mount_refused(dir.path()) {
        eprintln!("SKIPPED: {why}");
        return;
    }
    let run = dir.path().join("run");
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let host = built("host");
    let plugin = built("libalr.so");
    let mut args: Vec<&std::ffi::OsStr> = vec![run.as_os_str(), out.as_os_str()];
    args.extend([host.as_os_str(), "train".as_ref()]);
    args.extend(support::SMALL.iter().map(std::ffi::OsStr::new));
    for arg in [
        "--quiet",
        "--set",
        "episodes=100000",
        "--set",
        "checkpoint_every=1",
    ] {
        args.push(arg.as_ref());
    }
    args.extend(["--objective".as_ref(), plugin.as_os_str()]);
    let ran = in_mount_namespace(CHECKPOINT_SCRIPT, &args).unwrap();
    assert!(
        ran.status.success(),
        "the namespace script failed ({}): {}",
        ran.status,
        String::from_utf8_lossy(&ran.stderr)
    );
    let first = read(&out.join("first.stderr"));
    assert_eq!(read(&out.join("first.rc")).trim(), "1", "{first}");
    assert!(
        first.contains(&format!("{}/checkpoints/", run.display())),
        "the checkpoint file is not named: {first}"
    );
    assert!(
        first.contains(&format!("continue the run with --resume {}", run.display())),
        "no resume hint: {first}"
    );
    // The writer's own error: the file, then the OS's words once (burn's
    // record writer passed on only a Debug dump of them, `Io("...")`).
    assert_plain_cause(&first);
    let listing = read(&out.join("ls"));
    assert!(
        !listing.contains(".tmp"),
        "a half-written checkpoint stayed behind: {listing}"
    );
}

/// The message ends in the OS's words for a full disk, once, and holds no
/// `Debug` dump of a library's error.
fn assert_plain_cause(err: &str) {
    assert_eq!(
        err.matches("No space left on device (os error 28)").count(),
        1,
        "the cause is not given once in the OS's words: {err}"
    );
    for dump in ["Io(", "Os {", "StorageFull"] {
        assert!(
            !err.contains(dump),
            "a library's Debug dump {dump:?} in: {err}"
        );
    }
}

/// A fresh run directory with `name` (relative to it) linked to
/// `/dev/full`, where every write fails with ENOSPC as on a full disk; the
/// training into it; its stderr.
fn train_with_full(name: &str) -> (std::path::PathBuf, String, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let link = run.join(name);
    std::fs::create_dir_all(link.parent().unwrap()).unwrap();
    std::os::unix::fs::symlink("/dev/full", &link).unwrap();
    let out = support::train(&run, &["--set", "episodes=8"]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    (run, stderr, dir)
}

/// `name` under the run is named, with the resume hint.
fn assert_names_and_hints(run: &Path, name: &str, err: &str) {
    assert!(
        err.contains(&format!("cannot {}", run.join(name).display()))
            || err.contains(&format!("{}: ", run.join(name).display())),
        "{name} is not named: {err}"
    );
    assert!(
        err.contains(&format!("continue the run with --resume {}", run.display())),
        "no resume hint: {err}"
    );
}

#[test]
fn a_full_disk_under_the_plotter_names_the_file_and_hints() {
    let (run, err, _dir) = train_with_full("curves.svg");
    assert_names_and_hints(&run, "curves.svg", &err);
    // plotters' SVG writer gave `DrawingError(Os { .. StorageFull .. })`.
    assert_plain_cause(&err);
    // The PNG backend writes its file itself; its error's kind is read back
    // from plotters' text, so the hint still fires.
    let (run, err, _dir) = train_with_full("curves.png");
    assert_names_and_hints(&run, "curves.png", &err);
}

#[test]
fn a_full_disk_under_the_tensorboard_log_names_the_file_and_hints() {
    let (run, err, _dir) = train_with_full("events.out.tfevents.cliplab");
    assert_names_and_hints(&run, "events.out.tfevents.cliplab", &err);
    assert_plain_cause(&err);
}

#[test]
fn a_full_disk_under_the_action_journal_names_the_file_and_hints() {
    let (run, err, _dir) = train_with_full("checkpoints/actions.bin");
    assert_names_and_hints(&run, "checkpoints/actions.bin", &err);
    assert_plain_cause(&err);
}

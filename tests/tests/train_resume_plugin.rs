//! `host train --resume` continues a run only with the plugin it trained
//! with: the same file, or a rebuild whose outputs on the fingerprint probe
//! are the recorded build's (another checkout or machine links other bytes
//! with the same numbers). Another objective behind the same path is
//! refused, and so is a rebuild of a run that records no fingerprint unless
//! the caller gives it (`--recorded-outputs`, what `host compare` passes).
//! A plugin moved elsewhere is given with `--resume RUN --objective PATH`
//! and checked the same way; a run resumes from any directory.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Output;

use support::{SMALL, built, host, metrics_without_timing, ok};

fn train_with(plugin: &Path, out: &Path, episodes: u32) -> Output {
    host()
        .arg("train")
        .arg("--objective")
        .arg(plugin)
        .args(SMALL)
        .args(["--set", &format!("episodes={episodes}"), "--quiet"])
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn resume(run: &Path, episodes: u32, extra: &[&str]) -> Output {
    resume_in(Path::new("."), run, episodes, extra)
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The same plugin, rebuilt: 16 bytes appended (the loader ignores them),
/// so the file's sha256 changes and nothing it computes does.
fn rebuild(plugin: &Path) {
    let mut bytes = std::fs::read(plugin).unwrap();
    bytes.extend_from_slice(&[0x5a; 16]);
    std::fs::write(plugin, bytes).unwrap();
}

/// A copy of the ALR plugin under `dir`, free to be rebuilt or replaced.
fn alr_copy(dir: &Path) -> std::path::PathBuf {
    let plugin = dir.join("plugin").join("libobjective.so");
    std::fs::create_dir_all(plugin.parent().unwrap()).unwrap();
    std::fs::copy(built("libalr.so"), &plugin).unwrap();
    plugin
}

fn recorded_outputs(run: &Path) -> String {
    let text = std::fs::read_to_string(run.join("config.toml")).unwrap();
    text.lines()
        .find_map(|l| l.strip_prefix("outputs_sha256 = \""))
        .and_then(|rest| rest.strip_suffix('"'))
        .unwrap_or_else(|| panic!("config.toml records no objective.outputs_sha256:\n{text}"))
        .to_string()
}

/// An ALR copy under `dir` and two runs with it: `whole` of 6 episodes and
/// `cut` stopped at 3, with `cut`'s recorded outputs fingerprint.
struct CutRun {
    plugin: std::path::PathBuf,
    whole: std::path::PathBuf,
    cut: std::path::PathBuf,
    outputs: String,
}

fn cut_run(dir: &Path) -> CutRun {
    let plugin = alr_copy(dir);
    let (whole, cut) = (dir.join("whole"), dir.join("cut"));
    ok(&train_with(&plugin, &whole, 6));
    ok(&train_with(&plugin, &cut, 3));
    let outputs = recorded_outputs(&cut);
    CutRun {
        plugin,
        whole,
        cut,
        outputs,
    }
}

#[test]
fn a_rebuilt_plugin_resumes_and_another_objective_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let CutRun {
        plugin,
        whole,
        cut,
        outputs,
    } = cut_run(dir.path());
    assert_eq!(outputs.len(), 64, "{outputs}");

    // A rebuild resumes, says so, and continues to the uninterrupted run.
    rebuild(&plugin);
    let out = resume(&cut, 6, &[]);
    ok(&out);
    assert!(stderr(&out).contains("was rebuilt"), "{}", stderr(&out));
    assert_eq!(
        metrics_without_timing(&whole),
        metrics_without_timing(&cut),
        "the run resumed with the rebuild differs from the uninterrupted one"
    );

    // Another objective with the same parameters behind the same path.
    std::fs::copy(built("librb.so"), &plugin).unwrap();
    let out = resume(&cut, 8, &[]);
    assert!(!out.status.success(), "another objective was accepted");
    assert!(
        stderr(&out).contains("computes other numbers"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn a_run_without_a_recorded_fingerprint_takes_the_callers() {
    let dir = tempfile::tempdir().unwrap();
    let plugin = alr_copy(dir.path());
    let run = dir.path().join("run");
    ok(&train_with(&plugin, &run, 3));
    let outputs = recorded_outputs(&run);
    // As a run from before the fingerprint was recorded.
    let config = run.join("config.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    let old: String = text
        .lines()
        .filter(|l| !l.starts_with("outputs_sha256"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(old, text, "no outputs_sha256 line to drop");
    std::fs::write(&config, old).unwrap();
    rebuild(&plugin);

    let out = resume(&run, 5, &[]);
    assert!(!out.status.success(), "a rebuild was taken on trust");
    assert!(
        stderr(&out).contains("--recorded-outputs"),
        "the fix is not named: {}",
        stderr(&out)
    );
    let wrong = "0".repeat(64);
    let out = resume(&run, 5, &["--recorded-outputs", &wrong]);
    assert!(!out.status.success(), "a wrong fingerprint was accepted");
    assert!(
        stderr(&out).contains("computes other numbers"),
        "{}",
        stderr(&out)
    );
    ok(&resume(&run, 5, &["--recorded-outputs", &outputs]));
}

/// `host` in `cwd`, as a user in another directory would run it.
fn resume_in(cwd: &Path, run: &Path, episodes: u32, extra: &[&str]) -> Output {
    host()
        .current_dir(cwd)
        .arg("train")
        .arg("--resume")
        .arg(run)
        .args(["--set", &format!("episodes={episodes}"), "--quiet"])
        .args(extra)
        .output()
        .unwrap()
}

/// The outputs fingerprint `host objective check` prints for `plugin`.
fn fingerprint_of(plugin: &Path) -> String {
    let out = host()
        .args(["objective", "check"])
        .arg(plugin)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .find_map(|l| l.strip_prefix("outputs"))
        .and_then(|rest| rest.split_whitespace().next())
        .unwrap_or_else(|| panic!("no outputs line in:\n{text}"))
        .to_string()
}

#[test]
fn a_moved_plugin_resumes_with_objective_and_another_is_refused_naming_both_fingerprints() {
    let dir = tempfile::tempdir().unwrap();
    let CutRun {
        plugin,
        whole,
        cut,
        outputs,
    } = cut_run(dir.path());

    // Moved (and rebuilt): the recorded file is gone.
    let moved = dir.path().join("elsewhere").join("libmoved.so");
    std::fs::create_dir_all(moved.parent().unwrap()).unwrap();
    std::fs::rename(&plugin, &moved).unwrap();
    rebuild(&moved);
    let elsewhere = tempfile::tempdir().unwrap();
    let out = resume_in(elsewhere.path(), &cut, 6, &[]);
    assert!(!out.status.success(), "resumed without its plugin");
    let text = stderr(&out);
    assert!(
        text.contains("not there any more") && text.contains("--objective"),
        "the fix is not named: {text}"
    );

    let out = resume_in(
        elsewhere.path(),
        &cut,
        6,
        &["--objective", moved.to_str().unwrap()],
    );
    ok(&out);
    assert!(
        stderr(&out).contains("rebuilt or moved"),
        "{}",
        stderr(&out)
    );
    assert_eq!(
        metrics_without_timing(&whole),
        metrics_without_timing(&cut),
        "the run resumed with the moved plugin differs from the uninterrupted one"
    );

    // Another objective given as the moved plugin: refused, both named.
    let rb = built("librb.so");
    let out = resume_in(
        elsewhere.path(),
        &cut,
        8,
        &["--objective", rb.to_str().unwrap()],
    );
    assert!(!out.status.success(), "another objective was accepted");
    let text = stderr(&out);
    let rb_outputs = fingerprint_of(&rb);
    assert_ne!(rb_outputs, outputs);
    for fingerprint in [&outputs, &rb_outputs] {
        assert!(
            text.contains(fingerprint.as_str()),
            "{fingerprint} not named: {text}"
        );
    }
}

#[test]
fn a_run_resumes_from_another_directory_and_old_relative_records_still_resume() {
    let dir = tempfile::tempdir().unwrap();
    let plugin = alr_copy(dir.path());
    let run = dir.path().join("run");
    ok(&train_with(&plugin, &run, 3));
    let config = run.join("config.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    let recorded_path = format!("path = \"{}\"", plugin.display());
    assert!(text.contains(&recorded_path), "{text}");
    let elsewhere = tempfile::tempdir().unwrap();
    ok(&resume_in(elsewhere.path(), &run, 4, &[]));

    // As written before the absolute path and `given` were recorded: the
    // path relative to the directory the run started in.
    let old: String = text
        .lines()
        .filter(|l| !l.starts_with("given = "))
        .map(|l| {
            if l == recorded_path {
                "path = \"plugin/libobjective.so\"".to_string()
            } else {
                l.to_string()
            }
        })
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(old, text);
    std::fs::write(&config, old).unwrap();
    ok(&resume_in(dir.path(), &run, 5, &[]));
    let out = resume_in(elsewhere.path(), &run, 6, &[]);
    assert!(!out.status.success(), "a relative path resolved elsewhere");
    assert!(
        stderr(&out).contains("relative to the directory the run was started in"),
        "{}",
        stderr(&out)
    );
    ok(&resume_in(
        elsewhere.path(),
        &run,
        6,
        &["--objective", plugin.to_str().unwrap()],
    ));
}

//! Bad plugins, each built here from C (or, for a panic, the workspace's
//! `fixture_panic` SDK plugin): every load-time and call-time failure gives
//! its own error, and the message names the file and the problem.

use std::path::Path;
use std::process::Command;

use host::objective::{EvalError, LoadError, Objective, locate};

#[path = "bad_plugin_support.rs"]
mod bad_plugin;
use bad_plugin::build;

fn load_error(path: &Path) -> (LoadError, String) {
    let err = Objective::load(path).expect_err("the plugin must be refused");
    let message = err.to_string();
    assert!(
        message.contains(&path.display().to_string()),
        "message must name the file: {message}"
    );
    (err, message)
}

/// Builds the bad plugin with `defines` in a fresh folder; it must be refused.
fn refused(stem: &str, defines: &[&str]) -> (LoadError, String) {
    let dir = tempfile::tempdir().unwrap();
    load_error(&build(dir.path(), stem, defines))
}

/// Builds and loads the bad plugin with `defines`; its eval of `ratio` must fail.
fn built_eval_error(stem: &str, defines: &[&str], ratio: &[f32]) -> (EvalError, String) {
    let dir = tempfile::tempdir().unwrap();
    let objective = Objective::load(&build(dir.path(), stem, defines)).unwrap();
    eval_error(&objective, ratio)
}

/// With eps = 0.2, r = 1.5 and A = 1 is clipped to 1.2; r = 1 is not.
fn assert_clips_like_ppo(objective: &Objective) {
    let (mut loss, mut dloss) = ([0.0f32; 2], [0.0f32; 2]);
    objective
        .eval(
            &[1.0, 1.5],
            &[1.0, 1.0],
            &[0.2],
            &mut loss,
            &mut dloss,
            None,
        )
        .unwrap();
    assert_eq!(loss, [1.0, 1.2]);
}

fn eval_error(objective: &Objective, ratio: &[f32]) -> (EvalError, String) {
    let adv = vec![1.0f32; ratio.len()];
    let err = objective
        .eval_owned(ratio, &adv, &[0.2])
        .expect_err("the call must fail");
    let message = err.to_string();
    (err, message)
}

#[test]
fn the_baseline_test_plugin_is_good() {
    let dir = tempfile::tempdir().unwrap();
    let objective = Objective::load(&build(dir.path(), "good", &[])).unwrap();
    assert_eq!(
        (
            objective.name(),
            objective.version(),
            objective.params().len()
        ),
        ("bad", "0.0.1", 1)
    );
    assert_clips_like_ppo(&objective);
}

#[test]
fn missing_file() {
    let (err, msg) = load_error(Path::new("/nonexistent/libnothing.so"));
    assert!(matches!(err, LoadError::NotFound { .. }), "{err:?}");
    assert!(msg.contains("no such file"), "{msg}");
}

#[test]
fn not_a_library() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("libtext.so");
    std::fs::write(&path, "this is not an ELF file\n").unwrap();
    let (err, msg) = load_error(&path);
    assert!(matches!(err, LoadError::NotALibrary { .. }), "{err:?}");
    assert!(msg.contains("not a loadable shared library"), "{msg}");
}

#[test]
fn library_without_the_entry_symbol() {
    let (err, msg) = refused("noentry", &["NO_ENTRY"]);
    assert!(matches!(err, LoadError::MissingEntry { .. }), "{err:?}");
    assert!(
        msg.contains("does not export the entry symbol `cliplab_objective_entry`"),
        "{msg}"
    );
}

#[test]
fn wrong_major_version() {
    let (err, msg) = refused("major2", &["MAJOR=2u"]);
    assert!(
        matches!(
            err,
            LoadError::AbiMajorMismatch {
                found: 2,
                expected: 1,
                ..
            }
        ),
        "{err:?}"
    );
    assert!(
        msg.contains("ABI major version 2, this host speaks 1"),
        "{msg}"
    );
}

#[test]
fn too_small_struct_size() {
    let (err, msg) = refused("small", &["STRUCT_SIZE=16"]);
    assert!(
        matches!(err, LoadError::DescriptorTooSmall { size: 16, .. }),
        "{err:?}"
    );
    assert!(msg.contains("struct_size is 16 bytes"), "{msg}");
}

#[test]
fn parameter_with_min_above_max() {
    let (err, msg) = refused("minmax", &["P_MIN=1.0", "P_MAX=0.0", "P_DEFAULT=0.5"]);
    assert!(matches!(err, LoadError::BadParam { .. }), "{err:?}");
    assert!(msg.contains("parameter \"eps\": min 1 > max 0"), "{msg}");
}

#[test]
fn parameter_with_nan_default() {
    let (err, msg) = refused("nandefault", &["P_DEFAULT=NAN"]);
    assert!(matches!(err, LoadError::BadParam { .. }), "{err:?}");
    assert!(
        msg.contains("default is NaN; min, default and max must be finite"),
        "{msg}"
    );
}

#[test]
fn default_outside_an_open_range() {
    let (_, msg) = refused("openmin", &["P_DEFAULT=0.0"]);
    assert!(
        msg.contains("default 0 is outside the declared range (0, 1)"),
        "{msg}"
    );
}

#[test]
fn name_that_is_not_utf8() {
    let (err, msg) = refused("badutf8", &["NAME=\"\\xff\\xfe\""]);
    assert!(matches!(err, LoadError::InvalidUtf8 { .. }), "{err:?}");
    assert!(
        msg.contains("descriptor's name is not valid UTF-8"),
        "{msg}"
    );
}

#[test]
fn null_eval() {
    let (err, msg) = refused("nulleval", &["NULL_EVAL"]);
    assert!(matches!(err, LoadError::NullEval { .. }), "{err:?}");
    assert!(msg.contains("eval is NULL"), "{msg}");
}

#[test]
fn eval_that_writes_nan() {
    let (err, msg) = built_eval_error("nan", &["MODE=1"], &[1.0; 8]);
    assert!(
        matches!(
            err,
            EvalError::NonFinite {
                index: 3,
                output: "loss",
                ..
            }
        ),
        "{err:?}"
    );
    assert!(
        msg.contains("plugin bad (") && msg.contains("non-finite loss[3] = NaN"),
        "{msg}"
    );
}

#[test]
fn eval_that_leaves_outputs_unwritten() {
    let (err, msg) = built_eval_error("lazy", &["MODE=2"], &[1.0; 10]);
    assert!(
        matches!(
            err,
            EvalError::Unwritten {
                index: 5,
                output: "loss",
                ..
            }
        ),
        "{err:?}"
    );
    assert!(msg.contains("left loss[5] unwritten"), "{msg}");
}

#[test]
fn eval_that_reports_an_error() {
    let (err, msg) = built_eval_error("numeric", &["MODE=4"], &[2.5]);
    assert!(
        matches!(err, EvalError::Failed { status: 2, .. }),
        "{err:?}"
    );
    assert!(
        msg.contains("status 2 (numeric error): bad: cannot do r = 2.5"),
        "{msg}"
    );
    let (_, msg) = built_eval_error("status77", &["MODE=5"], &[2.5]);
    assert!(msg.contains("status 77 (unknown status code)"), "{msg}");
}

#[test]
fn eval_with_an_invalid_active_flag() {
    let (err, msg) = built_eval_error("flag7", &["MODE=6"], &[1.0; 4]);
    assert!(
        matches!(
            err,
            EvalError::BadActiveFlag {
                index: 0,
                value: 7,
                ..
            }
        ),
        "{err:?}"
    );
    assert!(msg.contains("active_clip[0] = 7"), "{msg}");
}

#[test]
fn eval_that_panics_is_reported_and_the_host_survives() {
    let objective = Objective::load(&locate::built_plugin("fixture_panic").unwrap()).unwrap();
    let (err, msg) = eval_error(&objective, &[1.0, -1.0]);
    assert!(matches!(err, EvalError::Panicked { .. }), "{err:?}");
    assert!(msg.contains("fixture_panic: ratio -1 is negative"), "{msg}");
    // Still alive, and the plugin still works.
    assert_clips_like_ppo(&objective);
}

#[test]
fn call_time_argument_checks() {
    let objective = Objective::load(&locate::built_plugin("alr").unwrap()).unwrap();
    let (mut loss, mut dloss) = ([0.0f32; 2], [0.0f32; 3]);
    let err = objective
        .eval(
            &[1.0, 1.0],
            &[1.0, 1.0],
            &[0.2, 0.3],
            &mut loss,
            &mut dloss,
            None,
        )
        .unwrap_err();
    assert!(err.to_string().contains("array lengths differ"), "{err}");
    let mut dloss = [0.0f32; 2];
    let err = objective
        .eval(
            &[1.0, 1.0],
            &[1.0, 1.0],
            &[0.2, 0.0],
            &mut loss,
            &mut dloss,
            None,
        )
        .unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("alpha = 0 is outside its range (0, 10]") && msg.contains("rollback strength"),
        "{msg}"
    );
    let err = objective
        .resolve_params(&[("epsilon".into(), 0.1)])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("no parameter named \"epsilon\"")
            && err.contains("eps ")
            && err.contains("alpha"),
        "{err}"
    );
    assert_eq!(
        objective.resolve_params(&[("alpha".into(), 1.0)]).unwrap(),
        vec![0.2, 1.0]
    );
}

/// `host objective check` fails on a plugin whose dL/dr has the wrong sign,
/// and passes on the same plugin built right.
#[test]
fn check_fails_on_a_wrong_derivative() {
    let dir = tempfile::tempdir().unwrap();
    let host = locate::built_plugin_dir().unwrap().join("host");
    let run = |lib: &Path| {
        Command::new(&host)
            .args(["objective", "check"])
            .arg(lib)
            .output()
            .unwrap()
    };
    let good = run(&build(dir.path(), "good", &[]));
    let stdout = String::from_utf8_lossy(&good.stdout);
    assert!(good.status.success(), "{stdout}");
    let wrong = run(&build(dir.path(), "wrongsign", &["MODE=3"]));
    let stdout = String::from_utf8_lossy(&wrong.stdout);
    assert!(!wrong.status.success(), "{stdout}");
    assert!(stdout.contains("FAIL derivative"), "{stdout}");
    assert!(
        stdout.contains("PASS finite") && stdout.contains("1 of 6 checks FAILED"),
        "{stdout}"
    );
}

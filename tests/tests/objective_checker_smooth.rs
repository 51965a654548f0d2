//! `host objective check`'s derivative check on smooth and steep objectives
//! (issue #35, point 1): correct ones must pass over their whole declared
//! parameter range, however steep the range makes them (the soft clip
//! L = A (1 + e tanh((r - 1) / e)) with e in (0, 1), probed down to
//! e = 1e-6), and wrong ones must fail (a derivative off by 1%, a sign error
//! near r = 1). Also the report: every failure with `--verbose`, the first
//! few and the count without, and the probed parameter values printed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use host::objective::check::run_checks;
use host::objective::{Objective, locate};

#[path = "bad_plugin_support.rs"]
mod bad_plugin;

/// Smooth objectives of one parameter `eps` in (0, 1), default `P_DEFAULT`.
/// `SHAPE` picks L / A (u = (r - 1) / e):
///   0: the soft clip 1 + e tanh u, dL/dr = A sech^2 u (steep as e -> 0);
///   1: an algebraic soft clip 1 + e u / sqrt(1 + u^2), dL/dr = A (1 + u^2)^-3/2
///      (slow tails: a derivative still visible far from r = 1);
///   2: 1 + e log r, dL/dr = A e / r (large curvature at small r).
/// `MODE` breaks the derivative only (L stays right):
///   1: dL/dr 1% too large everywhere;
///   2: dL/dr of the wrong sign for |r - 1| < 1e-3.
const SMOOTH_C: &str = r#"
#include <math.h>
#include "cliplab_objective.h"

#ifndef SHAPE
#define SHAPE 0
#endif
#ifndef MODE
#define MODE 0
#endif
#ifndef P_DEFAULT
#define P_DEFAULT 0.2
#endif

static const cliplab_param_desc PARAMS[1] = {
    {"eps", "softness", P_DEFAULT, 0.0, 1.0,
     CLIPLAB_PARAM_MIN_EXCLUSIVE | CLIPLAB_PARAM_MAX_EXCLUSIVE, 0},
};

static cliplab_status eval(const cliplab_eval_args *a) {
    if (a == NULL || a->struct_size < CLIPLAB_EVAL_ARGS_V1_SIZE || a->n_params != 1 ||
        a->params == NULL)
        return CLIPLAB_STATUS_INVALID_ARGUMENT;
    double e = a->params[0];
    if (!(e > 0.0 && e < 1.0)) return CLIPLAB_STATUS_INVALID_ARGUMENT;
    for (size_t i = 0; i < a->n; i++) {
        double r = a->ratio[i], adv = a->advantage[i], u = (r - 1.0) / e, v, s;
        if (SHAPE == 0) {
            double c = cosh(u);
            v = 1.0 + e * tanh(u);
            s = 1.0 / (c * c);
        } else if (SHAPE == 1) {
            double q = 1.0 / sqrt(1.0 + u * u);
            v = 1.0 + e * u * q;
            s = q * q * q;
        } else {
            v = 1.0 + e * log(r);
            s = e / r;
        }
        if (MODE == 1) s *= 1.01;
        if (MODE == 2 && fabs(r - 1.0) < 1e-3) s = -s;
        if (adv == 0.0) { v = 0.0; s = 0.0; }
        a->loss[i] = (float)(adv * v);
        a->dloss_dratio[i] = (float)(adv * s);
        if (a->active_clip) a->active_clip[i] = 0;
    }
    return CLIPLAB_STATUS_OK;
}

static const cliplab_objective DESCRIPTOR = {
    CLIPLAB_ABI_MAJOR, CLIPLAB_ABI_MINOR, sizeof(cliplab_objective),
    sizeof(cliplab_param_desc), "smooth", "0.0.1", "a smooth test objective", PARAMS, 1, eval,
};

CLIPLAB_EXPORT const cliplab_objective *cliplab_objective_entry(void) { return &DESCRIPTOR; }
"#;

const TANH: u32 = 0;
const ALGEBRAIC: u32 = 1;
const LOG: u32 = 2;
const OFF_BY_ONE_PERCENT: u32 = 1;
const SIGN_ERROR_NEAR_ONE: u32 = 2;

/// Builds the plugin of `shape` and `mode` with the default `eps` into `dir`.
fn build(dir: &Path, shape: u32, mode: u32, eps: f64) -> PathBuf {
    let stem = format!("smooth{shape}_{mode}_{}", eps.to_string().replace('.', "p"));
    let defines = [
        format!("SHAPE={shape}"),
        format!("MODE={mode}"),
        format!("P_DEFAULT={eps:e}"),
    ];
    let defines: Vec<&str> = defines.iter().map(String::as_str).collect();
    bad_plugin::build_source(dir, &stem, SMOOTH_C, &defines)
}

/// Every check's verdict and detail.
fn verdicts(lib: &Path) -> BTreeMap<&'static str, (bool, String)> {
    run_checks(&Objective::load(lib).unwrap())
        .into_iter()
        .map(|o| (o.name, (o.passed, o.detail)))
        .collect()
}

fn report(outcomes: &BTreeMap<&'static str, (bool, String)>) -> String {
    outcomes
        .iter()
        .map(|(name, (passed, detail))| {
            let verdict = if *passed { "PASS" } else { "FAIL" };
            format!("{verdict} {name}: {detail}\n")
        })
        .collect()
}

/// The defaults the plugins are built with: the checker probes each with
/// the ends of the declared range, eps = 1e-6 and 1 - 1e-6, so together
/// they cover (0, 1) from 1e-6 up.
const DEFAULTS: [f64; 9] = [1e-5, 1e-4, 1e-3, 0.01, 0.05, 0.2, 0.5, 0.9, 0.99];

fn assert_passes_over_the_range(shape: u32) {
    let dir = tempfile::tempdir().unwrap();
    for eps in DEFAULTS {
        let outcomes = verdicts(&build(dir.path(), shape, 0, eps));
        assert!(
            outcomes.values().all(|(passed, _)| *passed),
            "shape {shape}, default eps = {eps}:\n{}",
            report(&outcomes)
        );
    }
}

#[test]
fn the_soft_clip_passes_over_its_whole_declared_eps_range() {
    assert_passes_over_the_range(TANH);
}

#[test]
fn an_algebraic_soft_clip_passes_over_its_whole_declared_eps_range() {
    assert_passes_over_the_range(ALGEBRAIC);
}

#[test]
fn a_log_ratio_objective_passes_over_its_whole_declared_eps_range() {
    assert_passes_over_the_range(LOG);
}

/// The broken `mode` of every shape fails the derivative check, and only it.
fn assert_only_derivative_fails(mode: u32) {
    let dir = tempfile::tempdir().unwrap();
    for shape in [TANH, ALGEBRAIC, LOG] {
        let outcomes = verdicts(&build(dir.path(), shape, mode, 0.2));
        for (name, (passed, _)) in &outcomes {
            assert_eq!(
                *passed,
                *name != "derivative",
                "shape {shape}, mode {mode}, check {name}:\n{}",
                report(&outcomes)
            );
        }
    }
}

#[test]
fn a_derivative_off_by_one_percent_fails() {
    assert_only_derivative_fails(OFF_BY_ONE_PERCENT);
}

#[test]
fn a_sign_error_near_one_fails() {
    assert_only_derivative_fails(SIGN_ERROR_NEAR_ONE);
}

fn check(lib: &Path, verbose: bool) -> Output {
    let mut cmd = Command::new(locate::built_plugin_dir().unwrap().join("host"));
    cmd.args(["objective", "check"]).arg(lib);
    if verbose {
        cmd.arg("--verbose");
    }
    cmd.output().unwrap()
}

/// The lines of the derivative check's problems in `stdout`.
fn derivative_problems(stdout: &str) -> Vec<&str> {
    stdout
        .lines()
        .skip_while(|l| !l.starts_with("FAIL derivative"))
        .skip(1)
        .take_while(|l| l.starts_with("       "))
        .collect()
}

#[test]
fn the_report_lists_every_failure_with_verbose_and_the_first_few_without() {
    let dir = tempfile::tempdir().unwrap();
    let lib = build(dir.path(), TANH, OFF_BY_ONE_PERCENT, 0.2);
    let out = check(&lib, false);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "{stdout}");
    let head = stdout
        .lines()
        .find(|l| l.starts_with("FAIL derivative"))
        .unwrap_or_else(|| panic!("{stdout}"));
    let count: usize = head
        .split_whitespace()
        .nth(2)
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{head}"));
    assert!(count > 5, "{stdout}");
    let shown = derivative_problems(&stdout);
    assert_eq!(
        shown.len(),
        6,
        "five problems and the rest's count:\n{stdout}"
    );
    assert!(
        shown[5].contains(&format!(
            "and {} more (--verbose lists all {count})",
            count - 5
        )),
        "{stdout}"
    );
    let out = check(&lib, true);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let all = derivative_problems(&stdout);
    assert_eq!(all.len(), count, "{stdout}");
    assert!(all.iter().all(|l| l.contains("dL/dr = ")), "{stdout}");
}

#[test]
fn the_report_prints_the_probed_parameter_values() {
    let dir = tempfile::tempdir().unwrap();
    let out = check(&build(dir.path(), TANH, 0, 0.2), false);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(stdout.contains("probed parameter sets (3)"), "{stdout}");
    for set in [
        "smooth (eps=0.000001)",
        "smooth (eps=0.2)",
        "smooth (eps=0.999999)",
    ] {
        assert!(stdout.contains(&format!("\n  {set}\n")), "{set}:\n{stdout}");
    }
}

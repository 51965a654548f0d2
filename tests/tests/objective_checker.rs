//! `host objective check` against C plugins that each break one thing a
//! plugin author can get wrong without noticing: a NaN or a wrong derivative
//! only just above r = 1 or only just past a clip border (where a coarse grid
//! steps over it), the A = 0 convention, a wrong derivative of a continuous L
//! (which must fail the derivative check, not be reported as a jump), and a
//! real jump. Each plugin must fail exactly the checks that concern its hole
//! and pass the others.

use std::collections::BTreeMap;

use host::objective::Objective;
use host::objective::check::run_checks;

#[path = "bad_plugin_support.rs"]
mod bad_plugin;

/// PPO's clip (eps only, borders compared in float, inner branch on the
/// closed range), with `HOLE=n` switching on one defect.
const HOLEY_PPO_C: &str = r#"
#include <math.h>
#include "cliplab_objective.h"

#ifndef HOLE
#define HOLE 0
#endif

static const cliplab_param_desc PARAMS[1] = {
    {"eps", "clip range", 0.2, 0.0, 1.0,
     CLIPLAB_PARAM_MIN_EXCLUSIVE | CLIPLAB_PARAM_MAX_EXCLUSIVE, 0},
};

static cliplab_status eval(const cliplab_eval_args *a) {
    if (a == NULL || a->struct_size < CLIPLAB_EVAL_ARGS_V1_SIZE || a->n_params != 1 ||
        a->params == NULL)
        return CLIPLAB_STATUS_INVALID_ARGUMENT;
    double e = a->params[0];
    if (!(e > 0.0 && e < 1.0)) return CLIPLAB_STATUS_INVALID_ARGUMENT;
    float lo = (float)(1.0 - e), hi = (float)(1.0 + e);
    for (size_t i = 0; i < a->n; i++) {
        float r = a->ratio[i];
        double adv = a->advantage[i], v = r, s = 1.0;
        int active = 0;
        if (adv == 0.0) { v = 0.0; s = 0.0; }
        else if (adv > 0.0 && r > hi) { v = 1.0 + e; s = 0.0; active = 1; }
        else if (adv < 0.0 && r < lo) { v = 1.0 - e; s = 0.0; active = 1; }
        double loss = adv * v, dloss = adv * s;
        int just_above_one = adv != 0.0 && r > 1.0f && r < 1.0001f;
        /* 1: NaN only for r in (1, 1.0001) */
        if (HOLE == 1 && just_above_one) loss = NAN;
        /* 2: dL/dr = 0 only for r in (1, 1.0001) */
        if (HOLE == 2 && just_above_one) dloss = 0.0;
        /* 3: A = 0 gives L = r */
        if (HOLE == 3 && adv == 0.0) { loss = r; dloss = 1.0; }
        /* 4: A = 0 gives L = 0 but dL/dr = 1 */
        if (HOLE == 4 && adv == 0.0) dloss = 1.0;
        /* 5: dL/dr = 0 everywhere; L itself is correct and continuous */
        if (HOLE == 5) dloss = 0.0;
        /* 6: L jumps by 1e-3 A at r = 2.2 for A > 0 */
        if (HOLE == 6 && adv > 0.0 && r > 2.2f) loss += 1e-3 * adv;
        /* 7: NaN dL/dr only within 1e-4 below the lower border, A < 0 */
        if (HOLE == 7 && adv < 0.0 && r < lo && r > lo - 1e-4f) dloss = NAN;
        a->loss[i] = (float)loss;
        a->dloss_dratio[i] = (float)dloss;
        if (a->active_clip) a->active_clip[i] = (uint8_t)active;
    }
    return CLIPLAB_STATUS_OK;
}

static const cliplab_objective DESCRIPTOR = {
    CLIPLAB_ABI_MAJOR, CLIPLAB_ABI_MINOR, sizeof(cliplab_objective),
    sizeof(cliplab_param_desc), "holey", "0.0.1", "PPO with one hole", PARAMS, 1, eval,
};

CLIPLAB_EXPORT const cliplab_objective *cliplab_objective_entry(void) { return &DESCRIPTOR; }
"#;

const CHECKS: [&str; 6] = [
    "finite",
    "zero-advantage",
    "derivative",
    "continuity",
    "threads",
    "invalid-params",
];

/// Builds the plugin with `HOLE=hole`, runs every check, and returns each
/// check's verdict and detail.
fn verdicts(hole: u32) -> BTreeMap<&'static str, (bool, String)> {
    let dir = tempfile::tempdir().unwrap();
    let define = format!("HOLE={hole}");
    let path = bad_plugin::build_source(
        dir.path(),
        &format!("holey{hole}"),
        HOLEY_PPO_C,
        &[define.as_str()],
    );
    let objective = Objective::load(&path).unwrap();
    let outcomes: BTreeMap<&'static str, (bool, String)> = run_checks(&objective)
        .into_iter()
        .map(|o| (o.name, (o.passed, o.detail)))
        .collect();
    let names: Vec<&str> = outcomes.keys().copied().collect();
    let mut expected = CHECKS.to_vec();
    expected.sort();
    assert_eq!(names, expected, "the checker's list of checks");
    outcomes
}

/// Asserts that exactly the checks in `failing` fail (and those in `any`
/// may do either).
fn assert_fails(hole: u32, failing: &[&str], any: &[&str]) {
    let outcomes = verdicts(hole);
    let report: String = outcomes
        .iter()
        .map(|(name, (passed, detail))| {
            format!(
                "{} {name}: {detail}\n",
                if *passed { "PASS" } else { "FAIL" }
            )
        })
        .collect();
    for name in CHECKS {
        if any.contains(&name) {
            continue;
        }
        let passed = outcomes[name].0;
        assert_eq!(
            passed,
            !failing.contains(&name),
            "hole {hole}, check {name}:\n{report}"
        );
    }
}

#[test]
fn the_correct_plugin_passes_every_check() {
    assert_fails(0, &[], &[]);
}

#[test]
fn the_shipped_bad_plugin_template_passes_every_check_when_unbroken() {
    let dir = tempfile::tempdir().unwrap();
    let objective = Objective::load(&bad_plugin::build(dir.path(), "unbroken", &[])).unwrap();
    for outcome in run_checks(&objective) {
        assert!(outcome.passed, "{}: {}", outcome.name, outcome.detail);
    }
}

#[test]
fn a_nan_only_just_above_one_fails_finite_and_derivative() {
    // The continuity grid's dense points land in (1, 1.0001) too; whether
    // one of the threads check's scattered samples does is not the point.
    assert_fails(1, &["finite", "derivative", "continuity"], &["threads"]);
}

#[test]
fn a_wrong_derivative_only_just_above_one_fails_derivative() {
    assert_fails(2, &["derivative"], &[]);
}

#[test]
fn a_nan_derivative_just_past_the_lower_border_fails_finite_and_derivative() {
    assert_fails(7, &["finite", "derivative", "continuity"], &["threads"]);
}

#[test]
fn a_zero_advantage_with_nonzero_loss_fails_its_own_check() {
    assert_fails(3, &["zero-advantage"], &[]);
}

#[test]
fn a_zero_advantage_with_nonzero_derivative_fails_its_own_check() {
    assert_fails(4, &["zero-advantage"], &[]);
}

#[test]
fn a_wrong_derivative_of_a_continuous_loss_is_not_a_jump() {
    assert_fails(5, &["derivative"], &[]);
}

#[test]
fn a_real_jump_fails_continuity() {
    // Whether a finite-difference triple straddles r = 2.2 depends on the
    // grid, so the derivative check may go either way.
    assert_fails(6, &["continuity"], &["derivative"]);
    let outcomes = verdicts(6);
    let detail = &outcomes["continuity"].1;
    assert!(detail.contains("L jumps"), "{detail}");
    assert!(detail.contains("r = 2.2"), "{detail}");
}

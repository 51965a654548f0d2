//! A C plugin template for the tests: a correct PPO objective with `-D`
//! switches that break one thing each (see the `MODE` and other macros).
//! Used by the loader tests, the checker's tests, the trainer's
//! non-finite-output test; `build_source` builds any test's own C plugin.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

#[path = "../../abi/tests/support/c_compiler.rs"]
mod c_compiler;
use c_compiler::build_plugin;

/// A correct PPO plugin, with switches that break one thing each.
pub const BAD_PLUGIN_C: &str = r#"
#include <math.h>
#include <stdio.h>
#include "cliplab_objective.h"

#ifndef MAJOR
#define MAJOR CLIPLAB_ABI_MAJOR
#endif
#ifndef STRUCT_SIZE
#define STRUCT_SIZE sizeof(cliplab_objective)
#endif
#ifndef P_DEFAULT
#define P_DEFAULT 0.2
#endif
#ifndef P_MIN
#define P_MIN 0.0
#endif
#ifndef P_MAX
#define P_MAX 1.0
#endif
#ifndef NAME
#define NAME "bad"
#endif
#ifndef MODE
#define MODE 0
#endif

static const cliplab_param_desc PARAMS[1] = {
    {"eps", "clip range", P_DEFAULT, P_MIN, P_MAX,
     CLIPLAB_PARAM_MIN_EXCLUSIVE | CLIPLAB_PARAM_MAX_EXCLUSIVE, 0},
};

__attribute__((unused)) static cliplab_status eval(const cliplab_eval_args *a) {
    if (a == NULL || a->struct_size < CLIPLAB_EVAL_ARGS_V1_SIZE || a->n_params != 1)
        return CLIPLAB_STATUS_INVALID_ARGUMENT;
    double e = a->params[0];
    if (!(e > 0.0 && e < 1.0)) return CLIPLAB_STATUS_INVALID_ARGUMENT;
    if (MODE == 4) {
        snprintf(a->error_message, a->error_message_capacity, "bad: cannot do r = %g", a->ratio[0]);
        return CLIPLAB_STATUS_NUMERIC_ERROR;
    }
    if (MODE == 5) return 77;
    float lo = (float)(1.0 - e), hi = (float)(1.0 + e);
    size_t n = MODE == 2 ? a->n / 2 : a->n;   /* MODE 2: leave the rest unwritten */
    for (size_t i = 0; i < n; i++) {
        float r = a->ratio[i];
        double adv = a->advantage[i], v = r, s = 1.0;
        int active = 0;
        if (adv == 0.0) { v = 0.0; s = 0.0; }
        else if (adv > 0.0 && r > hi) { v = 1.0 + e; s = 0.0; active = 1; }
        else if (adv < 0.0 && r < lo) { v = 1.0 - e; s = 0.0; active = 1; }
        a->loss[i] = (float)(adv * v);
        a->dloss_dratio[i] = (float)(MODE == 3 ? -adv * s : adv * s); /* MODE 3: wrong sign */
        if (MODE == 1 && i == 3) a->loss[i] = NAN;                    /* MODE 1: NaN */
        /* MODE 7: NaN at sample 3 only when its advantage is off the
           quarter grid. The host's load probe uses advantages on it
           (-2.5 .. 2.5), training's normalised ones practically never are:
           the plugin loads and fails mid-run. */
        if (MODE == 7 && i == 3 && fmod(adv * 4.0, 1.0) != 0.0) a->loss[i] = NAN;
        if (a->active_clip) a->active_clip[i] = (uint8_t)(MODE == 6 ? 7 : active);
    }
    return CLIPLAB_STATUS_OK;
}

#ifdef NULL_EVAL
#define EVAL_FN NULL
#else
#define EVAL_FN eval
#endif

static const cliplab_objective DESCRIPTOR = {
    MAJOR, CLIPLAB_ABI_MINOR, STRUCT_SIZE, sizeof(cliplab_param_desc),
    NAME, "0.0.1", "test plugin", PARAMS, 1, EVAL_FN,
};

#ifdef NO_ENTRY
CLIPLAB_EXPORT const cliplab_objective *some_other_symbol(void) { return &DESCRIPTOR; }
#else
CLIPLAB_EXPORT const cliplab_objective *cliplab_objective_entry(void) { return &DESCRIPTOR; }
#endif
"#;

/// Compiles the bad plugin with `defines` into `dir/lib<stem>.so`.
pub fn build(dir: &Path, stem: &str, defines: &[&str]) -> PathBuf {
    build_source(dir, stem, BAD_PLUGIN_C, defines)
}

/// Compiles the C plugin `code` with `defines` into `dir/lib<stem>.so`.
pub fn build_source(dir: &Path, stem: &str, code: &str, defines: &[&str]) -> PathBuf {
    let source = dir.join(format!("{stem}.c"));
    std::fs::write(&source, code).unwrap();
    let lib = dir.join(format!("lib{stem}.so"));
    let defines = defines.iter().map(|d| format!("-D{d}"));
    assert!(
        build_plugin(1, defines, &source, &lib).success(),
        "building {stem}"
    );
    lib
}

//! `host objective new NAME [--lang rust|c]`: a plugin project that builds
//! anywhere, outside this repository, and passes `host objective check` as
//! written: a smooth soft clip, L = A (1 + e tanh((r - 1) / e)), to edit.
//!
//! A Rust project depends on this checkout's `abi` crate by path and gets
//! the workspace's own Cargo.lock (cargo drops the entries it does not use
//! and keeps the versions of those it does), so it compiles the versions
//! cliplab was tested with, offline from a warm cache; its release profile
//! is the built-ins' (unwinding panics, which the SDK catches at the FFI
//! edge; no debug info, which would make the .so 10 MB). A C project gets a
//! copy of the header, the only file it needs, and a Makefile.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

/// The language of a new plugin project.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Lang {
    Rust,
    C,
}

/// The workspace's lock file and the ABI header, as this host was built
/// with them.
const WORKSPACE_LOCK: &str = include_str!("../../../Cargo.lock");
const HEADER: &str = include_str!("../../../abi/include/cliplab_objective.h");
/// Where this host's `abi` crate was when it was built.
const BUILT_ABI_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../abi");

/// A plugin name is a C identifier and a Rust crate name at once, and gives
/// the library's file name (`libNAME.so`) and `host --objective NAME`.
fn check_name(name: &str) -> anyhow::Result<()> {
    let mut chars = name.chars();
    let starts_well = chars.next().is_some_and(|c| c.is_ascii_lowercase());
    if !starts_well || !chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_') {
        bail!(
            "plugin name `{name}`: use lower-case letters, digits and `_`, starting with a \
             letter (it names libNAME.so, the C symbols and the Rust crate), e.g. `softclip`"
        );
    }
    Ok(())
}

/// The `abi` crate the project will depend on: `given`, or this host's own.
fn abi_dir(given: Option<&Path>) -> anyhow::Result<PathBuf> {
    let dir = given.map_or_else(|| PathBuf::from(BUILT_ABI_DIR), Path::to_path_buf);
    let manifest = dir.join("Cargo.toml");
    if !manifest.is_file() {
        bail!(
            "no abi crate at {} (this host was built from another checkout, or it moved): \
             pass --abi PATH, the abi/ folder of a cliplab checkout",
            dir.display()
        );
    }
    dir.canonicalize()
        .with_context(|| format!("cannot resolve {}", dir.display()))
}

/// The files of a new project, as (path inside the project, contents).
pub fn project_files(name: &str, lang: Lang, abi: &Path) -> Vec<(PathBuf, String)> {
    let fill = |template: &str| template.replace("{{name}}", name);
    match lang {
        Lang::Rust => vec![
            (
                "Cargo.toml".into(),
                fill(RUST_MANIFEST).replace("{{abi}}", &abi.display().to_string()),
            ),
            ("Cargo.lock".into(), WORKSPACE_LOCK.to_string()),
            ("src/lib.rs".into(), fill(RUST_LIB)),
            ("README.md".into(), fill(RUST_README)),
            (".gitignore".into(), "/target\n".into()),
        ],
        Lang::C => vec![
            (format!("{name}.c").into(), fill(C_SOURCE)),
            ("cliplab_objective.h".into(), HEADER.to_string()),
            ("Makefile".into(), fill(C_MAKEFILE)),
            ("README.md".into(), fill(C_README)),
            (".gitignore".into(), "/*.so\n".into()),
        ],
    }
}

/// Writes the project into `dir` (default `./NAME`), which must not exist
/// or be empty; returns the folder.
pub fn create(
    name: &str,
    lang: Lang,
    dir: Option<&Path>,
    abi: Option<&Path>,
) -> anyhow::Result<PathBuf> {
    check_name(name)?;
    let dir = dir.map_or_else(|| PathBuf::from(name), Path::to_path_buf);
    if let Ok(mut entries) = std::fs::read_dir(&dir)
        && entries.next().is_some()
    {
        bail!(
            "{} exists and is not empty: give another folder with --dir, or remove it",
            dir.display()
        );
    }
    let abi = match lang {
        Lang::Rust => abi_dir(abi)?,
        Lang::C => PathBuf::new(),
    };
    for (path, contents) in project_files(name, lang, &abi) {
        let path = dir.join(path);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("cannot create {}", parent.display()))?;
        }
        std::fs::write(&path, contents)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(dir)
}

/// What to do next, printed after `create`.
pub fn next_steps(name: &str, lang: Lang, dir: &Path) -> String {
    let (build, lib) = match lang {
        Lang::Rust => (
            "cargo build --release",
            format!("target/release/lib{name}.so"),
        ),
        Lang::C => ("make", format!("lib{name}.so")),
    };
    format!(
        "wrote {dir}/, a {lang:?} plugin `{name}` (a smooth soft clip to edit):\n  \
         cd {dir} && {build}\n  \
         host objective check {lib}\n  \
         host train --objective $PWD/{lib}",
        dir = dir.display(),
    )
}

const RUST_MANIFEST: &str = r#"[package]
name = "{{name}}"
version = "0.1.0"
edition = "2024"
publish = false

# A cdylib: target/release/lib{{name}}.so, what `host --objective` loads.
[lib]
crate-type = ["cdylib"]

[dependencies]
# cliplab's ABI and plugin SDK. Cargo.lock pins the versions cliplab's own
# workspace was tested with; keep it.
abi = { path = "{{abi}}" }

[profile.release]
# The SDK catches a panic in your code and returns it to the host as an
# error; with panic = "abort" it could not.
panic = "unwind"
# A plugin links its own copy of std, whose debug info alone is about 10 MB.
debug = false
strip = "debuginfo"

# Its own workspace, so it also builds inside another project's folder.
[workspace]
"#;

const RUST_LIB: &str = r#"//! {{name}}: a clip objective for cliplab.
//!
//! The trainer maximises the mean of L(r, A) over a minibatch, where r is
//! the likelihood ratio pi_new / pi_old of a sample and A its advantage.
//! `sample` is the whole objective: it returns L, dL/dr (the host's
//! backward pass uses it; `host objective check` tests it against finite
//! differences) and whether a clipping branch set L (counted as the active
//! clip fraction).
//!
//! As written it is a smooth soft clip, L = A (1 + e tanh((r - 1) / e)):
//! slope A at r = 1 and flattening outside [1 - e, 1 + e]. Edit `sample`,
//! the description and the parameters; the SDK (`abi::sdk`) checks the
//! parameter values against their declared ranges and catches panics.

use abi::clip::{Sample, tanh_sech2};

/// L(r, A) and dL/dr for one sample. `params` holds the values of the
/// table below, in its order.
fn sample(r: f32, advantage: f32, params: &[f64]) -> Sample {
    let eps = params[0];
    if advantage == 0.0 {
        return Sample::ZERO;
    }
    let x = (f64::from(r) - 1.0) / eps;
    // tanh and sech^2 from one exponential, without overflow for large |x|.
    let (tanh, sech2) = tanh_sech2(x);
    let a = f64::from(advantage);
    Sample {
        loss: (a * (1.0 + eps * tanh)) as f32,
        dloss_dratio: (a * sech2) as f32,
        active: x.abs() > 1.0,
    }
}

abi::export_objective! {
    name: "{{name}}",
    description: "Soft clip: L = A (1 + e tanh((r - 1) / e)). Parameters: eps.",
    // abi::sdk::EPS is `eps`, default 0.2, in (0, 1); abi::sdk::param(...)
    // declares another (name, help, default, min, max, flags).
    params: [abi::sdk::EPS],
    sample: sample,
}
"#;

const RUST_README: &str = r#"# {{name}}

A cliplab clip-objective plugin (Rust). Build, check, train:

```sh
cargo build --release
host objective check target/release/lib{{name}}.so
host objective eval target/release/lib{{name}}.so --param eps=0.1 <<< "1.05,1"
host train --objective $PWD/target/release/lib{{name}}.so
```

`src/lib.rs` is the objective; `Cargo.lock` holds the dependency versions
cliplab is tested with.
"#;

const C_SOURCE: &str = r#"/*
 * {{name}}: a clip objective for cliplab, in C against cliplab_objective.h.
 *
 * The trainer maximises the mean of L(r, A) over a minibatch (r: the
 * likelihood ratio pi_new / pi_old, A: the advantage). eval() writes L,
 * dL/dr (the host's backward pass uses it; `host objective check` tests it
 * against finite differences) and, when asked, whether a clipping branch
 * set L.
 *
 * As written it is a smooth soft clip, L = A (1 + e tanh((r - 1) / e)).
 * The header documents every field; edit eval(), PARAMS and DESCRIPTOR.
 */
#include <math.h>
#include <stdio.h>

#include "cliplab_objective.h"

#define N_PARAMS 1

static const cliplab_param_desc PARAMS[N_PARAMS] = {
    {"eps", "clip range e: the ratio is clipped outside [1 - e, 1 + e]", 0.2, 0.0, 1.0,
     CLIPLAB_PARAM_MIN_EXCLUSIVE | CLIPLAB_PARAM_MAX_EXCLUSIVE, 0},
};

static int param_ok(const cliplab_param_desc *d, double v) {
    if (!isfinite(v)) return 0;
    if ((d->flags & CLIPLAB_PARAM_MIN_EXCLUSIVE) ? !(v > d->min) : !(v >= d->min)) return 0;
    if ((d->flags & CLIPLAB_PARAM_MAX_EXCLUSIVE) ? !(v < d->max) : !(v <= d->max)) return 0;
    return 1;
}

static cliplab_status fail(const cliplab_eval_args *a, cliplab_status status, const char *msg) {
    if (a->error_message != NULL && a->error_message_capacity > 0)
        snprintf(a->error_message, a->error_message_capacity, "%s", msg);
    return status;
}

static cliplab_status eval(const cliplab_eval_args *a) {
    if (a == NULL || a->struct_size < CLIPLAB_EVAL_ARGS_V1_SIZE)
        return CLIPLAB_STATUS_INVALID_ARGUMENT;
    if (a->n_params != N_PARAMS || a->params == NULL)
        return fail(a, CLIPLAB_STATUS_INVALID_ARGUMENT, "{{name}} takes 1 parameter: eps");
    for (size_t j = 0; j < N_PARAMS; j++) {
        if (!param_ok(&PARAMS[j], a->params[j])) {
            char msg[160];
            snprintf(msg, sizeof msg, "parameter %s = %g is outside its range", PARAMS[j].name,
                     a->params[j]);
            return fail(a, CLIPLAB_STATUS_INVALID_ARGUMENT, msg);
        }
    }
    if (a->n > 0 && (a->ratio == NULL || a->advantage == NULL || a->loss == NULL ||
                     a->dloss_dratio == NULL))
        return fail(a, CLIPLAB_STATUS_INVALID_ARGUMENT, "an array pointer is NULL but n > 0");

    const double eps = a->params[0];
    for (size_t i = 0; i < a->n; i++) {
        const double adv = (double)a->advantage[i];
        double value = 0.0, slope = 0.0;
        int active = 0;
        if (adv != 0.0) {
            const double x = ((double)a->ratio[i] - 1.0) / eps;
            const double t = tanh(x);
            value = adv * (1.0 + eps * t);
            slope = adv * (1.0 - t * t);
            active = fabs(x) > 1.0;
        }
        a->loss[i] = (float)value;
        a->dloss_dratio[i] = (float)slope;
        if (a->active_clip != NULL) a->active_clip[i] = (uint8_t)active;
    }
    return CLIPLAB_STATUS_OK;
}

static const cliplab_objective DESCRIPTOR = {
    CLIPLAB_ABI_MAJOR,
    CLIPLAB_ABI_MINOR,
    sizeof(cliplab_objective),
    sizeof(cliplab_param_desc),
    "{{name}}",
    "0.1.0",
    "Soft clip: L = A (1 + e tanh((r - 1) / e)). Parameters: eps.",
    PARAMS,
    N_PARAMS,
    eval,
};

CLIPLAB_EXPORT const cliplab_objective *cliplab_objective_entry(void) { return &DESCRIPTOR; }
"#;

const C_MAKEFILE: &str = "lib{{name}}.so: {{name}}.c cliplab_objective.h\n\
\t$(CC) -O2 -Wall -Wextra -shared -fPIC -o $@ {{name}}.c -lm\n";

const C_README: &str = r#"# {{name}}

A cliplab clip-objective plugin (C). `cliplab_objective.h` is the whole
ABI, documented. Build, check, train:

```sh
make
host objective check lib{{name}}.so
host train --objective $PWD/lib{{name}}.so
```
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_that_cannot_name_a_library_are_refused() {
        for bad in ["", "Soft", "2clip", "soft-clip", "soft clip", "é"] {
            let err = check_name(bad).unwrap_err().to_string();
            assert!(err.contains("lower-case letters"), "{bad}: {err}");
        }
        check_name("soft_clip2").unwrap();
    }

    #[test]
    fn a_non_empty_folder_is_not_overwritten() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("keep.txt"), "mine").unwrap();
        let err = create("x", Lang::C, Some(dir.path()), None).unwrap_err();
        assert!(err.to_string().contains("is not empty"), "{err}");
        assert_eq!(
            std::fs::read_to_string(dir.path().join("keep.txt")).unwrap(),
            "mine"
        );
    }

    #[test]
    fn every_template_is_filled_in() {
        for lang in [Lang::Rust, Lang::C] {
            for (path, text) in project_files("softclip", lang, Path::new("/abi")) {
                assert!(
                    !text.contains("{{"),
                    "{}: a placeholder left",
                    path.display()
                );
            }
        }
    }
}

//! Where cargo put the workspace's plugin libraries.
//!
//! Cargo writes cdylibs to `target/<profile>/`, next to the `host` binary;
//! test and bench executables live one level down, in `target/<profile>/deps/`,
//! and examples in `target/<profile>/examples/`. So the plugins are found from
//! the running executable, which also follows `CARGO_TARGET_DIR` wherever it
//! points.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

/// The six Rust objectives and the C one, in the order reports list them.
pub const BUILT_IN_PLUGINS: [&str; 7] =
    ["ppo", "rb", "ppos", "alr", "ppo_alr", "rb_alr", "dualclip"];

/// `libalr.so` (or the platform's equivalent) for the library name `alr`.
pub fn library_file_name(name: &str) -> String {
    format!(
        "{}{name}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    )
}

/// The folder holding the built plugins for the running executable.
pub fn built_plugin_dir() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("cannot find the running executable's path")?;
    let mut candidates = Vec::new();
    if let Some(dir) = exe.parent() {
        // Prefer target/<profile>/ over its deps/ (which holds copies of the
        // cdylibs too, but not the `host` binary under its plain name).
        if dir
            .file_name()
            .is_some_and(|n| n == "deps" || n == "examples")
            && let Some(parent) = dir.parent()
        {
            candidates.push(parent.to_path_buf());
        }
        candidates.push(dir.to_path_buf());
    }
    if let Some(target) = std::env::var_os("CARGO_TARGET_DIR") {
        candidates.push(Path::new(&target).join("release"));
    }
    let marker = library_file_name("ppo");
    candidates
        .iter()
        .find(|dir| dir.join(&marker).is_file())
        .cloned()
        .with_context(|| {
            format!(
                "no built plugins ({marker}) in {}; run `cargo build --workspace --release` first",
                candidates
                    .iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(" or ")
            )
        })
}

/// The built library of plugin `name` (e.g. `alr`), which must exist.
pub fn built_plugin(name: &str) -> anyhow::Result<PathBuf> {
    let path = built_plugin_dir()?.join(library_file_name(name));
    if !path.is_file() {
        bail!(
            "plugin {} is not built; run `cargo build --workspace --release`",
            path.display()
        );
    }
    Ok(path)
}

//! `host install-plugins`: copies the built plugins next to the running
//! `host` into `plugins/`, so that `host --objective plugins/libalr.so` works
//! literally after `cargo build --workspace --release`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;

use super::Objective;
use super::locate::{BUILT_IN_PLUGINS, built_plugin_dir, library_file_name};

#[derive(clap::Args)]
pub struct InstallArgs {
    /// Destination folder.
    #[arg(long, default_value = "plugins")]
    pub dest: PathBuf,
    /// Folder holding the built plugins (default: the folder of this `host`).
    #[arg(long)]
    pub from: Option<PathBuf>,
}

pub fn run(args: InstallArgs) -> anyhow::Result<ExitCode> {
    let from = match args.from {
        Some(dir) => dir,
        None => built_plugin_dir()?,
    };
    let installed = install(&from, &args.dest)?;
    for path in &installed {
        println!("installed {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Copies each built-in plugin from `from` to `dest`, after checking that it
/// loads. Returns the installed paths.
pub fn install(from: &Path, dest: &Path) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dest).with_context(|| format!("cannot create {}", dest.display()))?;
    let mut installed = Vec::new();
    for name in BUILT_IN_PLUGINS {
        let file = library_file_name(name);
        let source = from.join(&file);
        Objective::load(&source).with_context(|| format!("not installing {}", source.display()))?;
        let target = dest.join(&file);
        // Copy to a temporary name and rename: a process that has the old
        // library mapped keeps its copy instead of seeing it change under it.
        let partial = dest.join(format!(".{file}.partial"));
        std::fs::copy(&source, &partial).with_context(|| {
            format!("cannot copy {} to {}", source.display(), partial.display())
        })?;
        std::fs::rename(&partial, &target).with_context(|| {
            format!("cannot move {} to {}", partial.display(), target.display())
        })?;
        installed.push(target);
    }
    Ok(installed)
}

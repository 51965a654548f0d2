//! Which plugin a `--resume` loads, and whether it is the one the run
//! trained with.
//!
//! By default the file the run's config.toml records (absolute since
//! `objective.given` was recorded; older runs' paths are relative to the
//! directory they were started in). `--resume RUN --objective NAME|PATH`
//! points at the plugin moved or rebuilt elsewhere. Either way the file must
//! be the recorded one (same sha256) or compute the same numbers (same
//! outputs fingerprint): a library's bytes change with the checkout path and
//! the build, its numbers do not.

use std::path::Path;

use anyhow::bail;

use crate::objective::{Objective, behaviour_sha256, locate};
use crate::rundir::config_file::RunConfig;
use crate::train::config::TrainConfig;
use crate::train::plugin::PluginObjective;

/// The plugin to continue `run` with, its recorded parameter values
/// applied. `objective` is `--objective`; `given_outputs` stands in for an
/// outputs fingerprint the run's config.toml lacks (`--recorded-outputs`).
pub fn resume_plugin(
    run: &Path,
    recorded: &RunConfig<TrainConfig>,
    objective: Option<&Path>,
    given_outputs: Option<&str>,
) -> anyhow::Result<PluginObjective> {
    let (loaded, given) = match objective {
        Some(given) => {
            let located = locate(given)?;
            (Objective::load(&located.path)?, Some(located.given))
        }
        None => {
            if !recorded.plugin.is_file() {
                bail!(
                    "the plugin {} that {} trained with is not there any more{}: give its new \
                     place with `--resume {} --objective PATH` (or a plugin name such as `alr`); \
                     it is accepted if it computes the same numbers",
                    recorded.plugin.display(),
                    run.display(),
                    relative_note(&recorded.plugin),
                    run.display()
                );
            }
            (Objective::load(&recorded.plugin)?, None)
        }
    };
    let candidate = match &given {
        Some(g) => format!("--objective {g} ({})", loaded.path().display()),
        None => format!("the plugin {}", recorded.plugin.display()),
    };
    check_same_objective(&loaded, &candidate, recorded, given_outputs)?;
    let mut plugin = PluginObjective::with_params(loaded, &recorded.params)?;
    if let Some(g) = given {
        plugin.given = g;
    } else if !recorded.given.is_empty() {
        plugin.given = recorded.given.clone();
    }
    Ok(plugin)
}

/// Why a recorded relative path may not be found: it is relative to the
/// directory the run was started in.
fn relative_note(path: &Path) -> &'static str {
    if path.is_relative() {
        " (a path relative to the directory the run was started in)"
    } else {
        ""
    }
}

/// Whether `plugin` is the objective the run recorded: its file (same
/// sha256), or a build whose outputs fingerprint is the recorded one (or
/// `given_outputs` for runs that record none). `candidate` names the file
/// in the messages.
fn check_same_objective(
    plugin: &Objective,
    candidate: &str,
    recorded: &RunConfig<TrainConfig>,
    given_outputs: Option<&str>,
) -> anyhow::Result<()> {
    let (sha, trained) = (&recorded.sha256, recorded.plugin.display());
    let now_sha = plugin.sha256();
    if sha.is_empty() || now_sha == *sha {
        return Ok(());
    }
    let outputs = Some(recorded.outputs_sha256.as_str())
        .filter(|o| !o.is_empty())
        .or(given_outputs);
    let Some(outputs) = outputs else {
        bail!(
            "{candidate} is not the file the run trained with ({trained}: sha256 {sha}; this one \
             {now_sha}) and the run records no outputs fingerprint to tell a rebuild from another \
             objective: restore the file, or give the trained build's fingerprint with \
             --recorded-outputs, or start a new run"
        );
    };
    let now = behaviour_sha256(plugin);
    if now != outputs {
        bail!(
            "{candidate} computes other numbers than the plugin the run trained with ({trained}): \
             outputs fingerprint {now} now, {outputs} recorded (sha256 {now_sha} now, {sha} \
             recorded): it is another objective; give the run's own plugin or start a new run"
        );
    }
    eprintln!(
        "note: {candidate} was rebuilt or moved since the run started ({trained}: sha256 {sha} \
         then, {now_sha} now); its outputs are the recorded build's, bit for bit: resuming"
    );
    Ok(())
}

//! The study's only contact with the objective-plugin loader: identifying a
//! plugin (name, version, parameters, sha256), checking parameter values
//! against its declared ranges, and drawing its L(r) curves.

use std::path::Path;

use anyhow::Context;

use super::study::{ParamRecord, ParamValue, PluginRecord, file_safe};
use crate::objective::{Objective, behaviour_sha256, plot_objectives};

/// Loads the plugin at `path` (absolute) and describes it; `given` is the
/// path as the user wrote it.
pub fn describe(path: &Path, given: &str) -> anyhow::Result<PluginRecord> {
    let objective = Objective::load(path)?;
    Ok(PluginRecord {
        key: file_safe(objective.name()),
        name: objective.name().to_string(),
        version: objective.version().to_string(),
        given_path: given.to_string(),
        path: path.to_path_buf(),
        sha256: objective.sha256(),
        behaviour_sha256: Some(behaviour_sha256(&objective)),
        earlier_builds_sha256: Vec::new(),
        params: objective
            .params()
            .iter()
            .map(|p| ParamRecord {
                name: p.name.clone(),
                default: p.default,
                min: Some(p.min),
                max: Some(p.max),
                help: p.help.clone(),
            })
            .collect(),
    })
}

fn overrides(values: &[ParamValue]) -> Vec<(String, f64)> {
    values.iter().map(|v| (v.name.clone(), v.value)).collect()
}

/// Checks that the plugin accepts `values` (names and declared ranges),
/// asking the plugin's own parameter table.
pub fn check_params(plugin: &PluginRecord, values: &[ParamValue]) -> anyhow::Result<()> {
    let objective = Objective::load(&plugin.path)?;
    objective.resolve_params(&overrides(values))?;
    Ok(())
}

/// Draws L(r) for A = +1 and -1 of every (plugin, parameter values) pair to
/// `<stem>.svg/.png/.csv`, with the plugin tool's plotter. The plugins are
/// loaded from the paths recorded in the study, so they must still exist.
pub fn plot_objective_curves(
    curves: &[(&PluginRecord, Vec<ParamValue>)],
    stem: &Path,
) -> anyhow::Result<()> {
    let mut loaded = Vec::with_capacity(curves.len());
    for (plugin, values) in curves {
        let objective = Objective::load(&plugin.path).with_context(|| {
            format!(
                "plugin {} is no longer at {}",
                plugin.key,
                plugin.path.display()
            )
        })?;
        if !is_recorded_objective(&objective, plugin) {
            anyhow::bail!(
                "plugin {} at {} changed since the study ran (its file and its outputs differ from the recorded build's); its curves would not be the trained objective's",
                plugin.key,
                plugin.path.display()
            );
        }
        let resolved = objective.resolve_params(&overrides(values))?;
        loaded.push((objective, resolved));
    }
    let refs: Vec<(&Objective, Vec<f64>)> = loaded.iter().map(|(o, v)| (o, v.clone())).collect();
    plot_objectives(&refs, stem)
}

/// Whether the loaded `objective` is the one `plugin` records: the same
/// file, or a rebuild that computes the same numbers.
pub fn is_recorded_objective(objective: &Objective, plugin: &PluginRecord) -> bool {
    plugin.is_build(&objective.sha256())
        || plugin
            .behaviour_sha256
            .as_ref()
            .is_some_and(|b| *b == behaviour_sha256(objective))
}

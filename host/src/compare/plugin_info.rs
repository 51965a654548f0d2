//! The study's only contact with the objective-plugin loader: identifying a
//! plugin (name, version, parameters, sha256), checking parameter values
//! against its declared ranges, and drawing its L(r) curves.

use std::path::Path;

use anyhow::bail;

use super::study::{ParamValue, PluginRecord};

/// Loads the plugin at `path` and describes it. `path` must be absolute.
pub fn describe(path: &Path, given: &str) -> anyhow::Result<PluginRecord> {
    let _ = (path, given);
    bail!("the objective-plugin loader (host::objective::Objective) is not in this build yet")
}

/// Checks that `values` are accepted by the plugin (names and ranges).
pub fn check_params(plugin: &PluginRecord, values: &[ParamValue]) -> anyhow::Result<()> {
    for v in values {
        let Some(spec) = plugin.params.iter().find(|p| p.name == v.name) else {
            bail!("plugin {} has no parameter {}", plugin.name, v.name);
        };
        if spec.min.is_some_and(|m| v.value < m) || spec.max.is_some_and(|m| v.value > m) {
            bail!(
                "{}={} is outside the range plugin {} accepts ({:?} to {:?})",
                v.name,
                v.value,
                plugin.name,
                spec.min,
                spec.max
            );
        }
    }
    Ok(())
}

/// Draws L(r) for A = +1 and -1 of every (plugin, parameter values) pair to
/// `<stem>.svg/.png/.csv`.
pub fn plot_objective_curves(
    curves: &[(&PluginRecord, Vec<ParamValue>)],
    stem: &Path,
) -> anyhow::Result<()> {
    let _ = (curves, stem);
    bail!("the objective-curve plotter (host::objective::plot_objectives) is not in this build yet")
}

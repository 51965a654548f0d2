//! A loaded objective plugin with resolved parameter values, as a
//! [`ClipObjective`] for the update.

use std::path::Path;

use super::error::StepError;
use super::objective::ClipObjective;
use crate::objective::{EvalError, Objective, parse_override, refuse_non_finite_on_probe};
use crate::rundir::config_file::ObjectiveInfo;

/// Clip range used for the clip-fraction statistic when a plugin has no
/// parameter named `eps` (the paper's default).
pub const DEFAULT_CLIP_RANGE: f64 = 0.2;

pub struct PluginObjective {
    pub objective: Objective,
    /// In the plugin's table order.
    pub values: Vec<f64>,
    /// The plugin as the user named it (`alr`, `plugins/libalr.so`).
    pub given: String,
}

impl PluginObjective {
    /// Finds the plugin `given` names (a name on the plugin search path, or
    /// a path) and loads it from its absolute path, as [`Self::load`].
    pub fn find(given: &Path, overrides: &[String]) -> anyhow::Result<PluginObjective> {
        let located = crate::objective::locate(given)?;
        let mut plugin = PluginObjective::load(&located.path, overrides)?;
        plugin.given = located.given;
        Ok(plugin)
    }

    /// Loads the plugin and resolves `--param name=value` overrides; unknown
    /// names and out-of-range values are refused with the plugin's table.
    pub fn load(path: &Path, overrides: &[String]) -> anyhow::Result<PluginObjective> {
        let objective = Objective::load(path).map_err(anyhow::Error::new)?;
        PluginObjective::with_params(objective, overrides)
    }

    /// A loaded plugin with `--param name=value` overrides resolved.
    pub fn with_params(
        objective: Objective,
        overrides: &[String],
    ) -> anyhow::Result<PluginObjective> {
        let parsed = overrides
            .iter()
            .map(|text| parse_override(text))
            .collect::<Result<Vec<_>, _>>()
            .map_err(anyhow::Error::new)?;
        let values = objective
            .resolve_params(&parsed)
            .map_err(anyhow::Error::new)?;
        // Before any run directory exists: a plugin that writes NaN on the
        // probe would otherwise fail at the first update, after one exists.
        refuse_non_finite_on_probe(&objective, &values)?;
        Ok(PluginObjective {
            given: objective.path().display().to_string(),
            objective,
            values,
        })
    }

    /// The plugin as a run records it.
    pub fn info(&self) -> ObjectiveInfo {
        ObjectiveInfo {
            name: self.objective.name().to_string(),
            version: self.objective.version().to_string(),
            path: self.objective.path().display().to_string(),
            given: self.given.clone(),
            sha256: self.objective.sha256(),
            outputs_sha256: crate::objective::behaviour_sha256(&self.objective),
            params: self.named_values(),
        }
    }

    /// (name, value) pairs, in table order.
    pub fn named_values(&self) -> Vec<(String, f64)> {
        self.objective
            .params()
            .iter()
            .map(|p| p.name.clone())
            .zip(self.values.iter().copied())
            .collect()
    }
}

impl ClipObjective for PluginObjective {
    fn name(&self) -> String {
        self.objective.label()
    }

    fn clip_range(&self) -> f64 {
        self.named_values()
            .into_iter()
            .find(|(n, _)| n == "eps")
            .map_or(DEFAULT_CLIP_RANGE, |(_, v)| v)
    }

    fn eval(
        &self,
        ratio: &[f32],
        adv: &[f32],
        loss: &mut [f32],
        dloss_dr: &mut [f32],
        active: &mut [u8],
    ) -> Result<(), StepError> {
        self.objective
            .eval(ratio, adv, &self.values, loss, dloss_dr, Some(active))
            .map_err(|e| match e {
                // A plugin's NaN/inf is a non-finite number like any other:
                // the trainer stops and saves the last good state.
                EvalError::NonFinite { .. } => StepError::non_finite(e.to_string()),
                other => StepError::Failed(anyhow::Error::new(other)),
            })
    }
}

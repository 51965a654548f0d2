//! A loaded objective plugin with resolved parameter values, as a
//! [`ClipObjective`] for the update.

use std::path::Path;

use super::objective::ClipObjective;
use super::update::NonFiniteMarker;
use crate::objective::{EvalError, Objective, parse_override};

/// Clip range used for the clip-fraction statistic when a plugin has no
/// parameter named `eps` (the paper's default).
pub const DEFAULT_CLIP_RANGE: f64 = 0.2;

pub struct PluginObjective {
    pub objective: Objective,
    /// In the plugin's table order.
    pub values: Vec<f64>,
}

impl PluginObjective {
    /// Loads the plugin and resolves `--param name=value` overrides; unknown
    /// names and out-of-range values are refused with the plugin's table.
    pub fn load(path: &Path, overrides: &[String]) -> anyhow::Result<PluginObjective> {
        let objective = Objective::load(path).map_err(anyhow::Error::new)?;
        let parsed = overrides
            .iter()
            .map(|text| parse_override(text))
            .collect::<Result<Vec<_>, _>>()
            .map_err(anyhow::Error::new)?;
        let values = objective
            .resolve_params(&parsed)
            .map_err(anyhow::Error::new)?;
        Ok(PluginObjective { objective, values })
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
    ) -> anyhow::Result<()> {
        self.objective
            .eval(ratio, adv, &self.values, loss, dloss_dr, Some(active))
            .map_err(|e| {
                // A plugin's NaN/inf is a non-finite number like any other:
                // the trainer stops and saves the last good state.
                let non_finite = matches!(e, EvalError::NonFinite { .. });
                let err = anyhow::Error::new(e);
                if non_finite {
                    err.context(NonFiniteMarker)
                } else {
                    err
                }
            })
    }
}

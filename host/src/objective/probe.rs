//! The fixed probe a plugin is run on before anyone relies on it: the
//! inputs its behaviour fingerprint hashes ([`super::behaviour_sha256`]),
//! and the load-time check that its outputs there are finite, so a plugin
//! that writes NaN is refused before a run directory exists rather than at
//! the first update (after a run directory and a checkpoint were written).

use super::{EvalError, Objective};

/// The probe's advantages: both signs, zero, and sizes either side of 1.
const ADVANTAGES: [f32; 7] = [-2.5, -1.0, -0.25, 0.0, 0.25, 1.0, 2.5];

/// Every (ratio, advantage) pair of the probe for one parameter set: a 0.01
/// grid over [0, 3], 1, and each clip border 1 +- p, 1/(1 +- p) and 1e-4
/// either side of it for every parameter value p, times [`ADVANTAGES`].
pub(super) fn probe_samples(params: &[f64]) -> (Vec<f32>, Vec<f32>) {
    let mut ratios: Vec<f32> = (0..=300).map(|i| i as f32 * 0.01).collect();
    ratios.push(1.0);
    for &p in params {
        let p = p as f32;
        for border in [1.0 + p, 1.0 - p, 1.0 / (1.0 + p), 1.0 / (1.0 - p)] {
            if border.is_finite() && border > 0.0 {
                ratios.extend([border - 1e-4, border, border + 1e-4]);
            }
        }
    }
    let mut ratio = Vec::with_capacity(ratios.len() * ADVANTAGES.len());
    let mut adv = Vec::with_capacity(ratio.capacity());
    for &a in &ADVANTAGES {
        for &r in &ratios {
            ratio.push(r);
            adv.push(a);
        }
    }
    (ratio, adv)
}

/// Refuses a plugin whose outputs on the probe, with the run's parameter
/// `values`, are not finite. Ratio 0 is left out: a ratio is exp(log-prob
/// difference) in training, never 0, and log-style objectives may rightly
/// diverge there. Any other refusal of the call (a status, unwritten
/// outputs) is left to the update, which reports it with the same text.
pub fn refuse_non_finite_on_probe(objective: &Objective, values: &[f64]) -> anyhow::Result<()> {
    let (ratio, adv): (Vec<f32>, Vec<f32>) = {
        let (ratio, adv) = probe_samples(values);
        ratio.into_iter().zip(adv).filter(|&(r, _)| r > 0.0).unzip()
    };
    match objective.eval_owned(&ratio, &adv, values) {
        Err(e @ EvalError::NonFinite { .. }) => {
            let params = objective
                .params()
                .iter()
                .zip(values)
                .map(|(p, v)| format!("{} = {v}", p.name))
                .collect::<Vec<_>>()
                .join(", ");
            let shown = if params.is_empty() {
                String::new()
            } else {
                format!(" with {params}")
            };
            anyhow::bail!(
                "{e}, on the load probe{shown}, before training: {} cannot train. Make its eval \
                 write finite loss and dloss_dratio for every ratio r > 0 and advantage, then \
                 see `host objective check {}` for this and its other checks",
                objective.path().display(),
                objective.path().display()
            )
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objective::locate::built_plugin;

    /// The load check must not refuse a correct objective: every built-in
    /// plugin, at its defaults and at the probe's other parameter sets.
    #[test]
    fn every_built_in_plugin_passes_the_load_probe() {
        for name in ["ppo", "alr", "ppo_alr", "ppos", "rb", "rb_alr", "dualclip"] {
            let path = built_plugin(name)
                .unwrap_or_else(|e| panic!("{e}: run cargo build --workspace --release first"));
            let objective = Objective::load(&path).unwrap();
            for params in crate::objective::check::parameter_sets(&objective) {
                if let Err(e) = refuse_non_finite_on_probe(&objective, &params) {
                    panic!("{name} at {params:?}: {e:#}");
                }
            }
        }
    }
}

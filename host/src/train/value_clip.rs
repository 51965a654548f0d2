//! The e of a run's clipped value loss (eq. 20): `ppo.value_clip`, or with
//! `ppo.value_clip_from = eps` the objective's own `eps` parameter, so that
//! a row trained at e = 0.05 clips its value at 0.05 as the paper's eq. 20
//! does, not at a fixed 0.2.

use anyhow::bail;

use super::config::{PpoConfig, ValueClipFrom};

/// `ppo` with `value_clip` the e its update uses; `params` are the
/// objective's (name, value) pairs, `objective` its name (for messages).
/// An objective without an `eps` parameter, or with a negative one, cannot
/// give the value clip: the error says which setting to use instead.
pub fn resolve(
    ppo: &PpoConfig,
    objective: &str,
    params: &[(String, f64)],
) -> anyhow::Result<PpoConfig> {
    let value_clip = match ppo.value_clip_from {
        ValueClipFrom::Fixed => ppo.value_clip,
        ValueClipFrom::Eps => match params.iter().find(|(name, _)| name == "eps") {
            Some(&(_, e)) if e.is_finite() && e >= 0.0 => e,
            Some(&(_, e)) => bail!(
                "`ppo.value_clip_from = eps` clips the value with the objective's eps, but \
                 `{objective}` has eps = {e}: give --param eps=E with E >= 0"
            ),
            None => {
                let names: Vec<&str> = params.iter().map(|(n, _)| n.as_str()).collect();
                bail!(
                    "`ppo.value_clip_from = eps` clips the value with the objective's `eps` \
                     parameter, but `{objective}` has none (its parameters: {}): set \
                     ppo.value_clip_from=fixed and the clip with ppo.value_clip",
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                )
            }
        },
    };
    Ok(PpoConfig {
        value_clip,
        ..ppo.clone()
    })
}

#[cfg(test)]
mod tests {
    use burn::tensor::{Tensor, TensorData};

    use super::*;
    use crate::train::config::Preset;
    use crate::train::objective::InlinePpoClip;
    use crate::train::returns::clipped_value_loss;
    use crate::train::update::minibatch_loss;
    use crate::train::update::tests::setup;

    fn eps(e: f64) -> Vec<(String, f64)> {
        vec![("alpha".into(), 0.3), ("eps".into(), e)]
    }

    /// The mean of eq. 20's per-sample loss (the host reference) at clip `e`.
    fn mean_value_loss(v: &[f32], old: &[f32], t: &[f32], e: f64) -> f64 {
        let sum: f64 = (0..v.len())
            .map(|i| f64::from(clipped_value_loss(v[i], old[i], t[i], e as f32)))
            .sum();
        sum / v.len() as f64
    }

    #[test]
    fn the_value_loss_clips_at_the_objectives_eps() {
        let (model, mut mb, dev) = setup(64, 5);
        // Old values spread around the network's, so that the clamp bites
        // at 0.05 and not everywhere at 0.5.
        let obs = Tensor::<2>::from_data(TensorData::new(mb.obs.clone(), [64, mb.obs_len]), &dev);
        let (_, v) = model.forward(obs);
        let v = v.into_data().try_into_vec::<f32>().unwrap();
        mb.old_values = v
            .iter()
            .enumerate()
            .map(|(i, &v)| v + 0.6 * ((i % 7) as f32 / 6.0 - 0.5))
            .collect();
        mb.targets = v
            .iter()
            .enumerate()
            .map(|(i, &v)| v - 0.8 * ((i % 5) as f32 / 4.0 - 0.5))
            .collect();
        let faithful = Preset::PaperFaithfulMlp.config().ppo;
        let objective = InlinePpoClip { eps: 0.2 };
        for e in [0.05, 0.5] {
            let ppo = resolve(&faithful, "alr", &eps(e)).unwrap();
            assert_eq!(ppo.value_clip, e);
            let (_, stats) = minibatch_loss(&model, &mb, &objective, &ppo, &dev).unwrap();
            let want = mean_value_loss(&v, &mb.old_values, &mb.targets, e);
            assert!(
                (stats.value_loss - want).abs() <= 1e-5 * (1.0 + want),
                "e = {e}: value loss {} vs {want}",
                stats.value_loss
            );
            // Not the loss of the fixed clip the preset's value_clip gives.
            let fixed = mean_value_loss(&v, &mb.old_values, &mb.targets, faithful.value_clip);
            assert!(
                (want - fixed).abs() > 1e-3,
                "e = {e} must bite: {want} vs {fixed}"
            );
        }
    }

    #[test]
    fn a_fixed_clip_ignores_eps_and_a_missing_eps_is_refused() {
        let fixed = Preset::PaperMlp.config().ppo;
        assert_eq!(resolve(&fixed, "alr", &eps(0.05)).unwrap(), fixed);
        let faithful = Preset::PaperFaithfulMlp.config().ppo;
        let err = resolve(&faithful, "mine", &[("beta".into(), 1.0)])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`mine` has none") && err.contains("beta"),
            "{err}"
        );
        assert!(err.contains("ppo.value_clip_from=fixed"), "{err}");
        let err = resolve(&faithful, "mine", &eps(-0.1))
            .unwrap_err()
            .to_string();
        assert!(err.contains("eps = -0.1"), "{err}");
    }
}

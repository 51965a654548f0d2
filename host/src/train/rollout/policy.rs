//! The network a rollout samples from: burn's inference copy of the model,
//! or its flat copy run by the fused learner's forward pass (the same
//! network, without a framework call per layer at every environment step).

use anyhow::bail;
use burn::module::Module;
use burn::tensor::Device;

use super::{ObsRows, infer_rows};
use crate::train::fused::net::{FlatMlp, Workspace};
use crate::train::model::ActorCritic;

pub enum Policy {
    // Boxed: burn's module is far larger than the flat copy.
    Burn(Box<ActorCritic>),
    Fused(FlatMlp),
}

impl Policy {
    /// The inference copy of `model`: flat when `fused` (MLP only).
    pub fn new(model: &ActorCritic, fused: bool) -> anyhow::Result<Policy> {
        Ok(if fused {
            Policy::Fused(FlatMlp::from_model(model)?)
        } else {
            Policy::Burn(Box::new(model.valid()))
        })
    }

    /// Logits (`A` per row) and values of the rows `rows` of `obs`.
    pub fn infer(
        &self,
        obs: &ObsRows,
        rows: std::ops::Range<usize>,
        obs_len: usize,
        dev: &Device,
    ) -> anyhow::Result<(Vec<f32>, Vec<f32>)> {
        match self {
            Policy::Burn(model) => infer_rows(model, obs, rows, obs_len, dev),
            Policy::Fused(net) => {
                if net.obs_len() != obs_len {
                    bail!(
                        "internal: observations of {obs_len} elements for a network of {}",
                        net.obs_len()
                    );
                }
                let n = rows.len();
                let x = obs.rows_f32(rows, obs_len);
                let mut ws = Workspace::default();
                net.forward(&x, n, &mut ws);
                let [logits, values] = ws.out;
                Ok((logits, values))
            }
        }
    }
}

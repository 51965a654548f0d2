//! What the update needs of a clipping objective: L and dL/dr per sample.
//!
//! The trainer uses plugins (`host::objective::Objective`) through this trait,
//! so the update and its tests do not depend on loading a shared library.

use abi::clip::{self, ClipParams};

use super::error::StepError;

/// A clipping objective evaluated on one minibatch.
pub trait ClipObjective {
    /// For messages.
    fn name(&self) -> String;
    /// The clip range e, used for the clip-fraction statistic mean(|r - 1| > e).
    fn clip_range(&self) -> f64;
    /// Fills `loss[i] = L(r_i, A_i)`, `dloss_dr[i] = dL/dr` and `active[i]`
    /// (1 where the clipping branch sets L). All slices have the same length.
    /// Non-finite outputs are a [`StepError::NonFinite`].
    fn eval(
        &self,
        ratio: &[f32],
        adv: &[f32],
        loss: &mut [f32],
        dloss_dr: &mut [f32],
        active: &mut [u8],
    ) -> Result<(), StepError>;
}

/// PPO's clip objective, L = min(r A, clip(r, 1 - e, 1 + e) A), compiled
/// into the host from the same formula the `ppo` plugin exports
/// ([`abi::clip::PPO`]). Used by the tests and the benchmarks as a
/// plugin-free baseline.
#[derive(Clone, Copy, Debug)]
pub struct InlinePpoClip {
    pub eps: f32,
}

impl ClipObjective for InlinePpoClip {
    fn name(&self) -> String {
        "inline-ppo".into()
    }

    fn clip_range(&self) -> f64 {
        f64::from(self.eps)
    }

    fn eval(
        &self,
        ratio: &[f32],
        adv: &[f32],
        loss: &mut [f32],
        dloss_dr: &mut [f32],
        active: &mut [u8],
    ) -> Result<(), StepError> {
        let params = ClipParams::new(f64::from(self.eps), 0.0);
        for i in 0..ratio.len() {
            let s = clip::PPO.sample(&params, ratio[i], adv[i]);
            loss[i] = s.loss;
            dloss_dr[i] = s.dloss_dratio;
            active[i] = u8::from(s.active);
        }
        Ok(())
    }
}

//! What the update needs of a clipping objective: L and dL/dr per sample.
//!
//! The trainer uses plugins (`host::objective::Objective`) through this trait,
//! so the update and its tests do not depend on loading a shared library.

/// A clipping objective evaluated on one minibatch.
pub trait ClipObjective {
    /// For messages.
    fn name(&self) -> String;
    /// The clip range e, used for the clip-fraction statistic mean(|r - 1| > e).
    fn clip_range(&self) -> f64;
    /// Fills `loss[i] = L(r_i, A_i)`, `dloss_dr[i] = dL/dr` and `active[i]`
    /// (1 where the clipping branch sets L). All slices have the same length.
    /// Non-finite outputs are an error.
    fn eval(
        &self,
        ratio: &[f32],
        adv: &[f32],
        loss: &mut [f32],
        dloss_dr: &mut [f32],
        active: &mut [u8],
    ) -> anyhow::Result<()>;
}

/// PPO's clip objective, L = min(r A, clip(r, 1 - e, 1 + e) A), written
/// inline with the branch conventions of `spec/objectives.md`. Used by the
/// tests and the training benchmark as a plugin-free baseline.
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
    ) -> anyhow::Result<()> {
        let e = self.eps;
        for i in 0..ratio.len() {
            let (r, a) = (ratio[i], adv[i]);
            let (l, g, act) = if a == 0.0 {
                (0.0, 0.0, 0)
            } else if a > 0.0 && r > 1.0 + e {
                ((1.0 + e) * a, 0.0, 1)
            } else if a < 0.0 && r < 1.0 - e {
                ((1.0 - e) * a, 0.0, 1)
            } else {
                (r * a, a, 0)
            };
            loss[i] = l;
            dloss_dr[i] = g;
            active[i] = act;
        }
        Ok(())
    }
}

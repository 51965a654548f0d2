//! The built-in policies every subcommand plays: one place, so `render`
//! and `record` show the very episodes `rollout` measures.

use clap::ValueEnum;
use env_multiwalker::consts::{ACT_DIM, OBS_DIM};
use env_multiwalker::gait;
use env_multiwalker::rng::NumpyRng;

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum PolicyKind {
    /// i.i.d. uniform actions in [-1, 1]^4.
    Random,
    /// All zeros (free joints).
    Zero,
    /// The scripted gait of `env_multiwalker::gait` (as gait.py on the reference).
    Gait,
}

/// The policy's own random stream for a run on `seed`, apart from the
/// environments' streams.
pub fn stream(seed: u64) -> NumpyRng {
    NumpyRng::new(seed ^ 0x9e37_79b9_7f4a_7c15)
}

/// Fills `actions` (4 per agent, agents in order); `observe(agent)` gives
/// the agent's 31 observation floats and its environment's step within the
/// episode (the gait's clock). `random` draws from `rng` in action order.
pub fn act(
    kind: PolicyKind,
    rng: &mut NumpyRng,
    actions: &mut [f32],
    mut observe: impl FnMut(usize) -> ([f32; OBS_DIM], u32),
) {
    match kind {
        PolicyKind::Random => {
            for a in actions {
                *a = rng.uniform(-1.0, 1.0) as f32;
            }
        }
        PolicyKind::Zero => actions.fill(0.0),
        PolicyKind::Gait => {
            for (agent, act) in actions.chunks_exact_mut(ACT_DIM).enumerate() {
                let (obs, t) = observe(agent);
                act.copy_from_slice(&gait::action(&obs, t));
            }
        }
    }
}

//! The PPO clip objective as a cliplab plugin (`libppo.so`).
//!
//! L(r, A) = min(U(r) A, F(r) A), the surrogate the trainer maximises, with
//! U(r) = r; F(r) = 1 - e below the clip range, r inside, 1 + e above.
//!
//! Computed by the closed-form branches of `abi::clip` (A == 0 gives 0; the
//! inner branch holds on the closed range, borders compared in f32), with
//! parameters `eps` (default 0.2, in (0, 1)).
//! The definitions are in `docs/spec/objectives.md`.

use abi::clip::{ClipParams, PPO, Sample};

#[inline(always)]
fn sample(r: f32, advantage: f32, params: &ClipParams) -> Sample {
    PPO.sample(params, r, advantage)
}

abi::export_objective! {
    name: "ppo",
    description: "PPO (Schulman et al. 2017): L = min(r A, clip(r, 1-e, 1+e) A). Parameters: eps.",
    params: [abi::sdk::EPS],
    prepare: ClipParams::from_params,
    sample: sample,
}

//! The PPO+ALR clip objective as a cliplab plugin (`libppo_alr.so`).
//!
//! L(r, A) = min(U(r) A, F(r) A), the surrogate the trainer maximises, with
//! U(r) = f(r) (not r: the paper's eq. 25 leaves this open; with U = f(r) this is exactly PPO's clip applied to f(r), smooth at r = 1); F(r) = 1 - e below, f(r) inside, 1 + e above.
//!
//! Computed by the closed-form branches of `abi::clip` (A == 0 gives 0; the
//! inner branch holds on the closed range, borders compared in f32), with
//! parameters `eps` (default 0.2, in (0, 1)).
//! The definitions are in `docs/spec/objectives.md`.

use abi::clip::{ClipParams, PPO_ALR, Sample};

#[inline(always)]
fn sample(r: f32, advantage: f32, params: &ClipParams) -> Sample {
    PPO_ALR.sample(params, r, advantage)
}

abi::export_objective! {
    name: "ppo_alr",
    description: "PPO+ALR: PPO's clip applied to the activated ratio f(r) = e/tanh(e) tanh(r-1) + 1; the unclipped term is U = f(r), as in PPO-ALR (the paper leaves this open). Parameters: eps.",
    params: [abi::sdk::EPS],
    prepare: ClipParams::from_params,
    sample: sample,
}

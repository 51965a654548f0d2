//! The PPOS clip objective as a cliplab plugin (`libppos.so`).
//!
//! L(r, A) = min(U(r) A, F(r) A), the surrogate the trainer maximises, with
//! U(r) = r; F(r) = -a tanh(r-1) + 1 - e - a tanh(e) below, r inside, -a tanh(r-1) + 1 + e + a tanh(e) above.
//!
//! Computed by the closed-form branches of `abi::clip` (A == 0 gives 0; the
//! inner branch holds on the closed range, borders compared in f32), with
//! parameters `eps` (default 0.2, in (0, 1)) and `alpha` (default 0.3, in (0, 10]).
//! The definitions are in `docs/spec/objectives.md`.

use abi::clip::{ClipParams, PPOS, Sample};

#[inline(always)]
fn sample(r: f32, advantage: f32, params: &ClipParams) -> Sample {
    PPOS.sample(params, r, advantage)
}

abi::export_objective! {
    name: "ppos",
    description: "PPOS, tanh rollback (Zhu & Rosendo, as stated in the PPO-ALR paper): U = r, F = -a tanh(r-1) + 1 -/+ (e + a tanh e) outside [1-e, 1+e]. Parameters: eps, alpha.",
    params: [abi::sdk::EPS, abi::sdk::ALPHA],
    prepare: ClipParams::from_params,
    sample: sample,
}

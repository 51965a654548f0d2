//! The PPO-ALR clip objective as a cliplab plugin (`libalr.so`).
//!
//! L(r, A) = min(U(r) A, F(r) A), the surrogate the trainer maximises, with
//! U(r) = f(r) = k tanh(r-1) + 1 with k = e / tanh(e); F(r) = f(r) inside, PPOS's -a tanh(r-1) + 1 -/+ (e + a tanh e) outside.
//!
//! Computed by the closed-form branches of `abi::clip` (A == 0 gives 0; the
//! inner branch holds on the closed range, borders compared in f32), with
//! parameters `eps` (default 0.2, in (0, 1)) and `alpha` (default 0.3, in (0, 10]).
//! The definitions are in `docs/spec/objectives.md`.

use abi::clip::{ALR, ClipParams, Sample};

#[inline(always)]
fn sample(r: f32, advantage: f32, params: &ClipParams) -> Sample {
    ALR.sample(params, r, advantage)
}

abi::export_objective! {
    name: "alr",
    description: "PPO-ALR (activated likelihood ratio): U = f(r) = e/tanh(e) tanh(r-1) + 1, F = f(r) inside [1-e, 1+e] and PPOS's tanh rollback outside. Parameters: eps, alpha.",
    params: [abi::sdk::EPS, abi::sdk::ALPHA],
    prepare: ClipParams::from_params,
    sample: sample,
}

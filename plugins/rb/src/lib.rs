//! The PPO-RB clip objective as a cliplab plugin (`librb.so`).
//!
//! L(r, A) = min(U(r) A, F(r) A), the surrogate the trainer maximises, with
//! U(r) = r; F(r) = -a r + (1+a)(1-e) below, r inside, -a r + (1+a)(1+e) above.
//!
//! Computed by the closed-form branches of `abi::clip` (A == 0 gives 0; the
//! inner branch holds on the closed range, borders compared in f32), with
//! parameters `eps` (default 0.2, in (0, 1)) and `alpha` (default 0.3, in (0, 10]).
//! The definitions are in `docs/spec/objectives.md`.

use abi::clip::{ClipParams, RB, Sample};

#[inline(always)]
fn sample(r: f32, advantage: f32, params: &ClipParams) -> Sample {
    RB.sample(params, r, advantage)
}

abi::export_objective! {
    name: "rb",
    description: "PPO-RB, rollback clipping (Wang, He, Tan 2019): U = r, F = -a r + (1+a)(1-e) below and -a r + (1+a)(1+e) above [1-e, 1+e]. Parameters: eps, alpha.",
    params: [abi::sdk::EPS, abi::sdk::ALPHA],
    prepare: ClipParams::from_params,
    sample: sample,
}

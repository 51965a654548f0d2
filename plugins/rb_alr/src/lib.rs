//! The PPO-RB+ALR clip objective as a cliplab plugin (`librb_alr.so`).
//!
//! L(r, A) = min(U(r) A, F(r) A), the surrogate the trainer maximises, with
//! U(r) = f(r) (not r: the paper's eq. 26 leaves this open; U = f(r) keeps the objective smooth at r = 1, as in PPO-ALR); F(r) = -a r + (1+a)(1-e) below, f(r) inside, -a r + (1+a)(1+e) above.
//!
//! Computed by the closed-form branches of `abi::clip` (A == 0 gives 0; the
//! inner branch holds on the closed range, borders compared in f32), with
//! parameters `eps` (default 0.2, in (0, 1)) and `alpha` (default 0.3, in (0, 10]).
//! The definitions are in `docs/spec/objectives.md`.

use abi::clip::{ClipParams, RB_ALR, Sample};

#[inline(always)]
fn sample(r: f32, advantage: f32, params: &ClipParams) -> Sample {
    RB_ALR.sample(params, r, advantage)
}

abi::export_objective! {
    name: "rb_alr",
    description: "PPO-RB+ALR: PPO-RB's rollback applied to the activated ratio f(r) = e/tanh(e) tanh(r-1) + 1; the unclipped term is U = f(r), as in PPO-ALR (the paper leaves this open). Parameters: eps, alpha.",
    params: [abi::sdk::EPS, abi::sdk::ALPHA],
    prepare: ClipParams::from_params,
    sample: sample,
}

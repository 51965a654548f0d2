//! Test fixture (not an objective, never installed): PPO, except that a
//! negative ratio makes the per-sample function panic. The tests load it to
//! prove that the SDK's generated `eval` catches the panic and returns
//! `CLIPLAB_STATUS_PANIC` with the message, and that the host survives.
//! A panic needs Rust and the SDK, so this fixture is a workspace crate rather
//! than C built by the tests.

use abi::clip::{ClipParams, PPO, Sample};

fn sample(r: f32, advantage: f32, params: &ClipParams) -> Sample {
    if r < 0.0 {
        panic!("fixture_panic: ratio {r} is negative");
    }
    PPO.sample(params, r, advantage)
}

abi::export_objective! {
    name: "fixture_panic",
    description: "Test fixture: PPO that panics for a negative ratio.",
    params: [abi::sdk::EPS],
    prepare: ClipParams::from_params,
    sample: sample,
}

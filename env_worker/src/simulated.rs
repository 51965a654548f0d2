//! `--no-env`: the transport benchmark's stand-in for environment work, a
//! busy wait and optionally a payload-sized write, so the benchmark measures
//! the transport alone.

use std::time::{Duration, Instant};

use super::SimulatedWrite;

/// What a `--no-env` worker does in place of stepping (the transport
/// benchmark's stand-in for environment work).
pub(super) struct SimulatedWork {
    pub(super) busy: Duration,
    pub(super) write: Option<SimulatedWrite>,
    /// The target of `SimulatedWrite::Private`.
    pub(super) scratch: Vec<u8>,
}

impl SimulatedWork {
    /// Keeps this thread busy (as stepping would: a spin on the clock, not a
    /// sleep, so the core stays in use), then writes if asked to.
    pub(super) fn run(&mut self, payload: &mut [u8], seq: u64) {
        let started = Instant::now();
        while started.elapsed() < self.busy {
            std::hint::spin_loop();
        }
        match self.write {
            Some(SimulatedWrite::Payload) => payload.fill(seq as u8),
            Some(SimulatedWrite::Private) => {
                self.scratch.resize(payload.len(), 0);
                self.scratch.fill(seq as u8);
                std::hint::black_box(&self.scratch);
            }
            None => {}
        }
    }
}

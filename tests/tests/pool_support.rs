//! Helpers shared by the pool tests (included with `#[path]`; on its own this
//! file is an empty test crate).
#![allow(dead_code)]

use std::time::{Duration, Instant};

use env_pistonball::config::{Config, ObsMode};
use host::vecenv::StepView;

/// A run name unique to this test process and test.
pub fn run_name(test: &str) -> String {
    format!("t{}-{test}", std::process::id())
}

/// A small, fast config whose episodes end within a few steps.
pub fn small_config(mode: ObsMode) -> Config {
    Config {
        n_pistons: 3,
        continuous: false,
        max_cycles: 9,
        obs_mode: mode,
        ..Config::default()
    }
}

/// Deterministic discrete actions (0, 1, 2) for step `t`.
pub fn actions(n: usize, t: usize) -> Vec<f32> {
    (0..n)
        .map(|i| {
            let x = (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ (t as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            ((x >> 33) % 3) as f32
        })
        .collect()
}

/// One step's data, copied out of a view (environment order).
#[derive(Clone, Debug, PartialEq)]
pub struct Owned {
    pub obs: Vec<u8>,
    pub final_obs: Vec<u8>,
    pub reward_bits: Vec<u32>,
    pub terminated: Vec<u8>,
    pub truncated: Vec<u8>,
    pub episodes: Vec<host::vecenv::EpisodeEnd>,
}

impl Owned {
    /// Copies a view; `final_obs` only where an episode ended (elsewhere it
    /// is unspecified), zeros elsewhere.
    pub fn from_view(view: &StepView<'_>, env_obs_bytes: usize) -> Owned {
        Self::from_view_at(view, env_obs_bytes, 0)
    }

    /// As `from_view`, for a view whose chunks start at `first_env` (a
    /// group's step).
    pub fn from_view_at(view: &StepView<'_>, env_obs_bytes: usize, first_env: usize) -> Owned {
        let mut out = Owned {
            obs: Vec::new(),
            final_obs: Vec::new(),
            reward_bits: Vec::new(),
            terminated: Vec::new(),
            truncated: Vec::new(),
            episodes: view.episodes.clone(),
        };
        let mut next_env = first_env;
        for chunk in &view.chunks {
            assert_eq!(
                chunk.first_env, next_env,
                "chunks must cover the envs in order"
            );
            next_env += chunk.n_envs;
            out.obs.extend_from_slice(chunk.obs);
            out.reward_bits
                .extend(chunk.rewards.iter().map(|r| r.to_bits()));
            out.terminated.extend_from_slice(chunk.terminated);
            out.truncated.extend_from_slice(chunk.truncated);
            for e in 0..chunk.n_envs {
                let part = &chunk.final_obs[e * env_obs_bytes..(e + 1) * env_obs_bytes];
                if chunk.terminated[e] != 0 || chunk.truncated[e] != 0 {
                    out.final_obs.extend_from_slice(part);
                } else {
                    out.final_obs.extend(std::iter::repeat_n(0, env_obs_bytes));
                }
            }
        }
        out
    }

    /// Appends the next environments' data (a later group's step).
    pub fn append(&mut self, other: Owned) {
        self.obs.extend(other.obs);
        self.final_obs.extend(other.final_obs);
        self.reward_bits.extend(other.reward_bits);
        self.terminated.extend(other.terminated);
        self.truncated.extend(other.truncated);
        self.episodes.extend(other.episodes);
    }
}

/// Asserts that nothing of the run is left: no root folder, no /dev/shm files.
pub fn assert_run_clean(run: &str) {
    let root = abi::wire::run_root(run);
    assert!(
        !root.exists(),
        "run folder {} is left behind",
        root.display()
    );
    let files = abi::wire::run_shm_files(run);
    assert!(
        files.is_empty(),
        "shared-memory files left behind: {files:?}"
    );
}

/// True while `pid` exists and is not a zombie.
pub fn running(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => {
            let state = stat
                .rsplit(')')
                .next()
                .and_then(|s| s.split_whitespace().next());
            !matches!(state, Some("Z") | Some("X") | None)
        }
        Err(_) => false,
    }
}

/// Waits (sleeping in short slices) until none of `pids` runs; returns how long it took.
pub fn wait_gone(pids: &[u32], limit: Duration) -> Option<Duration> {
    let started = Instant::now();
    while started.elapsed() < limit {
        if pids.iter().all(|&p| !running(p)) {
            return Some(started.elapsed());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}

pub fn signal(pid: u32, sig: i32) {
    // SAFETY: kill(2) on a worker pid this test owns.
    let rc = unsafe { libc::kill(pid as i32, sig) };
    assert_eq!(rc, 0, "kill({pid}, {sig}) failed");
}

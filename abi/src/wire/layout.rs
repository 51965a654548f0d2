//! The bytes of the wire: limits, the request and reply headers, and the
//! layout of a step reply's payload. Both sides read and write exactly these.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::*;

use super::error::{WireError, wire_err};

/// Bumped on every incompatible change of a type or layout in this module.
pub const PROTOCOL_VERSION: u32 = 2;
/// Environments one worker may hold (the size of [`ReplyHeader::envs`]).
pub const MAX_ENVS_PER_WORKER: usize = 64;
/// Workers one run may have (bounds the `wake-host` event service).
pub const MAX_WORKERS: usize = 64;
/// Alignment of every payload; the step layout relies on it for `f32`s.
pub const PAYLOAD_ALIGN: usize = 8;
/// A hello carries the worker's announcement and config; this bounds its size.
pub const MAX_HELLO_BYTES: usize = 16 * 1024;

/// What the host asks of a worker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum RequestKind {
    /// "Announce yourself": the worker answers with a [`ReplyKind::Hello`].
    /// Empty payload. The host repeats it until the hello arrives, because
    /// the first message to a restarted worker can land on a stale connection.
    Hello = 1,
    /// Reset every environment. Payload: one little-endian `u64` seed per
    /// environment of the worker. The worker (re)builds its batch when the
    /// seeds differ from the ones it holds, then resets it. Answered with a
    /// [`ReplyKind::Step`].
    Reset = 2,
    /// Step every environment. Payload: `n_envs * n_agents * F` `f32`
    /// actions, env-major then agent-major, where `F` is the floats of one
    /// agent's action (1 for a discrete index, the dimension of a box; see
    /// [`super::AnnouncedActions::floats`]); native endianness, aligned.
    /// Answered with a [`ReplyKind::Step`].
    Step = 3,
    /// Exit. Empty payload, no answer.
    Shutdown = 4,
}

impl RequestKind {
    pub fn from_u32(v: u32) -> Option<Self> {
        match v {
            1 => Some(Self::Hello),
            2 => Some(Self::Reset),
            3 => Some(Self::Step),
            4 => Some(Self::Shutdown),
            _ => None,
        }
    }
}

/// What a worker sends back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum ReplyKind {
    /// Identity and environment; payload: [`super::hello_payload`].
    Hello = 1,
    /// Results of a reset or step; payload laid out by [`StepLayout`].
    Step = 2,
    /// The request failed; payload: the message as UTF-8.
    Error = 3,
}

impl ReplyKind {
    pub fn from_u32(v: u32) -> Option<Self> {
        match v {
            1 => Some(Self::Hello),
            2 => Some(Self::Step),
            3 => Some(Self::Error),
            _ => None,
        }
    }
}

/// Element type of the observation bytes, as carried on the wire.
pub const OBS_DTYPE_U8: u32 = crate::ObsDtype::U8.code();
/// Little-endian `f32` features.
pub const OBS_DTYPE_F32: u32 = crate::ObsDtype::F32.code();

/// Header of a host-to-worker request.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable, ZeroCopySend)]
#[type_name("cliplab::wire::RequestHeader")]
#[repr(C)]
pub struct RequestHeader {
    pub protocol_version: u32,
    /// A [`RequestKind`] as `u32`.
    pub kind: u32,
    /// Increases by one per request to this worker; the reply echoes it, so
    /// the host can drop stale replies.
    pub seq: u64,
    /// The host's process id: the worker exits when it disappears.
    pub host_pid: u32,
    pub worker_id: u32,
    /// Bytes of payload that are meaningful.
    pub payload_len: u64,
}

/// Per-environment status in a step reply.
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[type_name("cliplab::wire::EnvStatus")]
#[repr(C)]
pub struct EnvStatus {
    /// Steps taken in the episode now running (0 right after a reset).
    pub running_length: u32,
    /// Mean over agents of the rewards summed over the running episode.
    pub running_ret: f32,
    /// 1 if an episode ended in this step; the `ended_*` fields describe it.
    pub ended: u32,
    pub ended_length: u32,
    pub ended_ret: f32,
    /// 1 if the ended episode reached the goal.
    pub ended_success: u32,
}

/// Header of a worker-to-host reply.
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[type_name("cliplab::wire::ReplyHeader")]
#[repr(C)]
pub struct ReplyHeader {
    pub protocol_version: u32,
    /// A [`ReplyKind`] as `u32`.
    pub kind: u32,
    /// The `seq` of the request this answers (0 for an unsolicited hello).
    pub seq: u64,
    /// Fingerprint of the worker's environment config.
    pub config_fingerprint: u64,
    /// Nanoseconds the worker spent in the environment for this request.
    pub env_ns: u64,
    /// Bytes of payload that are meaningful.
    pub payload_len: u64,
    pub worker_id: u32,
    pub pid: u32,
    pub n_envs: u32,
    pub n_agents: u32,
    /// [`OBS_DTYPE_U8`] or [`OBS_DTYPE_F32`].
    pub obs_dtype: u32,
    pub obs_bytes_per_agent: u32,
    /// Valid for the first `n_envs` entries of a step reply.
    pub envs: [EnvStatus; MAX_ENVS_PER_WORKER],
}

impl Default for ReplyHeader {
    fn default() -> Self {
        Self::zeroed()
    }
}

/// Where each part of a step reply's payload lies. All arrays are env-major
/// (`env * n_agents + agent`), in this order:
///
/// | part        | type | count                  | offset            |
/// |-------------|------|------------------------|-------------------|
/// | rewards     | f32  | n_envs * n_agents      | 0                 |
/// | terminated  | u8   | n_envs                 | after rewards     |
/// | truncated   | u8   | n_envs                 | after terminated  |
/// | obs         | u8   | n_envs * n_agents * B  | rounded up to 8   |
/// | final_obs   | u8   | n_envs * n_agents * B  | right after obs   |
///
/// `B` is the observation size of one agent in bytes. Rewards come first so
/// that they sit at the payload's 8-byte aligned start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepLayout {
    pub n_envs: usize,
    pub n_agents: usize,
    pub obs_bytes_per_agent: usize,
}

/// The parts of a step payload, borrowed mutably (what the server fills).
pub struct StepPartsMut<'a> {
    pub rewards: &'a mut [f32],
    pub terminated: &'a mut [u8],
    pub truncated: &'a mut [u8],
    pub obs: &'a mut [u8],
    pub final_obs: &'a mut [u8],
}

/// The parts of a step payload, borrowed (what the host reads in place).
#[derive(Clone, Copy, Debug)]
pub struct StepParts<'a> {
    pub rewards: &'a [f32],
    pub terminated: &'a [u8],
    pub truncated: &'a [u8],
    pub obs: &'a [u8],
    pub final_obs: &'a [u8],
}

impl StepLayout {
    fn rewards_len(&self) -> usize {
        self.n_envs * self.n_agents * 4
    }
    fn flags_end(&self) -> usize {
        self.rewards_len() + 2 * self.n_envs
    }
    fn obs_offset(&self) -> usize {
        self.flags_end().div_ceil(PAYLOAD_ALIGN) * PAYLOAD_ALIGN
    }
    /// Bytes of one environment batch's observations.
    pub fn obs_len(&self) -> usize {
        self.n_envs * self.n_agents * self.obs_bytes_per_agent
    }
    /// Total payload bytes.
    pub fn total_len(&self) -> usize {
        self.obs_offset() + 2 * self.obs_len()
    }

    /// Splits a payload of at least [`Self::total_len`] bytes that starts at
    /// an address aligned to 4 (iceoryx2 payloads are aligned to
    /// [`PAYLOAD_ALIGN`]).
    pub fn split_mut<'a>(&self, payload: &'a mut [u8]) -> Result<StepPartsMut<'a>, WireError> {
        self.check_len(payload.len())?;
        let (rewards, rest) = payload.split_at_mut(self.rewards_len());
        let (terminated, rest) = rest.split_at_mut(self.n_envs);
        let (truncated, rest) = rest.split_at_mut(self.n_envs);
        let rest = &mut rest[self.obs_offset() - self.flags_end()..];
        let (obs, rest) = rest.split_at_mut(self.obs_len());
        let final_obs = &mut rest[..self.obs_len()];
        let rewards = bytemuck::try_cast_slice_mut(rewards)
            .map_err(|e| wire_err("step payload is not aligned for f32 rewards", e))?;
        Ok(StepPartsMut {
            rewards,
            terminated,
            truncated,
            obs,
            final_obs,
        })
    }

    /// Read-only counterpart of [`Self::split_mut`].
    pub fn split<'a>(&self, payload: &'a [u8]) -> Result<StepParts<'a>, WireError> {
        self.check_len(payload.len())?;
        let (rewards, rest) = payload.split_at(self.rewards_len());
        let (terminated, rest) = rest.split_at(self.n_envs);
        let (truncated, rest) = rest.split_at(self.n_envs);
        let rest = &rest[self.obs_offset() - self.flags_end()..];
        let (obs, rest) = rest.split_at(self.obs_len());
        let final_obs = &rest[..self.obs_len()];
        let rewards = bytemuck::try_cast_slice(rewards)
            .map_err(|e| wire_err("step payload is not aligned for f32 rewards", e))?;
        Ok(StepParts {
            rewards,
            terminated,
            truncated,
            obs,
            final_obs,
        })
    }

    fn check_len(&self, len: usize) -> Result<(), WireError> {
        if len < self.total_len() {
            return Err(WireError(format!(
                "step payload has {len} bytes, the layout needs {} ({} envs x {} agents x {} obs bytes)",
                self.total_len(),
                self.n_envs,
                self.n_agents,
                self.obs_bytes_per_agent
            )));
        }
        Ok(())
    }
}

/// Bytes of a request payload for a worker with `n_envs` environments:
/// room for its seeds and for the largest step the wire allows
/// ([`super::MAX_AGENTS`] agents of [`super::MAX_ACTION_DIM`] floats), since
/// the host opens a worker's request service before the hello tells it the
/// environment's shape.
pub fn request_payload_capacity(n_envs: usize) -> usize {
    (n_envs * 8).max(n_envs * super::MAX_AGENTS * super::MAX_ACTION_DIM * 4)
}

/// Bytes a worker's reply publisher must be able to loan.
pub fn reply_payload_capacity(layout: &StepLayout) -> usize {
    layout.total_len().max(MAX_HELLO_BYTES)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_layout_parts_do_not_overlap_and_fit() {
        let layout = StepLayout {
            n_envs: 3,
            n_agents: 5,
            obs_bytes_per_agent: 7,
        };
        let mut buf = vec![0u64; layout.total_len().div_ceil(8)];
        let bytes: &mut [u8] = bytemuck::cast_slice_mut(&mut buf);
        let parts = layout.split_mut(bytes).unwrap();
        parts.rewards.fill(1.5);
        parts.terminated.fill(2);
        parts.truncated.fill(3);
        parts.obs.fill(4);
        parts.final_obs.fill(5);
        let parts = layout.split(bytes).unwrap();
        assert_eq!(parts.rewards, &[1.5; 15]);
        assert_eq!(parts.terminated, &[2; 3]);
        assert_eq!(parts.truncated, &[3; 3]);
        assert_eq!(parts.obs, &[4; 105][..]);
        assert_eq!(parts.final_obs, &[5; 105][..]);
        assert_eq!(layout.obs_offset() % PAYLOAD_ALIGN, 0);
    }

    #[test]
    fn short_payload_is_an_error() {
        let layout = StepLayout {
            n_envs: 2,
            n_agents: 2,
            obs_bytes_per_agent: 4,
        };
        let buf = vec![0u8; layout.total_len() - 1];
        assert!(layout.split(&buf).is_err());
    }

    #[test]
    fn header_sizes_are_stable() {
        assert_eq!(core::mem::size_of::<RequestHeader>(), 32);
        assert_eq!(core::mem::size_of::<EnvStatus>(), 24);
        assert_eq!(
            core::mem::size_of::<ReplyHeader>(),
            64 + 24 * MAX_ENVS_PER_WORKER
        );
    }
}

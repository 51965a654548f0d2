//! What a worker tells the host about its environments in its hello: the
//! agent count, one agent's observation (shape and element type), one
//! agent's action space (discrete or a box), and the episode limit.
//!
//! The host builds its view of the environments from this announcement
//! alone, so a new environment needs no change to the host: a worker that
//! announces itself correctly is trained like Pistonball.
//!
//! A hello's payload is the [`Announcement`] (its bytes, as laid out here),
//! followed by the worker's environment config as UTF-8 TOML (shown in the
//! host's errors; its fingerprint is in the reply header).

use bytemuck::{Pod, Zeroable};

use super::error::WireError;
use crate::ObsDtype;

/// Dimensions an observation shape may have.
pub const MAX_OBS_RANK: usize = 4;
/// Floats a continuous action of one agent may have.
pub const MAX_ACTION_DIM: usize = 16;
/// Agents one environment may have.
pub const MAX_AGENTS: usize = 64;
/// Bytes of the environment's name (UTF-8, zero-padded).
pub const NAME_BYTES: usize = 32;

/// [`Announcement::action_kind`] of a discrete action space.
pub const ACTION_DISCRETE: u32 = 1;
/// [`Announcement::action_kind`] of a continuous box.
pub const ACTION_CONTINUOUS: u32 = 2;

/// The environment a worker serves, as its hello carries it (fixed size,
/// no padding, native endianness: both processes run on one machine).
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Announcement {
    /// Agents in each environment; every per-agent array is env-major.
    pub n_agents: u32,
    /// `ObsDtype::code` of the observation's elements.
    pub obs_dtype: u32,
    /// Dimensions of one agent's observation (1 to [`MAX_OBS_RANK`]).
    pub obs_rank: u32,
    /// The first `obs_rank` entries: the shape, outermost first (e.g.
    /// `[4, 64, 64]` for stacked frames, `[F]` for features).
    pub obs_shape: [u32; MAX_OBS_RANK],
    /// [`ACTION_DISCRETE`] or [`ACTION_CONTINUOUS`].
    pub action_kind: u32,
    /// The number of discrete actions, or the continuous action's dimension.
    pub action_size: u32,
    /// Longest episode, in steps (the environment truncates there); 0 if
    /// the environment has no limit.
    pub max_episode_steps: u32,
    /// A continuous action's box: the first `action_size` entries are each
    /// coordinate's bounds. The worker clips executed actions to them; the
    /// host's policy learns from its unclipped draws.
    pub action_low: [f32; MAX_ACTION_DIM],
    pub action_high: [f32; MAX_ACTION_DIM],
    /// The environment's name, e.g. `pistonball`, zero-padded.
    pub name: [u8; NAME_BYTES],
}

/// One agent's action space, as announced.
#[derive(Clone, Debug, PartialEq)]
pub enum AnnouncedActions {
    /// One of `n` actions, sent as the index in one `f32`.
    Discrete { n: usize },
    /// A box, one `f32` per coordinate.
    Continuous { low: Vec<f32>, high: Vec<f32> },
}

impl AnnouncedActions {
    /// `f32`s one agent's action takes in a step request.
    pub fn floats(&self) -> usize {
        match self {
            AnnouncedActions::Discrete { .. } => 1,
            AnnouncedActions::Continuous { low, .. } => low.len(),
        }
    }
}

impl std::fmt::Display for AnnouncedActions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AnnouncedActions::Discrete { n } => write!(f, "{n} discrete actions"),
            AnnouncedActions::Continuous { low, high } => {
                write!(f, "a continuous box of {} in ", low.len())?;
                let bounds: Vec<String> = low
                    .iter()
                    .zip(high)
                    .map(|(l, h)| format!("[{l}, {h}]"))
                    .collect();
                write!(f, "{}", bounds.join(" x "))
            }
        }
    }
}

impl Announcement {
    /// The announcement of an environment with these properties; refuses
    /// what the wire cannot carry.
    pub fn new(
        name: &str,
        n_agents: usize,
        obs_shape: &[usize],
        obs_dtype: ObsDtype,
        actions: &AnnouncedActions,
        max_episode_steps: usize,
    ) -> Result<Announcement, WireError> {
        let mut a = Announcement::zeroed();
        if name.len() > NAME_BYTES {
            return Err(WireError(format!(
                "the environment name {name:?} is longer than {NAME_BYTES} bytes"
            )));
        }
        a.name[..name.len()].copy_from_slice(name.as_bytes());
        if n_agents == 0 || n_agents > MAX_AGENTS {
            return Err(WireError(format!(
                "{n_agents} agents per environment: the wire carries 1 to {MAX_AGENTS}"
            )));
        }
        a.n_agents = n_agents as u32;
        if obs_shape.is_empty() || obs_shape.len() > MAX_OBS_RANK || obs_shape.contains(&0) {
            return Err(WireError(format!(
                "observation shape {obs_shape:?}: the wire carries 1 to {MAX_OBS_RANK} dimensions, none 0"
            )));
        }
        a.obs_rank = obs_shape.len() as u32;
        for (slot, &d) in a.obs_shape.iter_mut().zip(obs_shape) {
            *slot = u32::try_from(d)
                .map_err(|_| WireError(format!("observation dimension {d} is too large")))?;
        }
        a.obs_dtype = obs_dtype.code();
        match actions {
            AnnouncedActions::Discrete { n } => {
                if *n < 2 {
                    return Err(WireError(format!(
                        "{n} discrete actions: a policy needs at least 2"
                    )));
                }
                a.action_kind = ACTION_DISCRETE;
                a.action_size = *n as u32;
            }
            AnnouncedActions::Continuous { low, high } => {
                let dim = low.len();
                if dim == 0 || dim > MAX_ACTION_DIM || high.len() != dim {
                    return Err(WireError(format!(
                        "a continuous action of {dim} lower and {} upper bounds: \
                         the wire carries 1 to {MAX_ACTION_DIM} of each, as many of both",
                        high.len()
                    )));
                }
                // `<` is false for a NaN bound too.
                let ordered =
                    |i: usize| low[i].partial_cmp(&high[i]) == Some(std::cmp::Ordering::Less);
                if let Some(i) = (0..dim).find(|&i| !ordered(i)) {
                    return Err(WireError(format!(
                        "continuous coordinate {i} has bounds [{}, {}]: low must be below high",
                        low[i], high[i]
                    )));
                }
                a.action_kind = ACTION_CONTINUOUS;
                a.action_size = dim as u32;
                a.action_low[..dim].copy_from_slice(low);
                a.action_high[..dim].copy_from_slice(high);
            }
        }
        a.max_episode_steps = u32::try_from(max_episode_steps)
            .map_err(|_| WireError(format!("episode limit {max_episode_steps} is too large")))?;
        Ok(a)
    }

    /// Agents per environment; an error for a malformed announcement.
    pub fn agents(&self) -> Result<usize, WireError> {
        let n = self.n_agents as usize;
        if n == 0 || n > MAX_AGENTS {
            return Err(WireError(format!(
                "the hello announces {n} agents per environment (1 to {MAX_AGENTS})"
            )));
        }
        Ok(n)
    }

    /// The environment's name.
    pub fn name(&self) -> String {
        let end = self.name.iter().position(|&b| b == 0).unwrap_or(NAME_BYTES);
        String::from_utf8_lossy(&self.name[..end]).into_owned()
    }

    /// One agent's observation shape; an error for a malformed announcement.
    pub fn obs_shape(&self) -> Result<Vec<usize>, WireError> {
        let rank = self.obs_rank as usize;
        if rank == 0 || rank > MAX_OBS_RANK {
            return Err(WireError(format!(
                "the hello announces an observation of {rank} dimensions (1 to {MAX_OBS_RANK})"
            )));
        }
        Ok(self.obs_shape[..rank].iter().map(|&d| d as usize).collect())
    }

    pub fn obs_dtype(&self) -> Result<ObsDtype, WireError> {
        ObsDtype::from_code(self.obs_dtype).ok_or_else(|| {
            WireError(format!(
                "the hello announces observation element code {}, which is none of u8 (0) and f32 (1)",
                self.obs_dtype
            ))
        })
    }

    /// One agent's action space; an error for a malformed announcement.
    pub fn actions(&self) -> Result<AnnouncedActions, WireError> {
        let size = self.action_size as usize;
        match self.action_kind {
            ACTION_DISCRETE if size >= 2 => Ok(AnnouncedActions::Discrete { n: size }),
            ACTION_CONTINUOUS if (1..=MAX_ACTION_DIM).contains(&size) => {
                Ok(AnnouncedActions::Continuous {
                    low: self.action_low[..size].to_vec(),
                    high: self.action_high[..size].to_vec(),
                })
            }
            kind => Err(WireError(format!(
                "the hello announces action kind {kind} of size {size}: expected kind \
                 {ACTION_DISCRETE} (discrete, at least 2 actions) or {ACTION_CONTINUOUS} \
                 (continuous, 1 to {MAX_ACTION_DIM} dimensions)"
            ))),
        }
    }
}

/// A hello's payload: the announcement, then the config text.
pub fn hello_payload(announcement: &Announcement, config_toml: &str) -> Vec<u8> {
    let mut bytes = bytemuck::bytes_of(announcement).to_vec();
    bytes.extend_from_slice(config_toml.as_bytes());
    bytes
}

/// The inverse of [`hello_payload`].
pub fn parse_hello(payload: &[u8]) -> Result<(Announcement, String), WireError> {
    let size = std::mem::size_of::<Announcement>();
    if payload.len() < size {
        return Err(WireError(format!(
            "a hello of {} bytes is shorter than an announcement ({size} bytes): \
             the worker speaks an older protocol",
            payload.len()
        )));
    }
    let announcement = bytemuck::pod_read_unaligned(&payload[..size]);
    let config = String::from_utf8_lossy(&payload[size..]).into_owned();
    Ok((announcement, config))
}

/// FNV-1a (64-bit) of a config's text: what a worker's reply header carries
/// as `config_fingerprint` and what the host compares with the fingerprint
/// of the config it passed. Stable across processes, builds and platforms.
pub fn config_fingerprint(config_toml: &str) -> u64 {
    crate::fnv1a64(config_toml.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_announcement_survives_the_hello_and_says_what_it_was_given() {
        let actions = AnnouncedActions::Continuous {
            low: vec![-1.0, 0.0],
            high: vec![1.0, 2.0],
        };
        let a = Announcement::new("walker", 3, &[4, 24], ObsDtype::F32, &actions, 500).unwrap();
        let (back, toml) = parse_hello(&hello_payload(&a, "x = 1\n")).unwrap();
        assert_eq!(back, a);
        assert_eq!(toml, "x = 1\n");
        assert_eq!(back.name(), "walker");
        assert_eq!(back.obs_shape().unwrap(), vec![4, 24]);
        assert_eq!(back.obs_dtype().unwrap(), ObsDtype::F32);
        assert_eq!(back.actions().unwrap(), actions);
        assert_eq!(back.actions().unwrap().floats(), 2);
        assert_eq!(back.max_episode_steps, 500);
        assert_eq!(
            actions.to_string(),
            "a continuous box of 2 in [-1, 1] x [0, 2]"
        );
    }

    #[test]
    fn what_the_wire_cannot_carry_is_refused_with_the_limit() {
        let disc = AnnouncedActions::Discrete { n: 3 };
        let err = |r: Result<Announcement, WireError>| r.unwrap_err().0;
        assert!(err(Announcement::new("x", 0, &[2], ObsDtype::U8, &disc, 0)).contains("1 to 64"));
        assert!(err(Announcement::new("x", 2, &[], ObsDtype::U8, &disc, 0)).contains("dimensions"));
        assert!(err(Announcement::new("x", 2, &[1; 5], ObsDtype::U8, &disc, 0)).contains("1 to 4"));
        let one = AnnouncedActions::Discrete { n: 1 };
        assert!(err(Announcement::new("x", 2, &[2], ObsDtype::U8, &one, 0)).contains("at least 2"));
        let upside_down = AnnouncedActions::Continuous {
            low: vec![1.0],
            high: vec![-1.0],
        };
        assert!(
            err(Announcement::new(
                "x",
                2,
                &[2],
                ObsDtype::U8,
                &upside_down,
                0
            ))
            .contains("low must be below high")
        );
        assert!(
            parse_hello(&[0u8; 8])
                .unwrap_err()
                .0
                .contains("older protocol")
        );
        let mut bad = Announcement::new("x", 2, &[2], ObsDtype::U8, &disc, 0).unwrap();
        bad.action_kind = 7;
        assert!(bad.actions().unwrap_err().0.contains("action kind 7"));
        bad.n_agents = 65;
        assert!(bad.agents().unwrap_err().0.contains("65 agents"));
    }
}

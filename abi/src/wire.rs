//! The shared-memory wire contract between the host's environment pool
//! (`host::pool`) and the environment server (`env-pistonball serve`).
//!
//! Both binaries build every iceoryx2 object through the functions here, so
//! they agree on service names, limits, header types and payload layouts.
//!
//! # Services of a run (all names start with `cliplab/<run>/`)
//! - `w<id>/request`: publish-subscribe, host to worker `id`. Payload `[u8]`
//!   with header [`RequestHeader`]; see [`RequestKind`] for each payload.
//! - `w<id>/reply`: publish-subscribe, worker `id` to host. Payload `[u8]` with
//!   header [`ReplyHeader`]; a step reply's payload is laid out by
//!   [`StepLayout`], a hello's payload is the worker's config as TOML, an
//!   error's payload is the message as UTF-8.
//! - `w<id>/wake`: event, host to worker: "a request is waiting".
//! - `wake-host`: event, every worker to the host: "a reply is waiting"
//!   (event id = worker id).
//!
//! # Isolation
//! Every run has its own iceoryx2 root folder ([`run_root`]) and file prefix
//! ([`shm_prefix`]): two runs never open each other's services, and a run's
//! files can be removed as a whole ([`remove_run_files`]). Root folders sit
//! in a per-user folder of mode 0700 ([`crate::runtime_dir`]), and every
//! segment in `/dev/shm` is owner-only, so other users cannot attach either.

use core::fmt;
use std::path::PathBuf;
use std::time::Duration;

use bytemuck::{Pod, Zeroable};
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

/// Bumped on every incompatible change of a type or layout in this module.
pub const PROTOCOL_VERSION: u32 = 1;
/// Environments one worker may hold (the size of [`ReplyHeader::envs`]).
pub const MAX_ENVS_PER_WORKER: usize = 64;
/// Workers one run may have (bounds the `wake-host` event service).
pub const MAX_WORKERS: usize = 64;
/// Alignment of every payload; the step layout relies on it for `f32`s.
pub const PAYLOAD_ALIGN: usize = 8;
/// A hello carries the worker's config as TOML; this bounds its size.
pub const MAX_HELLO_BYTES: usize = 16 * 1024;
/// Longest run name (it appears in file names and service names).
pub const MAX_RUN_NAME_LEN: usize = 48;

/// An error building the wire objects (names, iceoryx2 services or ports).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireError(pub String);

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for WireError {}

fn wire_err(what: impl fmt::Display, err: impl fmt::Debug) -> WireError {
    WireError(format!("{what}: {err:?}"))
}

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
    /// Step every environment. Payload: `n_envs * n_agents` `f32` actions
    /// (native endianness, aligned). Answered with a [`ReplyKind::Step`].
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
    /// Identity and config; payload: the worker's config as TOML.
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
pub const OBS_DTYPE_U8: u32 = 0;
/// Little-endian `f32` features.
pub const OBS_DTYPE_F32: u32 = 1;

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

/// Bytes of a request payload for a worker with `n_envs` environments.
pub fn request_payload_capacity(n_envs: usize, n_agents: usize) -> usize {
    (n_envs * 8).max(n_envs * n_agents * 4)
}

/// Bytes a worker's reply publisher must be able to loan.
pub fn reply_payload_capacity(layout: &StepLayout) -> usize {
    layout.total_len().max(MAX_HELLO_BYTES)
}

/// Checks that a run name is usable in file and service names.
pub fn validate_run_name(run_name: &str) -> Result<(), WireError> {
    let ok_chars = run_name
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if run_name.is_empty() || run_name.len() > MAX_RUN_NAME_LEN || !ok_chars {
        return Err(WireError(format!(
            "run name {run_name:?} is not usable: use 1 to {MAX_RUN_NAME_LEN} characters from A-Z, a-z, 0-9, '-' and '_'"
        )));
    }
    Ok(())
}

/// A fixed-length tag of the run name (FNV-1a, 64 bits, hex).
///
/// iceoryx2 puts each event's Unix socket at `<root>/<prefix><u128 id>.event`,
/// and a socket path is limited to 107 bytes. With the run name itself in both
/// the root folder and the prefix, names longer than about 24 characters
/// failed with `ResourceCreationFailed`; the tag keeps the paths' length
/// independent of the name's.
fn run_tag(run_name: &str) -> String {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in run_name.bytes() {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{hash:016x}")
}

/// The run's iceoryx2 root folder: `<user runtime folder>/<tag of the run
/// name>/` (see [`crate::runtime_dir`]).
pub fn run_root(run_name: &str) -> PathBuf {
    crate::runtime_dir::user_dir().join(run_tag(run_name))
}

/// The prefix of the run's files in `/dev/shm` (unique to the run name).
pub fn shm_prefix(run_name: &str) -> String {
    format!("clp_{}_", run_tag(run_name))
}

/// Longest Unix socket path (`sun_path` is 108 bytes with its NUL).
const MAX_SOCKET_PATH: usize = 107;

/// The longest event-socket path iceoryx2 can make for this run: root folder,
/// '/', prefix, a u128 in decimal (at most 39 digits) and ".event".
pub fn worst_case_socket_path_len(run_name: &str) -> usize {
    run_root(run_name).as_os_str().len() + 1 + shm_prefix(run_name).len() + 39 + ".event".len()
}

/// The folder where iceoryx2 puts shared-memory segments on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// The iceoryx2 config of a run: its own root path and file prefix, and
/// no automatic clean-up surprises beyond iceoryx2's defaults (dead nodes
/// of this run are removed when a node is created).
pub fn run_config(run_name: &str) -> Result<Config, WireError> {
    validate_run_name(run_name)?;
    let socket_len = worst_case_socket_path_len(run_name);
    if socket_len > MAX_SOCKET_PATH {
        return Err(WireError(format!(
            "the temporary folder {} is too long for iceoryx2's event sockets ({socket_len} of at most {MAX_SOCKET_PATH} bytes): set TMPDIR to a shorter path",
            std::env::temp_dir().display()
        )));
    }
    crate::runtime_dir::ensure().map_err(WireError)?;
    let mut cfg = Config::default();
    let mut root = run_root(run_name)
        .into_os_string()
        .into_string()
        .map_err(|p| {
            WireError(format!(
                "temporary folder {p:?} is not UTF-8: set TMPDIR to a plain path"
            ))
        })?;
    root.push('/');
    let root = Path::new(root.as_bytes()).map_err(|e| {
        wire_err(
            format!("iceoryx2 rejects root path {root:?} (set TMPDIR to a shorter path)"),
            e,
        )
    })?;
    cfg.global.set_root_path(&root);
    cfg.global.prefix = FileName::new(shm_prefix(run_name).as_bytes())
        .map_err(|e| wire_err("iceoryx2 rejects the file prefix", e))?;
    Ok(cfg)
}

/// Creates a node of the run. `name` is for humans (`host`, `worker-3`).
pub fn create_node(run_name: &str, name: &str) -> Result<Node<ipc::Service>, WireError> {
    let cfg = run_config(run_name)?;
    let node_name: NodeName = name
        .try_into()
        .map_err(|e| wire_err(format!("bad node name {name:?}"), e))?;
    NodeBuilder::new()
        .name(&node_name)
        // The trainer and the server own SIGINT/SIGTERM themselves.
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .config(&cfg)
        .create::<ipc::Service>()
        .map_err(|e| {
            wire_err(
                format!("cannot create iceoryx2 node {name:?} of run {run_name:?}"),
                e,
            )
        })
        .and_then(|node| {
            // The one segment iceoryx2 makes world-writable (see there).
            crate::runtime_dir::restrict_to_owner(&run_shm_files(run_name)).map_err(WireError)?;
            Ok(node)
        })
}

fn service_name(run_name: &str, tail: &str) -> Result<ServiceName, WireError> {
    let name = format!("cliplab/{run_name}/{tail}");
    name.as_str()
        .try_into()
        .map_err(|e| wire_err(format!("bad service name {name:?}"), e))
}

/// The request service's port factory.
pub type RequestService = publish_subscribe::PortFactory<ipc::Service, [u8], RequestHeader>;
/// The reply service's port factory.
pub type ReplyService = publish_subscribe::PortFactory<ipc::Service, [u8], ReplyHeader>;
/// An event service's port factory.
pub type EventService = event::PortFactory<ipc::Service>;
pub type RequestPublisher = Publisher<ipc::Service, [u8], RequestHeader>;
pub type RequestSubscriber = Subscriber<ipc::Service, [u8], RequestHeader>;
pub type ReplyPublisher = Publisher<ipc::Service, [u8], ReplyHeader>;
pub type ReplySubscriber = Subscriber<ipc::Service, [u8], ReplyHeader>;
pub type WakeNotifier = Notifier<ipc::Service>;
pub type WakeListener = Listener<ipc::Service>;

/// Opens (or creates) worker `worker_id`'s request service.
///
/// Limits (explicit, because a publisher preallocates
/// `max_subscribers * (buffer + borrowed) + history + loaned` samples): two
/// publishers and two subscribers, so a restarted peer can join while the
/// dead one is still registered; buffer 2, since a repeated hello may queue
/// behind another; history 0.
pub fn open_request_service(
    node: &Node<ipc::Service>,
    run_name: &str,
    worker_id: usize,
) -> Result<RequestService, WireError> {
    node.service_builder(&service_name(run_name, &format!("w{worker_id}/request"))?)
        .publish_subscribe::<[u8]>()
        .user_header::<RequestHeader>()
        .payload_alignment(
            Alignment::new(PAYLOAD_ALIGN).ok_or_else(|| WireError("bad alignment".into()))?,
        )
        .max_publishers(2)
        .max_subscribers(2)
        .max_nodes(4)
        .history_size(0)
        .subscriber_max_buffer_size(2)
        .subscriber_max_borrowed_samples(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| {
            wire_err(
                format!("cannot open the request service of worker {worker_id}"),
                e,
            )
        })
}

/// Opens (or creates) worker `worker_id`'s reply service.
///
/// One subscriber (the host), buffer 1, one borrowed sample (the step the
/// trainer is reading), history 0: with one loaned sample the worker's
/// publisher holds 3 samples. Two publishers, so a restarted worker can
/// publish before the dead one is cleaned.
pub fn open_reply_service(
    node: &Node<ipc::Service>,
    run_name: &str,
    worker_id: usize,
) -> Result<ReplyService, WireError> {
    node.service_builder(&service_name(run_name, &format!("w{worker_id}/reply"))?)
        .publish_subscribe::<[u8]>()
        .user_header::<ReplyHeader>()
        .payload_alignment(
            Alignment::new(PAYLOAD_ALIGN).ok_or_else(|| WireError("bad alignment".into()))?,
        )
        .max_publishers(2)
        .max_subscribers(1)
        .max_nodes(4)
        .history_size(0)
        .subscriber_max_buffer_size(1)
        .subscriber_max_borrowed_samples(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| {
            wire_err(
                format!("cannot open the reply service of worker {worker_id}"),
                e,
            )
        })
}

/// Opens (or creates) worker `worker_id`'s wake-up event (host to worker).
pub fn open_worker_wake(
    node: &Node<ipc::Service>,
    run_name: &str,
    worker_id: usize,
) -> Result<EventService, WireError> {
    node.service_builder(&service_name(run_name, &format!("w{worker_id}/wake"))?)
        .event()
        .max_notifiers(2)
        .max_listeners(2)
        .max_nodes(4)
        .event_id_max_value(1)
        .open_or_create()
        .map_err(|e| {
            wire_err(
                format!("cannot open the wake-up event of worker {worker_id}"),
                e,
            )
        })
}

/// Opens (or creates) the host's wake-up event (every worker to the host).
pub fn open_host_wake(
    node: &Node<ipc::Service>,
    run_name: &str,
) -> Result<EventService, WireError> {
    node.service_builder(&service_name(run_name, "wake-host")?)
        .event()
        .max_notifiers(2 * MAX_WORKERS)
        .max_listeners(2)
        .max_nodes(2 * MAX_WORKERS + 2)
        .event_id_max_value(MAX_WORKERS)
        .open_or_create()
        .map_err(|e| wire_err("cannot open the host's wake-up event", e))
}

/// The host's publisher on a worker's request service: one loaned sample,
/// fixed size (`Static`), sized for `capacity` payload bytes.
pub fn request_publisher(
    service: &RequestService,
    capacity: usize,
) -> Result<RequestPublisher, WireError> {
    service
        .publisher_builder()
        .initial_max_slice_len(capacity.max(1))
        .allocation_strategy(AllocationStrategy::Static)
        .max_loaned_samples(1)
        .create()
        .map_err(|e| wire_err("cannot create the request publisher", e))
}

/// The worker's subscriber on its request service.
pub fn request_subscriber(service: &RequestService) -> Result<RequestSubscriber, WireError> {
    service
        .subscriber_builder()
        .buffer_size(2)
        .create()
        .map_err(|e| wire_err("cannot create the request subscriber", e))
}

/// The worker's publisher on its reply service: one loaned sample, fixed
/// size, so with the service limits it preallocates 3 samples.
pub fn reply_publisher(
    service: &ReplyService,
    capacity: usize,
) -> Result<ReplyPublisher, WireError> {
    service
        .publisher_builder()
        .initial_max_slice_len(capacity.max(1))
        .allocation_strategy(AllocationStrategy::Static)
        .max_loaned_samples(1)
        .create()
        .map_err(|e| wire_err("cannot create the reply publisher", e))
}

/// The host's subscriber on a worker's reply service.
pub fn reply_subscriber(service: &ReplyService) -> Result<ReplySubscriber, WireError> {
    service
        .subscriber_builder()
        .buffer_size(1)
        .create()
        .map_err(|e| wire_err("cannot create the reply subscriber", e))
}

/// A notifier on an event service, signalling `event_id`.
pub fn notifier(service: &EventService, event_id: usize) -> Result<WakeNotifier, WireError> {
    service
        .notifier_builder()
        .default_event_id(EventId::new(event_id))
        .create()
        .map_err(|e| wire_err("cannot create a wake-up notifier", e))
}

/// A listener on an event service.
pub fn listener(service: &EventService) -> Result<WakeListener, WireError> {
    service
        .listener_builder()
        .create()
        .map_err(|e| wire_err("cannot create a wake-up listener", e))
}

/// Files of the run in `/dev/shm` (names starting with [`shm_prefix`]).
pub fn run_shm_files(run_name: &str) -> Vec<PathBuf> {
    let prefix = shm_prefix(run_name);
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else {
        return Vec::new();
    };
    entries
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .map(|e| e.path())
        .collect()
}

/// Removes every file of the run: its root folder and its `/dev/shm` files.
/// Only call it when no process of the run is alive (see
/// [`alive_nodes_of_run`]); the prefix is unique to the run, so nothing of
/// another run is touched. Returns the number of entries removed.
pub fn remove_run_files(run_name: &str) -> Result<usize, WireError> {
    validate_run_name(run_name)?;
    let mut removed = 0;
    for path in run_shm_files(run_name) {
        match std::fs::remove_file(&path) {
            Ok(()) => removed += 1,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(WireError(format!("cannot remove {}: {e}", path.display()))),
        }
    }
    let root = run_root(run_name);
    match std::fs::remove_dir_all(&root) {
        Ok(()) => removed += 1,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(WireError(format!("cannot remove {}: {e}", root.display()))),
    }
    Ok(removed)
}

/// A node of a run whose process is alive.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AliveNode {
    pub name: String,
    pub pid: i32,
}

/// The run's nodes whose processes are alive (dead ones are skipped).
pub fn alive_nodes_of_run(run_name: &str) -> Result<Vec<AliveNode>, WireError> {
    let cfg = run_config(run_name)?;
    if !run_root(run_name).exists() {
        return Ok(Vec::new());
    }
    let mut alive = Vec::new();
    Node::<ipc::Service>::list(&cfg, |state| {
        if let NodeState::Alive(view) = state {
            use iceoryx2::node::NodeView;
            if let Some(details) = view.details() {
                alive.push(AliveNode {
                    name: details.name().to_string(),
                    pid: details.process_id().value(),
                });
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| wire_err(format!("cannot list the nodes of run {run_name:?}"), e))?;
    Ok(alive)
}

/// How often a worker checks that its host is alive while idle, and how
/// often the host checks its workers while waiting. Both bound how fast a
/// death is noticed.
pub const LIVENESS_TICK: Duration = Duration::from_millis(50);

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
    fn run_names_are_checked() {
        assert!(validate_run_name("run-1_a").is_ok());
        assert!(validate_run_name("").is_err());
        assert!(validate_run_name("a/b").is_err());
        assert!(validate_run_name(&"x".repeat(MAX_RUN_NAME_LEN + 1)).is_err());
        // The longest allowed name keeps every socket path in bounds, and
        // different names get different folders and prefixes.
        let longest = "x".repeat(MAX_RUN_NAME_LEN);
        assert!(worst_case_socket_path_len(&longest) <= MAX_SOCKET_PATH);
        assert!(run_config(&longest).is_ok());
        assert_ne!(shm_prefix("run-a"), shm_prefix("run-b"));
        assert_ne!(run_root("run-a"), run_root("run-b"));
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

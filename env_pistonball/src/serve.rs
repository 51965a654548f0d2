//! The environment server process (`env-pistonball serve`).
//!
//! Hosts a batch of environments for one worker slot of a pool run and steps
//! it on request over the iceoryx2 services of `abi::wire`. Observations are
//! written by the batch straight into the loaned shared-memory sample.
//! Waiting is event-driven (an iceoryx2 listener with a timeout), never a spin.
//!
//! Lifetime: the server exits on a `Shutdown` request, or within
//! [`HOST_CHECK`] once the host process that talks to it has gone (the pool
//! also sets a parent-death signal on the workers it spawns).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use abi::wire::{self, ReplyHeader, ReplyKind, RequestKind, StepLayout};
use anyhow::{Context, bail};
use iceoryx2::port::listener::ListenerWaitError;
use tracing::{debug, info, warn};

use crate::batch::{BatchEnv, EpisodeStats, StepBuffers};
use crate::config::{Config, ObsDtype};

mod uds;

/// How often an idle server checks that its host is still alive.
pub const HOST_CHECK: Duration = Duration::from_millis(100);

#[derive(clap::Args, Debug, Clone)]
pub struct ServeArgs {
    /// Run name: selects the run's iceoryx2 root folder, file prefix and
    /// service names (the host must use the same one).
    #[arg(long)]
    pub run_name: String,
    /// This worker's slot in the run (0-based).
    #[arg(long, default_value_t = 0)]
    pub worker_id: usize,
    /// Environments this worker holds.
    #[arg(long)]
    pub n_envs: usize,
    /// Environment config file (TOML); without it and `--config-toml`, the defaults.
    #[arg(long, conflicts_with = "config_toml")]
    pub config: Option<PathBuf>,
    /// Environment config as inline TOML (what the pool passes).
    #[arg(long)]
    pub config_toml: Option<String>,
    /// Override one config field, e.g. `--set n_pistons=20` (repeatable).
    #[arg(long = "set", value_name = "FIELD=VALUE")]
    pub set: Vec<String>,
    /// Exit when this process is gone (the pool passes its own pid).
    #[arg(long)]
    pub host_pid: Option<u32>,
    /// Exit after this many seconds without any request (0: never).
    #[arg(long, default_value_t = 0)]
    pub idle_exit_s: u64,
    /// Wire protocol version to announce (only for testing the host's check).
    #[arg(long, hide = true, default_value_t = wire::PROTOCOL_VERSION)]
    pub announce_protocol_version: u32,
    /// Serve the same protocol over this Unix socket instead of iceoryx2
    /// (the transport benchmark's baseline).
    #[arg(long, hide = true)]
    pub uds: Option<PathBuf>,
    /// Answer every reset and step without touching the environments (the
    /// payload is left as it is): measures the transport alone.
    #[arg(long, hide = true)]
    pub no_env: bool,
    /// With --no-env: stay busy this many microseconds per reset or step, in
    /// place of the environments' work, so that the transport benchmark can
    /// tell the cost of the host waking after a long wait from the cost of
    /// moving the payload.
    #[arg(long, hide = true, default_value_t = 0, requires = "no_env")]
    pub simulated_work_us: u64,
    /// With --no-env: also write as many bytes as the whole reply payload
    /// each time, inside the measured work: into the payload (as the
    /// environments would) or into this process's private memory (to tell
    /// cache effects from shared-memory effects).
    #[arg(long, hide = true, value_enum, requires = "no_env")]
    pub simulated_write: Option<SimulatedWrite>,
    /// Fault injection for tests: abort (as a crash would) on receiving the
    /// step request after this many answered ones.
    #[arg(long, hide = true)]
    pub crash_after_steps: Option<u64>,
}

/// Where `--simulated-write` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SimulatedWrite {
    Payload,
    Private,
}

pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    // Before the first node: iceoryx2 logs at `info` by default and warns
    // on stderr, which the pool forwards into the training log, whenever
    // it reads its global config (`Config::global_config() | No config file
    // was loaded`, once per worker when it cleans up a half-made node). Its
    // errors still come through; IOX2_LOG_LEVEL overrides this.
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    init_logging();
    let config = load_config(&args)?;
    if args.n_envs == 0 || args.n_envs > wire::MAX_ENVS_PER_WORKER {
        bail!(
            "--n-envs {} is out of range: a worker holds 1 to {} environments",
            args.n_envs,
            wire::MAX_ENVS_PER_WORKER
        );
    }
    if let Some(path) = &args.uds {
        return uds::serve(path, &config, args.n_envs, args.no_env);
    }
    let mut server = Server::new(&args, config)?;
    server.serve()
}

/// Logs to stderr (the pool forwards it), `RUST_LOG` filtered, default
/// `info`; a subscriber the binary already installed wins.
fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(false)
        .try_init();
}

/// The config from `--config`/`--config-toml`, then each `--set`.
fn load_config(args: &ServeArgs) -> anyhow::Result<Config> {
    let mut config = if let Some(path) = &args.config {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read config file {}", path.display()))?;
        Config::from_toml_str(&text)
            .with_context(|| format!("bad config file {}", path.display()))?
    } else if let Some(text) = &args.config_toml {
        Config::from_toml_str(text).context("bad --config-toml")?
    } else {
        Config::default()
    };
    for kv in &args.set {
        let (key, value) = kv.split_once('=').with_context(|| {
            format!("--set {kv:?}: expected FIELD=VALUE, e.g. --set n_pistons=20")
        })?;
        config
            .set(key, value)
            .with_context(|| format!("--set {kv}"))?;
    }
    config.validate().context("invalid environment config")?;
    Ok(config)
}

/// The wire layout of one reply for `n_envs` environments of `config`.
pub fn step_layout(config: &Config, n_envs: usize) -> StepLayout {
    StepLayout {
        n_envs,
        n_agents: config.n_pistons,
        obs_bytes_per_agent: config.obs_layout().bytes_per_agent,
    }
}

/// Per-environment bookkeeping the batch does not expose: the running
/// episode's length and return, reported so the host can describe an episode
/// a crash interrupts.
#[derive(Clone, Copy, Default)]
struct Running {
    length: u32,
    ret_sum: f64,
}

/// Steps a batch into caller-provided wire buffers and fills the statuses;
/// shared by the iceoryx2 server and the socket baseline.
pub(crate) struct Stepper {
    config: Config,
    n_envs: usize,
    batch: Option<BatchEnv>,
    seeds: Vec<u64>,
    running: Vec<Running>,
    finished: Vec<EpisodeStats>,
}

impl Stepper {
    pub(crate) fn new(config: Config, n_envs: usize) -> Self {
        Stepper {
            config,
            n_envs,
            batch: None,
            seeds: Vec::new(),
            running: vec![Running::default(); n_envs],
            finished: Vec::new(),
        }
    }

    pub(crate) fn layout(&self) -> StepLayout {
        step_layout(&self.config, self.n_envs)
    }

    /// Resets with `seeds`, rebuilding the batch when they changed.
    pub(crate) fn reset(
        &mut self,
        seeds: &[u64],
        payload: &mut [u8],
        header: &mut ReplyHeader,
    ) -> anyhow::Result<()> {
        if seeds.len() != self.n_envs {
            bail!(
                "reset carries {} seeds, this worker holds {} environments",
                seeds.len(),
                self.n_envs
            );
        }
        if self.batch.is_none() || self.seeds != seeds {
            self.batch =
                Some(BatchEnv::new(&self.config, seeds).context("cannot build the batch")?);
            self.seeds = seeds.to_vec();
        }
        let layout = self.layout();
        let parts = layout.split_mut(payload)?;
        let batch = self.batch.as_mut().context("batch missing after build")?;
        batch.reset(StepBuffers {
            obs: parts.obs,
            final_obs: parts.final_obs,
            rewards: parts.rewards,
            terminated: parts.terminated,
            truncated: parts.truncated,
        });
        self.running.fill(Running::default());
        self.fill_statuses(header, &[]);
        Ok(())
    }

    pub(crate) fn step(
        &mut self,
        actions: &[f32],
        payload: &mut [u8],
        header: &mut ReplyHeader,
    ) -> anyhow::Result<()> {
        let n_agents = self.config.n_pistons;
        if actions.len() != self.n_envs * n_agents {
            bail!(
                "step carries {} actions, this worker needs {} ({} envs x {} agents)",
                actions.len(),
                self.n_envs * n_agents,
                self.n_envs,
                n_agents
            );
        }
        let Some(batch) = self.batch.as_mut() else {
            bail!("step before the first reset");
        };
        let layout = step_layout(&self.config, self.n_envs);
        let parts = layout.split_mut(payload)?;
        self.finished.clear();
        batch.step(
            actions,
            StepBuffers {
                obs: parts.obs,
                final_obs: parts.final_obs,
                rewards: parts.rewards,
                terminated: parts.terminated,
                truncated: parts.truncated,
            },
            &mut self.finished,
        );
        for env in 0..self.n_envs {
            let rewards = &parts.rewards[env * n_agents..(env + 1) * n_agents];
            let running = &mut self.running[env];
            running.length += 1;
            running.ret_sum += rewards.iter().map(|&r| f64::from(r)).sum::<f64>();
        }
        let finished = std::mem::take(&mut self.finished);
        for done in &finished {
            self.running[done.env] = Running::default();
        }
        self.fill_statuses(header, &finished);
        self.finished = finished;
        Ok(())
    }

    fn fill_statuses(&self, header: &mut ReplyHeader, finished: &[EpisodeStats]) {
        let n_agents = self.config.n_pistons as f64;
        for (status, running) in header.envs.iter_mut().zip(&self.running) {
            *status = wire::EnvStatus {
                running_length: running.length,
                running_ret: (running.ret_sum / n_agents) as f32,
                ..Default::default()
            };
        }
        for done in finished {
            let status = &mut header.envs[done.env];
            status.ended = 1;
            status.ended_length = done.length;
            status.ended_ret = done.ret;
            status.ended_success = u32::from(done.success);
        }
    }
}

/// Fills the identity fields every reply carries.
pub(crate) fn identity(
    header: &mut ReplyHeader,
    config: &Config,
    n_envs: usize,
    worker_id: usize,
    protocol_version: u32,
) {
    let layout = config.obs_layout();
    header.protocol_version = protocol_version;
    header.config_fingerprint = config.fingerprint();
    header.worker_id = worker_id as u32;
    header.pid = std::process::id();
    header.n_envs = n_envs as u32;
    header.n_agents = config.n_pistons as u32;
    header.obs_dtype = match layout.dtype {
        ObsDtype::U8 => wire::OBS_DTYPE_U8,
        ObsDtype::F32 => wire::OBS_DTYPE_F32,
    };
    header.obs_bytes_per_agent = layout.bytes_per_agent as u32;
}

/// What a `--no-env` worker does in place of stepping (the transport
/// benchmark's stand-in for environment work).
struct SimulatedWork {
    busy: Duration,
    write: Option<SimulatedWrite>,
    /// The target of `SimulatedWrite::Private`.
    scratch: Vec<u8>,
}

impl SimulatedWork {
    /// Keeps this thread busy (as stepping would: a spin on the clock, not a
    /// sleep, so the core stays in use), then writes if asked to.
    fn run(&mut self, payload: &mut [u8], seq: u64) {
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

/// True while process `pid` exists.
pub fn process_alive(pid: u32) -> bool {
    let Ok(pid) = i32::try_from(pid) else {
        return false;
    };
    // SAFETY: signal 0 sends nothing; kill only checks that the process exists.
    let rc = unsafe { libc::kill(pid, 0) };
    rc == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// The iceoryx2 side of a worker: its node, ports and batch.
struct Server {
    run_name: String,
    worker_id: usize,
    n_envs: usize,
    protocol_version: u32,
    config: Config,
    stepper: Stepper,
    host_pid: Option<u32>,
    idle_exit: Option<Duration>,
    /// `--no-env`: answer without touching the environments.
    simulated: Option<SimulatedWork>,
    crash_after_steps: Option<u64>,
    steps_answered: u64,
    // Ports before services before the node: fields drop in this order.
    requests: wire::RequestSubscriber,
    replies: wire::ReplyPublisher,
    wake_me: wire::WakeListener,
    wake_host: wire::WakeNotifier,
    _services: (
        wire::RequestService,
        wire::ReplyService,
        wire::EventService,
        wire::EventService,
    ),
    _node: iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
}

impl Server {
    fn new(args: &ServeArgs, config: Config) -> anyhow::Result<Self> {
        let run = &args.run_name;
        let id = args.worker_id;
        if id >= wire::MAX_WORKERS {
            bail!(
                "--worker-id {id} is out of range: a run has at most {} workers",
                wire::MAX_WORKERS
            );
        }
        let node = wire::create_node(run, &format!("worker-{id}"))?;
        let request_service = wire::open_request_service(&node, run, id)?;
        let reply_service = wire::open_reply_service(&node, run, id)?;
        let wake_service = wire::open_worker_wake(&node, run, id)?;
        let host_service = wire::open_host_wake(&node, run)?;
        let stepper = Stepper::new(config.clone(), args.n_envs);
        let capacity = wire::reply_payload_capacity(&stepper.layout());
        let server = Server {
            run_name: run.clone(),
            worker_id: id,
            n_envs: args.n_envs,
            protocol_version: args.announce_protocol_version,
            config,
            host_pid: args.host_pid,
            idle_exit: (args.idle_exit_s > 0).then(|| Duration::from_secs(args.idle_exit_s)),
            simulated: args.no_env.then(|| SimulatedWork {
                busy: Duration::from_micros(args.simulated_work_us),
                write: args.simulated_write,
                scratch: Vec::new(),
            }),
            crash_after_steps: args.crash_after_steps,
            steps_answered: 0,
            requests: wire::request_subscriber(&request_service)?,
            replies: wire::reply_publisher(&reply_service, capacity)?,
            wake_me: wire::listener(&wake_service)?,
            wake_host: wire::notifier(&host_service, id)?,
            stepper,
            _services: (request_service, reply_service, wake_service, host_service),
            _node: node,
        };
        info!(
            worker = id,
            pid = std::process::id(),
            run = %server.run_name,
            n_envs = server.n_envs,
            obs_mode = server.config.obs_mode.name(),
            reply_bytes = capacity,
            "environment server ready"
        );
        Ok(server)
    }

    fn serve(&mut self) -> anyhow::Result<()> {
        let pid = std::process::id();
        // Unsolicited hello: the spawning host is already listening. A host
        // that attaches later asks again with a Hello request.
        self.send_hello(0)?;
        let mut last_request = Instant::now();
        loop {
            match self.wake_me.timed_wait(|_| {}, HOST_CHECK) {
                // A signal cut the wait short: poll, then wait again.
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => bail!("waiting for requests failed: {e:?}"),
            }
            while let Some(sample) = self
                .requests
                .receive()
                .map_err(|e| anyhow::anyhow!("receiving a request failed: {e:?}"))?
            {
                last_request = Instant::now();
                let header = *sample.user_header();
                self.host_pid = Some(header.host_pid);
                let len = (header.payload_len as usize).min(sample.payload().len());
                let payload = &sample.payload()[..len];
                match RequestKind::from_u32(header.kind) {
                    Some(RequestKind::Shutdown) => {
                        info!(worker = self.worker_id, pid, "shutdown requested");
                        return Ok(());
                    }
                    Some(RequestKind::Hello) => self.send_hello(header.seq)?,
                    Some(kind) if header.protocol_version != self.protocol_version => {
                        let msg = format!(
                            "request {kind:?} speaks wire protocol version {}, this worker speaks {}",
                            header.protocol_version, self.protocol_version
                        );
                        self.send_error(header.seq, &msg)?;
                    }
                    Some(kind) => {
                        if let Err(err) = self.handle(kind, header.seq, payload) {
                            warn!(
                                worker = self.worker_id,
                                pid, "request {kind:?} failed: {err:#}"
                            );
                            self.send_error(header.seq, &format!("{err:#}"))?;
                        }
                    }
                    None => {
                        let msg = format!("unknown request kind {}", header.kind);
                        self.send_error(header.seq, &msg)?;
                    }
                }
            }
            if let Some(host) = self.host_pid
                && !process_alive(host)
            {
                warn!(
                    worker = self.worker_id,
                    pid,
                    host_pid = host,
                    "host is gone; exiting"
                );
                return Ok(());
            }
            if let Some(limit) = self.idle_exit
                && last_request.elapsed() > limit
            {
                info!(
                    worker = self.worker_id,
                    pid, "no request for {limit:?}; exiting"
                );
                return Ok(());
            }
        }
    }

    fn handle(&mut self, kind: RequestKind, seq: u64, payload: &[u8]) -> anyhow::Result<()> {
        let layout = self.stepper.layout();
        let mut sample = self
            .replies
            .loan_slice_uninit(layout.total_len())
            .map_err(|e| anyhow::anyhow!("cannot loan a reply sample: {e:?}"))?;
        let mut header = self.reply_header(ReplyKind::Step, seq, layout.total_len());
        let uninit = sample.payload_mut();
        // SAFETY: the loaned slice lies in a mapped shared-memory file. The
        // kernel zero-fills its pages on first touch and later they hold the
        // bytes of earlier samples, so every byte is initialised memory; u8
        // has no invalid bit patterns. The batch overwrites every part the
        // wire contract defines (obs, rewards, flags; final_obs only where an
        // episode ended, which is all the contract promises); with --no-env
        // the old bytes stay.
        let bytes: &mut [u8] =
            unsafe { &mut *(uninit as *mut [std::mem::MaybeUninit<u8>] as *mut [u8]) };
        let started = Instant::now();
        match (kind, self.simulated.as_mut()) {
            (_, Some(sim)) => sim.run(bytes, seq),
            (RequestKind::Reset, None) => {
                if payload.len() != self.n_envs * 8 {
                    bail!(
                        "reset payload has {} bytes, expected {} seeds",
                        payload.len(),
                        self.n_envs
                    );
                }
                let seeds: Vec<u64> = payload
                    .chunks_exact(8)
                    .map(|c| u64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
                    .collect();
                self.stepper.reset(&seeds, bytes, &mut header)?;
            }
            (RequestKind::Step, None) => {
                if self.crash_after_steps == Some(self.steps_answered) {
                    warn!(
                        worker = self.worker_id,
                        pid = std::process::id(),
                        "--crash-after-steps {}: aborting",
                        self.steps_answered
                    );
                    std::process::abort();
                }
                self.steps_answered += 1;
                let actions: &[f32] = bytemuck::try_cast_slice(payload)
                    .map_err(|e| anyhow::anyhow!("step payload is not a slice of f32: {e:?}"))?;
                self.stepper.step(actions, bytes, &mut header)?;
            }
            (RequestKind::Hello | RequestKind::Shutdown, None) => {
                bail!("{kind:?} has no step reply")
            }
        }
        header.env_ns = started.elapsed().as_nanos() as u64;
        *sample.user_header_mut() = header;
        // SAFETY: every byte is initialised (see above).
        let sample = unsafe { sample.assume_init() };
        sample
            .send()
            .map_err(|e| anyhow::anyhow!("cannot send the reply: {e:?}"))?;
        self.notify_host()?;
        debug!(worker = self.worker_id, seq, "replied to {kind:?}");
        Ok(())
    }

    fn send_hello(&mut self, seq: u64) -> anyhow::Result<()> {
        let toml = self.config.to_toml_string();
        self.send_bytes(ReplyKind::Hello, seq, toml.as_bytes())
    }

    fn send_error(&mut self, seq: u64, msg: &str) -> anyhow::Result<()> {
        let bytes = msg.as_bytes();
        self.send_bytes(
            ReplyKind::Error,
            seq,
            &bytes[..bytes.len().min(wire::MAX_HELLO_BYTES)],
        )
    }

    fn send_bytes(&mut self, kind: ReplyKind, seq: u64, bytes: &[u8]) -> anyhow::Result<()> {
        let sample = self
            .replies
            .loan_slice_uninit(bytes.len())
            .map_err(|e| anyhow::anyhow!("cannot loan a reply sample: {e:?}"))?;
        let mut sample = sample.write_from_slice(bytes);
        *sample.user_header_mut() = self.reply_header(kind, seq, bytes.len());
        sample
            .send()
            .map_err(|e| anyhow::anyhow!("cannot send the reply: {e:?}"))?;
        self.notify_host()
    }

    /// The header of a `kind` reply to request `seq` with `payload_len`
    /// bytes: this worker's identity, then what this reply is.
    fn reply_header(&self, kind: ReplyKind, seq: u64, payload_len: usize) -> ReplyHeader {
        let mut header = ReplyHeader::default();
        identity(
            &mut header,
            &self.config,
            self.n_envs,
            self.worker_id,
            self.protocol_version,
        );
        header.kind = kind as u32;
        header.seq = seq;
        header.payload_len = payload_len as u64;
        header
    }

    fn notify_host(&self) -> anyhow::Result<()> {
        self.wake_host
            .notify()
            .map_err(|e| anyhow::anyhow!("cannot wake the host: {e:?}"))?;
        Ok(())
    }
}

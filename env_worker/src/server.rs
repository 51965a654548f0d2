//! The iceoryx2 side of a worker: its node, the request and reply services
//! of its slot, and the loop that answers requests until a shutdown, the
//! host's end, or the idle limit.

use std::time::{Duration, Instant};

use abi::wire::{self, ReplyHeader, ReplyKind, RequestKind};
use anyhow::bail;
use iceoryx2::port::listener::ListenerWaitError;
use tracing::{debug, info, warn};

use super::simulated::SimulatedWork;
use super::stepper::Stepper;
use super::{Environment, ServeArgs};

/// How often an idle server checks that its host is still alive.
pub const HOST_CHECK: Duration = Duration::from_millis(100);

/// True while process `pid` exists.
pub fn process_alive(pid: u32) -> bool {
    let Ok(pid) = i32::try_from(pid) else {
        return false;
    };
    // SAFETY: signal 0 sends nothing; kill only checks that the process exists.
    let rc = unsafe { libc::kill(pid, 0) };
    rc == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// Fault injection: aborts, as a crash would, when `answered` requests of
/// a kind have been answered and the switch `flag` asked for a crash then;
/// otherwise returns the count with this request.
fn crash_point(crash_after: Option<u64>, answered: u64, flag: &str) -> u64 {
    if crash_after == Some(answered) {
        warn!(pid = std::process::id(), "{flag} {answered}: aborting");
        std::process::abort();
    }
    answered + 1
}

/// The iceoryx2 side of a worker: its node, ports and batch.
pub(super) struct Server<E> {
    run_name: String,
    worker_id: usize,
    n_envs: usize,
    protocol_version: u32,
    stepper: Stepper<E>,
    host_pid: Option<u32>,
    idle_exit: Option<Duration>,
    /// `--no-env`: answer without touching the environments.
    simulated: Option<SimulatedWork>,
    crash_after_steps: Option<u64>,
    steps_answered: u64,
    crash_after_resets: Option<u64>,
    resets_answered: u64,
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

impl<E: Environment> Server<E> {
    pub(super) fn new(args: &ServeArgs, stepper: Stepper<E>) -> anyhow::Result<Self> {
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
        let capacity = wire::reply_payload_capacity(&stepper.layout());
        let server = Server {
            run_name: run.clone(),
            worker_id: id,
            n_envs: args.n_envs,
            protocol_version: args.announce_protocol_version,
            host_pid: args.host_pid,
            idle_exit: (args.idle_exit_s > 0).then(|| Duration::from_secs(args.idle_exit_s)),
            simulated: args.no_env.then(|| SimulatedWork {
                busy: Duration::from_micros(args.simulated_work_us),
                write: args.simulated_write,
                scratch: Vec::new(),
            }),
            crash_after_steps: args.crash_after_steps,
            steps_answered: 0,
            crash_after_resets: args.crash_after_resets,
            resets_answered: 0,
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
            env = %server.stepper.announcement().name(),
            reply_bytes = capacity,
            "environment server ready"
        );
        Ok(server)
    }

    pub(super) fn serve(&mut self) -> anyhow::Result<()> {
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
                self.resets_answered = crash_point(
                    self.crash_after_resets,
                    self.resets_answered,
                    "--crash-after-resets",
                );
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
                self.steps_answered = crash_point(
                    self.crash_after_steps,
                    self.steps_answered,
                    "--crash-after-steps",
                );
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
        let payload = wire::hello_payload(self.stepper.announcement(), self.stepper.config_toml());
        let end = payload.len().min(wire::MAX_HELLO_BYTES);
        self.send_bytes(ReplyKind::Hello, seq, &payload[..end])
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
        self.stepper
            .identity(&mut header, self.worker_id, self.protocol_version);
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

//! The host's ports to one worker slot: send a request, pick up its reply.
//! The slot's services outlive the worker processes that come and go in it.

use abi::wire::{self, ReplyHeader, ReplyKind, RequestHeader, RequestKind, StepLayout};
use anyhow::{anyhow, bail};
use iceoryx2::node::Node;
use iceoryx2::prelude::ipc;
use iceoryx2::sample::Sample;
use tracing::debug;

pub type ReplySample = Sample<ipc::Service, [u8], ReplyHeader>;

/// What arrived from a worker.
pub enum Reply {
    /// A hello: its header and payload (`wire::parse_hello` reads it).
    Hello(Box<ReplyHeader>, Vec<u8>),
    /// The step reply to the awaited request; now held in `current`.
    Step,
    /// The worker could not serve the awaited request.
    Error(String),
}

pub struct WorkerLink {
    pub id: usize,
    pub first_env: usize,
    pub n_envs: usize,
    /// How the worker's step replies are laid out: known from its hello
    /// (`Pool::check_hello` sets it), no agents before.
    pub layout: StepLayout,
    /// The last step reply (what the trainer reads); held until the next
    /// request is sent.
    pub current: Option<ReplySample>,
    /// `seq` of the request being awaited.
    pub awaited: u64,
    next_seq: u64,
    requests: wire::RequestPublisher,
    replies: wire::ReplySubscriber,
    wake_worker: wire::WakeNotifier,
    _services: (wire::RequestService, wire::ReplyService, wire::EventService),
}

impl WorkerLink {
    pub fn open(
        node: &Node<ipc::Service>,
        run_name: &str,
        id: usize,
        first_env: usize,
        n_envs: usize,
    ) -> anyhow::Result<WorkerLink> {
        let request_service = wire::open_request_service(node, run_name, id)?;
        let reply_service = wire::open_reply_service(node, run_name, id)?;
        let wake_service = wire::open_worker_wake(node, run_name, id)?;
        let capacity = wire::request_payload_capacity(n_envs);
        Ok(WorkerLink {
            id,
            first_env,
            n_envs,
            layout: StepLayout {
                n_envs,
                n_agents: 0,
                obs_bytes_per_agent: 0,
            },
            current: None,
            awaited: 0,
            next_seq: 1,
            requests: wire::request_publisher(&request_service, capacity)?,
            replies: wire::reply_subscriber(&reply_service)?,
            wake_worker: wire::notifier(&wake_service, 0)?,
            _services: (request_service, reply_service, wake_service),
        })
    }

    /// Releases the last reply, sends a request and wakes the worker;
    /// replies to it carry the returned `seq` (also stored in `awaited`).
    ///
    /// The reply is released first so that the worker can write its next
    /// reply into the same shared-memory sample, whose pages are still in
    /// the cache: otherwise it alternates between samples and a pixels step
    /// writes 26 MB of cold memory (`host bench transport`: a one-worker pool
    /// went from 79% to 88-91% of in-process steps/s for pixels).
    pub fn send(&mut self, kind: RequestKind, payload: &[u8]) -> anyhow::Result<u64> {
        self.current = None;
        let seq = self.next_seq;
        self.next_seq += 1;
        let sample = self
            .requests
            .loan_slice_uninit(payload.len())
            .map_err(|e| anyhow!("worker {}: cannot loan a request sample: {e:?}", self.id))?;
        let mut sample = sample.write_from_slice(payload);
        *sample.user_header_mut() = RequestHeader {
            protocol_version: wire::PROTOCOL_VERSION,
            kind: kind as u32,
            seq,
            host_pid: std::process::id(),
            worker_id: self.id as u32,
            payload_len: payload.len() as u64,
        };
        sample
            .send()
            .map_err(|e| anyhow!("worker {}: cannot send a request: {e:?}", self.id))?;
        self.wake_worker
            .notify()
            .map_err(|e| anyhow!("worker {}: cannot wake it: {e:?}", self.id))?;
        self.awaited = seq;
        Ok(seq)
    }

    /// Takes what arrived for the awaited request, skipping stale replies.
    /// A step reply replaces `current`; the previous one is released first
    /// (the subscriber may borrow one sample at a time).
    pub fn poll(&mut self) -> anyhow::Result<Option<Reply>> {
        loop {
            let has = self
                .replies
                .has_samples()
                .map_err(|e| anyhow!("worker {}: reply connection failed: {e:?}", self.id))?;
            if !has {
                return Ok(None);
            }
            self.current = None;
            let Some(sample) = self
                .replies
                .receive()
                .map_err(|e| anyhow!("worker {}: cannot receive a reply: {e:?}", self.id))?
            else {
                return Ok(None);
            };
            let header = *sample.user_header();
            let len = (header.payload_len as usize).min(sample.payload().len());
            match ReplyKind::from_u32(header.kind) {
                Some(ReplyKind::Hello) => {
                    let payload = sample.payload()[..len].to_vec();
                    return Ok(Some(Reply::Hello(Box::new(header), payload)));
                }
                Some(ReplyKind::Step) if header.seq == self.awaited => {
                    if len < self.layout.total_len() {
                        bail!(
                            "worker {} (pid {}) sent a step reply of {len} bytes, the layout needs {}",
                            self.id,
                            header.pid,
                            self.layout.total_len()
                        );
                    }
                    self.current = Some(sample);
                    return Ok(Some(Reply::Step));
                }
                Some(ReplyKind::Error) if header.seq == self.awaited => {
                    let msg = String::from_utf8_lossy(&sample.payload()[..len]).into_owned();
                    return Ok(Some(Reply::Error(msg)));
                }
                _ => debug!(
                    worker = self.id,
                    seq = header.seq,
                    awaited = self.awaited,
                    "stale reply skipped"
                ),
            }
        }
    }

    /// The current step reply's header and parts.
    pub fn current_parts(&self) -> Option<(&ReplyHeader, wire::StepParts<'_>)> {
        let sample = self.current.as_ref()?;
        let parts = self.layout.split(sample.payload()).ok()?;
        Some((sample.user_header(), parts))
    }
}

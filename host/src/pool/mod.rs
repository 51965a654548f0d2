//! The environment-process pool over iceoryx2 shared memory.
//!
//! [`Pool`] runs W worker processes (`env-pistonball serve`), each holding a
//! consecutive slice of the E environments, and steps them in lock step:
//! it sends every worker its actions, then waits (event-driven, no spin)
//! until each has answered. For double buffering, `VecEnv::begin_step` and
//! `finish_step` do the same for one half of the workers at a time. The
//! trainer reads each worker's observations in place, as a borrowed slice of
//! the worker's shared-memory sample.
//!
//! Faults: a worker that dies is noticed within [`wire::LIVENESS_TICK`] of
//! its death, one that stops answering after [`PoolConfig::step_timeout`].
//! Either is killed, its stale iceoryx2 resources are removed, a new worker
//! takes its slot (after its hello), and its environments are reported as
//! interrupted per the `vecenv` conventions. Workers die with the host (a
//! parent-death signal, and a liveness check for attached ones).
//!
//! [`LocalVecEnv`] is the in-process baseline with the same trait.

pub mod bench;
mod link;
pub mod local;
mod process;

use std::ops::Range;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use abi::wire::{self, EnvStatus, RequestKind};
use anyhow::{Context, bail};
use env_pistonball::config::Config;
use iceoryx2::node::Node;
use iceoryx2::prelude::ipc;
use tracing::{info, warn};

use crate::splitmix::splitmix64;
use crate::vecenv::{Chunk, EnvSpec, EpisodeEnd, Restart, StepView, VecEnv};
use link::{Reply, WorkerLink};
pub use local::{LocalVecEnv, env_spec};
pub use process::{ENV_EXE_VAR, find_worker_exe};
use process::{SpawnSpec, WorkerProcess};

/// Who starts the workers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum WorkerMode {
    /// The pool starts them and replaces any that fail (the default).
    Spawn,
    /// They were started by hand (`env-pistonball serve --run-name <run>
    /// --worker-id <w> --n-envs <n> ...`); the pool attaches to them. A
    /// failed attached worker is an error (it cannot be restarted from here).
    Attach,
}

#[derive(Clone, Debug)]
pub struct PoolConfig {
    /// Names the run's iceoryx2 root folder, file prefix and services; two
    /// pools with different names never see each other.
    pub run_name: String,
    pub env: Config,
    /// One per environment; environment i is seeded by `seeds[i]` alone.
    pub seeds: Vec<u64>,
    pub n_workers: usize,
    /// The `env-pistonball` binary; default: [`find_worker_exe`].
    pub worker_exe: Option<PathBuf>,
    pub mode: WorkerMode,
    /// A worker that takes longer than this for one request is declared
    /// hung, killed and replaced.
    pub step_timeout: Duration,
    /// How long a new worker may take to send its hello.
    pub start_timeout: Duration,
    /// Replacements per worker slot before the pool gives up.
    pub max_respawns: usize,
    /// Extra arguments for `env-pistonball serve` (e.g. `--set k=v`).
    pub extra_worker_args: Vec<String>,
    /// Fault injection for tests, `(worker, steps)`: the first process of
    /// that worker slot aborts on the step request after `steps` answered
    /// ones (its replacement does not).
    pub inject_crash: Option<(usize, u64)>,
}

impl PoolConfig {
    pub fn new(
        run_name: impl Into<String>,
        env: Config,
        seeds: Vec<u64>,
        n_workers: usize,
    ) -> PoolConfig {
        PoolConfig {
            run_name: run_name.into(),
            env,
            seeds,
            n_workers,
            worker_exe: None,
            mode: WorkerMode::Spawn,
            step_timeout: Duration::from_secs(10),
            start_timeout: Duration::from_secs(10),
            max_respawns: 8,
            extra_worker_args: Vec::new(),
            inject_crash: None,
        }
    }
}

/// Something the pool noticed and handled (also logged).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PoolEvent {
    WorkerDied {
        worker: usize,
        pid: u32,
        status: String,
    },
    WorkerHung {
        worker: usize,
        pid: u32,
    },
    WorkerReplaced {
        worker: usize,
        old_pid: u32,
        new_pid: u32,
    },
}

/// Host-owned stand-ins for the parts of a replaced worker's last step.
struct Recovered {
    final_obs: Vec<u8>,
    rewards: Vec<f32>,
    terminated: Vec<u8>,
    truncated: Vec<u8>,
}

struct Slot {
    link: WorkerLink,
    process: Option<WorkerProcess>,
    seeds: Vec<u64>,
    respawns: usize,
    statuses: Vec<EnvStatus>,
    env_ns: u64,
    recovered: Option<Recovered>,
    /// A step was sent by `begin_step` and not yet finished.
    in_flight: bool,
}

impl Slot {
    /// The environments this slot holds.
    fn envs(&self) -> Range<usize> {
        self.link.first_env..self.link.first_env + self.link.n_envs
    }

    fn pid(&self) -> u32 {
        self.process.as_ref().map_or(0, WorkerProcess::pid)
    }
}

/// Why a worker was lost while the host waited for it.
enum Loss {
    Died(String),
    Hung,
}

/// The node and the host's own wake-up port; dropped after the slots.
struct HostPorts {
    listener: wire::WakeListener,
    _service: wire::EventService,
    node: Node<ipc::Service>,
}

pub struct Pool {
    cfg: PoolConfig,
    spec: EnvSpec,
    exe: Option<PathBuf>,
    slots: Vec<Slot>,
    ports: Option<HostPorts>,
    events: Vec<PoolEvent>,
    was_reset: bool,
}

impl Pool {
    /// Starts (or attaches to) the workers and waits for their hellos.
    pub fn start(cfg: PoolConfig) -> anyhow::Result<Pool> {
        check_config(&cfg)?;
        let run = cfg.run_name.clone();
        let exe = match cfg.mode {
            WorkerMode::Spawn => Some(find_worker_exe(cfg.worker_exe.as_deref())?),
            WorkerMode::Attach => None,
        };
        crate::cleanup::sweep_quietly();
        if cfg.mode == WorkerMode::Spawn {
            remove_stale_run(&run)?;
        }
        crate::cleanup::claim(&run)?;
        let node = wire::create_node(&run, "host")?;
        let service = wire::open_host_wake(&node, &run)?;
        let listener = wire::listener(&service)?;
        let spec = env_spec(&cfg.env, cfg.seeds.len());
        let mut pool = Pool {
            spec,
            exe,
            slots: Vec::new(),
            ports: Some(HostPorts {
                listener,
                _service: service,
                node,
            }),
            events: Vec::new(),
            was_reset: false,
            cfg,
        };
        // From here on, an error drops `pool`, which stops what was started.
        let mut first_env = 0;
        for (id, n_envs) in split_envs(pool.spec.n_envs, pool.cfg.n_workers)
            .into_iter()
            .enumerate()
        {
            let layout = env_pistonball::serve::step_layout(&pool.cfg.env, n_envs);
            let link = WorkerLink::open(pool.node()?, &run, id, first_env, layout)?;
            pool.slots.push(Slot {
                link,
                process: None,
                seeds: pool.cfg.seeds[first_env..first_env + n_envs].to_vec(),
                respawns: 0,
                statuses: vec![EnvStatus::default(); n_envs],
                env_ns: 0,
                recovered: None,
                in_flight: false,
            });
            first_env += n_envs;
        }
        for w in 0..pool.slots.len() {
            pool.launch(w)?;
        }
        for w in 0..pool.slots.len() {
            pool.await_hello(w)?;
        }
        info!(run = %run, workers = pool.slots.len(), envs = pool.spec.n_envs, "pool ready");
        Ok(pool)
    }

    pub fn run_name(&self) -> &str {
        &self.cfg.run_name
    }

    /// The current worker processes' ids, by worker slot.
    pub fn worker_pids(&self) -> Vec<u32> {
        self.slots.iter().map(Slot::pid).collect()
    }

    /// Everything the pool noticed and handled so far.
    pub fn events(&self) -> &[PoolEvent] {
        &self.events
    }

    /// The longest time a worker spent in its environments in the last
    /// reset or step (to separate transport from environment work).
    pub fn last_env_time(&self) -> Duration {
        Duration::from_nanos(self.slots.iter().map(|s| s.env_ns).max().unwrap_or(0))
    }

    fn node(&self) -> anyhow::Result<&Node<ipc::Service>> {
        Ok(&self.ports.as_ref().context("pool is shut down")?.node)
    }

    fn wait_for_wakeup(&self) -> anyhow::Result<()> {
        let ports = self.ports.as_ref().context("pool is shut down")?;
        match ports.listener.timed_wait(|_| {}, wire::LIVENESS_TICK) {
            // A signal (the trainer's Ctrl-C handler) cut the wait short: the
            // callers poll and wait again; the trainer checks its flag.
            Ok(_) | Err(iceoryx2::port::listener::ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(anyhow::anyhow!("waiting for workers failed: {e:?}")),
        }
    }

    /// Starts slot `w`'s process (spawn mode); attach mode learns the pid from the hello.
    fn launch(&mut self, w: usize) -> anyhow::Result<()> {
        let Some(exe) = &self.exe else {
            return Ok(());
        };
        let slot = &self.slots[w];
        let mut extra_args = self.cfg.extra_worker_args.clone();
        if let Some((victim, steps)) = self.cfg.inject_crash
            && victim == w
            && slot.respawns == 0
        {
            extra_args.push(format!("--crash-after-steps={steps}"));
        }
        let process = WorkerProcess::spawn(&SpawnSpec {
            exe,
            run_name: &self.cfg.run_name,
            worker_id: w,
            n_envs: slot.link.n_envs,
            config_toml: &self.cfg.env.to_toml_string(),
            extra_args: &extra_args,
        })?;
        info!(worker = w, pid = process.pid(), "worker started");
        self.slots[w].process = Some(process);
        Ok(())
    }

    /// Asks slot `w` for its hello until it comes, then checks it.
    fn await_hello(&mut self, w: usize) -> anyhow::Result<()> {
        let started = Instant::now();
        let mut next_ask = started;
        let expected_pid = self.slots[w].process.as_ref().map(WorkerProcess::pid);
        loop {
            let now = Instant::now();
            if now >= next_ask {
                // Repeated: the first request to a restarted worker can land
                // on the dead one's stale connection.
                self.slots[w].link.send(RequestKind::Hello, &[])?;
                next_ask = now + Duration::from_millis(100);
            }
            while let Some(reply) = self.slots[w].link.poll()? {
                if let Reply::Hello(header, toml) = reply
                    && expected_pid.is_none_or(|pid| pid == header.pid)
                {
                    self.check_hello(w, &header, &toml)?;
                    if expected_pid.is_none() {
                        self.slots[w].process = Some(WorkerProcess::Attached { pid: header.pid });
                    }
                    info!(worker = w, pid = header.pid, "worker said hello");
                    return Ok(());
                }
            }
            let slot = &mut self.slots[w];
            if let Some(process) = slot.process.as_mut()
                && let Some(status) = process.exited()
            {
                let tail = process.stderr_tail();
                bail!(
                    "worker {w} (pid {}) exited ({status}) before its hello; its last output:\n{tail}",
                    process.pid()
                );
            }
            if started.elapsed() > self.cfg.start_timeout {
                let pid = slot.pid();
                if let Some(process) = slot.process.as_mut() {
                    process.kill();
                }
                bail!(
                    "worker {w} (pid {pid}) sent no hello within {:?}{}",
                    self.cfg.start_timeout,
                    if self.cfg.mode == WorkerMode::Attach {
                        format!(
                            ": start it with `env-pistonball serve --run-name {} --worker-id {w} --n-envs {}`",
                            self.cfg.run_name, slot.link.n_envs
                        )
                    } else {
                        String::new()
                    }
                );
            }
            self.wait_for_wakeup()?;
        }
    }

    fn check_hello(&self, w: usize, header: &wire::ReplyHeader, toml: &str) -> anyhow::Result<()> {
        let pid = header.pid;
        if header.protocol_version != wire::PROTOCOL_VERSION {
            bail!(
                "worker {w} (pid {pid}) speaks wire protocol version {}, this host speaks version {}: \
                 build env-pistonball and host from the same checkout",
                header.protocol_version,
                wire::PROTOCOL_VERSION
            );
        }
        let ours = self.cfg.env.fingerprint();
        if header.config_fingerprint != ours {
            bail!(
                "worker {w} (pid {pid}) runs a different environment config than the host:\n  \
                 worker (fingerprint {:016x}): {}\n  host   (fingerprint {ours:016x}): {}",
                header.config_fingerprint,
                one_line(toml),
                one_line(&self.cfg.env.to_toml_string())
            );
        }
        let expected = self.slots[w].link.n_envs;
        if header.n_envs as usize != expected {
            bail!(
                "worker {w} (pid {pid}) holds {} environments, the pool expects {expected}: \
                 start it with --n-envs {expected}",
                header.n_envs
            );
        }
        Ok(())
    }

    /// Waits until every slot in `which` has answered its awaited request.
    /// Returns the slots lost on the way (dead or hung, already killed).
    fn await_replies(&mut self, which: &[usize]) -> anyhow::Result<Vec<(usize, Loss)>> {
        let started = Instant::now();
        let mut pending = which.to_vec();
        let mut lost = Vec::new();
        loop {
            let mut still = Vec::with_capacity(pending.len());
            for &w in &pending {
                match self.slots[w].link.poll()? {
                    Some(Reply::Step) => self.take_statuses(w),
                    Some(Reply::Error(msg)) => {
                        bail!("worker {w} (pid {}) failed: {msg}", self.slots[w].pid())
                    }
                    Some(Reply::Hello(..)) | None => still.push(w),
                }
            }
            pending = still;
            if pending.is_empty() {
                return Ok(lost);
            }
            let timed_out = started.elapsed() > self.cfg.step_timeout;
            let mut still = Vec::with_capacity(pending.len());
            for &w in &pending {
                let slot = &mut self.slots[w];
                let Some(process) = slot.process.as_mut() else {
                    still.push(w);
                    continue;
                };
                if let Some(status) = process.exited() {
                    lost.push((w, Loss::Died(status)));
                } else if timed_out {
                    process.kill();
                    lost.push((w, Loss::Hung));
                } else {
                    still.push(w);
                }
            }
            pending = still;
            if pending.is_empty() {
                return Ok(lost);
            }
            self.wait_for_wakeup()?;
        }
    }

    fn take_statuses(&mut self, w: usize) {
        let slot = &mut self.slots[w];
        if let Some((header, _)) = slot.link.current_parts() {
            let n = slot.link.n_envs;
            slot.statuses.copy_from_slice(&header.envs[..n]);
            slot.env_ns = header.env_ns;
        }
    }

    /// Resets the slots `which` on their seeds and waits; a lost worker is
    /// replaced by one reset on new seeds.
    fn reset_workers(&mut self, which: &[usize]) -> anyhow::Result<()> {
        for &w in which {
            let slot = &mut self.slots[w];
            slot.recovered = None;
            slot.link
                .send(RequestKind::Reset, &seed_bytes(&slot.seeds))?;
        }
        self.finish_round(which, RequestKind::Reset, &mut Vec::new())
    }

    /// Sends step requests to the slots `group`; `actions` covers exactly
    /// their environments.
    fn send_steps(&mut self, group: Range<usize>, actions: &[f32]) -> anyhow::Result<()> {
        let n_agents = self.spec.n_agents;
        let base = self.slots[group.start].link.first_env * n_agents;
        for slot in &mut self.slots[group] {
            slot.recovered = None;
            let first = slot.link.first_env * n_agents - base;
            let part = &actions[first..first + slot.link.n_envs * n_agents];
            slot.link
                .send(RequestKind::Step, bytemuck::cast_slice(part))?;
            slot.in_flight = true;
        }
        Ok(())
    }

    /// Waits for the slots `which` to answer their `kind` request, replacing
    /// the lost ones (a lost step's episodes go to `interrupted`).
    fn finish_round(
        &mut self,
        which: &[usize],
        kind: RequestKind,
        interrupted: &mut Vec<EpisodeEnd>,
    ) -> anyhow::Result<()> {
        for (w, loss) in self.await_replies(which)? {
            self.replace(w, loss, kind == RequestKind::Step, interrupted)?;
        }
        for &w in which {
            self.slots[w].in_flight = false;
        }
        Ok(())
    }

    /// The episodes of the slots `group` that ended in their last step, after
    /// the interrupted ones, in environment order.
    fn ended_episodes(&self, group: Range<usize>, interrupted: Vec<EpisodeEnd>) -> Vec<EpisodeEnd> {
        let mut episodes = interrupted;
        for slot in &self.slots[group] {
            if slot.recovered.is_some() {
                continue;
            }
            for (i, s) in slot
                .statuses
                .iter()
                .enumerate()
                .filter(|(_, s)| s.ended != 0)
            {
                episodes.push(EpisodeEnd {
                    env: slot.link.first_env + i,
                    length: s.ended_length,
                    ret: s.ended_ret,
                    success: s.ended_success != 0,
                    interrupted: false,
                });
            }
        }
        episodes.sort_by_key(|e| e.env);
        episodes
    }

    /// Checks a step request for the slots `group`.
    fn check_step(&self, group: &Range<usize>, actions: &[f32]) -> anyhow::Result<()> {
        if !self.was_reset {
            bail!("step() before reset(): call reset() first");
        }
        self.ensure_idle(group.clone(), "sending another")?;
        let n_envs: usize = self.slots[group.clone()]
            .iter()
            .map(|s| s.link.n_envs)
            .sum();
        let expected = n_envs * self.spec.n_agents;
        if actions.len() != expected {
            bail!(
                "step got {} actions for workers {group:?}, expected {expected} (their environments x n_agents)",
                actions.len()
            );
        }
        Ok(())
    }

    /// The environments that the slots `group` (not empty) hold.
    fn worker_envs(&self, group: Range<usize>) -> Range<usize> {
        self.slots[group.start].envs().start..self.slots[group.end - 1].envs().end
    }

    /// An error unless no slot of `group` has a step in flight.
    fn ensure_idle(&self, group: Range<usize>, before: &str) -> anyhow::Result<()> {
        match group.into_iter().find(|&w| self.slots[w].in_flight) {
            Some(w) => bail!("worker {w} is still stepping: finish its step before {before}"),
            None => Ok(()),
        }
    }

    /// The worker slots of double-buffering group `group`: the first half of
    /// the workers, or the second.
    fn group_workers(&self, group: usize) -> anyhow::Result<Range<usize>> {
        let w = self.slots.len();
        match (self.n_groups(), group) {
            (2, 0) => Ok(0..w / 2),
            (2, 1) => Ok(w / 2..w),
            (n, g) => bail!("worker group {g} does not exist: this pool has {n} group(s)"),
        }
    }

    /// Waits for the workers `group` sent to by `begin_step` (replacing lost
    /// ones, as `step` does) and returns their data.
    fn finish_workers(&mut self, group: Range<usize>) -> anyhow::Result<StepView<'_>> {
        if let Some(w) = group.clone().find(|&w| !self.slots[w].in_flight) {
            bail!("worker {w} has no step in flight: call begin_step first");
        }
        let mut interrupted = Vec::new();
        let which: Vec<usize> = group.clone().collect();
        self.finish_round(&which, RequestKind::Step, &mut interrupted)?;
        let episodes = self.ended_episodes(group.clone(), interrupted);
        self.view(group, episodes)
    }

    /// Replaces slot `w`'s lost worker with a fresh one, reset on new seeds.
    fn replace(
        &mut self,
        w: usize,
        loss: Loss,
        in_step: bool,
        interrupted: &mut Vec<EpisodeEnd>,
    ) -> anyhow::Result<()> {
        let mut loss = loss;
        loop {
            let slot = &mut self.slots[w];
            let old_pid = slot.pid();
            match &loss {
                Loss::Died(status) => {
                    warn!(worker = w, pid = old_pid, %status, "worker died");
                    self.events.push(PoolEvent::WorkerDied {
                        worker: w,
                        pid: old_pid,
                        status: status.clone(),
                    });
                }
                Loss::Hung => {
                    warn!(worker = w, pid = old_pid, timeout = ?self.cfg.step_timeout, "worker hung; killed it");
                    self.events.push(PoolEvent::WorkerHung {
                        worker: w,
                        pid: old_pid,
                    });
                }
            }
            if self.cfg.mode == WorkerMode::Attach {
                bail!(
                    "attached worker {w} (pid {old_pid}) was lost; restart it by hand and start a new pool"
                );
            }
            let slot = &mut self.slots[w];
            if slot.respawns >= self.cfg.max_respawns {
                bail!(
                    "worker {w} was replaced {} times already; giving up",
                    slot.respawns
                );
            }
            slot.respawns += 1;
            if let Some(process) = slot.process.as_mut() {
                process.kill();
            }
            // The lost step's episodes end truncated. Their final
            // observation would be the one the actions were chosen on, but
            // that sample was released when the step was sent: zeros, as the
            // `vecenv` conventions say.
            if in_step && slot.recovered.is_none() {
                let n = slot.link.n_envs;
                slot.recovered = Some(Recovered {
                    final_obs: vec![0; slot.link.layout.obs_len()],
                    rewards: vec![0.0; n * self.spec.n_agents],
                    terminated: vec![0; n],
                    truncated: vec![1; n],
                });
                for (i, status) in slot.statuses.iter().enumerate() {
                    interrupted.push(EpisodeEnd {
                        env: slot.link.first_env + i,
                        length: status.running_length,
                        ret: status.running_ret,
                        success: false,
                        interrupted: true,
                    });
                }
            }
            slot.link.current = None;
            let cleanup = self.node()?.try_cleanup_dead_nodes();
            info!(
                worker = w,
                cleaned = cleanup.cleanups,
                failed = cleanup.failed_cleanups,
                "removed dead nodes"
            );
            let slot = &mut self.slots[w];
            slot.seeds = respawn_seeds(&slot.seeds);
            self.launch(w)?;
            self.await_hello(w)?;
            let new_pid = self.slots[w].pid();
            let seeds = seed_bytes(&self.slots[w].seeds);
            self.slots[w].link.send(RequestKind::Reset, &seeds)?;
            match self.await_replies(&[w])?.pop() {
                None => {
                    info!(worker = w, old_pid, new_pid, "worker replaced");
                    self.events.push(PoolEvent::WorkerReplaced {
                        worker: w,
                        old_pid,
                        new_pid,
                    });
                    return Ok(());
                }
                Some((_, again)) => loss = again,
            }
        }
    }

    fn view(&self, group: Range<usize>, episodes: Vec<EpisodeEnd>) -> anyhow::Result<StepView<'_>> {
        let mut chunks = Vec::with_capacity(group.len());
        let mut restarts = Vec::new();
        for w in group {
            let slot = &self.slots[w];
            if slot.recovered.is_some() {
                restarts.extend(slot.seeds.iter().enumerate().map(|(i, &seed)| Restart {
                    env: slot.link.first_env + i,
                    seed,
                }));
            }
            let (_, parts) = slot
                .link
                .current_parts()
                .with_context(|| format!("worker {w} has no step data"))?;
            let chunk = match &slot.recovered {
                Some(rec) => Chunk {
                    first_env: slot.link.first_env,
                    n_envs: slot.link.n_envs,
                    obs: parts.obs,
                    final_obs: &rec.final_obs,
                    rewards: &rec.rewards,
                    terminated: &rec.terminated,
                    truncated: &rec.truncated,
                },
                None => Chunk {
                    first_env: slot.link.first_env,
                    n_envs: slot.link.n_envs,
                    obs: parts.obs,
                    final_obs: parts.final_obs,
                    rewards: parts.rewards,
                    terminated: parts.terminated,
                    truncated: parts.truncated,
                },
            };
            chunks.push(chunk);
        }
        Ok(StepView {
            chunks,
            episodes,
            restarts,
        })
    }
}

impl VecEnv for Pool {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self) -> anyhow::Result<StepView<'_>> {
        self.ensure_idle(0..self.slots.len(), "a reset")?;
        let all: Vec<usize> = (0..self.slots.len()).collect();
        self.reset_workers(&all)?;
        self.was_reset = true;
        self.view(0..self.slots.len(), Vec::new())
    }

    fn step(&mut self, actions: &[f32]) -> anyhow::Result<StepView<'_>> {
        let all = 0..self.slots.len();
        self.check_step(&all, actions)?;
        self.send_steps(all.clone(), actions)?;
        self.finish_workers(all)
    }

    /// Two groups (the halves of the workers) when there are at least two
    /// workers.
    fn n_groups(&self) -> usize {
        if self.slots.len() >= 2 { 2 } else { 1 }
    }

    fn group_envs(&self, group: usize) -> Range<usize> {
        self.group_workers(group)
            .map_or(0..0, |workers| self.worker_envs(workers))
    }

    fn begin_step(&mut self, group: usize, actions: &[f32]) -> anyhow::Result<()> {
        let workers = self.group_workers(group)?;
        self.check_step(&workers, actions)?;
        self.send_steps(workers, actions)
    }

    fn finish_step(&mut self, group: usize) -> anyhow::Result<StepView<'_>> {
        let workers = self.group_workers(group)?;
        self.finish_workers(workers)
    }

    fn workers_lost(&self) -> (u64, u64) {
        crate::pool_faults::count(&self.events)
    }

    fn restart(&mut self, restarts: &[Restart]) -> anyhow::Result<StepView<'_>> {
        self.ensure_idle(0..self.slots.len(), "a restart")?;
        let mut touched = Vec::new();
        for r in restarts {
            let w = self
                .slots
                .iter()
                .position(|s| s.envs().contains(&r.env))
                .with_context(|| {
                    format!(
                        "restart of environment {}, the pool has {}",
                        r.env, self.spec.n_envs
                    )
                })?;
            if !touched.contains(&w) {
                touched.push(w);
            }
        }
        // A worker resets all its environments at once: each touched worker
        // must restart all of them, as a replaced worker does.
        for &w in &touched {
            let range = self.slots[w].envs();
            if let Some(e) = range
                .clone()
                .find(|e| !restarts.iter().any(|r| r.env == *e))
            {
                bail!(
                    "the restarts cover only part of worker {w}'s environments {range:?} \
                     (not {e}): a resumed run needs the same rollout.n_envs and \
                     rollout.n_workers as the run it continues"
                );
            }
        }
        for &w in &touched {
            let slot = &mut self.slots[w];
            let envs = slot.envs();
            for r in restarts.iter().filter(|r| envs.contains(&r.env)) {
                slot.seeds[r.env - envs.start] = r.seed;
            }
        }
        self.reset_workers(&touched)?;
        self.view(0..self.slots.len(), Vec::new())
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        for slot in &mut self.slots {
            if slot.process.is_some() {
                let _ = slot.link.send(RequestKind::Shutdown, &[]);
            }
        }
        for slot in &mut self.slots {
            if let Some(process) = slot.process.as_mut() {
                process.wait_or_kill(Duration::from_secs(1));
            }
        }
        // Ports and services first, then the node: then no iceoryx2 object
        // of this process refers to the run's files any more.
        self.slots.clear();
        self.ports = None;
        match wire::alive_nodes_of_run(&self.cfg.run_name) {
            Ok(alive) if alive.is_empty() => match wire::remove_run_files(&self.cfg.run_name) {
                Ok(_) => crate::cleanup::release(&self.cfg.run_name),
                Err(e) => warn!(run = %self.cfg.run_name, "cannot remove the run's files: {e}"),
            },
            Ok(alive) => {
                warn!(run = %self.cfg.run_name, ?alive, "run still has live processes; its files stay")
            }
            Err(e) => warn!(run = %self.cfg.run_name, "cannot list the run's nodes: {e}"),
        }
    }
}

fn check_config(cfg: &PoolConfig) -> anyhow::Result<()> {
    wire::validate_run_name(&cfg.run_name)?;
    cfg.env.validate().context("invalid environment config")?;
    let n_envs = cfg.seeds.len();
    if n_envs == 0 {
        bail!("no seeds: give one seed per environment");
    }
    if cfg.n_workers == 0 || cfg.n_workers > wire::MAX_WORKERS.min(n_envs) {
        bail!(
            "{} workers for {n_envs} environments: use 1 to {} workers",
            cfg.n_workers,
            wire::MAX_WORKERS.min(n_envs)
        );
    }
    if n_envs.div_ceil(cfg.n_workers) > wire::MAX_ENVS_PER_WORKER {
        bail!(
            "{n_envs} environments on {} workers is more than {} per worker: use more workers",
            cfg.n_workers,
            wire::MAX_ENVS_PER_WORKER
        );
    }
    Ok(())
}

/// Removes what a previous run of this name left behind (a killed host);
/// refuses if a process of that run is still alive.
fn remove_stale_run(run: &str) -> anyhow::Result<()> {
    let alive = wire::alive_nodes_of_run(run)?;
    if !alive.is_empty() {
        let who: Vec<String> = alive
            .iter()
            .map(|n| format!("{} (pid {})", n.name, n.pid))
            .collect();
        bail!(
            "run name {run:?} is in use by live processes: {}; stop them or choose another run name",
            who.join(", ")
        );
    }
    let removed = wire::remove_run_files(run)?;
    if removed > 0 {
        warn!(
            run,
            removed, "removed stale files of an earlier run with this name"
        );
    }
    Ok(())
}

/// Environments per worker: as even as possible, the first ones get the rest.
fn split_envs(n_envs: usize, n_workers: usize) -> Vec<usize> {
    (0..n_workers)
        .map(|w| n_envs / n_workers + usize::from(w < n_envs % n_workers))
        .collect()
}

/// Seeds for a replaced worker's environments, from the seeds they ran on:
/// new episodes, still a pure function of the configured seeds and the
/// number of crashes (a SplitMix64 step of each seed). Reported in
/// `StepView::restarts`, so a resumed run can replay them.
fn respawn_seeds(seeds: &[u64]) -> Vec<u64> {
    seeds.iter().map(|&s| splitmix64(s)).collect()
}

fn seed_bytes(seeds: &[u64]) -> Vec<u8> {
    seeds.iter().flat_map(|s| s.to_le_bytes()).collect()
}

fn one_line(toml: &str) -> String {
    toml.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envs_split_evenly_and_cover_all() {
        assert_eq!(split_envs(8, 2), vec![4, 4]);
        assert_eq!(split_envs(7, 3), vec![3, 2, 2]);
        assert_eq!(split_envs(5, 5), vec![1; 5]);
    }

    #[test]
    fn respawn_seeds_are_new_distinct_and_a_pure_function() {
        let once = respawn_seeds(&[1, 2]);
        assert_ne!(once[0], 1);
        assert_ne!(once[1], 2);
        assert_ne!(once[0], once[1]);
        assert_eq!(once, respawn_seeds(&[1, 2]));
        let twice = respawn_seeds(&once);
        assert!(
            twice
                .iter()
                .all(|s| !once.contains(s) && ![1, 2].contains(s))
        );
    }
}

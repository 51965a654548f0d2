//! The environment-process pool over iceoryx2 shared memory.
//!
//! [`Pool`] runs W worker processes (an environment's worker binary, e.g.
//! `env-pistonball serve`), each holding a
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

mod config;
mod faults;
mod group;
mod link;
pub mod local;
mod process;
mod recovery;
mod startup;
mod stepping;

use std::ops::Range;
use std::path::PathBuf;
use std::time::Duration;

use abi::wire::{self, EnvStatus, RequestKind};
use anyhow::{Context, bail};
use iceoryx2::node::Node;
use iceoryx2::prelude::ipc;
use tracing::{info, warn};

use crate::vecenv::{EnvSpec, Restart, StepView, VecEnv};
pub use config::{InjectedCrash, PoolConfig, PoolEvent, WorkerEnv, WorkerMode};
use config::{check_config, worker_envs};
pub use group::{GroupPool, SeedEnv};
use link::WorkerLink;
pub use local::{LocalVecEnv, env_spec};
use process::WorkerProcess;
pub use process::{ENV_EXE_VAR, find_worker_exe};
use recovery::Recovered;
use startup::remove_stale_run;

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
    /// What the first worker announced (`Pool::check_hello`); set once
    /// `Pool::start` returns.
    spec: Option<EnvSpec>,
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
            WorkerMode::Spawn => Some(find_worker_exe(
                cfg.worker_exe.as_deref(),
                &cfg.env.exe_name,
            )?),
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
        let mut pool = Pool {
            spec: None,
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
        for (id, n_envs) in worker_envs(&pool.cfg).into_iter().enumerate() {
            let link = WorkerLink::open(pool.node()?, &run, id, first_env, n_envs)?;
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
        info!(run = %run, workers = pool.slots.len(), envs = pool.cfg.seeds.len(), "pool ready");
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

    /// The environments' spec, known from the first hello on.
    fn spec_known(&self) -> &EnvSpec {
        self.spec
            .as_ref()
            .expect("internal: a started pool has its workers' announcement")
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
}

impl VecEnv for Pool {
    fn spec(&self) -> &EnvSpec {
        self.spec_known()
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
        faults::count(&self.events)
    }

    fn restart(&mut self, restarts: &[Restart]) -> anyhow::Result<StepView<'_>> {
        let all = 0..self.slots.len();
        self.restart_workers(all.clone(), restarts)?;
        self.view(all, Vec::new())
    }

    fn steps_in_background(&self) -> bool {
        true
    }
}

impl Pool {
    /// Restarts environments of the slots `workers` on the given seeds
    /// (`VecEnv::restart`; environments numbered as in the whole pool).
    fn restart_workers(
        &mut self,
        workers: Range<usize>,
        restarts: &[Restart],
    ) -> anyhow::Result<()> {
        self.ensure_idle(workers.clone(), "a restart")?;
        let mut touched = Vec::new();
        for r in restarts {
            let w = workers
                .clone()
                .find(|&w| self.slots[w].envs().contains(&r.env))
                .with_context(|| {
                    format!(
                        "restart of environment {}, the pool has {}",
                        r.env,
                        self.cfg.seeds.len()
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
        self.reset_workers(&touched)
    }

    /// Resets the slots `workers` on their seeds (`VecEnv::reset` of a part
    /// of the pool).
    fn reset_range(&mut self, workers: Range<usize>) -> anyhow::Result<()> {
        self.ensure_idle(workers.clone(), "a reset")?;
        let which: Vec<usize> = workers.collect();
        self.reset_workers(&which)?;
        self.was_reset = true;
        Ok(())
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

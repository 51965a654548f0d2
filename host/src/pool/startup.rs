//! Starting a worker slot: spawning its process (or waiting for an attached
//! one), its hello, and the checks that it runs what the host asked for;
//! and removing a dead earlier run's files first.

use std::time::{Duration, Instant};

use abi::wire::{self, RequestKind, StepLayout};
use anyhow::{Context, bail};
use tracing::{debug, warn};

use super::link::Reply;
use super::process::{SpawnSpec, WorkerProcess};
use super::{Pool, WorkerMode};
use crate::vecenv::EnvSpec;

impl Pool {
    /// Starts slot `w`'s process (spawn mode); attach mode learns the pid from the hello.
    pub(super) fn launch(&mut self, w: usize) -> anyhow::Result<()> {
        let Some(exe) = &self.exe else {
            return Ok(());
        };
        let slot = &self.slots[w];
        let mut extra_args = self.cfg.extra_worker_args.clone();
        if let Some(crash) = self.cfg.inject_crash
            && crash.hits(w, slot.respawns)
        {
            extra_args.push(crash.worker_arg());
        }
        let process = WorkerProcess::spawn(&SpawnSpec {
            exe,
            run_name: &self.cfg.run_name,
            worker_id: w,
            n_envs: slot.link.n_envs,
            config_toml: &self.cfg.env.config_toml,
            extra_args: &extra_args,
        })?;
        debug!(worker = w, pid = process.pid(), "worker started");
        self.slots[w].process = Some(process);
        Ok(())
    }

    /// Asks slot `w` for its hello until it comes, then checks it.
    pub(super) fn await_hello(&mut self, w: usize) -> anyhow::Result<()> {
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
                if let Reply::Hello(header, payload) = reply
                    && expected_pid.is_none_or(|pid| pid == header.pid)
                {
                    self.check_hello(w, &header, &payload)?;
                    if expected_pid.is_none() {
                        self.slots[w].process = Some(WorkerProcess::Attached { pid: header.pid });
                    }
                    debug!(worker = w, pid = header.pid, "worker said hello");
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
                            ": start it with `{} serve --run-name {} --worker-id {w} --n-envs {}`",
                            self.cfg.env.exe_name, self.cfg.run_name, slot.link.n_envs
                        )
                    } else {
                        String::new()
                    }
                );
            }
            self.wait_for_wakeup()?;
        }
    }

    /// Checks slot `w`'s hello (protocol, config, environment count, and
    /// what it announces), then takes the environment's shape from it: the
    /// first worker's announcement defines the pool's [`EnvSpec`], every
    /// later one (and every replacement) must announce the same.
    pub(super) fn check_hello(
        &mut self,
        w: usize,
        header: &wire::ReplyHeader,
        payload: &[u8],
    ) -> anyhow::Result<()> {
        let pid = header.pid;
        let exe = &self.cfg.env.exe_name;
        if header.protocol_version != wire::PROTOCOL_VERSION {
            bail!(
                "worker {w} (pid {pid}) speaks wire protocol version {}, this host speaks version {}: \
                 build {exe} and host from the same checkout",
                header.protocol_version,
                wire::PROTOCOL_VERSION
            );
        }
        let (announcement, toml) = wire::parse_hello(payload).with_context(|| {
            format!("worker {w} (pid {pid}): build {exe} and host from the same checkout")
        })?;
        let n_envs = self.slots[w].link.n_envs;
        let theirs = EnvSpec::from_announcement(&announcement, self.cfg.seeds.len())
            .with_context(|| format!("worker {w} (pid {pid}) announces a malformed environment"))?;
        let expected = match (&self.spec, &self.cfg.env.expect) {
            (Some(spec), _) => Some((spec, "the pool's other workers announced")),
            (None, Some(expect)) => Some((expect, "the config expects")),
            (None, None) => None,
        };
        // Both checks, then one error: a worker of another binary differs
        // in both, a worker given another config usually in both as well.
        let mut problems = Vec::new();
        if let Some((ours, whose)) = expected
            && ours.n_envs(theirs.n_envs) != theirs
        {
            problems.push(format!(
                "it announces a different environment than {whose}:\n  \
                 worker announces: {}\n  {whose}: {}",
                theirs.describe(),
                ours.describe()
            ));
        }
        let ours = wire::config_fingerprint(&self.cfg.env.config_toml);
        if header.config_fingerprint != ours {
            problems.push(format!(
                "it runs a different environment config than the host:\n  \
                 worker (fingerprint {:016x}): {}\n  host   (fingerprint {ours:016x}): {}",
                header.config_fingerprint,
                one_line(&toml),
                one_line(&self.cfg.env.config_toml)
            ));
        }
        if !problems.is_empty() {
            bail!(
                "worker {w} (pid {pid}, {exe}) is not the environment the host was configured for: {}\n\
                 the worker binary and the config must describe the same environment \
                 (is {exe} the right binary, and was the worker given the host's config?)",
                problems.join("; ")
            );
        }
        if header.n_envs as usize != n_envs {
            bail!(
                "worker {w} (pid {pid}) holds {} environments, the pool expects {n_envs}: \
                 start it with --n-envs {n_envs}",
                header.n_envs
            );
        }
        self.slots[w].link.layout = StepLayout {
            n_envs,
            n_agents: theirs.n_agents,
            obs_bytes_per_agent: theirs.obs_bytes(),
        };
        if self.spec.is_none() {
            self.spec = Some(theirs);
        }
        Ok(())
    }
}

/// Removes what a previous run of this name left behind (a killed host);
/// refuses if a process of that run is still alive.
pub(super) fn remove_stale_run(run: &str) -> anyhow::Result<()> {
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

fn one_line(toml: &str) -> String {
    toml.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(", ")
}

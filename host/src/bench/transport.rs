//! `host bench transport`: the pool over iceoryx2 versus the same protocol
//! over a Unix domain socket, and the pool versus stepping in-process.
//!
//! For each observation mode it measures, side by side in one run:
//! - the round trip of one step of the whole batch (send actions, receive
//!   every observation), median and p99, over iceoryx2 (pool, 1 worker) and
//!   over a Unix socket (`env-pistonball serve --uds`, same headers, layout
//!   and batch work, plus the copies a socket needs);
//! - the transport overhead: round trip minus the worker's time in the
//!   environments (which the worker measures and reports in each reply);
//! - a wake-up check: transport only, the worker busy a while before it
//!   answers (and then writing the payload's size of bytes, into the
//!   payload or into private memory), which separates the host's cost of
//!   waking after a long wait and of a polluted cache from the transport's;
//! - environment steps/s in-process on one thread, through a pool of one
//!   worker, and through a pool of two workers, measured in turn over
//!   several rounds (all three kept running), so that a noisy neighbour
//!   slows every variant alike; the table gives median rates and the
//!   median of the per-round ratios.

use std::io::{Read, Write};
use std::os::unix::net::UnixStream;
use std::path::PathBuf;
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use abi::wire::{self, ReplyHeader, RequestHeader, RequestKind};
use anyhow::{Context, bail};
use env_pistonball::config::Config;

use abi::stats::{median, quantile_index};

use crate::pool::{LocalVecEnv, Pool, PoolConfig, find_worker_exe};
use crate::vecenv::VecEnv;

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Pistons (agents) per environment.
    #[arg(long, default_value_t = 20)]
    pub n_pistons: usize,
    /// Environments in the batch.
    #[arg(long, default_value_t = 8)]
    pub n_envs: usize,
    /// Measured steps per mode and variant.
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// Unmeasured steps before each measurement.
    #[arg(long, default_value_t = 10)]
    pub warmup: usize,
    /// Rounds of the steps/s comparison: each round steps in-process, the
    /// one-worker pool and the two-worker pool `--steps` steps each, in turn.
    #[arg(long, default_value_t = 5)]
    pub rounds: usize,
    /// Observation modes, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "vector,pixels,pixels64")]
    pub modes: Vec<String>,
    /// Simulated environment work per step (microseconds, comma-separated)
    /// for the wake-up check: transport only, the worker busy this long per
    /// step; then the longest of them with the worker also writing the
    /// payload's size of bytes, into the payload and into private memory.
    /// The first shows the host's cost of waking after a long wait, the
    /// others what a large write costs the host afterwards.
    #[arg(long, value_delimiter = ',', default_value = "500,2000,5000")]
    pub simulated_work_us: Vec<u64>,
    /// The env-pistonball binary (default: next to this one, or $CLIPLAB_ENV_EXE).
    #[arg(long)]
    pub worker_exe: Option<PathBuf>,
}

/// Per-step samples of one variant, over one or more rounds.
struct Timings {
    round_trip: Vec<Duration>,
    overhead: Vec<Duration>,
    /// (batch steps, wall time) of each round.
    rounds: Vec<(usize, Duration)>,
}

impl Timings {
    fn new(steps: usize) -> Self {
        Timings {
            round_trip: Vec::with_capacity(steps),
            overhead: Vec::with_capacity(steps),
            rounds: Vec::new(),
        }
    }
    fn push(&mut self, round_trip: Duration, env: Duration) {
        self.round_trip.push(round_trip);
        self.overhead.push(round_trip.saturating_sub(env));
    }
    /// Environment steps/s of each round.
    fn round_rates(&self, n_envs: usize) -> Vec<f64> {
        self.rounds
            .iter()
            .map(|&(steps, wall)| (steps * n_envs) as f64 / wall.as_secs_f64().max(1e-12))
            .collect()
    }
    /// The median round's environment steps/s.
    fn env_steps_per_s(&self, n_envs: usize) -> f64 {
        median(&self.round_rates(n_envs))
    }
    /// The median over rounds of this variant's rate over `base`'s rate in
    /// the same round.
    fn median_ratio_to(&self, base: &Timings, n_envs: usize) -> f64 {
        let ratios: Vec<f64> = self
            .round_rates(n_envs)
            .iter()
            .zip(base.round_rates(n_envs))
            .map(|(a, b)| a / b)
            .collect();
        median(&ratios)
    }
}

fn quantile(samples: &[Duration], q: f64) -> Duration {
    let mut sorted = samples.to_vec();
    sorted.sort();
    sorted
        .get(quantile_index(sorted.len(), q))
        .copied()
        .unwrap_or_default()
}

fn us(d: Duration) -> String {
    format!("{:.1}", d.as_secs_f64() * 1e6)
}

fn ms(d: Duration) -> String {
    format!("{:.2}", d.as_secs_f64() * 1e3)
}

/// Actions that keep the pistons moving (discrete 0/1/2, fixed sequence).
fn bench_actions(n: usize, t: usize) -> Vec<f32> {
    (0..n).map(|i| ((i * 7 + t * 13) % 3) as f32).collect()
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    if args.steps == 0 || args.n_envs == 0 || args.rounds == 0 {
        bail!("--steps, --n-envs and --rounds must be at least 1");
    }
    let exe = find_worker_exe(args.worker_exe.as_deref(), "env-pistonball")?;
    println!(
        "host bench transport: n_pistons {}, E = {} environments, {} measured steps (+{} warm-up) per variant; \
         steps/s: medians of {} rounds",
        args.n_pistons, args.n_envs, args.steps, args.warmup, args.rounds
    );
    println!(
        "times per step of the whole batch; overhead = round trip - worker's environment time\n"
    );
    let mut rows = Vec::new();
    for mode in &args.modes {
        let mut config = Config::default();
        config
            .set("obs_mode", mode)
            .with_context(|| format!("--modes {mode}"))?;
        config.n_pistons = args.n_pistons;
        config.continuous = false;
        config.validate().context("invalid benchmark config")?;
        rows.push(measure_mode(&args, &config, &exe)?);
    }
    println!(
        "Transport only (workers answer without stepping; payload not written), round trip in us;\n\
         the last columns: overhead when the worker stays busy (simulated work) before answering:\n"
    );
    let longest = args.simulated_work_us.iter().copied().max().unwrap_or(0);
    let woken_head: String = args
        .simulated_work_us
        .iter()
        .map(|us| format!(" overhead p50, worker busy {us} us |"))
        .chain([
            format!(" busy {longest} us + payload written |"),
            format!(" busy {longest} us + as many bytes written to private memory |"),
        ])
        .collect();
    let woken_rule = "---|".repeat(args.simulated_work_us.len() + 2);
    println!(
        "| mode | payload/step | iceoryx2 p50 / p99 | Unix socket p50 / p99 | socket / iceoryx2 (p50) | iceoryx2 overhead p50 |{woken_head}"
    );
    println!("|---|---|---|---|---|---|{woken_rule}");
    for (transport, _) in &rows {
        println!("{transport}");
    }
    println!(
        "\nFull steps (overhead = round trip - worker's environment time; env-steps/s = E x batch steps/s, \
         median round; in brackets the median of the per-round ratios to in-process):\n"
    );
    println!(
        "| mode | iceoryx2 RTT p50 / p99 (ms) | socket RTT p50 / p99 (ms) | iceoryx2 overhead p50 / p99 (us) | socket overhead p50 (us) | socket / iceoryx2 overhead | in-process env-steps/s | pool(1) env-steps/s (vs in-process) | pool(2) env-steps/s (vs in-process) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (_, step) in &rows {
        println!("{step}");
    }
    Ok(ExitCode::SUCCESS)
}

/// One mode's (transport-only row, full-step row).
fn measure_mode(
    args: &BenchArgs,
    config: &Config,
    exe: &std::path::Path,
) -> anyhow::Result<(String, String)> {
    let seeds: Vec<u64> = (0..args.n_envs as u64).map(|s| 1000 + s).collect();
    let n_actions = args.n_envs * config.n_pistons;
    let layout = env_pistonball::serve::step_layout(config, args.n_envs);
    let name = config.obs_mode.name();
    let actions: Vec<Vec<f32>> = (0..16).map(|t| bench_actions(n_actions, t)).collect();
    // `no_env`: None steps the environments; Some((us, write)) answers
    // without touching them, busy for `us` microseconds instead, and then
    // writing the payload's size of bytes where `write` says ("payload",
    // "private"; "" for not at all).
    let start_pool = |workers: usize, no_env: Option<(u64, &str)>| -> anyhow::Result<Pool> {
        let tag = no_env.map_or("s".to_string(), |(us, w)| format!("t{us}{w}"));
        let run = format!("bench-{}-{name}-{workers}{tag}", std::process::id());
        let mut cfg = PoolConfig::pistonball(run, config, seeds.clone(), workers)?;
        cfg.worker_exe = Some(exe.to_path_buf());
        if let Some((us, write)) = no_env {
            cfg.extra_worker_args = vec!["--no-env".into(), format!("--simulated-work-us={us}")];
            if !write.is_empty() {
                cfg.extra_worker_args
                    .push(format!("--simulated-write={write}"));
            }
        }
        let mut pool = Pool::start(cfg)?;
        warm_up(&mut pool, args, &actions)?;
        Ok(pool)
    };
    let pool_env_time = |p: &Pool| p.last_env_time();
    // One round through a fresh pool (the transport-only variants).
    let pool_run = |workers: usize, no_env: Option<(u64, &str)>| -> anyhow::Result<Timings> {
        let mut pool = start_pool(workers, no_env)?;
        let mut timings = Timings::new(args.steps);
        time_round(&mut pool, args, &actions, pool_env_time, &mut timings)?;
        Ok(timings)
    };
    eprintln!("[{name}] transport only (no environment work): iceoryx2, Unix socket ...");
    let pure_iox = pool_run(1, Some((0, "")))?;
    let pure_uds = measure_uds(args, config, exe, &seeds, true)?;
    eprintln!(
        "[{name}] wake-up check: transport only, simulated work {:?} us ...",
        args.simulated_work_us
    );
    let mut woken = Vec::new();
    for &us in &args.simulated_work_us {
        woken.push(pool_run(1, Some((us, "")))?);
    }
    // The longest wait again, with the payload's size of bytes written into
    // the payload, then into the worker's private memory.
    let longest = args.simulated_work_us.iter().copied().max().unwrap_or(0);
    for write in ["payload", "private"] {
        woken.push(pool_run(1, Some((longest, write)))?);
    }
    eprintln!(
        "[{name}] in-process, pool of 1 worker, pool of 2 workers: {} rounds ...",
        args.rounds
    );
    let mut local_env = LocalVecEnv::new(config, &seeds)?;
    warm_up(&mut local_env, args, &actions)?;
    let mut pool1_env = start_pool(1, None)?;
    let mut pool2_env = if args.n_envs >= 2 {
        Some(start_pool(2, None)?)
    } else {
        None
    };
    let mut local = Timings::new(args.steps * args.rounds);
    let mut pool1 = Timings::new(args.steps * args.rounds);
    let mut pool2 = Timings::new(args.steps * args.rounds);
    for _ in 0..args.rounds {
        time_round(
            &mut local_env,
            args,
            &actions,
            |_| Duration::ZERO,
            &mut local,
        )?;
        time_round(&mut pool1_env, args, &actions, pool_env_time, &mut pool1)?;
        if let Some(p) = pool2_env.as_mut() {
            time_round(p, args, &actions, pool_env_time, &mut pool2)?;
        }
    }
    let pool2 = pool2_env.is_some().then_some(pool2);
    drop((pool1_env, pool2_env));
    eprintln!("[{name}] Unix socket ...");
    let uds = measure_uds(args, config, exe, &seeds, false)?;
    let payload_mb = layout.total_len() as f64 / 1e6;
    let transport = transport_row(name, payload_mb, &pure_iox, &pure_uds, &woken);
    let step = step_row(name, args.n_envs, &local, &pool1, pool2.as_ref(), &uds);
    Ok((transport, step))
}

/// The transport-only table's row: round trips through iceoryx2 and a Unix
/// socket with no environment work, then the wake-up overheads.
fn transport_row(
    name: &str,
    payload_mb: f64,
    pure_iox: &Timings,
    pure_uds: &Timings,
    woken: &[Timings],
) -> String {
    let pure_iox_p50 = quantile(&pure_iox.round_trip, 0.5);
    let pure_uds_p50 = quantile(&pure_uds.round_trip, 0.5);
    let woken_cells: String = woken
        .iter()
        .map(|t| format!(" {} |", us(quantile(&t.overhead, 0.5))))
        .collect();
    format!(
        "| {name} | {payload_mb:.2} MB | {} / {} | {} / {} | {:.0}x | {} |{woken_cells}",
        us(pure_iox_p50),
        us(quantile(&pure_iox.round_trip, 0.99)),
        us(pure_uds_p50),
        us(quantile(&pure_uds.round_trip, 0.99)),
        pure_uds_p50.as_secs_f64() / pure_iox_p50.as_secs_f64().max(1e-9),
        us(quantile(&pure_iox.overhead, 0.5)),
    )
}

/// The full-step table's row: the pool's and the socket's step times and
/// overheads, and the env steps per second in process and in the pools.
fn step_row(
    name: &str,
    n_envs: usize,
    local: &Timings,
    pool1: &Timings,
    pool2: Option<&Timings>,
    uds: &Timings,
) -> String {
    let ratio = |t: &Timings| t.median_ratio_to(local, n_envs);
    let iox_over = quantile(&pool1.overhead, 0.5);
    let uds_over = quantile(&uds.overhead, 0.5);
    format!(
        "| {name} | {} / {} | {} / {} | {} / {} | {} | {:.0}x | {:.0} | {:.0} ({:.0}%) | {} |",
        ms(quantile(&pool1.round_trip, 0.5)),
        ms(quantile(&pool1.round_trip, 0.99)),
        ms(quantile(&uds.round_trip, 0.5)),
        ms(quantile(&uds.round_trip, 0.99)),
        us(iox_over),
        us(quantile(&pool1.overhead, 0.99)),
        us(uds_over),
        uds_over.as_secs_f64() / iox_over.as_secs_f64().max(1e-9),
        local.env_steps_per_s(n_envs),
        pool1.env_steps_per_s(n_envs),
        100.0 * ratio(pool1),
        pool2.map_or("-".to_string(), |t| format!(
            "{:.0} ({:.0}%)",
            t.env_steps_per_s(n_envs),
            100.0 * ratio(t)
        )),
    )
}

/// Resets `env` and steps it `--warmup` steps, unmeasured.
fn warm_up<V: VecEnv>(env: &mut V, args: &BenchArgs, actions: &[Vec<f32>]) -> anyhow::Result<()> {
    env.reset()?;
    for t in 0..args.warmup {
        env.step(&actions[t % actions.len()])?;
    }
    Ok(())
}

/// Steps `env` `--steps` steps, adding their samples and the round's wall
/// time to `timings`; `env_time` gives the environment work inside a step.
fn time_round<V: VecEnv>(
    env: &mut V,
    args: &BenchArgs,
    actions: &[Vec<f32>],
    env_time: impl Fn(&V) -> Duration,
    timings: &mut Timings,
) -> anyhow::Result<()> {
    let wall = Instant::now();
    for t in 0..args.steps {
        let started = Instant::now();
        let view = env.step(&actions[t % actions.len()])?;
        // Touch one byte per chunk, as a consumer at least would.
        std::hint::black_box(
            view.chunks
                .iter()
                .map(|c| c.obs.first().copied().unwrap_or(0))
                .sum::<u8>(),
        );
        drop(view);
        let round_trip = started.elapsed();
        timings.push(round_trip, env_time(env));
    }
    timings.rounds.push((args.steps, wall.elapsed()));
    Ok(())
}

/// The same protocol over a Unix socket, against `env-pistonball serve --uds`.
fn measure_uds(
    args: &BenchArgs,
    config: &Config,
    exe: &std::path::Path,
    seeds: &[u64],
    no_env: bool,
) -> anyhow::Result<Timings> {
    let dir = std::env::temp_dir().join(format!("cliplab-uds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let path = dir.join(format!("{}.sock", config.obs_mode.name()));
    let _ = std::fs::remove_file(&path);
    let mut server = Command::new(exe)
        .args([
            "serve",
            "--run-name",
            "uds-bench",
            "--n-envs",
            &args.n_envs.to_string(),
            "--config-toml",
        ])
        .arg(config.to_toml_string())
        .arg("--uds")
        .arg(&path)
        .args(no_env.then_some("--no-env"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .with_context(|| format!("cannot start {}", exe.display()))?;
    let result = drive_uds(args, config, seeds, &path);
    let _ = server.kill();
    let _ = server.wait();
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn drive_uds(
    args: &BenchArgs,
    config: &Config,
    seeds: &[u64],
    path: &std::path::Path,
) -> anyhow::Result<Timings> {
    let started = Instant::now();
    let mut stream = loop {
        match UnixStream::connect(path) {
            Ok(s) => break s,
            Err(_) if started.elapsed() < Duration::from_secs(10) => {
                std::thread::sleep(Duration::from_millis(10))
            }
            Err(e) => bail!(
                "cannot connect to the socket server at {}: {e}",
                path.display()
            ),
        }
    };
    let layout = env_pistonball::serve::step_layout(config, args.n_envs);
    let mut reply = vec![0u8; layout.total_len()];
    let mut seq = 0u64;
    let mut round =
        |kind: RequestKind, payload: &[u8], reply: &mut [u8]| -> anyhow::Result<Duration> {
            seq += 1;
            let header = RequestHeader {
                protocol_version: wire::PROTOCOL_VERSION,
                kind: kind as u32,
                seq,
                host_pid: std::process::id(),
                worker_id: 0,
                payload_len: payload.len() as u64,
            };
            stream.write_all(bytemuck::bytes_of(&header))?;
            stream.write_all(payload)?;
            let mut back = ReplyHeader::default();
            stream.read_exact(bytemuck::bytes_of_mut(&mut back))?;
            stream.read_exact(reply)?;
            if back.seq != seq {
                bail!("socket server answered seq {} to {seq}", back.seq);
            }
            Ok(Duration::from_nanos(back.env_ns))
        };
    let seed_bytes: Vec<u8> = seeds.iter().flat_map(|s| s.to_le_bytes()).collect();
    round(RequestKind::Reset, &seed_bytes, &mut reply)?;
    let n_actions = args.n_envs * config.n_pistons;
    let actions: Vec<Vec<u8>> = (0..16)
        .map(|t| {
            bench_actions(n_actions, t)
                .iter()
                .flat_map(|a| a.to_ne_bytes())
                .collect()
        })
        .collect();
    for t in 0..args.warmup {
        round(RequestKind::Step, &actions[t % actions.len()], &mut reply)?;
    }
    let mut timings = Timings::new(args.steps);
    let wall = Instant::now();
    for t in 0..args.steps {
        let started = Instant::now();
        let env = round(RequestKind::Step, &actions[t % actions.len()], &mut reply)?;
        std::hint::black_box(reply[reply.len() / 2]);
        timings.push(started.elapsed(), env);
    }
    timings.rounds.push((args.steps, wall.elapsed()));
    Ok(timings)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_pick_from_the_sorted_samples() {
        let samples: Vec<Duration> = [5u64, 1, 3, 2, 4]
            .iter()
            .map(|&n| Duration::from_micros(n))
            .collect();
        assert_eq!(quantile(&samples, 0.5), Duration::from_micros(3));
        assert_eq!(quantile(&samples, 1.0), Duration::from_micros(5));
        assert_eq!(quantile(&samples, 0.0), Duration::from_micros(1));
    }
}

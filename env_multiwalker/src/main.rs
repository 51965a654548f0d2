//! `env-multiwalker`: serve the host over shared memory, roll out a
//! policy, measure environment steps per second, trace a walker, or draw
//! frames (`render` to PNG, `record` to GIF).

use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use env_multiwalker::batch::{BatchEnv, EpisodeStats, StepBuffers};
use env_multiwalker::config::Config;
use env_multiwalker::consts::{ACT_DIM, OBS_DIM};
use env_multiwalker::rng::NumpyRng;

mod cli;

use cli::policy::{self, PolicyKind};

#[derive(Parser, Debug)]
#[command(
    name = "env-multiwalker",
    version,
    about = "Multiwalker (multiwalker_v9) on rapier2d"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Serve one worker slot of a host's run.
    Serve(env_worker::ServeArgs),
    /// Roll out a policy; print episode length, return and fall rate.
    Rollout(RolloutArgs),
    /// Environment steps per second on this one thread, random policy.
    Bench(BenchArgs),
    /// A walker's bodies and joints over the first steps under a constant
    /// action (as scripts/multiwalker_probe/startup.py prints the reference's).
    Trace(TraceArgs),
    /// Draw the frame after some steps of a policy to a PNG.
    Render(cli::media::RenderArgs),
    /// Record episodes of a policy to an animated GIF.
    Record(cli::media::RecordArgs),
}

#[derive(Args, Debug)]
struct TraceArgs {
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, default_value_t = 8)]
    steps: u32,
    /// The walker whose bodies are printed.
    #[arg(long, default_value_t = 0)]
    walker: usize,
    /// The action every walker takes, four comma-separated floats.
    #[arg(long, default_value = "0,0,0,0", value_delimiter = ',')]
    action: Vec<f32>,
    /// Every walker runs the scripted gait instead of --action.
    #[arg(long)]
    gait: bool,
    /// Start from the body states in this file (as
    /// scripts/multiwalker_probe/dump_state.py writes them) after the reset.
    #[arg(long)]
    from_state: Option<std::path::PathBuf>,
    /// The gait's step at the trace's first step (the steps the state
    /// file's episode had run).
    #[arg(long, default_value_t = 0)]
    gait_offset: u32,
    #[command(flatten)]
    config: ConfigArgs,
}

#[derive(Args, Debug)]
struct ConfigArgs {
    /// A TOML file with Config fields (missing ones take the reference defaults).
    #[arg(long)]
    config: Option<std::path::PathBuf>,
    /// Any Config field, e.g. --set n_walkers=4 (repeatable).
    #[arg(long = "set", value_name = "FIELD=VALUE")]
    set: Vec<String>,
}

impl ConfigArgs {
    fn build(&self) -> anyhow::Result<Config> {
        let mut config = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read config file {}", path.display()))?;
                Config::from_toml_str(&text)
                    .with_context(|| format!("in config file {}", path.display()))?
            }
            None => Config::default(),
        };
        for item in &self.set {
            let (key, value) = item
                .split_once('=')
                .with_context(|| format!("--set {item}: expected FIELD=VALUE"))?;
            config
                .set(key, value)
                .with_context(|| format!("--set {item}"))?;
        }
        Ok(config)
    }
}

#[derive(Args, Debug)]
struct RolloutArgs {
    #[arg(long, value_enum, default_value = "random")]
    policy: PolicyKind,
    /// Episodes to finish.
    #[arg(long, default_value_t = 50)]
    episodes: usize,
    /// Environment i runs on seed + i.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, default_value_t = 1)]
    envs: usize,
    /// Print one JSON object (means with 95% intervals) instead of a line.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    config: ConfigArgs,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Environment steps to time (all environments together).
    #[arg(long, default_value_t = 20_000)]
    steps: usize,
    #[arg(long, default_value_t = 4)]
    envs: usize,
    #[command(flatten)]
    config: ConfigArgs,
}

/// A batch with its buffers, stepped by a policy.
struct Runner {
    batch: BatchEnv,
    obs: Vec<u8>,
    final_obs: Vec<u8>,
    rewards: Vec<f32>,
    terminated: Vec<u8>,
    truncated: Vec<u8>,
    actions: Vec<f32>,
    rng: NumpyRng,
    /// Each environment's step within its episode (for the gait).
    t: Vec<u32>,
    n_walkers: usize,
}

impl Runner {
    fn new(config: &Config, seed: u64, envs: usize) -> anyhow::Result<Runner> {
        anyhow::ensure!(envs >= 1, "--envs must be at least 1");
        let seeds: Vec<u64> = (0..envs as u64).map(|i| seed.wrapping_add(i)).collect();
        let batch = BatchEnv::new(config, &seeds)?;
        let agents = envs * config.n_walkers;
        let mut r = Runner {
            batch,
            obs: vec![0; agents * OBS_DIM * 4],
            final_obs: vec![0; agents * OBS_DIM * 4],
            rewards: vec![0.0; agents],
            terminated: vec![0; envs],
            truncated: vec![0; envs],
            actions: vec![0.0; agents * ACT_DIM],
            rng: policy::stream(seed),
            t: vec![0; envs],
            n_walkers: config.n_walkers,
        };
        let (batch, out, _) = r.split();
        batch.reset(out)?;
        Ok(r)
    }

    /// The batch, its buffers and the actions, borrowed apart.
    fn split(&mut self) -> (&mut BatchEnv, StepBuffers<'_>, &[f32]) {
        let out = StepBuffers {
            obs: &mut self.obs,
            final_obs: &mut self.final_obs,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
        };
        (&mut self.batch, out, &self.actions)
    }

    fn step(&mut self, kind: PolicyKind, ended: &mut Vec<EpisodeStats>) -> anyhow::Result<()> {
        let (obs, t, n) = (&self.obs, &self.t, self.n_walkers);
        policy::act(kind, &mut self.rng, &mut self.actions, |agent| {
            let mut one = [0.0f32; OBS_DIM];
            let bytes = &obs[agent * OBS_DIM * 4..(agent + 1) * OBS_DIM * 4];
            for (o, b) in one.iter_mut().zip(bytes.chunks_exact(4)) {
                *o = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            }
            (one, t[agent / n])
        });
        let (batch, out, actions) = self.split();
        batch.step(actions, out, ended)?;
        for (e, t) in self.t.iter_mut().enumerate() {
            let ended = self.terminated[e] != 0 || self.truncated[e] != 0;
            *t = if ended { 0 } else { *t + 1 };
        }
        Ok(())
    }
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, var.sqrt())
}

/// `"name": {"mean": m, "sd": s, "ci95": [lo, hi]}` with the normal
/// interval of the mean (as compare_stats.py prints).
fn json_mean(name: &str, v: &[f64]) -> String {
    let (m, sd) = mean_sd(v);
    let half = 1.96 * sd / (v.len().max(1) as f64).sqrt();
    format!(
        "\"{name}\": {{\"mean\": {m:.4}, \"sd\": {sd:.4}, \"ci95\": [{:.4}, {:.4}]}}",
        m - half,
        m + half
    )
}

/// `"name": {"rate": p, "ci95": [lo, hi]}` with the Wilson interval.
fn json_rate(name: &str, k: usize, n: usize) -> String {
    let n = n.max(1) as f64;
    let p = k as f64 / n;
    let z2 = 1.96f64 * 1.96;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = 1.96 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
    format!(
        "\"{name}\": {{\"rate\": {p:.4}, \"ci95\": [{:.4}, {:.4}]}}",
        (centre - half).max(0.0),
        (centre + half).min(1.0)
    )
}

fn rollout(args: RolloutArgs) -> anyhow::Result<()> {
    let config = args.config.build()?;
    let mut runner = Runner::new(&config, args.seed, args.envs)?;
    let mut done: Vec<EpisodeStats> = Vec::new();
    while done.len() < args.episodes {
        runner.step(args.policy, &mut done)?;
    }
    done.truncate(args.episodes);
    let lengths: Vec<f64> = done.iter().map(|e| f64::from(e.length)).collect();
    let returns: Vec<f64> = done.iter().map(|e| f64::from(e.ret)).collect();
    let travel: Vec<f64> = done.iter().map(|e| f64::from(e.package_travel)).collect();
    let falls = done.iter().filter(|e| e.fell).count();
    let package_falls = done.iter().filter(|e| e.package_fell).count();
    let successes = done.iter().filter(|e| e.success).count();
    let capped = done
        .iter()
        .filter(|e| e.length == config.max_cycles)
        .count();
    if args.json {
        let n = done.len();
        let fields = [
            format!(
                "\"side\": \"rapier\", \"policy\": \"{:?}\", \"episodes\": {n}, \"n_walkers\": {}",
                args.policy, config.n_walkers
            ),
            json_mean("length", &lengths),
            json_mean("return_per_walker", &returns),
            json_mean("package_travel", &travel),
            json_rate("walker_fell", falls, n),
            json_rate("package_fell", package_falls, n),
            json_rate("at_max_cycles", capped, n),
            json_rate("success", successes, n),
        ];
        println!("{{{}}}", fields.join(", "));
        return Ok(());
    }
    let (lm, ls) = mean_sd(&lengths);
    let (rm, rs) = mean_sd(&returns);
    let (tm, ts) = mean_sd(&travel);
    println!(
        "policy {:?}, {} episodes, n_walkers {}: length {lm:.1} ± {ls:.1} [{}, {}], return {rm:.2} ± {rs:.2} [{:.2}, {:.2}], package travel {tm:.2} ± {ts:.2} m, fall rate {:.3}, package fell {package_falls}, success {successes}, at max_cycles {capped}",
        args.policy,
        done.len(),
        config.n_walkers,
        lengths.iter().copied().fold(f64::INFINITY, f64::min),
        lengths.iter().copied().fold(0.0, f64::max),
        returns.iter().copied().fold(f64::INFINITY, f64::min),
        returns.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        falls as f64 / done.len().max(1) as f64,
    );
    Ok(())
}

fn bench(args: BenchArgs) -> anyhow::Result<()> {
    let config = args.config.build()?;
    let mut runner = Runner::new(&config, 0, args.envs)?;
    let mut ended = Vec::new();
    let batches = args.steps.div_ceil(args.envs).max(1);
    let start = Instant::now();
    for _ in 0..batches {
        runner.step(PolicyKind::Random, &mut ended)?;
    }
    let secs = start.elapsed().as_secs_f64();
    let steps = batches * args.envs;
    println!(
        "{steps} env steps ({} envs, n_walkers {}, random policy, auto-resets included: {}) in {secs:.2} s: {:.0} env steps/s",
        args.envs,
        config.n_walkers,
        ended.len(),
        steps as f64 / secs
    );
    Ok(())
}

fn trace(args: TraceArgs) -> anyhow::Result<()> {
    let config = args.config.build()?;
    anyhow::ensure!(args.action.len() == ACT_DIM, "--action takes 4 floats");
    let n = config.n_walkers;
    let mut game = env_multiwalker::game::Game::new(&config, args.seed);
    let mut obs = vec![0.0; n * OBS_DIM];
    let mut rewards = vec![0.0; n];
    game.reset_with_seed(args.seed, &mut obs);
    if let Some(path) = &args.from_state {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let mut states = Vec::new();
        for line in text
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(str::parse)
                .collect::<Result<_, _>>()
                .with_context(|| format!("bad state line {line:?}"))?;
            anyhow::ensure!(v.len() == 6, "state line {line:?}: expected 6 numbers");
            states.push([v[0], v[1], v[2], v[3], v[4], v[5]]);
        }
        game.load_state(&states).map_err(anyhow::Error::msg)?;
    }
    let names = ["hull", "upper-1", "lower-1", "upper+1", "lower+1"];
    let mut actions: Vec<f32> = args.action.repeat(n);
    for t in 0..=args.steps {
        if t > 0 {
            if args.gait {
                for (o, a) in obs
                    .chunks_exact(OBS_DIM)
                    .zip(actions.chunks_exact_mut(ACT_DIM))
                {
                    a.copy_from_slice(&env_multiwalker::gait::action(o, args.gait_offset + t - 1));
                }
            }
            let status = game.step(&actions, &mut obs, &mut rewards)?;
            if status.ended() {
                println!("ended at step {t}");
                break;
            }
        }
        println!("step {t}");
        let (Some(bodies), Some((joints, contacts))) = (
            game.walker_bodies(args.walker),
            game.walker_joints(args.walker),
        ) else {
            println!("  walker {} removed", args.walker);
            continue;
        };
        for (name, b) in names.iter().zip(bodies) {
            println!(
                "  {name:8} pos ({:.4}, {:.4}) ang {:+.4} vel ({:+.4}, {:+.4}) w {:+.4}",
                b[0], b[1], b[2], b[3], b[4], b[5]
            );
        }
        let joints: Vec<String> = joints
            .iter()
            .map(|(a, s)| format!("{a:+.4}/{s:+.4}"))
            .collect();
        let (_, py, _) = game.package_pose();
        println!(
            "  joints {} contacts [{}, {}] package y {py:.4} vy {:+.4}",
            joints.join(" "),
            u8::from(contacts[0]),
            u8::from(contacts[1]),
            game.package_vy()
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Serve(args) => env_worker::serve(args, env_multiwalker::serve::Worker::new),
        Command::Rollout(args) => rollout(args),
        Command::Bench(args) => bench(args),
        Command::Trace(args) => trace(args),
        Command::Render(args) => cli::media::render(args),
        Command::Record(args) => cli::media::record(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

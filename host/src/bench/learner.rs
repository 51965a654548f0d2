//! `host bench learner`: the MLP learner's minibatch step alone (forward,
//! the objective plugin's call, backward, global-norm clipping, Adam), per
//! seed, for seed groups of several sizes, on the fused learner and on
//! burn's, side by side in one run; with the step's FLOP count, the GFLOP/s
//! it reaches, and the GFLOP/s of one large matrix product on one core (the
//! arithmetic limit of this machine's kernels).
//!
//! One measurement is one update of one epoch of `--minibatches`
//! minibatches per seed of the group, as the trainer runs it (the fused
//! learner moving the network and Adam state out of burn and back, burn's
//! group stacking its seeds); per-seed step = time / (S x minibatches).
//! Rounds interleave every variant, so a change in the machine's load hits
//! them alike; medians are reported.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::backend::Samples;
use crate::train::config::{Preset, TrainConfig};
use crate::train::device::{self, Backend};
use crate::train::fused;
use crate::train::fused::kernels::{Mat, matmul};
use crate::train::fused::net::FlatMlp;
use crate::train::group::loss::GroupError;
use crate::train::group::model as group_model;
use crate::train::group::update::{SeedBatch, group_update};
use crate::train::model::ActorCritic;
use crate::train::objective::ClipObjective;
use crate::train::plugin::PluginObjective;
use crate::train::setup::fresh_optim;
use crate::train::update::{Batch, UpdateArgs, UpdateTiming, update};
use abi::stats::median;

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Seed-group sizes S.
    #[arg(long, value_delimiter = ',', default_values_t = vec![1, 5, 8])]
    pub group_sizes: Vec<usize>,
    /// Learners to compare.
    #[arg(long, value_delimiter = ',', default_values_t = vec!["fused".to_string(), "burn".to_string()])]
    pub learners: Vec<String>,
    /// The network and minibatch of this preset (an MLP preset).
    #[arg(long, value_enum, default_value = "paper-mlp")]
    pub preset: Preset,
    /// Minibatch steps per update (one epoch); the paper-mlp update has
    /// 1,875 samples, 59 minibatches of 32.
    #[arg(long, default_value_t = 59)]
    pub minibatches: usize,
    /// Timed rounds (every variant once per round); medians are reported.
    #[arg(long, default_value_t = 7)]
    pub repeats: usize,
    /// The objective plugin (default: the built ALR plugin).
    #[arg(long)]
    pub objective: Option<PathBuf>,
    /// One JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// A seed group of one learner: its networks, optimisers and samples.
struct Variant {
    fused: bool,
    models: Vec<Option<ActorCritic>>,
    optims: Vec<burn::optim::ModuleOptimizer>,
    samples: Vec<Samples>,
    seconds: Vec<f64>,
}

/// Multiply-adds of one sample's pass through every layer, and of the
/// backward pass's input gradients (every layer but each tower's first).
fn macs(net: &FlatMlp) -> (usize, usize) {
    let mut forward = 0;
    let mut input_grads = 0;
    for tower in [&net.actor, &net.critic] {
        for (l, at) in tower.layers.iter().enumerate() {
            forward += at.d_in * at.d_out;
            if l > 0 {
                input_grads += at.d_in * at.d_out;
            }
        }
    }
    (forward, input_grads)
}

impl Variant {
    fn new(fused: bool, s: usize, cfg: &TrainConfig, n: usize) -> anyhow::Result<Variant> {
        let dev = Backend::Flex.train_device()?;
        let obs_len = crate::train::setup::obs_len(cfg);
        let mut models = Vec::new();
        let mut samples = Vec::new();
        for seed in 0..s as u64 {
            let mut rng = Pcg64::seed_from_u64(seed);
            models.push(Some(ActorCritic::new(
                cfg.model_kind(),
                &cfg.model,
                obs_len,
                &mut rng,
                &dev,
            )));
            samples.push(Samples::new(obs_len, n, &mut rng));
        }
        Ok(Variant {
            fused,
            optims: (0..s).map(|_| fresh_optim(cfg)).collect(),
            models,
            samples,
            seconds: Vec::new(),
        })
    }

    /// One update of every seed; returns its seconds.
    fn run(&mut self, cfg: &TrainConfig, objective: &dyn ClipObjective) -> anyhow::Result<f64> {
        let dev = Backend::Flex.train_device()?;
        let mut ppo = cfg.ppo.clone();
        ppo.epochs = 1;
        let args = UpdateArgs {
            objective,
            cfg: &ppo,
            dev: &dev,
            index: 1,
            lr: ppo.lr,
        };
        let obs_fns: Vec<_> = self.samples.iter().map(Samples::obs_rows).collect();
        let batches: Vec<Batch> = self
            .samples
            .iter()
            .zip(&obs_fns)
            .map(|(s, obs)| s.as_batch(obs))
            .collect();
        let mut timing = UpdateTiming::default();
        let step_error = |e| anyhow::anyhow!("{e}");
        let started = Instant::now();
        if self.fused || self.models.len() == 1 {
            for (k, batch) in batches.iter().enumerate() {
                let model = self.models[k].take().context("internal: model lost")?;
                let mut rng = Pcg64::seed_from_u64(k as u64);
                let (model, _) = if self.fused {
                    let fresh = fresh_optim(cfg);
                    fused::update::update(
                        model,
                        &mut self.optims[k],
                        fresh,
                        batch,
                        &args,
                        &mut rng,
                        &mut timing,
                    )
                } else {
                    update(
                        model,
                        &mut self.optims[k],
                        batch,
                        &args,
                        &mut rng,
                        &mut timing,
                    )
                }
                .map_err(step_error)?;
                self.models[k] = Some(model);
            }
        } else {
            // burn's seed group: the seeds stacked into one network.
            let models: Vec<&ActorCritic> = self.models.iter().flatten().collect();
            let group = group_model::stack(&models)?;
            let mut optim = fresh_optim(cfg);
            let mut seeds: Vec<SeedBatch> = batches
                .into_iter()
                .enumerate()
                .map(|(k, batch)| SeedBatch {
                    batch,
                    rng: Pcg64::seed_from_u64(k as u64),
                    seed: k as u64,
                })
                .collect();
            group_update(group, &mut optim, &mut seeds, &args, &mut timing).map_err(
                |e| match e {
                    GroupError::Seed { error, .. } => step_error(error),
                    GroupError::Failed(e) => e,
                },
            )?;
        }
        Ok(started.elapsed().as_secs_f64())
    }
}

/// GFLOP/s of one `size`-cubed matrix product on one core (the best of a few).
fn gemm_limit(size: usize) -> f64 {
    let a: Vec<f32> = (0..size * size).map(|i| (i % 7) as f32 * 0.1).collect();
    let mut c = vec![0.0f32; size * size];
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        matmul(
            &mut c,
            Mat::new(&a, size, size),
            Mat::new(&a, size, size),
            false,
        );
        best = best.min(t.elapsed().as_secs_f64());
    }
    std::hint::black_box(&c);
    2.0 * (size as f64).powi(3) / best / 1e9
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    if args.repeats == 0 || args.minibatches == 0 {
        bail!("--repeats and --minibatches must be at least 1");
    }
    if args.group_sizes.contains(&0) {
        bail!("--group-sizes: a group has at least one seed");
    }
    let mut fused_flags = Vec::new();
    for l in &args.learners {
        fused_flags.push(match l.as_str() {
            "fused" => true,
            "burn" => false,
            other => bail!("--learners: `{other}` is not a learner (fused, burn)"),
        });
    }
    // One thread, as the trainer's default and the peers' benchmark.
    // SAFETY: nothing else runs yet: no pool, no logger thread, no tensor work.
    unsafe { device::set_threads(1) };
    let cfg = args.preset.config();
    let probe = ActorCritic::new(
        cfg.model_kind(),
        &cfg.model,
        crate::train::setup::obs_len(&cfg),
        &mut Pcg64::seed_from_u64(0),
        &Backend::Flex.train_device()?,
    );
    let net = FlatMlp::from_model(&probe)
        .with_context(|| format!("--preset {}: an MLP preset", args.preset.name()))?;
    let mb = cfg.ppo.minibatch_size;
    let (fwd, input_grads) = macs(&net);
    // Forward 2 FLOP per multiply-add; backward: weight gradients as many,
    // input gradients for every layer above the input.
    let flop_per_step = (2 * (2 * fwd + input_grads) * mb) as f64;
    let path = match &args.objective {
        Some(p) => p.clone(),
        None => crate::objective::locate::built_plugin("alr")?,
    };
    let plugin = PluginObjective::load(&path, &[])?;
    let n = mb * args.minibatches;
    let mut variants = Vec::new();
    for &s in &args.group_sizes {
        for &f in &fused_flags {
            variants.push((s, Variant::new(f, s, &cfg, n)?));
        }
    }
    // A warm-up round, then the timed rounds.
    for round in 0..=args.repeats {
        for (_, v) in variants.iter_mut() {
            let t = v.run(&cfg, &plugin)?;
            if round > 0 {
                v.seconds.push(t);
            }
        }
    }
    let limit = gemm_limit(512);
    let rows: Vec<(String, usize, f64)> = variants
        .iter()
        .map(|(s, v)| {
            let per_seed_step = median(&v.seconds) / (*s * args.minibatches) as f64;
            let name = if v.fused { "fused" } else { "burn" };
            (name.to_string(), *s, per_seed_step)
        })
        .collect();
    if args.json {
        let out = serde_json::json!({
            "preset": args.preset.name(),
            "minibatch": mb,
            "minibatches_per_update": args.minibatches,
            "flop_per_step": flop_per_step,
            "gemm_512_gflops": limit,
            "rows": rows.iter().map(|(l, s, t)| serde_json::json!({
                "learner": l, "group_size": s, "us_per_seed_step": t * 1e6,
                "gflops": flop_per_step / t / 1e9,
            })).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(ExitCode::SUCCESS);
    }
    print_table(&args, &path, mb, flop_per_step, limit, &rows);
    Ok(ExitCode::SUCCESS)
}

/// The text report: the setup, the machine's gemm rate, then one line per
/// learner and group size with its speed-up over burn at that size.
fn print_table(
    args: &BenchArgs,
    path: &std::path::Path,
    mb: usize,
    flop_per_step: f64,
    limit: f64,
    rows: &[(String, usize, f64)],
) {
    println!(
        "learner step of {} (minibatch {mb}, {} minibatches per update, objective {}), one thread, median of {} rounds",
        args.preset.name(),
        args.minibatches,
        path.display(),
        args.repeats
    );
    println!(
        "{:.2} MFLOP per step; one 512^3 gemm on this core: {limit:.1} GFLOP/s",
        flop_per_step / 1e6
    );
    println!(
        "{:<8} {:>3} {:>16} {:>9} {:>14}",
        "learner", "S", "us/seed/step", "GFLOP/s", "vs burn (S)"
    );
    for (l, s, t) in rows {
        let burn = rows
            .iter()
            .find(|(l2, s2, _)| l2 == "burn" && s2 == s)
            .map(|(_, _, b)| format!("{:.1}x faster", b / t))
            .unwrap_or_default();
        println!(
            "{l:<8} {s:>3} {:>16.1} {:>9.2} {burn:>14}",
            t * 1e6,
            flop_per_step / t / 1e9
        );
    }
}

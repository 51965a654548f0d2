//! `host bench objective`: samples/s of `eval` through the plugin versus the
//! same formula compiled into the host.
//!
//! Three paths per objective and batch size, measured interleaved (so drift
//! on a noisy machine hits all three alike), median of `--samples` timings:
//! * inline: `abi::clip`'s formula and `abi::sdk::fill_samples` loop,
//!   monomorphised in the host, exactly the code the plugin runs;
//! * plugin raw: one FFI call to the plugin's `eval`, no host-side checks;
//! * plugin checked: `Objective::eval`, what the trainer calls: parameter
//!   checks, NaN pre-fill of the outputs and the finiteness scan.

use std::hint::black_box;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use abi::clip::{self, ClipParams};
use abi::sdk::fill_samples;
use anyhow::bail;

use super::Objective;
use super::locate::{built_plugin_dir, library_file_name};
use env_pistonball::stats::median;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Plugins to measure (default: the six Rust built-ins next to this host).
    #[arg(long = "plugin", value_name = "PATH")]
    pub plugins: Vec<PathBuf>,
    /// Batch sizes.
    #[arg(long, value_delimiter = ',', default_values_t = [32usize, 4096, 1_000_000])]
    pub sizes: Vec<usize>,
    /// Timings per path and size; the median is reported.
    #[arg(long, default_value_t = 15)]
    pub samples: usize,
    /// Minimum duration of one timing, in milliseconds.
    #[arg(long, default_value_t = 20)]
    pub sample_ms: u64,
}

/// One eval over slices: `(ratio, advantage, params, loss, dloss_dr, active)`.
pub type InlineFn = fn(&[f32], &[f32], &[f64], &mut [f32], &mut [f32], Option<&mut [u8]>);

macro_rules! inline_fn {
    ($family:path) => {
        |ratio, adv, params, loss, dloss, active| {
            let prepared = ClipParams::from_params(params);
            fill_samples(
                ratio,
                adv,
                loss,
                dloss,
                active,
                #[inline(always)]
                |r, a| $family.sample(&prepared, r, a),
            );
        }
    };
}

/// The formula of built-in plugin `name`, compiled into the host (the same
/// code the plugin runs, monomorphised for that objective).
pub fn inline_objective(name: &str) -> Option<InlineFn> {
    let f: InlineFn = match name {
        "ppo" => inline_fn!(clip::PPO),
        "rb" => inline_fn!(clip::RB),
        "ppos" => inline_fn!(clip::PPOS),
        "alr" => inline_fn!(clip::ALR),
        "ppo_alr" => inline_fn!(clip::PPO_ALR),
        "rb_alr" => inline_fn!(clip::RB_ALR),
        _ => return None,
    };
    Some(f)
}

/// Deterministic inputs: r spread over [0.5, 1.5], A of both signs.
fn inputs(n: usize) -> (Vec<f32>, Vec<f32>) {
    let mut state = 0x2545_f491_u32;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        state as f32 / u32::MAX as f32
    };
    (0..n).map(|_| (0.5 + next(), next() * 4.0 - 2.0)).unzip()
}

struct Buffers {
    loss: Vec<f32>,
    dloss: Vec<f32>,
    active: Vec<u8>,
}

/// Seconds per call of `f`, timed over enough calls to last `min`.
fn time_calls(iters: usize, f: &mut dyn FnMut()) -> f64 {
    let start = Instant::now();
    for _ in 0..iters {
        f();
    }
    start.elapsed().as_secs_f64() / iters as f64
}

fn calibrate(min: Duration, f: &mut dyn FnMut()) -> usize {
    let mut iters = 1usize;
    loop {
        let start = Instant::now();
        for _ in 0..iters {
            f();
        }
        if start.elapsed() >= min / 4 || iters >= 1 << 30 {
            let per = start.elapsed().as_secs_f64() / iters as f64;
            return ((min.as_secs_f64() / per.max(1e-12)).ceil() as usize).max(1);
        }
        iters *= 2;
    }
}

/// Median samples/s of (inline, raw plugin, checked plugin).
///
/// Each call takes the next of several input windows, so that the branch
/// predictor cannot learn a small batch by heart (a trainer never passes the
/// same batch twice).
fn measure(
    objective: &Objective,
    inline: InlineFn,
    n: usize,
    args: &BenchArgs,
) -> anyhow::Result<[f64; 3]> {
    let params: Vec<f64> = objective.params().iter().map(|p| p.default).collect();
    let windows = (1usize << 16).div_ceil(n).max(1);
    let (ratio, adv) = inputs(windows * n);
    let window = |k: usize| (k % windows) * n..(k % windows + 1) * n;
    let mut bufs: [Buffers; 3] = std::array::from_fn(|_| Buffers {
        loss: vec![0.0; n],
        dloss: vec![0.0; n],
        active: vec![0; n],
    });
    let [b_inline, b_raw, b_checked] = &mut bufs;

    // Fail early, outside the timed loops, if the plugin misbehaves or does
    // not compute what the inline formula computes.
    let w = window(0);
    objective.eval(
        &ratio[w.clone()],
        &adv[w.clone()],
        &params,
        &mut b_checked.loss,
        &mut b_checked.dloss,
        Some(&mut b_checked.active),
    )?;
    inline(
        &ratio[w.clone()],
        &adv[w],
        &params,
        &mut b_inline.loss,
        &mut b_inline.dloss,
        Some(&mut b_inline.active),
    );
    if b_inline.loss != b_checked.loss
        || b_inline.dloss != b_checked.dloss
        || b_inline.active != b_checked.active
    {
        bail!(
            "plugin {} and its inline formula disagree; the benchmark would compare different code",
            objective.label()
        );
    }

    let (mut k_inline, mut k_raw, mut k_checked) = (0usize, 0usize, 0usize);
    let mut paths: [Box<dyn FnMut() + '_>; 3] = [
        Box::new(|| {
            let w = window(k_inline);
            k_inline += 1;
            inline(
                black_box(&ratio[w.clone()]),
                &adv[w],
                &params,
                &mut b_inline.loss,
                &mut b_inline.dloss,
                Some(&mut b_inline.active),
            );
            black_box(&b_inline.loss);
        }),
        Box::new(|| {
            let w = window(k_raw);
            k_raw += 1;
            let outcome = objective.call_raw(
                black_box(&ratio[w.clone()]),
                &adv[w],
                &params,
                &mut b_raw.loss,
                &mut b_raw.dloss,
                Some(&mut b_raw.active),
            );
            black_box(&outcome.is_ok());
        }),
        Box::new(|| {
            let w = window(k_checked);
            k_checked += 1;
            let result = objective.eval(
                black_box(&ratio[w.clone()]),
                &adv[w],
                &params,
                &mut b_checked.loss,
                &mut b_checked.dloss,
                Some(&mut b_checked.active),
            );
            black_box(&result.is_ok());
        }),
    ];
    let min = Duration::from_millis(args.sample_ms);
    let iters: Vec<usize> = paths
        .iter_mut()
        .map(|f| calibrate(min, f.as_mut()))
        .collect();
    let mut timings: [Vec<f64>; 3] = Default::default();
    for _ in 0..args.samples.max(1) {
        for (k, f) in paths.iter_mut().enumerate() {
            timings[k].push(time_calls(iters[k], f.as_mut()));
        }
    }
    Ok(timings.map(|t| n as f64 / median(&t)))
}

fn default_plugins() -> anyhow::Result<Vec<PathBuf>> {
    let dir = built_plugin_dir()?;
    Ok(clip::BUILTINS
        .iter()
        .map(|(name, _)| dir.join(library_file_name(name)))
        .collect())
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let paths = if args.plugins.is_empty() {
        default_plugins()?
    } else {
        args.plugins.clone()
    };
    println!(
        "eval throughput, million samples/s (median of {} timings of >= {} ms each; active flags written)\n",
        args.samples, args.sample_ms
    );
    println!(
        "| objective | n | inline | plugin raw | plugin checked | raw / inline | checked / inline |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|");
    for path in &paths {
        let objective = Objective::load(path)?;
        let Some(inline) = inline_objective(objective.name()) else {
            eprintln!(
                "skipping {}: no inline twin of objective {:?} in the host",
                path.display(),
                objective.name()
            );
            continue;
        };
        for &n in &args.sizes {
            let [inline_rate, raw_rate, checked_rate] = measure(&objective, inline, n, &args)?;
            println!(
                "| {} | {n} | {:.1} | {:.1} | {:.1} | {:.3} | {:.3} |",
                objective.name(),
                inline_rate / 1e6,
                raw_rate / 1e6,
                checked_rate / 1e6,
                raw_rate / inline_rate,
                checked_rate / inline_rate
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

//! `host bench backend`: the trainer's two networks on each burn backend
//! compiled into this host (flex always; ndarray with `--features ndarray`;
//! a GPU backend with its feature), side by side in one run.
//!
//! Each workload is the trainer's own code on synthetic data: a training step
//! is one `update::update` pass over exactly one minibatch (forward, the
//! inline PPO objective, backward, global-norm clipping, Adam), an inference
//! is `rollout::infer` on a batch of the rollout's size. Repeats interleave the
//! backends and the workloads (every workload on every backend once, then
//! again, ...), so that a change in the machine's load hits all of them
//! alike; the medians are reported with their ratio to flex.

use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use burn::module::Module;
use burn::optim::AdamConfig;
use burn::tensor::Device;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use crate::train::action::Actions;
use crate::train::config::{ModelKind, Preset, TanhImpl, TrainConfig};
use crate::train::device::{self, Backend};
use crate::train::model::{ActorCritic, PoolOrder};
use crate::train::objective::InlinePpoClip;
use crate::train::rollout::{ObsRows, infer};
use crate::train::update::{Batch, UpdateArgs, UpdateTiming, update};
use abi::stats::median;

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Backends to compare (default: every one compiled in).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub devices: Vec<Backend>,
    /// Timed repeats of each workload per backend; medians are reported.
    #[arg(long, default_value_t = 7)]
    pub repeats: usize,
    /// Threads of the CPU kernels (rayon); 0 = one per core.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Leave out the CNN (its ndarray training step takes seconds).
    #[arg(long)]
    pub no_cnn: bool,
    /// One JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Work {
    Train,
    Infer,
}

/// One workload: a network of a preset and a batch size.
struct Workload {
    label: String,
    config: TrainConfig,
    work: Work,
    batch: usize,
    /// The CNN's ReLU/max-pool order (the same function either way).
    pool_order: PoolOrder,
}

fn workloads(with_cnn: bool) -> Vec<Workload> {
    let cpu = Preset::Cpu.config();
    let paper = Preset::Paper.config();
    // Inference batches are one rollout step of each preset (all agents of
    // all environments); the MLP's 512 is the batch the reference
    // figures used, 1920 the cpu preset's minibatch; 32 the paper's.
    let infer_cpu = cpu.rollout.n_envs * cpu.env.n_pistons;
    let infer_paper = paper.rollout.n_envs * paper.env.n_pistons;
    // The same MLP with burn's exact tanh, for the gain of the default's
    // sigmoid form (`model.tanh`).
    let mut cpu_libm = cpu.clone();
    cpu_libm.model.tanh = TanhImpl::Libm;
    let mut out = vec![
        (cpu.clone(), Work::Train, 512),
        (cpu.clone(), Work::Train, cpu.ppo.minibatch_size),
        (cpu_libm.clone(), Work::Train, cpu.ppo.minibatch_size),
        (cpu.clone(), Work::Infer, infer_cpu),
        (cpu_libm, Work::Infer, infer_cpu),
    ]
    .into_iter()
    .map(|(c, w, b)| (c, w, b, PoolOrder::default()))
    .collect::<Vec<_>>();
    if with_cnn {
        // The CNN in its order and in the other, which computes the same
        // numbers: the gain of pooling before the ReLU.
        for order in [PoolOrder::PoolThenRelu, PoolOrder::ReluThenPool] {
            out.push((paper.clone(), Work::Train, paper.ppo.minibatch_size, order));
            out.push((paper.clone(), Work::Infer, infer_paper, order));
        }
    }
    out.into_iter()
        .map(|(config, work, batch, pool_order)| {
            let net = match config.model_kind() {
                ModelKind::Cnn => "CNN",
                _ => "MLP",
            };
            let what = match work {
                Work::Train => "training step",
                Work::Infer => "inference",
            };
            let tanh = match (config.model_kind(), config.model.tanh) {
                (ModelKind::Cnn, _) => match pool_order {
                    PoolOrder::PoolThenRelu => ", max-pool then ReLU",
                    PoolOrder::ReluThenPool => ", ReLU then max-pool",
                },
                (_, TanhImpl::Sigmoid) => ", sigmoid tanh",
                (_, TanhImpl::Libm) => ", libm tanh",
            };
            Workload {
                label: format!("{net} {what}, batch {batch}{tanh}"),
                config,
                work,
                batch,
                pool_order,
            }
        })
        .collect()
}

/// Synthetic samples of a workload: observations in [0, 1], random actions,
/// advantages and value targets.
pub(crate) struct Samples {
    pub obs: Vec<f32>,
    pub obs_len: usize,
    pub actions: Actions,
    pub logp: Vec<f32>,
    pub adv: Vec<f32>,
    pub values: Vec<f32>,
    pub targets: Vec<f32>,
}

impl Samples {
    /// Row i of the observations appended to `out` (a [`Batch`]'s source).
    pub(crate) fn obs_rows(&self) -> impl Fn(usize, &mut Vec<f32>) + '_ {
        move |i, out| out.extend_from_slice(&self.obs[i * self.obs_len..(i + 1) * self.obs_len])
    }

    /// The samples as one update's batch, `obs` from [`Samples::obs_rows`].
    pub(crate) fn as_batch<'a>(&'a self, obs: &'a dyn Fn(usize, &mut Vec<f32>)) -> Batch<'a> {
        Batch {
            obs,
            obs_len: self.obs_len,
            actions: &self.actions,
            logp: &self.logp,
            adv: &self.adv,
            values: &self.values,
            targets: &self.targets,
        }
    }

    pub(crate) fn new(obs_len: usize, n: usize, rng: &mut Pcg64) -> Self {
        let mut uniform = |lo: f32, hi: f32, k: usize| -> Vec<f32> {
            (0..k).map(|_| rng.random_range(lo..hi)).collect()
        };
        let obs = uniform(0.0, 1.0, n * obs_len);
        let adv = uniform(-1.0, 1.0, n);
        let values = uniform(-1.0, 1.0, n);
        let targets = uniform(-1.0, 1.0, n);
        Samples {
            obs,
            obs_len,
            actions: Actions::Discrete((0..n).map(|i| (i % 3) as i64).collect()),
            logp: vec![(1.0f32 / 3.0).ln(); n],
            adv,
            values,
            targets,
        }
    }
}

/// A network of the workload's config on `backend`, with its Adam.
struct Subject {
    backend: Backend,
    dev: Device,
    model: Option<ActorCritic>,
    optim: burn::optim::ModuleOptimizer,
}

impl Subject {
    fn new(backend: Backend, w: &Workload, obs_len: usize) -> anyhow::Result<Self> {
        let dev = backend.train_device()?;
        let mut rng = Pcg64::seed_from_u64(7);
        let model = match ActorCritic::new(
            w.config.model_kind(),
            &w.config.model,
            obs_len,
            &mut rng,
            &dev,
        ) {
            ActorCritic::Cnn(cnn) => ActorCritic::Cnn(cnn.with_pool_order(w.pool_order)),
            mlp => mlp,
        };
        let optim = AdamConfig::new()
            .with_epsilon(w.config.ppo.adam_eps as f32)
            .init();
        Ok(Subject {
            backend,
            dev,
            model: Some(model),
            optim,
        })
    }

    /// Runs the workload once; returns its seconds.
    fn run(&mut self, w: &Workload, s: &Samples, rng: &mut Pcg64) -> anyhow::Result<f64> {
        match w.work {
            Work::Infer => self.infer_once(s),
            Work::Train => self.train_step(w, s, rng),
        }
    }

    fn infer_once(&self, s: &Samples) -> anyhow::Result<f64> {
        let model = self.model.as_ref().context("internal: model lost")?.valid();
        let rows = ObsRows::F32(s.obs.clone());
        let idev = self.dev.clone().inner();
        let started = Instant::now();
        std::hint::black_box(infer(&model, &rows, s.obs_len, &idev)?);
        Ok(started.elapsed().as_secs_f64())
    }

    /// One `update` pass of one epoch over exactly one minibatch: one
    /// gradient step, as the trainer takes it.
    fn train_step(&mut self, w: &Workload, s: &Samples, rng: &mut Pcg64) -> anyhow::Result<f64> {
        let obs = s.obs_rows();
        let batch = s.as_batch(&obs);
        let mut ppo = w.config.ppo.clone();
        ppo.epochs = 1;
        ppo.minibatch_size = w.batch;
        let objective = InlinePpoClip { eps: 0.2 };
        let mut timing = UpdateTiming::default();
        let model = self.model.take().context("internal: model lost")?;
        let started = Instant::now();
        let args = UpdateArgs {
            objective: &objective,
            cfg: &ppo,
            dev: &self.dev,
            index: 0,
            lr: ppo.lr,
        };
        let (model, _) = update(model, &mut self.optim, &batch, &args, rng, &mut timing)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        self.dev
            .sync()
            .map_err(|e| anyhow::anyhow!("{} device sync failed: {e:?}", self.backend.name()))?;
        let seconds = started.elapsed().as_secs_f64();
        self.model = Some(model);
        Ok(seconds)
    }
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    if args.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    let backends = if args.devices.is_empty() {
        Backend::compiled()
    } else {
        args.devices.clone()
    };
    for b in &backends {
        b.check_compiled()?;
    }
    // SAFETY: nothing else runs yet: no pool, no logger thread, no tensor work.
    unsafe { device::set_threads(args.threads) };
    let threads = if args.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        args.threads
    };
    if !args.json {
        print_table_head(&backends, threads, args.repeats);
    }
    // Every workload's subjects first, then the repeats with the workloads
    // interleaved too (A1 B1 C1 ..., A2 B2 C2 ...): two workloads that are
    // compared (the tanh forms, the pool orders) meet the same load.
    struct Bench {
        w: Workload,
        samples: Samples,
        subjects: Vec<Subject>,
        times: Vec<Vec<f64>>,
    }
    let mut rng = Pcg64::seed_from_u64(11);
    let mut benches = workloads(!args.no_cnn)
        .into_iter()
        .map(|w| {
            let obs_len = w.config.env.obs_layout().shape.iter().product();
            let samples = Samples::new(obs_len, w.batch, &mut rng);
            let subjects = backends
                .iter()
                .map(|&b| Subject::new(b, &w, obs_len))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let times = vec![Vec::with_capacity(args.repeats); subjects.len()];
            Ok(Bench {
                w,
                samples,
                subjects,
                times,
            })
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    for rep in 0..=args.repeats {
        for b in &mut benches {
            for (k, subject) in b.subjects.iter_mut().enumerate() {
                let seconds = subject
                    .run(&b.w, &b.samples, &mut rng)
                    .with_context(|| format!("{} on {}", b.w.label, subject.backend.name()))?;
                if rep > 0 {
                    b.times[k].push(seconds);
                }
            }
        }
    }
    let mut report = Vec::new();
    for Bench { w, times, .. } in &benches {
        let medians: Vec<f64> = times.iter().map(|t| median(t)).collect();
        if !args.json {
            print_row(&w.label, &backends, &medians);
        }
        report.push(serde_json::json!({
            "workload": w.label,
            "batch": w.batch,
            "median_ms": backends.iter().zip(&medians)
                .map(|(b, m)| (b.name().to_string(), serde_json::json!(m * 1e3)))
                .collect::<serde_json::Map<_, _>>(),
        }));
    }
    if args.json {
        println!(
            "{}",
            serde_json::json!({ "threads": threads, "repeats": args.repeats, "results": report })
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The table's title line and header: a column per backend, then each
/// backend's time over flex's.
fn print_table_head(backends: &[Backend], threads: usize, repeats: usize) {
    println!(
        "host bench backend: {} threads, {} timed repeats (+1 warm-up) per workload and backend, medians in ms",
        threads, repeats
    );
    if !Backend::Ndarray.is_compiled() {
        println!(
            "(ndarray is not compiled in: build with `cargo build --release -p host --features ndarray` to compare it)"
        );
    }
    let head: String = backends
        .iter()
        .map(|b| format!(" {} |", b.name()))
        .collect();
    let others = backends.iter().filter(|&&b| b != Backend::Flex);
    let ratios: String = others
        .clone()
        .map(|b| format!(" {} / flex |", b.name()))
        .collect();
    println!("\n| workload |{head}{ratios}");
    println!("|---|{}", "---|".repeat(backends.len() + others.count()));
}

/// One workload's row: each backend's median in ms, then its ratio to flex.
fn print_row(label: &str, backends: &[Backend], medians: &[f64]) {
    let flex = backends
        .iter()
        .position(|&b| b == Backend::Flex)
        .map(|k| medians[k]);
    let cells: String = medians
        .iter()
        .map(|m| format!(" {:.3} |", m * 1e3))
        .collect();
    let ratio_cells: String = backends
        .iter()
        .zip(medians)
        .filter(|(b, _)| **b != Backend::Flex)
        .map(|(_, m)| flex.map_or(" - |".into(), |f| format!(" {:.2}x |", m / f)))
        .collect();
    println!("| {} |{cells}{ratio_cells}", label);
}

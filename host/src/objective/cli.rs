//! `host objective check|eval|plot|new`: the plugin author's tools.

use std::io::{BufRead, BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};

use super::{Objective, check, parse_override, plot_objectives};

#[derive(clap::Subcommand)]
pub enum ObjectiveCmd {
    /// Conformance check: prints the descriptor and runs finiteness,
    /// finite-difference, continuity, thread-safety and parameter checks.
    /// Exits non-zero when any check fails.
    Check {
        /// The plugin: a name looked up on the plugin search path (`alr`
        /// for libalr.so) or the library's path (e.g. ./libsoftclip.so).
        path: PathBuf,
        /// List every problem of a failed check (by default the first
        /// few, with the count).
        #[arg(long, short)]
        verbose: bool,
    },
    /// Reads CSV rows `r,A` on stdin, writes `r,A,L,dLdr,active` on stdout.
    Eval {
        /// The plugin: a name (`alr`) or the library's path.
        path: PathBuf,
        /// A parameter override, `name=value` (repeatable).
        #[arg(long = "param", value_name = "NAME=VALUE")]
        params: Vec<String>,
    },
    /// Plots L(r) for A = +1 and A = -1, r in [0, 2.5], for one or several
    /// plugins overlaid; writes FILE's stem as .svg, .png and .csv.
    Plot {
        /// The plugins: names (`alr`) or the libraries' paths.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// `name=value`, applied to every plugin that has that parameter.
        #[arg(long = "param", value_name = "NAME=VALUE")]
        params: Vec<String>,
        /// Output file; its extension (if any) is replaced.
        #[arg(long)]
        out: PathBuf,
    },
    /// Writes a plugin project that builds outside this repository (a
    /// smooth soft clip to edit): Rust (a crate on the `abi` SDK, with the
    /// workspace's Cargo.lock) or C (the header and a Makefile).
    New {
        /// The plugin's name: lower-case letters, digits, `_` (libNAME.so).
        name: String,
        #[arg(long, value_enum, default_value = "rust")]
        lang: super::new::Lang,
        /// The project folder (default ./NAME); must not exist or be empty.
        #[arg(long)]
        dir: Option<PathBuf>,
        /// The `abi` crate to depend on (Rust; default: this host's checkout).
        #[arg(long)]
        abi: Option<PathBuf>,
    },
}

pub fn run(cmd: ObjectiveCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        ObjectiveCmd::Check { path, verbose } => run_check(&Objective::find(&path)?, verbose),
        ObjectiveCmd::Eval { path, params } => run_eval(&Objective::find(&path)?, &params),
        ObjectiveCmd::Plot { paths, params, out } => run_plot(&paths, &params, out),
        ObjectiveCmd::New {
            name,
            lang,
            dir,
            abi,
        } => {
            let dir = super::new::create(&name, lang, dir.as_deref(), abi.as_deref())?;
            println!("{}", super::new::next_steps(&name, lang, &dir));
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// How many problems of a failed check are listed without `--verbose`.
pub const SHOWN_PROBLEMS: usize = 5;

fn run_check(objective: &Objective, verbose: bool) -> anyhow::Result<ExitCode> {
    println!("{}\n", check::describe(objective));
    println!("{}\n", check::probed_sets_text(objective));
    let outcomes = check::run_checks(objective);
    for outcome in &outcomes {
        if outcome.passed {
            println!("PASS {:<15} {}", outcome.name, outcome.detail);
            continue;
        }
        let n = outcome.problems.len();
        let shown = if verbose { n } else { n.min(SHOWN_PROBLEMS) };
        println!("FAIL {:<15} {n} problem(s):", outcome.name);
        for problem in &outcome.problems[..shown] {
            println!("       {problem}");
        }
        if shown < n {
            println!(
                "       ... and {} more (--verbose lists all {n})",
                n - shown
            );
        }
    }
    let failed = outcomes.iter().filter(|o| !o.passed).count();
    if failed == 0 {
        println!("\nall {} checks passed", outcomes.len());
        Ok(ExitCode::SUCCESS)
    } else {
        println!("\n{failed} of {} checks FAILED", outcomes.len());
        Ok(ExitCode::FAILURE)
    }
}

fn parse_overrides(texts: &[String]) -> anyhow::Result<Vec<(String, f64)>> {
    texts
        .iter()
        .map(|t| parse_override(t).map_err(Into::into))
        .collect()
}

/// Parses one `r,A` row; `None` for a header such as `r,A`.
fn parse_row(line: &str, number: usize) -> anyhow::Result<Option<(f32, f32)>> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    let [r, a] = fields[..] else {
        bail!("stdin line {number}: expected two fields `r,A`, got {line:?}");
    };
    match (r.parse::<f32>(), a.parse::<f32>()) {
        (Ok(r), Ok(a)) if !(r.is_finite() && a.is_finite()) => bail!(
            "stdin line {number}: {line:?} is not finite; the ratio and the advantage must be finite numbers (the plugin is never called on NaN or inf in training)"
        ),
        (Ok(r), Ok(a)) => Ok(Some((r, a))),
        _ if number == 1 => Ok(None),
        _ => bail!("stdin line {number}: {line:?} is not two numbers `r,A`"),
    }
}

fn run_eval(objective: &Objective, overrides: &[String]) -> anyhow::Result<ExitCode> {
    let params = objective.resolve_params(&parse_overrides(overrides)?)?;
    let (mut ratio, mut adv) = (Vec::new(), Vec::new());
    for (i, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line.context("cannot read stdin")?;
        if line.trim().is_empty() {
            continue;
        }
        if let Some((r, a)) = parse_row(&line, i + 1)? {
            ratio.push(r);
            adv.push(a);
        }
    }
    let e = objective.eval_owned(&ratio, &adv, &params)?;
    let mut out = BufWriter::new(std::io::stdout().lock());
    writeln!(out, "r,A,L,dLdr,active")?;
    for i in 0..ratio.len() {
        writeln!(
            out,
            "{},{},{},{},{}",
            ratio[i], adv[i], e.loss[i], e.dloss_dr[i], e.active[i]
        )?;
    }
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}

fn run_plot(paths: &[PathBuf], overrides: &[String], out: PathBuf) -> anyhow::Result<ExitCode> {
    let overrides = parse_overrides(overrides)?;
    let objectives = paths
        .iter()
        .map(|p| Objective::find(p))
        .collect::<anyhow::Result<Vec<_>>>()?;
    for (name, _) in &overrides {
        if !objectives
            .iter()
            .any(|o| o.params().iter().any(|p| &p.name == name))
        {
            bail!("--param {name}: none of the plotted plugins has a parameter named {name:?}");
        }
    }
    let mut curves = Vec::with_capacity(objectives.len());
    for objective in &objectives {
        let mine: Vec<(String, f64)> = overrides
            .iter()
            .filter(|(n, _)| objective.params().iter().any(|p| &p.name == n))
            .cloned()
            .collect();
        curves.push((objective, objective.resolve_params(&mine)?));
    }
    let stem = out.with_extension("");
    plot_objectives(&curves, &stem)?;
    for ext in ["svg", "png", "csv"] {
        println!("wrote {}.{ext}", stem.display());
    }
    Ok(ExitCode::SUCCESS)
}

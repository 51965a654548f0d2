//! `env-multiwalker trace`: every walker's bodies over the first steps under
//! a constant action, the gait, or a recorded action file (`--actions`,
//! with `--json` the hulls per step for scripts/multiwalker_probe/open_loop.py).

use anyhow::Context;
use clap::Args;
use env_multiwalker::config::Config;
use env_multiwalker::consts::{ACT_DIM, OBS_DIM};

use crate::ConfigArgs;

#[derive(Args, Debug)]
pub struct TraceArgs {
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Steps to run (at most; the episode's end stops the trace). Default 8,
    /// or every line of --actions.
    #[arg(long)]
    steps: Option<u32>,
    /// The walker whose bodies are printed.
    #[arg(long, default_value_t = 0)]
    walker: usize,
    /// The action every walker takes, four comma-separated floats.
    #[arg(long, default_value = "0,0,0,0", value_delimiter = ',')]
    action: Vec<f32>,
    /// Every walker runs the scripted gait instead of --action.
    #[arg(long, conflicts_with = "actions")]
    gait: bool,
    /// A recorded action sequence, one line per step: n_walkers * 4 floats
    /// (walker 0's four joints, then walker 1's, ...) separated by spaces or
    /// commas; blank lines and lines starting with `#` are skipped. For the
    /// open-loop comparison (scripts/multiwalker_probe/open_loop.py).
    #[arg(long, value_name = "FILE")]
    actions: Option<std::path::PathBuf>,
    /// Print one JSON object with every walker's hull origin after the reset
    /// and after each step, instead of one walker's bodies as text.
    #[arg(long)]
    json: bool,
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

/// Where each step's actions come from in a trace.
enum ActionSource {
    /// The same action for every walker at every step (`--action`).
    Constant(Vec<f32>),
    /// Each walker's scripted gait on its own observation (`--gait`).
    Gait { offset: u32 },
    /// One recorded row of `n_walkers * 4` floats per step (`--actions`).
    Recorded(Vec<Vec<f32>>),
}

impl ActionSource {
    /// Writes step `t`'s actions (`t` = 0 for the first step) given the
    /// observations the step starts from.
    fn fill(&self, t: u32, obs: &[f32], actions: &mut [f32]) {
        match self {
            ActionSource::Constant(a) => {
                for chunk in actions.chunks_exact_mut(ACT_DIM) {
                    chunk.copy_from_slice(a);
                }
            }
            ActionSource::Gait { offset } => {
                for (o, a) in obs
                    .chunks_exact(OBS_DIM)
                    .zip(actions.chunks_exact_mut(ACT_DIM))
                {
                    a.copy_from_slice(&env_multiwalker::gait::action(o, offset + t));
                }
            }
            // The caller never asks past the recording (see `trace_steps`).
            ActionSource::Recorded(rows) => actions.copy_from_slice(&rows[t as usize]),
        }
    }
}

/// The format `--actions` expects, for error messages.
fn actions_format(n_walkers: usize) -> String {
    format!(
        "one line per step of {} floats (4 per walker, n_walkers = {n_walkers}) separated by spaces or commas; blank lines and lines starting with # are skipped",
        n_walkers * ACT_DIM
    )
}

/// The rows of an action file's text: `n_walkers * 4` finite floats each.
/// The error names the line and the format.
fn parse_actions(text: &str, n_walkers: usize) -> Result<Vec<Vec<f32>>, String> {
    let want = n_walkers * ACT_DIM;
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|f| !f.is_empty())
            .collect();
        if fields.len() != want {
            return Err(format!(
                "line {}: {} floats, expected {}",
                k + 1,
                fields.len(),
                actions_format(n_walkers)
            ));
        }
        let mut row = Vec::with_capacity(want);
        for f in fields {
            // The game clips actions to [-1, 1], but a NaN or an infinity
            // in a recording is a broken recording, not an action.
            match f.parse::<f32>() {
                Ok(v) if v.is_finite() => row.push(v),
                _ => {
                    return Err(format!(
                        "line {}: {f:?} is not a finite float; expected {}",
                        k + 1,
                        actions_format(n_walkers)
                    ));
                }
            }
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(format!(
            "no action lines; expected {}",
            actions_format(n_walkers)
        ));
    }
    Ok(rows)
}

/// `parse_actions` on a file, the error naming the file.
fn read_actions(path: &std::path::Path, n_walkers: usize) -> anyhow::Result<Vec<Vec<f32>>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read action file {}", path.display()))?;
    parse_actions(&text, n_walkers)
        .map_err(|e| anyhow::anyhow!("action file {}: {e}", path.display()))
}

/// Every walker's hull origin after the reset (`hulls[0]`) and after each
/// step (`hulls[t]`), `None` once a walker's bodies were removed; the step
/// that ended the episode is the last one.
#[derive(Debug, PartialEq)]
struct HullTrace {
    seed: u64,
    hulls: Vec<Vec<Option<(f64, f64)>>>,
    ended_at: Option<u32>,
}

impl HullTrace {
    fn to_json(&self) -> String {
        // Non-finite positions are not JSON numbers; write them as null
        // rather than print an unreadable file.
        let num = |v: f64| {
            if v.is_finite() {
                format!("{v}")
            } else {
                "null".to_string()
            }
        };
        let steps: Vec<String> = self
            .hulls
            .iter()
            .map(|walkers| {
                let w: Vec<String> = walkers
                    .iter()
                    .map(|h| match h {
                        Some((x, y)) => format!("[{}, {}]", num(*x), num(*y)),
                        None => "null".to_string(),
                    })
                    .collect();
                format!("[{}]", w.join(", "))
            })
            .collect();
        let ended = self
            .ended_at
            .map_or_else(|| "null".to_string(), |t| t.to_string());
        format!(
            "{{\"seed\": {}, \"n_walkers\": {}, \"ended_at\": {ended}, \"hulls\": [{}]}}",
            self.seed,
            self.hulls.first().map_or(0, Vec::len),
            steps.join(", ")
        )
    }
}

/// The reset on `seed` (the reference's `reset(seed=seed)`), optionally
/// followed by body states from a file, as a trace starts.
fn trace_start(
    config: &Config,
    seed: u64,
    from_state: Option<&std::path::Path>,
) -> anyhow::Result<(env_multiwalker::game::Game, Vec<f32>)> {
    let mut game = env_multiwalker::game::Game::new(config, seed);
    let mut obs = vec![0.0; config.n_walkers * OBS_DIM];
    game.reset_with_seed(seed, &mut obs);
    if let Some(path) = from_state {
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
    Ok((game, obs))
}

/// Runs up to `steps` steps from the trace's start under `source`,
/// recording every hull.
fn hull_trace(
    config: &Config,
    seed: u64,
    from_state: Option<&std::path::Path>,
    source: &ActionSource,
    steps: u32,
) -> anyhow::Result<HullTrace> {
    let n = config.n_walkers;
    let (mut game, mut obs) = trace_start(config, seed, from_state)?;
    let mut rewards = vec![0.0; n];
    let mut actions = vec![0.0; n * ACT_DIM];
    let read = |game: &env_multiwalker::game::Game| -> Vec<Option<(f64, f64)>> {
        (0..n).map(|i| game.hull_position(i)).collect()
    };
    let mut hulls = vec![read(&game)];
    let mut ended_at = None;
    for t in 0..steps {
        source.fill(t, &obs, &mut actions);
        let status = game.step(&actions, &mut obs, &mut rewards)?;
        hulls.push(read(&game));
        if status.ended() {
            ended_at = Some(t + 1);
            break;
        }
    }
    Ok(HullTrace {
        seed,
        hulls,
        ended_at,
    })
}

/// The steps a trace runs: `--steps` (default 8), and never past the end of
/// a recording.
fn trace_steps(requested: Option<u32>, source: &ActionSource) -> u32 {
    match source {
        ActionSource::Recorded(rows) => {
            let len = u32::try_from(rows.len()).unwrap_or(u32::MAX);
            requested.map_or(len, |s| s.min(len))
        }
        _ => requested.unwrap_or(8),
    }
}

pub fn trace(args: TraceArgs) -> anyhow::Result<()> {
    let config = args.config.build()?;
    anyhow::ensure!(args.action.len() == ACT_DIM, "--action takes 4 floats");
    let n = config.n_walkers;
    let source = if let Some(path) = &args.actions {
        ActionSource::Recorded(read_actions(path, n)?)
    } else if args.gait {
        ActionSource::Gait {
            offset: args.gait_offset,
        }
    } else {
        ActionSource::Constant(args.action.clone())
    };
    let steps = trace_steps(args.steps, &source);
    if args.json {
        let trace = hull_trace(
            &config,
            args.seed,
            args.from_state.as_deref(),
            &source,
            steps,
        )?;
        println!("{}", trace.to_json());
        return Ok(());
    }
    let (mut game, mut obs) = trace_start(&config, args.seed, args.from_state.as_deref())?;
    let mut rewards = vec![0.0; n];
    let names = ["hull", "upper-1", "lower-1", "upper+1", "lower+1"];
    let mut actions = vec![0.0; n * ACT_DIM];
    for t in 0..=steps {
        if t > 0 {
            source.fill(t - 1, &obs, &mut actions);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Cli, Command};
    use clap::Parser;
    use env_multiwalker::rng::NumpyRng;
    use std::io::Write;

    fn zero_rows(n_walkers: usize, steps: usize) -> Vec<Vec<f32>> {
        vec![vec![0.0; n_walkers * ACT_DIM]; steps]
    }

    /// Uniform [-1, 1] rows from a fixed stream, as open_loop.py writes them.
    fn random_rows(n_walkers: usize, steps: usize, seed: u64) -> Vec<Vec<f32>> {
        let mut rng = NumpyRng::new(seed);
        (0..steps)
            .map(|_| {
                (0..n_walkers * ACT_DIM)
                    .map(|_| rng.uniform(-1.0, 1.0) as f32)
                    .collect()
            })
            .collect()
    }

    #[test]
    fn an_action_file_reads_spaces_commas_comments_and_exact_floats() {
        let text = "# step 1\n0.5 -0.25, 1,0 0 0 0 0 0 0 0 -1\n\n  0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9,1.0,-0.5,0.33333334\n";
        let rows = parse_actions(text, 3).expect("a good file");
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0][..4], [0.5, -0.25, 1.0, 0.0]);
        assert_eq!(rows[0][11], -1.0);
        // The shortest repr of an f32 (as numpy prints it) reads back as
        // the same f32, so both sides take the same actions bit for bit.
        assert_eq!(rows[1][11], 1.0f32 / 3.0);
        assert_eq!(parse_actions("1 2 3 4\n", 1).expect("n = 1").len(), 1);
    }

    #[test]
    fn a_bad_action_file_is_an_error_naming_the_file_line_and_format() {
        let wrong_count = parse_actions("0 0 0 0\n0 0 0\n", 1).expect_err("3 floats");
        assert!(wrong_count.contains("line 2"), "{wrong_count}");
        assert!(wrong_count.contains("3 floats, expected"), "{wrong_count}");
        assert!(
            wrong_count.contains("4 floats (4 per walker, n_walkers = 1)"),
            "{wrong_count}"
        );
        let not_a_number = parse_actions("0 0 x 0\n", 1).expect_err("x");
        assert!(
            not_a_number.contains("line 1: \"x\" is not a finite float"),
            "{not_a_number}"
        );
        let nan = parse_actions("0 0 NaN 0\n", 1).expect_err("NaN");
        assert!(nan.contains("\"NaN\" is not a finite float"), "{nan}");
        let empty = parse_actions("# nothing\n\n", 3).expect_err("no rows");
        assert!(empty.contains("no action lines"), "{empty}");
        assert!(empty.contains("12 floats"), "{empty}");

        let mut file = tempfile::NamedTempFile::new().expect("temp file");
        writeln!(file, "0 0 0 0 0 0 0 0 0 0 0").expect("write");
        let err = format!(
            "{:#}",
            read_actions(file.path(), 3).expect_err("11 floats for 3 walkers")
        );
        assert!(err.contains(&file.path().display().to_string()), "{err}");
        assert!(
            err.contains("line 1: 11 floats, expected one line per step of 12 floats"),
            "{err}"
        );
        let missing = std::path::Path::new("/nonexistent/actions.txt");
        let err = format!("{:#}", read_actions(missing, 3).expect_err("missing"));
        assert!(
            err.contains("cannot read action file /nonexistent/actions.txt"),
            "{err}"
        );
    }

    #[test]
    fn the_json_has_a_row_per_step_and_a_hull_per_walker_and_stops_at_the_end() {
        let config = Config::default();
        let source = ActionSource::Recorded(zero_rows(3, 5));
        let trace =
            hull_trace(&config, 0, None, &source, trace_steps(None, &source)).expect("trace");
        let v: serde_json::Value = serde_json::from_str(&trace.to_json()).expect("valid JSON");
        assert_eq!(v["seed"], 0);
        assert_eq!(v["n_walkers"], 3);
        assert!(v["ended_at"].is_null());
        let hulls = v["hulls"].as_array().expect("hulls");
        assert_eq!(hulls.len(), 6, "the reset and 5 steps");
        for step in hulls {
            let walkers = step.as_array().expect("walkers");
            assert_eq!(walkers.len(), 3);
            for h in walkers {
                assert_eq!(h.as_array().map(Vec::len), Some(2), "{h}");
            }
        }
        // Row 0 is the reset pose: each hull at the reference's start x.
        for (i, h) in trace.hulls[0].iter().enumerate() {
            let (x, _) = h.expect("present at reset");
            assert!(
                (x - env_multiwalker::consts::start_x(i)).abs() < 1e-5,
                "{x}"
            );
        }
        // --steps caps a recording, never extends it.
        assert_eq!(trace_steps(Some(3), &source), 3);
        assert_eq!(trace_steps(Some(30), &source), 5);

        // Zero action falls within 500 steps: the trace ends at that step,
        // whose row is the last, with the fallen walker removed.
        let long = ActionSource::Recorded(zero_rows(3, 500));
        let trace = hull_trace(&config, 0, None, &long, 500).expect("trace");
        let end = trace.ended_at.expect("zero action falls");
        assert!(end < 500, "{end}");
        assert_eq!(trace.hulls.len(), end as usize + 1);
        let last = trace.hulls.last().expect("rows");
        assert!(last.iter().any(Option::is_none), "{last:?}");
        assert!(trace.to_json().contains("null"));
    }

    #[test]
    fn a_recorded_trace_is_deterministic_and_follows_its_actions() {
        let config = Config::default();
        let a = ActionSource::Recorded(random_rows(3, 40, 1));
        let b = ActionSource::Recorded(random_rows(3, 40, 2));
        let first = hull_trace(&config, 7, None, &a, 40).expect("trace");
        let again = hull_trace(&config, 7, None, &a, 40).expect("trace");
        assert_eq!(first, again);
        assert_eq!(first.to_json(), again.to_json());
        let other = hull_trace(&config, 7, None, &b, 40).expect("trace");
        assert_eq!(other.hulls[0], first.hulls[0], "the same reset");
        assert_ne!(other.hulls, first.hulls, "the actions were not used");
        // A constant source equal to a recording of that constant gives the
        // same trace.
        let constant = ActionSource::Constant(vec![0.0; ACT_DIM]);
        let zeros = ActionSource::Recorded(zero_rows(3, 20));
        assert_eq!(
            hull_trace(&config, 7, None, &constant, 20).expect("trace"),
            hull_trace(&config, 7, None, &zeros, 20).expect("trace")
        );
    }

    #[test]
    fn actions_and_gait_cannot_be_given_together() {
        let cli = Cli::try_parse_from(["env-multiwalker", "trace", "--actions", "a.txt", "--gait"]);
        assert!(cli.is_err());
        let cli = Cli::try_parse_from(["env-multiwalker", "trace", "--actions", "a.txt", "--json"])
            .expect("parses");
        let Command::Trace(args) = cli.command else {
            panic!("not a trace: {cli:?}")
        };
        assert_eq!(args.steps, None);
        assert!(args.json);
    }
}

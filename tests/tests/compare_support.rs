//! Helpers shared by the compare_* tests (included with `#[path]`): synthetic
//! run directories in the trainer's format, and a synthetic study grid.
#![allow(dead_code)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use host::compare::study::{Grid, ParamRecord, ParamSweep, PluginRecord};

/// A tiny deterministic generator (SplitMix64), independent of the crate's RNG.
pub struct Mix(pub u64);

impl Mix {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One synthetic episode.
#[derive(Clone, Debug)]
pub struct Ep {
    pub length: f64,
    pub ret: f64,
    pub success: bool,
}

/// Episodes whose success probability rises from 0 to `skill` over the run.
pub fn synthetic_episodes(seed: u64, episodes: usize, skill: f64) -> Vec<Ep> {
    let mut rng = Mix(seed
        .wrapping_mul(7919)
        .wrapping_add((skill * 1000.0) as u64));
    (0..episodes)
        .map(|i| {
            let p = skill * (i + 1) as f64 / episodes as f64;
            let success = rng.next_f64() < p;
            let length = if success {
                (40.0 + 80.0 * rng.next_f64()).round()
            } else {
                125.0
            };
            let ret = if success {
                100.0 - 0.1 * length
            } else {
                -12.5 + 10.0 * rng.next_f64()
            };
            Ep {
                length,
                ret,
                success,
            }
        })
        .collect()
}

/// Writes a run directory the way the trainer does: metrics.jsonl (episode and
/// update rows, plus fields and a row type the study does not use) and
/// summary.json. `finished = false` leaves out summary.json (a crashed run).
pub fn write_run(dir: &Path, eps: &[Ep], sha256: &str, finished: bool) {
    std::fs::create_dir_all(dir).unwrap();
    let mut text = String::new();
    let mut steps = 0u64;
    for (i, e) in eps.iter().enumerate() {
        steps += e.length as u64;
        writeln!(
            text,
            r#"{{"type":"episode","episode":{},"env_steps":{steps},"length":{},"return":{},"success":{},"agents":15}}"#,
            i + 1,
            e.length,
            e.ret,
            e.success
        )
        .unwrap();
        if i % 2 == 1 {
            let clip = 0.3 / (1.0 + i as f64 / 10.0);
            writeln!(
                text,
                r#"{{"type":"update","update":{},"episodes":{},"env_steps":{steps},"policy_objective":0.1,"value_loss":1.0,"entropy":1.0,"approx_kl":0.01,"clip_fraction":{clip},"active_clip_fraction":{},"ratio_min":0.8,"ratio_max":1.2,"env_steps_per_s":1000.0,"update_time_s":0.01}}"#,
                i / 2 + 1,
                i + 1,
                clip / 2.0
            )
            .unwrap();
        }
    }
    text.push_str("{\"type\":\"note\",\"text\":\"ignored\"}\n");
    std::fs::write(dir.join("metrics.jsonl"), text).unwrap();
    std::fs::write(dir.join("config.toml"), "episodes = 0\n").unwrap();
    if finished {
        let summary = format!(
            r#"{{"completed":true,"objective":{{"name":"x","version":"1","path":"p","sha256":"{sha256}","params":{{}}}},"seed":0,"n_pistons":15,"episodes":{},"env_steps":{steps},"wall_time_s":1.5,"whole_run":{{"length_mean":0,"return_mean":0,"success_rate":0}},"last_100":{{}},"future_field":1}}"#,
            eps.len()
        );
        std::fs::write(dir.join("summary.json"), summary).unwrap();
    }
}

/// Every cell of `study` finished with synthetic metrics of `episodes`
/// episodes (skill by objective), and the study saved in `dir`.
pub fn finish_synthetic(dir: &Path, study: &mut host::compare::study::Study, episodes: usize) {
    for cell in &mut study.cells {
        let eps = synthetic_episodes(cell.seed, episodes, skill_of(&cell.id));
        write_run(
            &dir.join(cell.rel_dir()),
            &eps,
            &format!("{:0>64}", cell.objective),
            true,
        );
        cell.status = host::compare::study::CellStatus::Finished;
    }
    study.save(dir).unwrap();
}

pub fn plugin(key: &str, params: &[(&str, f64)]) -> PluginRecord {
    PluginRecord {
        key: key.to_string(),
        name: key.to_string(),
        version: "0.1.0".to_string(),
        given_path: format!("plugins/lib{key}.so"),
        path: PathBuf::from(format!("/nonexistent/lib{key}.so")),
        sha256: format!("{key:0>64}"),
        behaviour_sha256: Some(format!("{key:b>64}")),
        earlier_builds_sha256: Vec::new(),
        params: params
            .iter()
            .map(|(n, d)| ParamRecord {
                name: n.to_string(),
                default: *d,
                min: Some(0.0),
                max: Some(1.0),
                help: String::new(),
            })
            .collect(),
    }
}

/// Two objectives (`good` with an `eps` sweep of two values, `bad` without
/// parameters), the given piston counts and seeds.
pub fn synthetic_grid(n_pistons: &[u32], seeds: &[u64], episodes: u64) -> Grid {
    Grid {
        objectives: vec![plugin("good", &[("eps", 0.2)]), plugin("bad", &[])],
        sweeps: vec![ParamSweep {
            name: "eps".into(),
            values: vec![0.05, 0.2],
        }],
        n_pistons: n_pistons.to_vec(),
        seeds: seeds.to_vec(),
        episodes: Some(episodes),
        preset: Some("cpu".into()),
        sets: vec![],
        rows: vec![],
        tables: vec![],
        agents: None,
    }
}

/// Skill of a synthetic cell by objective slug.
pub fn skill_of(slug: &str) -> f64 {
    match slug {
        s if s.starts_with("good-eps0.05") => 0.95,
        s if s.starts_with("good") => 0.7,
        _ => 0.2,
    }
}

/// The probability of improvement, P(X > Y) + P(X = Y) / 2, counted over
/// every pair directly: the tests' formula, independent of the crate's.
pub fn pairwise_poi(xs: &[f64], ys: &[f64]) -> f64 {
    let mut s = 0.0;
    for x in xs {
        for y in ys {
            s += if x > y {
                1.0
            } else if x == y {
                0.5
            } else {
                0.0
            };
        }
    }
    s / (xs.len() * ys.len()) as f64
}

/// Parses `| a | b | c |` into its cells.
pub fn table_cells(line: &str) -> Vec<String> {
    line.trim()
        .trim_matches('|')
        .split('|')
        .map(|c| c.trim().to_string())
        .collect()
}

/// `12.3 [10.1, 14.0]` into (estimate, lo, hi).
pub fn parse_interval(s: &str) -> (f64, f64, f64) {
    let (est, rest) = s
        .split_once(" [")
        .unwrap_or_else(|| panic!("not an interval: {s:?}"));
    let (lo, hi) = rest.trim_end_matches(']').split_once(", ").unwrap();
    (
        est.parse().unwrap(),
        lo.parse().unwrap(),
        hi.parse().unwrap(),
    )
}

/// The rows (after the header and separator) of the first table following
/// the line `heading` in a Markdown text.
pub fn table_after(md: &str, heading: &str) -> Vec<Vec<String>> {
    let mut lines = md.lines().skip_while(|l| l.trim() != heading);
    assert!(lines.next().is_some(), "heading {heading:?} not in report");
    lines
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .map(table_cells)
        .collect()
}

/// The text of the `## {title}` section, up to the next `## ` heading.
pub fn section<'a>(md: &'a str, title: &str) -> &'a str {
    let start = md
        .find(&format!("\n## {title}\n"))
        .unwrap_or_else(|| panic!("no section {title:?}"));
    let body = &md[start + 1..];
    match body[3..].find("\n## ") {
        Some(end) => &body[..end + 4],
        None => body,
    }
}

/// The trainer arguments of a job as text: what a substitute runner
/// reports as the command it would have run.
pub fn trainer_command(job: &host::compare::runner::CellJob) -> Vec<String> {
    host::compare::runner::trainer_args(job)
        .iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect()
}

/// The invocation a test's study session records.
pub fn invocation() -> host::compare::runner::Invocation {
    host::compare::runner::Invocation {
        command: vec!["host".into(), "compare".into()],
        cwd: "/tmp".into(),
        git_commit: None,
        host_sha256: None,
    }
}

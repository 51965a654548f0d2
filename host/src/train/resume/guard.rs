//! Checks that keep a run directory's results safe: what `--resume` may do
//! with a run, and what `--config RUN/config.toml` takes from that run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use crate::rundir::metrics::METRICS_JSONL;
use crate::rundir::summary::SUMMARY_JSON;
use crate::rundir::write_error::WriteError;

/// Episode rows in a run's `metrics.jsonl`. A torn last line (a killed
/// writer) is not an episode; a damaged line before it is an error.
pub fn logged_episodes(run_dir: &Path) -> anyhow::Result<u64> {
    let path = run_dir.join(METRICS_JSONL);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    let lines: Vec<&str> = text.lines().collect();
    let mut episodes = 0;
    for (i, line) in lines.iter().enumerate() {
        match serde_json::from_str::<serde_json::Value>(line) {
            Ok(row) => {
                if row.get("type").and_then(|t| t.as_str()) == Some("episode") {
                    episodes += 1;
                }
            }
            Err(_) if i + 1 == lines.len() && !text.ends_with('\n') => {}
            Err(e) => bail!("{} line {} is not JSON: {e}", path.display(), i + 1),
        }
    }
    Ok(episodes)
}

/// Whether the run wrote its `summary.json` with `completed: true`.
pub fn is_completed(run_dir: &Path) -> bool {
    std::fs::read_to_string(run_dir.join(SUMMARY_JSON))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v.get("completed").and_then(|c| c.as_bool()))
        .unwrap_or(false)
}

/// What a `--resume` to `target` episodes does with a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResumePlan {
    /// Train on to `target`.
    Continue,
    /// The run finished with exactly `target` episodes: nothing to do, and
    /// nothing is rewritten.
    AlreadyDone { episodes: u64 },
}

/// Refuses a resume that would drop logged episodes; a finished run at its
/// target is left alone.
pub fn plan_resume(run_dir: &Path, target: u64) -> anyhow::Result<ResumePlan> {
    let logged = logged_episodes(run_dir)?;
    if target < logged {
        bail!(
            "{} has {logged} episodes logged and episodes = {target} would drop {}: \
             a resumed run can only go on (give --set episodes={logged} or more), \
             or start a new run with --out",
            run_dir.display(),
            logged - target
        );
    }
    if target == logged && is_completed(run_dir) {
        return Ok(ResumePlan::AlreadyDone { episodes: logged });
    }
    Ok(ResumePlan::Continue)
}

/// The `[objective]` section of a run's `config.toml`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordedObjective {
    pub path: PathBuf,
    /// Parameter values by name.
    pub params: BTreeMap<String, f64>,
    pub sha256: String,
}

impl RecordedObjective {
    /// `NAME=VALUE` assignments of the parameters (plugin-loader form;
    /// f64's Display is the shortest text that parses back to the value).
    pub fn param_assignments(&self) -> Vec<String> {
        self.params
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect()
    }
}

/// Reads `[objective]` of a config file; None when it has none (a
/// hand-written settings file).
pub fn recorded_objective(path: &Path, text: &str) -> anyhow::Result<Option<RecordedObjective>> {
    let table: toml::Table = text
        .parse()
        .with_context(|| format!("in {}", path.display()))?;
    let Some(obj) = table.get("objective") else {
        return Ok(None);
    };
    let obj = obj
        .as_table()
        .with_context(|| format!("{}: `objective` must be a table", path.display()))?;
    let plugin = obj
        .get("path")
        .and_then(|v| v.as_str())
        .with_context(|| format!("{} has [objective] but no objective.path", path.display()))?;
    let mut params = BTreeMap::new();
    if let Some(p) = obj.get("params") {
        let p = p
            .as_table()
            .with_context(|| format!("{}: objective.params must be a table", path.display()))?;
        for (k, v) in p {
            let value = v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .with_context(|| {
                    format!("{}: objective.params.{k} must be a number", path.display())
                })?;
            params.insert(k.clone(), value);
        }
    }
    let sha256 = obj
        .get("sha256")
        .and_then(|v| v.as_str())
        .unwrap_or_default()
        .to_string();
    Ok(Some(RecordedObjective {
        path: PathBuf::from(plugin),
        params,
        sha256,
    }))
}

/// The plugin and parameter assignments of a fresh run: `--objective` and
/// `--param` on top of what `--config` recorded. A `--objective` naming
/// another plugin than the config's is refused (the parameters would not
/// belong to it); a `--param` overriding a recorded value is reported.
pub fn objective_for_fresh_run(
    config_path: Option<&Path>,
    recorded: Option<&RecordedObjective>,
    objective: Option<&Path>,
    params: &[String],
) -> anyhow::Result<(PathBuf, Vec<String>)> {
    let Some(rec) = recorded else {
        let Some(path) = objective else {
            bail!(
                "no objective: give --objective PATH (e.g. --objective plugins/libalr.so), or --resume RUN_DIR"
            );
        };
        return Ok((path.to_path_buf(), params.to_vec()));
    };
    let shown = config_path.map_or_else(|| "--config".into(), |p| p.display().to_string());
    let path = match objective {
        None => rec.path.clone(),
        Some(given) => {
            let same = match (
                std::fs::canonicalize(given),
                std::fs::canonicalize(&rec.path),
            ) {
                (Ok(a), Ok(b)) => a == b,
                _ => given == rec.path,
            };
            if !same {
                bail!(
                    "--objective {} overrides objective.path = {} of {shown}, whose parameters belong to that plugin: \
                     drop --objective to rerun that configuration, or remove the [objective] section from the file",
                    given.display(),
                    rec.path.display()
                );
            }
            given.to_path_buf()
        }
    };
    let mut merged = rec.params.clone();
    let mut out: BTreeMap<String, String> = rec
        .params
        .iter()
        .map(|(k, v)| (k.clone(), format!("{k}={v}")))
        .collect();
    for p in params {
        let name = p.split_once('=').map_or(p.as_str(), |(n, _)| n).trim();
        if let Some(old) = merged.remove(name) {
            eprintln!("note: --param {p} overrides {name} = {old} of {shown}");
        }
        out.insert(name.to_string(), p.clone());
    }
    Ok((path, out.into_values().collect()))
}

/// Adds what to do to an error caused by a full disk (or quota): the
/// write that failed is named by the error itself (a [`WriteError`] names
/// its file). Keyed on the error's type and kind, never on its text.
pub fn full_disk_hint(err: anyhow::Error, run_dir: &Path) -> anyhow::Error {
    let full = err.chain().any(|cause| {
        cause
            .downcast_ref::<WriteError>()
            .is_some_and(WriteError::is_disk_full)
            || cause
                .downcast_ref::<std::io::Error>()
                .is_some_and(|io| crate::rundir::write_error::is_full(io.kind()))
    });
    if !full {
        return err;
    }
    err.context(format!(
        "the disk holding {} is full: free some space, then continue the run with --resume {} \
         (it goes on from its last checkpoint)",
        run_dir.display(),
        run_dir.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_full_disk_hint_fires_for_a_write_error_and_not_for_a_message_alone() {
        let path = Path::new("r/checkpoints/update-000060/optim.bpk");
        let full = WriteError::new("write", path, std::io::Error::from_raw_os_error(28));
        let hinted = format!("{:#}", full_disk_hint(full.into(), Path::new("r")));
        assert!(
            hinted.contains("continue the run with --resume r")
                && hinted.contains(&path.display().to_string()),
            "{hinted}"
        );
        // The same words with no error behind them are not a full disk.
        let text = anyhow::anyhow!("bad plugin: No space left on device");
        assert_eq!(
            format!("{:#}", full_disk_hint(text, Path::new("r"))),
            "bad plugin: No space left on device"
        );
        let denied = WriteError::new("write", path, std::io::Error::from_raw_os_error(13));
        assert!(
            !format!("{:#}", full_disk_hint(denied.into(), Path::new("r"))).contains("--resume")
        );
    }

    #[test]
    fn torn_last_line_is_not_an_episode_but_a_damaged_middle_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let ep = r#"{"type":"episode","episode":1}"#;
        let up = r#"{"type":"update","update":1}"#;
        std::fs::write(
            dir.path().join(METRICS_JSONL),
            format!("{ep}\n{up}\n{ep}\n{{\"type\":\"epi"),
        )
        .unwrap();
        assert_eq!(logged_episodes(dir.path()).unwrap(), 2);
        std::fs::write(
            dir.path().join(METRICS_JSONL),
            format!("{ep}\n{{bad\n{ep}\n"),
        )
        .unwrap();
        assert!(logged_episodes(dir.path()).is_err());
    }

    #[test]
    fn a_full_disk_says_the_run_can_be_resumed() {
        let io = std::io::Error::from_raw_os_error(28);
        let err = anyhow::Error::new(io).context("cannot write runs/x/metrics.jsonl");
        let text = format!("{:#}", full_disk_hint(err, Path::new("runs/x")));
        assert!(
            text.contains("--resume runs/x") && text.contains("metrics.jsonl"),
            "{text}"
        );
        let other = anyhow::anyhow!("something else");
        assert_eq!(
            format!("{:#}", full_disk_hint(other, Path::new("d"))),
            "something else"
        );
    }

    #[test]
    fn recorded_parameters_are_kept_and_flags_override_them() {
        let text = "seed = 1\n[objective]\npath = \"plugins/libalr.so\"\nsha256 = \"ab\"\n[objective.params]\neps = 0.1\nalpha = 0.3\n";
        let rec = recorded_objective(Path::new("c.toml"), text)
            .unwrap()
            .unwrap();
        assert_eq!(rec.params.get("eps"), Some(&0.1));
        let (path, params) = objective_for_fresh_run(None, Some(&rec), None, &[]).unwrap();
        assert_eq!(path, PathBuf::from("plugins/libalr.so"));
        assert_eq!(params, vec!["alpha=0.3", "eps=0.1"]);
        let (_, params) =
            objective_for_fresh_run(None, Some(&rec), None, &["eps=0.05".into()]).unwrap();
        assert_eq!(params, vec!["alpha=0.3", "eps=0.05"]);
        let err = objective_for_fresh_run(
            Some(Path::new("c.toml")),
            Some(&rec),
            Some(Path::new("plugins/libppo.so")),
            &[],
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("overrides objective.path"), "{err}");
    }
}

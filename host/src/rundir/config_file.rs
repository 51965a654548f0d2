//! `RUN/config.toml`: the resolved training settings, then `[objective]`
//! (the plugin: absolute path, the name or path as given, name, version,
//! sha256, outputs fingerprint and parameter values) and
//! `[cliplab]` (version, git commit, preset). Written once when a run
//! starts; a resume and `host eval` read it back. The settings are the
//! trainer's: they come in as a TOML table and go out through the parser
//! the reader passes.

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};

pub const CONFIG_TOML: &str = "config.toml";

/// The plugin as the run records it.
#[derive(Clone, Debug)]
pub struct ObjectiveInfo {
    pub name: String,
    pub version: String,
    /// The file trained with, absolute.
    pub path: String,
    /// The plugin as the user named it (`alr`, `plugins/libalr.so`).
    pub given: String,
    pub sha256: String,
    /// The plugin's outputs fingerprint (`objective::behaviour_sha256`):
    /// what lets a resume tell a rebuild of the same objective from another.
    pub outputs_sha256: String,
    pub params: Vec<(String, f64)>,
}

/// What a run's `config.toml` says; `C` its settings.
#[derive(Clone, Debug)]
pub struct RunConfig<C> {
    pub config: C,
    /// `objective.path` (absolute since `objective.given` was recorded).
    pub plugin: PathBuf,
    /// `objective.given`, the plugin as the user named it; empty in runs
    /// started before it was recorded.
    pub given: String,
    /// The plugin's parameter values as `name=value` overrides.
    pub params: Vec<String>,
    /// `objective.sha256`; empty when the file has none.
    pub sha256: String,
    /// `objective.outputs_sha256`; empty in runs started before it was recorded.
    pub outputs_sha256: String,
    /// `cliplab.preset` (`cpu` when absent).
    pub preset: String,
    /// The file's text.
    pub text: String,
}

/// Reads a run's `config.toml`, its settings through `settings` (given the
/// file's text).
pub fn read<C>(
    run: &Path,
    settings: impl FnOnce(&str) -> anyhow::Result<C>,
) -> anyhow::Result<RunConfig<C>> {
    let path = run.join(CONFIG_TOML);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "cannot read {}: is {} a run directory?",
            path.display(),
            run.display()
        )
    })?;
    let in_file = || format!("in {}", path.display());
    let config = settings(&text).with_context(in_file)?;
    let table: toml::Table = text.parse().with_context(in_file)?;
    let obj = table
        .get("objective")
        .and_then(|v| v.as_table())
        .with_context(|| format!("{} has no [objective] section", path.display()))?;
    let plugin = obj
        .get("path")
        .and_then(|v| v.as_str())
        .with_context(|| format!("{} has no objective.path", path.display()))?;
    let params = obj
        .get("params")
        .and_then(|v| v.as_table())
        .map(|t| {
            t.iter()
                .filter_map(|(k, v)| v.as_float().map(|f| format!("{k}={f}")))
                .collect()
        })
        .unwrap_or_default();
    let text_of = |v: Option<&toml::Value>| v.and_then(|v| v.as_str()).map(str::to_string);
    Ok(RunConfig {
        config,
        plugin: PathBuf::from(plugin),
        given: text_of(obj.get("given")).unwrap_or_default(),
        params,
        sha256: text_of(obj.get("sha256")).unwrap_or_default(),
        outputs_sha256: text_of(obj.get("outputs_sha256")).unwrap_or_default(),
        preset: text_of(table.get("cliplab").and_then(|v| v.get("preset")))
            .unwrap_or_else(|| "cpu".into()),
        text,
    })
}

/// The text of a run's `config.toml`: the settings `table`, then the
/// plugin's and cliplab's sections.
/// `config_file` is the `--config` file applied on top of the preset, if
/// any: recorded as `cliplab.config_file`, since its settings override the
/// preset's and `preset` alone would misstate where they came from.
pub fn resolved_toml(
    mut table: toml::Table,
    info: &ObjectiveInfo,
    preset: &str,
    config_file: Option<&Path>,
) -> anyhow::Result<String> {
    let mut obj = toml::Table::new();
    obj.insert("path".into(), info.path.clone().into());
    obj.insert("given".into(), info.given.clone().into());
    obj.insert("name".into(), info.name.clone().into());
    obj.insert("version".into(), info.version.clone().into());
    obj.insert("sha256".into(), info.sha256.clone().into());
    if !info.outputs_sha256.is_empty() {
        obj.insert("outputs_sha256".into(), info.outputs_sha256.clone().into());
    }
    let params: toml::Table = info
        .params
        .iter()
        .map(|(n, v)| (n.clone(), toml::Value::Float(*v)))
        .collect();
    obj.insert("params".into(), toml::Value::Table(params));
    table.insert("objective".into(), toml::Value::Table(obj));
    let mut meta = toml::Table::new();
    meta.insert("version".into(), env!("CARGO_PKG_VERSION").into());
    if let Some(commit) = git_commit() {
        meta.insert("git_commit".into(), commit.into());
    }
    meta.insert("preset".into(), preset.into());
    if let Some(file) = config_file {
        meta.insert("config_file".into(), file.display().to_string().into());
    }
    table.insert("cliplab".into(), toml::Value::Table(meta));
    let body = toml::to_string(&table).map_err(|e| anyhow!("serialising config.toml: {e}"))?;
    Ok(format!(
        "# cliplab training run: the resolved configuration (reusable with --config)\n{body}"
    ))
}

/// The git commit of the working directory, if `git rev-parse HEAD` works.
pub fn git_commit() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

//! The study manifest, `runs/<study>/study.json`: the grid, every command that
//! ran it, and each cell's status and attempts (crashes with their stderr
//! tail). It is rewritten atomically after every change of a cell's status, so
//! an interrupted study can be resumed from it.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};

pub mod paths;

/// Manifest file name inside the study folder.
pub const STUDY_FILE: &str = "study.json";
/// Folder of the cells' run directories inside the study folder.
pub const CELLS_DIR: &str = "cells";
/// Folder of the cells' stderr logs inside the study folder.
pub const LOGS_DIR: &str = "logs";
const FORMAT: u32 = 1;

/// A tunable parameter of a plugin, as the plugin declares it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamRecord {
    pub name: String,
    pub default: f64,
    #[serde(default)]
    pub min: Option<f64>,
    #[serde(default)]
    pub max: Option<f64>,
    #[serde(default)]
    pub help: String,
}

/// One objective plugin of the study, identified when the study was created.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PluginRecord {
    /// Name used in cell ids and tables (the plugin's name, made file-safe).
    pub key: String,
    /// The plugin's own name.
    pub name: String,
    pub version: String,
    /// The path as given on the command line.
    pub given_path: String,
    /// Absolute path, passed to the trainer (study.json stores it relative
    /// to the study folder where it can, see [`paths`]).
    pub path: PathBuf,
    /// SHA-256 of the library file.
    pub sha256: String,
    /// SHA-256 of what the plugin computes on a fixed probe
    /// ([`crate::objective::behaviour_sha256`]): the same for a rebuild of
    /// the same objective in another checkout, whose file bytes differ.
    /// Absent in studies made before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub behaviour_sha256: Option<String>,
    /// File hashes of the earlier builds the study continued from, each
    /// with the same outputs: cells trained by them are this objective's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub earlier_builds_sha256: Vec<String>,
    pub params: Vec<ParamRecord>,
}

impl PluginRecord {
    /// Whether `other` is this plugin's objective: the same file, or a
    /// build whose outputs on the probe are bit for bit the same.
    pub fn same_objective(&self, other: &PluginRecord) -> bool {
        self.sha256 == other.sha256
            || matches!((&self.behaviour_sha256, &other.behaviour_sha256), (Some(a), Some(b)) if a == b)
    }

    /// Whether a library file with hash `sha256` is this plugin: its own
    /// build or one the study continued from.
    pub fn is_build(&self, sha256: &str) -> bool {
        self.sha256 == sha256 || self.earlier_builds_sha256.iter().any(|s| s == sha256)
    }

    /// Adds the file hashes of `earlier` (a record of the same objective
    /// this one continues) to this record's history.
    pub fn remember_builds_of(&mut self, earlier: &PluginRecord) {
        for sha in earlier
            .earlier_builds_sha256
            .iter()
            .chain(std::iter::once(&earlier.sha256))
        {
            if !self.is_build(sha) {
                self.earlier_builds_sha256.push(sha.clone());
            }
        }
    }

    pub fn has_param(&self, name: &str) -> bool {
        self.params.iter().any(|p| p.name == name)
    }
}

/// Values of one parameter to sweep; they apply to the plugins that have it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamSweep {
    pub name: String,
    pub values: Vec<f64>,
}

/// A parameter set to a value for one cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamValue {
    pub name: String,
    pub value: f64,
}

/// What the study runs: objectives x applicable parameter values x piston
/// counts x seeds, each cell trained with the same episodes, preset and extra
/// `--set` overrides. A grid file (`--grid`) lists its [`Row`]s instead of
/// the product of objectives and parameter values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub objectives: Vec<PluginRecord>,
    pub sweeps: Vec<ParamSweep>,
    pub n_pistons: Vec<u32>,
    pub seeds: Vec<u64>,
    pub episodes: Option<u64>,
    pub preset: Option<String>,
    /// Extra `key=value` trainer overrides applied to every cell.
    pub sets: Vec<String>,
    /// The rows of a grid file; when present they replace objectives x sweeps.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rows: Vec<Row>,
    /// The grid file's tables: which rows the report shows together.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tables: Vec<TableSpec>,
    /// What the agent-count dimension (`n_pistons`) sets, for a study on an
    /// environment other than Pistonball; None: `env.n_pistons`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agents: Option<AgentCount>,
}

/// The agent-count dimension of a study on a `[worker]` environment: the
/// setting each cell's count goes to and the report's word for the agents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentCount {
    /// A `--set` key, e.g. `worker.config.n_walkers`.
    pub key: String,
    /// e.g. `walkers`.
    pub noun: String,
}

/// Pistonball's agent count, where a study names no other.
pub const PISTONS_KEY: &str = "env.n_pistons";

impl Grid {
    /// The setting a cell's agent count goes to.
    pub fn agents_key(&self) -> &str {
        self.agents.as_ref().map_or(PISTONS_KEY, |a| a.key.as_str())
    }

    /// What the report calls the agents: `pistons`, or the study's word.
    pub fn agents_noun(&self) -> &str {
        self.agents.as_ref().map_or("pistons", |a| a.noun.as_str())
    }
}

/// One row of a grid file: an objective with fixed parameter values and its
/// own trainer overrides (e.g. MP-MAPPO: ppo with `mp.paths=2`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// File-safe and unique: the cell ids' prefix.
    pub name: String,
    /// The report's name for the row, e.g. `MP-MAPPO (K = 2)`.
    pub label: String,
    /// Key of the row's plugin in [`Grid::objectives`].
    pub objective: String,
    pub params: Vec<ParamValue>,
    /// `key=value` trainer overrides of this row, after the grid's own.
    pub sets: Vec<String>,
    /// The paper's numbers for this row, per piston count (report only).
    #[serde(default)]
    pub paper: Vec<PaperNumbers>,
}

/// A row's length / return / success as the paper reports them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperNumbers {
    pub n_pistons: u32,
    pub length: f64,
    #[serde(rename = "return")]
    pub ret: f64,
    pub success: f64,
}

/// A table of the report: some rows of the grid side by side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableSpec {
    pub title: String,
    /// Row names, in display order.
    pub rows: Vec<String>,
    /// What the table tests, shown under its title.
    #[serde(default)]
    pub note: String,
}

/// The name and label of a grid-file row, carried by its variant and cells.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RowName {
    pub name: String,
    pub label: String,
}

/// An objective with one combination of its swept parameter values: one row
/// of the report's tables.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    pub objective: String,
    pub params: Vec<ParamValue>,
    /// Set for the rows of a grid file (their name is the slug).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub row: Option<RowName>,
}

impl Variant {
    /// The id fragment, e.g. `alr-eps0.05` (`alr` without swept parameters;
    /// a grid-file row's name).
    pub fn slug(&self) -> String {
        if let Some(row) = &self.row {
            return row.name.clone();
        }
        let mut s = self.objective.clone();
        for p in &self.params {
            s.push_str(&format!("-{}{}", file_safe(&p.name), p.value));
        }
        s
    }

    /// The table label, e.g. `alr (eps=0.05)`, or a grid-file row's label.
    pub fn label(&self) -> String {
        if let Some(row) = &self.row {
            return row.label.clone();
        }
        if self.params.is_empty() {
            self.objective.clone()
        } else {
            let ps: Vec<String> = self
                .params
                .iter()
                .map(|p| format!("{}={}", p.name, p.value))
                .collect();
            format!("{} ({})", self.objective, ps.join(", "))
        }
    }
}

impl Grid {
    /// Every (objective, parameter values) combination, in command-line order;
    /// a grid file's rows in file order. Rows whose plugin is missing are
    /// left out (a grid file is checked when it is read).
    pub fn variants(&self) -> Vec<(Variant, &PluginRecord)> {
        if !self.rows.is_empty() {
            return self
                .rows
                .iter()
                .filter_map(|row| {
                    let plugin = self.objectives.iter().find(|p| p.key == row.objective)?;
                    Some((row.variant(), plugin))
                })
                .collect();
        }
        let mut out = Vec::new();
        for plugin in &self.objectives {
            let applicable: Vec<&ParamSweep> = self
                .sweeps
                .iter()
                .filter(|s| plugin.has_param(&s.name))
                .collect();
            let mut combos: Vec<Vec<ParamValue>> = vec![Vec::new()];
            for sweep in applicable {
                combos = combos
                    .into_iter()
                    .flat_map(|combo| {
                        sweep.values.iter().map(move |&value| {
                            let mut c = combo.clone();
                            c.push(ParamValue {
                                name: sweep.name.clone(),
                                value,
                            });
                            c
                        })
                    })
                    .collect();
            }
            for params in combos {
                out.push((
                    Variant {
                        objective: plugin.key.clone(),
                        params,
                        row: None,
                    },
                    plugin,
                ));
            }
        }
        out
    }

    /// Every cell of the grid, in report order (variant, piston count, seed).
    pub fn cells(&self) -> Vec<Cell> {
        let mut cells = Vec::new();
        for (variant, plugin) in self.variants() {
            for &n_pistons in &self.n_pistons {
                for &seed in &self.seeds {
                    cells.push(Cell {
                        id: format!("{}-n{n_pistons}-s{seed}", variant.slug()),
                        objective: variant.objective.clone(),
                        plugin_path: plugin.path.clone(),
                        params: variant.params.clone(),
                        row: variant.row.clone(),
                        sets: self.row_sets(&variant).to_vec(),
                        n_pistons,
                        seed,
                        status: CellStatus::Pending,
                        attempts: Vec::new(),
                    });
                }
            }
        }
        cells
    }

    /// The trainer overrides of a variant's own row (none outside grid files).
    pub fn row_sets(&self, variant: &Variant) -> &[String] {
        variant
            .row
            .as_ref()
            .and_then(|r| self.rows.iter().find(|row| row.name == r.name))
            .map_or(&[], |row| row.sets.as_slice())
    }

    /// The row called `name`, if the grid has rows.
    pub fn row(&self, name: &str) -> Option<&Row> {
        self.rows.iter().find(|r| r.name == name)
    }
}

impl Row {
    pub fn variant(&self) -> Variant {
        Variant {
            objective: self.objective.clone(),
            params: self.params.clone(),
            row: Some(RowName {
                name: self.name.clone(),
                label: self.label.clone(),
            }),
        }
    }
}

/// Where a cell stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CellStatus {
    Pending,
    Running,
    Finished,
    Crashed,
}

/// How an attempt at a cell ended, stored as its lowercase word in
/// study.json and in `run-cell`'s attempt records.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AttemptOutcome {
    /// Still training, as far as its writer knows (`host compare` while
    /// the trainer runs; a `run-cell` task until it records its end).
    Running,
    Finished,
    /// Stopped before the end: by a signal with a checkpoint saved
    /// (`run-cell`), or the study process itself stopped while the cell
    /// ran (found on resume). The next attempt resumes it.
    Interrupted,
    /// The trainer ended without finishing the cell.
    Crashed,
    /// A `run-cell` task died without recording an exit (SIGKILL, OOM, a
    /// lost node): `collect`'s word for a `running` record nobody holds.
    Killed,
}

impl AttemptOutcome {
    /// The word study.json stores.
    pub fn as_str(self) -> &'static str {
        match self {
            AttemptOutcome::Running => "running",
            AttemptOutcome::Finished => "finished",
            AttemptOutcome::Interrupted => "interrupted",
            AttemptOutcome::Crashed => "crashed",
            AttemptOutcome::Killed => "killed",
        }
    }
}

impl std::fmt::Display for AttemptOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An outcome equals the word study.json stores for it.
impl PartialEq<&str> for AttemptOutcome {
    fn eq(&self, word: &&str) -> bool {
        self.as_str() == *word
    }
}

/// One try at training a cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    pub started_unix: f64,
    /// How long it ran; for an `interrupted` attempt, until the last write
    /// of its cell's metrics.jsonl (the study process that started it was
    /// gone before it ended).
    #[serde(default)]
    pub wall_s: Option<f64>,
    pub outcome: AttemptOutcome,
    #[serde(default)]
    pub exit: Option<String>,
    /// Last lines of the trainer's stderr (the full log is in `logs/`).
    #[serde(default)]
    pub stderr_tail: String,
    /// The exact trainer command.
    #[serde(default)]
    pub command: Vec<String>,
    /// The machine that ran it, for cells run by `host compare run-cell`
    /// (absent for cells `host compare` ran itself).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub host: Option<String>,
    /// That machine's CPU model (results are not bit-identical across CPUs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_model: Option<String>,
}

/// One training run of the grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// `<objective>[-<param><value>...]-n<N>-s<seed>` (`<row name>-n<N>-s<seed>`
    /// in a grid file's study); also the run folder's name.
    pub id: String,
    pub objective: String,
    pub plugin_path: PathBuf,
    pub params: Vec<ParamValue>,
    /// The grid-file row the cell belongs to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub row: Option<RowName>,
    /// The row's own trainer overrides (after the grid's `--set`s).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sets: Vec<String>,
    pub n_pistons: u32,
    pub seed: u64,
    pub status: CellStatus,
    pub attempts: Vec<Attempt>,
}

impl Cell {
    pub fn variant(&self) -> Variant {
        Variant {
            objective: self.objective.clone(),
            params: self.params.clone(),
            row: self.row.clone(),
        }
    }

    /// What trains the cell besides its seed and piston count: two cells
    /// with one id must agree on it to share a run.
    pub fn settings(&self) -> (&str, &[ParamValue], &[String]) {
        (&self.objective, &self.params, &self.sets)
    }

    /// The run directory, relative to the study folder.
    pub fn rel_dir(&self) -> PathBuf {
        Path::new(CELLS_DIR).join(&self.id)
    }
}

/// One invocation of `host compare` on this study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Session {
    pub command: Vec<String>,
    pub cwd: String,
    pub started_unix: f64,
    /// How long the session ran; `None` for one whose process was killed.
    #[serde(default)]
    pub wall_s: Option<f64>,
    pub jobs: usize,
    /// SHA-256 of the `host` executable that trained this session's cells.
    #[serde(default)]
    pub host_sha256: Option<String>,
}

/// The whole manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Study {
    pub format: u32,
    pub cliplab_version: String,
    #[serde(default)]
    pub git_commit: Option<String>,
    pub created_unix: f64,
    pub grid: Grid,
    pub cells: Vec<Cell>,
    pub sessions: Vec<Session>,
    /// Cells of an earlier grid that the current one leaves out, with
    /// their status and attempts: a later command that names them again
    /// gets them back as they were (a narrower rerun never forgets).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set_aside: Vec<Cell>,
}

impl Study {
    pub fn new(grid: Grid, git_commit: Option<String>) -> Self {
        let cells = grid.cells();
        Study {
            format: FORMAT,
            cliplab_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit,
            created_unix: unix_now(),
            grid,
            cells,
            sessions: Vec::new(),
            set_aside: Vec::new(),
        }
    }

    /// Reads `<dir>/study.json`; `Ok(None)` if there is none yet.
    pub fn load(dir: &Path) -> anyhow::Result<Option<Self>> {
        let path = dir.join(STUDY_FILE);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
        };
        let mut study: Study = serde_json::from_str(&text).with_context(|| {
            format!(
                "{} is not a cliplab study manifest (damaged, or from another tool)",
                path.display()
            )
        })?;
        if study.format != FORMAT {
            bail!(
                "{} has format {}, this cliplab reads format {FORMAT}",
                path.display(),
                study.format
            );
        }
        paths::resolve(&mut study, dir);
        Ok(Some(study))
    }

    /// Like [`Study::load`] but a missing manifest is an error.
    pub fn load_existing(dir: &Path) -> anyhow::Result<Self> {
        Study::load(dir)?.with_context(|| {
            format!(
                "{} has no {STUDY_FILE}: it is not a study folder (create one with `host compare --out {}`)",
                dir.display(),
                dir.display()
            )
        })
    }

    /// Writes `<dir>/study.json` atomically (temporary file, then rename), so
    /// an interruption never leaves half a manifest. Paths are stored
    /// relative to `dir` where they can be ([`paths`]).
    pub fn save(&self, dir: &Path) -> anyhow::Result<()> {
        let path = dir.join(STUDY_FILE);
        let tmp = dir.join(format!("{STUDY_FILE}.tmp"));
        let text = serde_json::to_string_pretty(&paths::stored(self, dir))?;
        std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    }
}

pub use crate::clock::{format_utc, unix_now};

/// Keeps ASCII letters, digits, `_` and `.`; everything else becomes `_`.
pub fn file_safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A cell's training configuration as its trainer resolves it: the preset
/// (`cpu` when the study names none), then `sets` in order, then the agent
/// count (`agents_key`, [`Grid::agents_key`]).
pub fn trainer_config(
    preset: Option<&str>,
    sets: &[String],
    agents_key: &str,
    n_agents: u32,
) -> anyhow::Result<crate::train::config::TrainConfig> {
    let mut sets = sets.to_vec();
    sets.push(format!("{agents_key}={n_agents}"));
    settings_config(preset, &sets)
}

/// The preset (`cpu` when the study names none) with `sets` applied in order.
pub fn settings_config(
    preset: Option<&str>,
    sets: &[String],
) -> anyhow::Result<crate::train::config::TrainConfig> {
    use crate::train::config::{Preset, split_assignments};
    let preset = match preset {
        Some(name) => Preset::from_name(name)?,
        None => Preset::Cpu,
    };
    let mut cfg = preset.config();
    cfg.set_many(&split_assignments(sets)?)?;
    Ok(cfg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plugin(key: &str, params: &[&str]) -> PluginRecord {
        PluginRecord {
            key: key.into(),
            name: key.into(),
            version: "1".into(),
            given_path: format!("lib{key}.so"),
            path: PathBuf::from(format!("/p/lib{key}.so")),
            sha256: "00".into(),
            behaviour_sha256: None,
            earlier_builds_sha256: Vec::new(),
            params: params
                .iter()
                .map(|n| ParamRecord {
                    name: (*n).into(),
                    default: 0.2,
                    min: None,
                    max: None,
                    help: String::new(),
                })
                .collect(),
        }
    }

    #[test]
    fn sweeps_apply_only_to_plugins_with_the_parameter() {
        let grid = Grid {
            objectives: vec![
                plugin("ppo", &["eps"]),
                plugin("mystery", &[]),
                plugin("rb", &["eps", "alpha"]),
            ],
            sweeps: vec![
                ParamSweep {
                    name: "eps".into(),
                    values: vec![0.05, 0.5],
                },
                ParamSweep {
                    name: "alpha".into(),
                    values: vec![0.3],
                },
            ],
            n_pistons: vec![15, 20],
            seeds: vec![0, 1, 2],
            episodes: None,
            preset: None,
            sets: vec![],
            rows: vec![],
            tables: vec![],
            agents: None,
        };
        let slugs: Vec<String> = grid.variants().iter().map(|(v, _)| v.slug()).collect();
        assert_eq!(
            slugs,
            [
                "ppo-eps0.05",
                "ppo-eps0.5",
                "mystery",
                "rb-eps0.05-alpha0.3",
                "rb-eps0.5-alpha0.3"
            ]
        );
        let cells = grid.cells();
        assert_eq!(cells.len(), 5 * 2 * 3);
        assert_eq!(cells[0].id, "ppo-eps0.05-n15-s0");
        assert_eq!(cells[5].id, "ppo-eps0.05-n20-s2");
    }

    #[test]
    fn rows_replace_the_product_and_carry_their_sets_into_the_cells() {
        let row = |name: &str, label: &str, objective: &str, eps: f64, sets: &[&str]| Row {
            name: name.into(),
            label: label.into(),
            objective: objective.into(),
            params: vec![ParamValue {
                name: "eps".into(),
                value: eps,
            }],
            sets: sets.iter().map(|s| s.to_string()).collect(),
            paper: vec![],
        };
        let grid = Grid {
            objectives: vec![plugin("ppo", &["eps"]), plugin("alr", &["eps"])],
            sweeps: vec![],
            n_pistons: vec![15, 20],
            seeds: vec![0, 1],
            episodes: None,
            preset: None,
            sets: vec!["ppo.lr=1e-3".into()],
            rows: vec![
                row("ppo", "MAPPO", "ppo", 0.2, &[]),
                row("mp2", "MP-MAPPO (K = 2)", "ppo", 0.2, &["mp.paths=2"]),
                row("alr-eps0.05", "MAPPO-ALR, e = 0.05", "alr", 0.05, &[]),
            ],
            tables: vec![],
            agents: None,
        };
        let labels: Vec<String> = grid.variants().iter().map(|(v, _)| v.label()).collect();
        assert_eq!(labels, ["MAPPO", "MP-MAPPO (K = 2)", "MAPPO-ALR, e = 0.05"]);
        let cells = grid.cells();
        assert_eq!(cells.len(), 3 * 2 * 2);
        let mp: Vec<&Cell> = cells.iter().filter(|c| c.id.starts_with("mp2-")).collect();
        assert_eq!(mp[0].id, "mp2-n15-s0");
        assert!(
            mp.iter()
                .all(|c| c.sets == ["mp.paths=2"] && c.objective == "ppo")
        );
        assert!(
            cells
                .iter()
                .filter(|c| c.id.starts_with("ppo-"))
                .all(|c| c.sets.is_empty())
        );
        // A cell finds its row's variant again (the report groups by it).
        assert_eq!(mp[0].variant(), grid.variants()[1].0);
        let safe = |id: &str| {
            id.chars()
                .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
        };
        assert!(cells.iter().all(|c| safe(&c.id)), "ids must be file-safe");
    }

    #[test]
    fn a_plain_study_manifest_reads_and_writes_without_row_fields() {
        let grid = Grid {
            objectives: vec![plugin("ppo", &["eps"])],
            sweeps: vec![],
            n_pistons: vec![15],
            seeds: vec![0],
            episodes: Some(3),
            preset: None,
            sets: vec![],
            rows: vec![],
            tables: vec![],
            agents: None,
        };
        let text = serde_json::to_string(&Study::new(grid.clone(), None)).unwrap();
        assert!(
            !text.contains("\"rows\"") && !text.contains("\"row\""),
            "{text}"
        );
        let back: Study = serde_json::from_str(&text).unwrap();
        assert_eq!(back.grid, grid);
    }
}

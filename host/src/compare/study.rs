//! The study manifest, `runs/<study>/study.json`: the grid, every command that
//! ran it, and each cell's status and attempts (crashes with their stderr
//! tail). It is rewritten atomically after every change of a cell's status, so
//! an interrupted study can be resumed from it.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};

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
    /// Absolute path, passed to the trainer.
    pub path: PathBuf,
    pub sha256: String,
    pub params: Vec<ParamRecord>,
}

impl PluginRecord {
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
/// `--set` overrides.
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
}

/// An objective with one combination of its swept parameter values: one row
/// of the report's tables.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    pub objective: String,
    pub params: Vec<ParamValue>,
}

impl Variant {
    /// The id fragment, e.g. `alr-eps0.05` (`alr` without swept parameters).
    pub fn slug(&self) -> String {
        let mut s = self.objective.clone();
        for p in &self.params {
            s.push_str(&format!("-{}{}", file_safe(&p.name), p.value));
        }
        s
    }

    /// The table label, e.g. `alr (eps=0.05)`.
    pub fn label(&self) -> String {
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
    /// Every (objective, parameter values) combination, in command-line order.
    pub fn variants(&self) -> Vec<(Variant, &PluginRecord)> {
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

/// One try at training a cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    pub started_unix: f64,
    #[serde(default)]
    pub wall_s: Option<f64>,
    /// `finished`, `crashed`, or `interrupted` (the study process itself
    /// stopped while the cell ran; found on resume).
    pub outcome: String,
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
    /// `<objective>[-<param><value>...]-n<N>-s<seed>`; also the run folder's name.
    pub id: String,
    pub objective: String,
    pub plugin_path: PathBuf,
    pub params: Vec<ParamValue>,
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
        }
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
    #[serde(default)]
    pub wall_s: Option<f64>,
    pub jobs: usize,
    #[serde(default)]
    pub cells_run: usize,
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
        let study: Study = serde_json::from_str(&text).with_context(|| {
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
    /// an interruption never leaves half a manifest.
    pub fn save(&self, dir: &Path) -> anyhow::Result<()> {
        let path = dir.join(STUDY_FILE);
        let tmp = dir.join(format!("{STUDY_FILE}.tmp"));
        let text = serde_json::to_string_pretty(self)?;
        std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))?;
        Ok(())
    }

    /// Total wall time of all sessions that recorded one.
    pub fn total_wall_s(&self) -> f64 {
        self.sessions.iter().filter_map(|s| s.wall_s).sum()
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
}

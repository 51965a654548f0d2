//! Grid files (`host compare --grid FILE`): a study whose rows are listed
//! one by one instead of being the product of objectives and parameter
//! values, each row with its own parameter values and trainer overrides
//! (MP-MAPPO is ppo with `mp.paths=2`), plus the shared settings and the
//! tables the report draws. docs/studies/paper.toml is the paper's grid.
//!
//! The format (a row's `plugin` is a name looked up on the plugin search
//! path, `"alr"`, or a path relative to the directory `host compare` runs
//! in, as `--objectives` entries are):
//!
//! ```toml
//! preset = "paper-mlp"          # optional; --preset overrides
//! episodes = 5000               # optional; --episodes overrides
//! n_pistons = [15, 20]          # optional; --n-pistons overrides
//! sets = []                     # every cell; --set adds to them
//! ```
//!
//! A study on another environment names its worker in `sets` and says
//! which setting its agent count is (`n_agents` is `n_pistons`'s other
//! name; the report says "3 walkers"):
//!
//! ```toml
//! n_agents = [3]
//! agents = { key = "worker.config.n_walkers", noun = "walkers" }
//! sets = ["worker.exe=env-multiwalker", "worker.config.max_cycles=500"]
//! ```
//!
//! Rows and tables:
//!
//! ```toml
//!
//! [[row]]
//! name = "mp2"                  # file-safe, unique: the cell ids' prefix
//! label = "MP-MAPPO (K = 2)"    # the report's name (default: name)
//! plugin = "plugins/libppo.so"
//! params = { eps = 0.2 }        # the plugin's parameters (default: its defaults)
//! sets = ["mp.paths=2"]         # this row's trainer overrides
//! paper = [{ n_pistons = 15, length = 98.34, return = 52.11, success = 0.3443 }]
//!
//! [[table]]
//! title = "Tables 2-3"
//! rows = ["ppo", "mp2"]
//! note = "what the table tests"
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};
use serde::Deserialize;

use super::study::{AgentCount, PaperNumbers, ParamValue, Row, TableSpec, file_safe};

/// The file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileText {
    preset: Option<String>,
    episodes: Option<u64>,
    n_pistons: Option<Vec<u32>>,
    n_agents: Option<Vec<u32>>,
    agents: Option<AgentCount>,
    #[serde(default)]
    sets: Vec<String>,
    #[serde(default)]
    row: Vec<RowText>,
    #[serde(default)]
    table: Vec<TableSpecText>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RowText {
    name: String,
    label: Option<String>,
    plugin: PathBuf,
    #[serde(default)]
    params: BTreeMap<String, f64>,
    #[serde(default)]
    sets: Vec<String>,
    #[serde(default)]
    paper: Vec<PaperNumbers>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TableSpecText {
    title: String,
    rows: Vec<String>,
    #[serde(default)]
    note: String,
}

/// A grid file, checked for its own consistency (plugins are identified
/// and the sets checked against the trainer by the caller).
#[derive(Clone, Debug, PartialEq)]
pub struct GridFile {
    pub preset: Option<String>,
    pub episodes: Option<u64>,
    pub n_pistons: Option<Vec<u32>>,
    /// The agent-count dimension of a study on a `[worker]` environment.
    pub agents: Option<AgentCount>,
    pub sets: Vec<String>,
    /// Each row with the plugin path it names (its `objective` is filled in
    /// once the plugin is identified).
    pub rows: Vec<(Row, PathBuf)>,
    pub tables: Vec<TableSpec>,
}

/// File-safe, and cannot be mistaken for an option or a hidden file.
fn is_row_name(name: &str) -> bool {
    name.starts_with(|c: char| c.is_ascii_alphanumeric())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
}

/// Reads and checks a grid file.
pub fn read_grid_file(path: &Path) -> anyhow::Result<GridFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the grid file {}", path.display()))?;
    parse_grid_file(&text).with_context(|| format!("grid file {}", path.display()))
}

/// Parses grid-file text; errors name the row or table at fault.
pub fn parse_grid_file(text: &str) -> anyhow::Result<GridFile> {
    let file: FileText = toml::from_str(text).map_err(|e| anyhow!("{}", e.message()))?;
    let counts = match (file.n_pistons, file.n_agents) {
        (Some(_), Some(_)) => {
            bail!("n_pistons and n_agents name the same thing (the agent counts): give one of them")
        }
        (pistons, agents) => pistons.or(agents),
    };
    if let Some(a) = &file.agents
        && (a.key.trim().is_empty() || a.noun.trim().is_empty())
    {
        bail!(
            "agents = {{ key, noun }} needs both: the setting the count goes to and the report's \
             word, e.g. agents = {{ key = \"worker.config.n_walkers\", noun = \"walkers\" }}"
        );
    }
    if file.row.is_empty() {
        bail!("no rows: add at least one [[row]] with name and plugin");
    }
    let mut rows: Vec<(Row, PathBuf)> = Vec::new();
    for r in file.row {
        if !is_row_name(&r.name) {
            bail!(
                "row name {:?} must start with a letter or digit and use only letters, digits, \
                 `_`, `-` and `.` (it names the cells' folders); e.g. {:?}",
                r.name,
                file_safe(&r.name)
            );
        }
        if rows.iter().any(|(row, _)| row.name == r.name) {
            bail!(
                "row {} is listed twice; give every row its own name",
                r.name
            );
        }
        for set in &r.sets {
            if !set.contains('=') {
                bail!("row {}: sets entry {set:?} is not key=value", r.name);
            }
        }
        let row = Row {
            label: r.label.unwrap_or_else(|| r.name.clone()),
            name: r.name,
            objective: String::new(),
            params: r
                .params
                .into_iter()
                .map(|(name, value)| ParamValue { name, value })
                .collect(),
            sets: r.sets,
            paper: r.paper,
        };
        rows.push((row, r.plugin));
    }
    let tables: Vec<TableSpec> = file
        .table
        .into_iter()
        .map(|t| TableSpec {
            title: t.title,
            rows: t.rows,
            note: t.note,
        })
        .collect();
    for t in &tables {
        if let Some(missing) = t
            .rows
            .iter()
            .find(|n| !rows.iter().any(|(r, _)| &r.name == *n))
        {
            bail!(
                "table {:?} names row {missing}, which the file does not define",
                t.title
            );
        }
    }
    Ok(GridFile {
        preset: file.preset,
        episodes: file.episodes,
        n_pistons: counts,
        agents: file.agents,
        sets: file.sets,
        rows,
        tables,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"
preset = "paper-mlp"
episodes = 50
n_pistons = [15, 20]

[[row]]
name = "ppo"
label = "MAPPO"
plugin = "plugins/libppo.so"
params = { eps = 0.2 }

[[row]]
name = "mp2"
label = "MP-MAPPO (K = 2)"
plugin = "plugins/libppo.so"
params = { eps = 0.2 }
sets = ["mp.paths=2"]
paper = [{ n_pistons = 15, length = 98.34, return = 52.11, success = 0.3443 }]

[[table]]
title = "Tables 2-3"
rows = ["ppo", "mp2"]
"#;

    #[test]
    fn reads_rows_sets_paper_numbers_and_tables() {
        let g = parse_grid_file(TEXT).unwrap();
        assert_eq!(g.preset.as_deref(), Some("paper-mlp"));
        assert_eq!(
            (g.episodes, g.n_pistons.clone()),
            (Some(50), Some(vec![15, 20]))
        );
        assert_eq!(g.rows.len(), 2);
        let (mp, path) = &g.rows[1];
        assert_eq!(path, Path::new("plugins/libppo.so"));
        assert_eq!(
            (mp.name.as_str(), mp.label.as_str()),
            ("mp2", "MP-MAPPO (K = 2)")
        );
        assert_eq!(mp.sets, ["mp.paths=2"]);
        assert_eq!(mp.params[0].value, 0.2);
        assert_eq!(mp.paper[0].ret, 52.11);
        assert_eq!(g.tables[0].rows, ["ppo", "mp2"]);
    }

    #[test]
    fn bad_files_are_refused_with_the_fault_named() {
        let err = |text: &str| format!("{:#}", parse_grid_file(text).unwrap_err());
        let e = err("episodes = 5\n");
        assert!(e.contains("no rows"), "{e}");
        let e = err("[[row]]\nname = \"a b\"\nplugin = \"x.so\"\n");
        assert!(
            e.contains("row name \"a b\"") && e.contains("\"a_b\""),
            "{e}"
        );
        let e = err("[[row]]\nname = \"-x\"\nplugin = \"x.so\"\n");
        assert!(e.contains("row name \"-x\""), "{e}");
        assert!(is_row_name("alr-eps0.05") && is_row_name("rb_alr"));
        let e = err(
            "[[row]]\nname = \"a\"\nplugin = \"x.so\"\n[[row]]\nname = \"a\"\nplugin = \"y.so\"\n",
        );
        assert!(e.contains("row a is listed twice"), "{e}");
        let e = err("[[row]]\nname = \"a\"\nplugin = \"x.so\"\nsets = [\"mp.paths\"]\n");
        assert!(e.contains("not key=value"), "{e}");
        let e = err(
            "[[row]]\nname = \"a\"\nplugin = \"x.so\"\n[[table]]\ntitle = \"T\"\nrows = [\"b\"]\n",
        );
        assert!(e.contains("names row b"), "{e}");
        let e = err("[[row]]\nname = \"a\"\nplugin = \"x.so\"\neps = 0.2\n");
        assert!(e.contains("unknown field `eps`"), "{e}");
        let row = "[[row]]\nname = \"a\"\nplugin = \"x.so\"\n";
        let e = err(&format!("n_pistons = [15]\nn_agents = [3]\n{row}"));
        assert!(e.contains("give one of them"), "{e}");
        let e = err(&format!(
            "agents = {{ key = \"\", noun = \"walkers\" }}\n{row}"
        ));
        assert!(e.contains("needs both"), "{e}");
    }

    #[test]
    fn a_worker_study_names_its_agent_count_setting() {
        let text = r#"
n_agents = [3, 4]
agents = { key = "worker.config.n_walkers", noun = "walkers" }
sets = ["worker.exe=env-multiwalker"]
[[row]]
name = "ppo"
plugin = "plugins/libppo.so"
"#;
        let g = parse_grid_file(text).unwrap();
        assert_eq!(g.n_pistons, Some(vec![3, 4]));
        let agents = g.agents.unwrap();
        assert_eq!(
            (agents.key.as_str(), agents.noun.as_str()),
            ("worker.config.n_walkers", "walkers")
        );
    }
}

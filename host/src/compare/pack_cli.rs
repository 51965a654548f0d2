//! `host pack STUDY [--out DIR]`: writes the study's finished cells into
//! compact files, one per cell ([`super::pack`]), with its `study.json` beside them, for
//! committing. Run it as cells finish: each run packs every finished cell,
//! those of the run directories and those the study's own pack already
//! holds (a study resumed from the repository), so a cell is packed once
//! and kept. Unfinished cells are not packed: a resumed study trains them
//! again from their start.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};

use super::metrics::{finished_summary, read_metrics};
use super::pack::{PACK_DIR, PackedCell, pack_path, packed_ids, read_study_pack, write_pack};
use super::study::{Cell, STUDY_FILE, Study};

#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:\n  \
    host pack runs/paper --out docs/results/paper   commit a study's finished cells\n  \
    host report docs/results/paper                  its report, from the pack alone\n\n\
    Resume a committed study: copy its study.json and packed/ into a study folder \
    (`mkdir -p runs/paper && cp -r docs/results/paper/{study.json,packed} runs/paper/`) and \
    run its `host compare` command with --out runs/paper: packed cells count as finished.")]
pub struct PackArgs {
    /// The study folder (the --out of `host compare`).
    pub study: PathBuf,
    /// Folder to write packed/ (a file per cell) and a copy of study.json into (default:
    /// the study folder itself). A pack already there must hold no cell
    /// that the new one would drop.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run_pack(args: PackArgs) -> anyhow::Result<ExitCode> {
    let study_dir = &args.study;
    let out = args.out.as_deref().unwrap_or(study_dir);
    let study = Study::load_existing(study_dir)?;
    let (cells, from_runs) = finished_cells(study_dir, &study)?;
    let ids: BTreeSet<String> = cells.iter().map(|c| c.id.clone()).collect();
    let same_folder = same_dir(study_dir, out);
    if !same_folder {
        refuse_dropping(out, &ids, study_dir)?;
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let path = pack_path(out);
    write_pack(&path, &cells)?;
    if !same_folder {
        let from = study_dir.join(STUDY_FILE);
        let to = out.join(STUDY_FILE);
        std::fs::copy(&from, &to)
            .with_context(|| format!("cannot copy {} to {}", from.display(), to.display()))?;
    }
    let bytes: u64 = std::fs::read_dir(&path)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok()?.metadata().ok())
        .map(|m| m.len())
        .sum();
    let unfinished: Vec<&str> = all_cells(&study)
        .filter(|c| !ids.contains(&c.id))
        .map(|c| c.id.as_str())
        .collect();
    println!(
        "packed {} finished cells into {} ({:.1} MB): {from_runs} from run directories, {} kept \
         from the study's pack",
        cells.len(),
        path.display(),
        bytes as f64 / 1e6,
        cells.len() - from_runs
    );
    if !unfinished.is_empty() {
        println!(
            "{} cells not finished, not packed (a resumed study trains them from their start): {}",
            unfinished.len(),
            unfinished.join(", ")
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The study's cells, current and set aside (a narrower grid keeps them).
fn all_cells(study: &Study) -> impl Iterator<Item = &Cell> {
    study.cells.iter().chain(&study.set_aside)
}

/// Every finished cell in study order: its run directory's files where it
/// holds the finished run, else its record in the study's pack. Returns
/// them and how many came from run directories.
fn finished_cells(dir: &Path, study: &Study) -> anyhow::Result<(Vec<PackedCell>, usize)> {
    let mut earlier: Vec<Option<PackedCell>> = Vec::new();
    let mut packed = std::collections::HashMap::new();
    for (i, c) in read_study_pack(dir)?.into_iter().enumerate() {
        packed.insert(c.id.clone(), i);
        earlier.push(Some(c));
    }
    let mut cells = Vec::new();
    let mut from_runs = 0;
    for cell in all_cells(study) {
        let run_dir = dir.join(cell.rel_dir());
        if finished_summary(&run_dir).is_some() {
            cells.push(from_run_dir(&cell.id, &run_dir)?);
            from_runs += 1;
        } else if let Some(c) = packed.get(&cell.id).and_then(|&i| earlier[i].take()) {
            cells.push(c);
        }
    }
    let strays: Vec<&str> = earlier.iter().flatten().map(|c| c.id.as_str()).collect();
    if !strays.is_empty() {
        bail!(
            "{} holds cells that {} does not list: {}; that pack is another study's (pack a \
             study folder restored from its own study.json and {PACK_DIR}/)",
            pack_path(dir).display(),
            dir.join(STUDY_FILE).display(),
            strays.join(", ")
        );
    }
    Ok((cells, from_runs))
}

/// A finished run directory's rows, config.toml and summary.json.
fn from_run_dir(id: &str, run_dir: &Path) -> anyhow::Result<PackedCell> {
    let read = |name: &str| {
        let path = run_dir.join(name);
        std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))
    };
    let rows = read_metrics(run_dir).with_context(|| {
        format!(
            "cell {id} says it finished but its metrics do not read; delete {} and run the \
             study again to retrain it",
            run_dir.display()
        )
    })?;
    Ok(PackedCell {
        id: id.to_string(),
        config_toml: read("config.toml")?,
        summary_json: read("summary.json")?,
        rows,
    })
}

/// Refuses to overwrite a pack in `out` that holds cells the new one lacks
/// (packing a study folder that was not restored from `out` would lose them).
fn refuse_dropping(out: &Path, ids: &BTreeSet<String>, study_dir: &Path) -> anyhow::Result<()> {
    let lost: Vec<String> = packed_ids(out)?.difference(ids).cloned().collect();
    if lost.is_empty() {
        return Ok(());
    }
    bail!(
        "{} holds {} finished cells that {} has not ({}); packing would drop them. Restore the \
         study folder from it first (`cp -r {}/{{{STUDY_FILE},{PACK_DIR}}} {}/`), then resume and pack again",
        pack_path(out).display(),
        lost.len(),
        study_dir.display(),
        lost.join(", "),
        out.display(),
        study_dir.display()
    )
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

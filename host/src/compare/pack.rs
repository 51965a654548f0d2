//! A study's finished cells in compact files, `<study>/packed/<cell>.csv.gz`:
//! what `host report` reads from a cell (its episode rows, its update rows,
//! its `config.toml` and `summary.json`), without checkpoints or run
//! directories, so a study can be committed and reported from a clone.
//!
//! The format is one gzip-compressed CSV table in long form, one row per
//! record, with a `row` column saying which columns it fills:
//!
//! - `format`: the first row; `episode_rows` holds the format version
//!   ([`FORMAT`]).
//! - `cell`: one per cell, before any episode or update row; `config_toml`
//!   and `summary_json` hold those files verbatim, `episode_rows` and
//!   `update_rows` the number of its rows of each kind (so a lost row is
//!   noticed).
//! - `episode`: `length`, `return`, `success`, episodes in order (episode 1
//!   first).
//! - `update`: in order; `episodes` completed when it ran, `clip_fraction`,
//!   `active_clip_fraction`, `policy_objective`, `value_loss`, `entropy`
//!   (empty where the run did not log it).
//!
//! CSV and gzip rather than Parquet: `zcat packed/<cell>.csv.gz | head` or pandas'
//! `read_csv` read it with no Parquet reader, and the `csv` and `flate2`
//! crates are small and already in the build (flate2 through png), where a
//! Parquet writer brings arrow's dependency tree. Floats are written as the
//! shortest decimal that parses back to the same `f64` (ryu), so a report
//! from the pack is byte for byte the report from the run directories; that
//! is also why the size is what it is: the loss and entropy columns are
//! full-precision means whose digits are noise to a compressor.
//!
//! The packed numbers are the `f64`s the report reads from `metrics.jsonl`
//! ([`super::metrics::parse_metrics`]), not a re-parse of its text:
//! serde_json's default float parsing can land one unit in the last place
//! off the decimal written (`95.19999694824219` reads as
//! `95.1999969482422`), and the pack keeps what the report computed with.
//!
//! What the report does not read stays in the run directories: episode
//! and update numbers (the rows' order gives them), `env_steps`,
//! `approx_kl`, gradient norms, timings.

use std::collections::BTreeSet;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use flate2::Compression;
use flate2::read::GzDecoder;
use flate2::write::GzEncoder;
use serde::{Deserialize, Serialize};

use super::metrics::{EpisodeRow, RunMetrics, RunSummary, UpdateRow, loss_weights};

/// The pack's folder inside a study folder: `packed/<cell>.csv.gz`.
pub const PACK_DIR: &str = "packed";
/// The end of a cell file's name.
const CELL_SUFFIX: &str = ".csv.gz";
/// The version written in the `format` row.
pub const FORMAT: u64 = 1;

/// One finished cell as the pack holds it.
#[derive(Clone, Debug)]
pub struct PackedCell {
    pub id: String,
    /// The cell's `config.toml`, verbatim.
    pub config_toml: String,
    /// The cell's `summary.json`, verbatim.
    pub summary_json: String,
    /// Its episode and update rows (`loss_weights` unset: see [`PackedCell::metrics`]).
    pub rows: RunMetrics,
}

impl PackedCell {
    /// The rows with c1 and c2 from the packed `config.toml`, as the report
    /// reads a run directory.
    pub fn metrics(&self) -> RunMetrics {
        RunMetrics {
            loss_weights: loss_weights(&self.config_toml),
            ..self.rows.clone()
        }
    }

    /// The packed `summary.json`, parsed.
    pub fn summary(&self) -> anyhow::Result<RunSummary> {
        serde_json::from_str(&self.summary_json)
            .with_context(|| format!("cell {}: its packed summary.json does not parse", self.id))
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum RowKind {
    #[default]
    Format,
    Cell,
    Episode,
    Update,
}

/// One CSV row; the columns a row kind does not use are empty.
#[derive(Debug, Default, Serialize, Deserialize)]
struct Record {
    cell: String,
    row: RowKind,
    length: Option<f64>,
    #[serde(rename = "return")]
    ret: Option<f64>,
    success: Option<bool>,
    episodes: Option<u64>,
    clip_fraction: Option<f64>,
    active_clip_fraction: Option<f64>,
    policy_objective: Option<f64>,
    value_loss: Option<f64>,
    entropy: Option<f64>,
    episode_rows: Option<u64>,
    update_rows: Option<u64>,
    config_toml: Option<String>,
    summary_json: Option<String>,
}

/// The pack's column names, in order (the CSV header).
const COLUMNS: [&str; 15] = [
    "cell",
    "row",
    "length",
    "return",
    "success",
    "episodes",
    "clip_fraction",
    "active_clip_fraction",
    "policy_objective",
    "value_loss",
    "entropy",
    "episode_rows",
    "update_rows",
    "config_toml",
    "summary_json",
];

/// The pack folder of the study in `dir`: one file per cell.
pub fn pack_path(dir: &Path) -> PathBuf {
    dir.join(PACK_DIR)
}

/// A cell's file in a pack folder.
fn cell_file(pack: &Path, id: &str) -> PathBuf {
    pack.join(format!("{id}{CELL_SUFFIX}"))
}

/// The cell files of the pack folder `pack`, in name order (none without one).
fn cell_files(pack: &Path) -> anyhow::Result<Vec<PathBuf>> {
    if !pack.exists() {
        return Ok(Vec::new());
    }
    let mut files = Vec::new();
    for entry in
        std::fs::read_dir(pack).with_context(|| format!("cannot read {}", pack.display()))?
    {
        let path = entry
            .with_context(|| format!("cannot read {}", pack.display()))?
            .path();
        if path.to_string_lossy().ends_with(CELL_SUFFIX) {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// The gzip-compressed CSV of `cells`, in their order. The gzip header
/// carries no time, so packing the same cells gives the same bytes.
pub fn encode(cells: &[PackedCell]) -> anyhow::Result<Vec<u8>> {
    let gz = GzEncoder::new(Vec::new(), Compression::best());
    let mut w = csv::Writer::from_writer(gz);
    w.serialize(Record {
        row: RowKind::Format,
        episode_rows: Some(FORMAT),
        ..Record::default()
    })?;
    for c in cells {
        w.serialize(Record {
            cell: c.id.clone(),
            row: RowKind::Cell,
            episode_rows: Some(c.rows.episodes.len() as u64),
            update_rows: Some(c.rows.updates.len() as u64),
            config_toml: Some(c.config_toml.clone()),
            summary_json: Some(c.summary_json.clone()),
            ..Record::default()
        })?;
    }
    for c in cells {
        for e in &c.rows.episodes {
            w.serialize(Record {
                cell: c.id.clone(),
                row: RowKind::Episode,
                length: Some(e.length),
                ret: Some(e.ret),
                success: Some(e.success),
                ..Record::default()
            })?;
        }
        for u in &c.rows.updates {
            w.serialize(Record {
                cell: c.id.clone(),
                row: RowKind::Update,
                episodes: Some(u.episodes),
                clip_fraction: Some(u.clip_fraction),
                active_clip_fraction: u.active_clip_fraction,
                policy_objective: u.policy_objective,
                value_loss: u.value_loss,
                entropy: u.entropy,
                ..Record::default()
            })?;
        }
    }
    let gz = w
        .into_inner()
        .map_err(|e| anyhow::anyhow!("cannot write the pack: {}", e.error()))?;
    Ok(gz.finish()?)
}

/// Writes each of `cells` to its own file in the pack folder `pack`
/// (through a temporary file: an interrupted write leaves the earlier one).
/// A file per cell keeps every file small and makes a commit of newly
/// finished cells add files rather than rewrite one large one.
pub fn write_pack(pack: &Path, cells: &[PackedCell]) -> anyhow::Result<()> {
    std::fs::create_dir_all(pack).with_context(|| format!("cannot create {}", pack.display()))?;
    for c in cells {
        crate::rundir::write_atomic(&cell_file(pack, &c.id), &encode(std::slice::from_ref(c))?)?;
    }
    Ok(())
}

/// What to do about a pack that does not read.
fn damaged(path: &Path) -> String {
    format!(
        "{} is damaged or cut short: restore the committed one (`git checkout -- {}`) or pack \
         the study again from its run directories (`host pack STUDY`)",
        path.display(),
        path.display()
    )
}

/// Hands each record after the format row of the pack at `path` to `each`
/// with its line, until `each` returns true (done early) or the file ends.
fn read_records(
    path: &Path,
    mut each: impl FnMut(Record, u64) -> anyhow::Result<bool>,
) -> anyhow::Result<()> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut r = csv::Reader::from_reader(GzDecoder::new(BufReader::new(file)));
    let header = r.headers().with_context(|| damaged(path))?.clone();
    let expected = csv::StringRecord::from(COLUMNS.to_vec());
    if header != expected {
        bail!(
            "{} is not a cliplab cells pack: its columns are {:?}, a pack's are {:?}",
            path.display(),
            header.iter().collect::<Vec<_>>(),
            COLUMNS
        );
    }
    let mut first = true;
    let mut raw = csv::StringRecord::new();
    while r.read_record(&mut raw).with_context(|| damaged(path))? {
        let line = raw.position().map_or(0, |p| p.line());
        let record: Record = raw
            .deserialize(Some(&header))
            .with_context(|| format!("{}: line {line}: not a pack row", path.display()))?;
        if first {
            first = false;
            if record.row != RowKind::Format || record.episode_rows != Some(FORMAT) {
                bail!(
                    "{}: the first row is not `format` with version {FORMAT}; this cliplab reads \
                     pack format {FORMAT}",
                    path.display()
                );
            }
            continue;
        }
        if each(record, line)? {
            return Ok(());
        }
    }
    if first {
        bail!("{}", damaged(path));
    }
    Ok(())
}

/// Every cell of the pack at `path`, checked: each row names a cell listed
/// before the rows, and each cell has the number of rows its `cell` row
/// records. Episodes and updates are numbered 1, 2, 3, ... in row order.
pub fn read_pack(path: &Path) -> anyhow::Result<Vec<PackedCell>> {
    let mut cells: Vec<PackedCell> = Vec::new();
    let mut counts: Vec<(u64, u64)> = Vec::new();
    let mut at: Option<usize> = None;
    read_records(path, |rec, line| {
        let here = || format!("{}: line {line}", path.display());
        let kind = rec.row;
        if kind == RowKind::Cell {
            if at.is_some() {
                bail!("{}: a cell row after the episode and update rows", here());
            }
            if cells.iter().any(|c| c.id == rec.cell) {
                bail!("{}: cell {} is listed twice", here(), rec.cell);
            }
            let (Some(episodes), Some(updates)) = (rec.episode_rows, rec.update_rows) else {
                bail!("{}: cell {} lacks its row counts", here(), rec.cell);
            };
            counts.push((episodes, updates));
            cells.push(PackedCell {
                id: rec.cell,
                config_toml: rec.config_toml.unwrap_or_default(),
                summary_json: rec.summary_json.unwrap_or_default(),
                rows: RunMetrics::default(),
            });
            return Ok(false);
        }
        let i = match at {
            Some(i) if cells[i].id == rec.cell => i,
            _ => cells
                .iter()
                .position(|c| c.id == rec.cell)
                .with_context(|| {
                    format!(
                        "{}: rows of cell {:?}, which no cell row lists",
                        here(),
                        rec.cell
                    )
                })?,
        };
        at = Some(i);
        let rows = &mut cells[i].rows;
        match kind {
            RowKind::Episode => {
                let missing = |what| format!("{}: episode row without {what}", here());
                rows.episodes.push(EpisodeRow {
                    episode: rows.episodes.len() as u64 + 1,
                    env_steps: 0,
                    length: rec.length.with_context(|| missing("length"))?,
                    ret: rec.ret.with_context(|| missing("return"))?,
                    success: rec.success.with_context(|| missing("success"))?,
                });
            }
            RowKind::Update => {
                let missing = |what| format!("{}: update row without {what}", here());
                rows.updates.push(UpdateRow {
                    update: rows.updates.len() as u64 + 1,
                    episodes: rec.episodes.with_context(|| missing("episodes"))?,
                    clip_fraction: rec
                        .clip_fraction
                        .with_context(|| missing("clip_fraction"))?,
                    active_clip_fraction: rec.active_clip_fraction,
                    policy_objective: rec.policy_objective,
                    value_loss: rec.value_loss,
                    entropy: rec.entropy,
                });
            }
            RowKind::Format | RowKind::Cell => bail!("{}: a second format row", here()),
        }
        Ok(false)
    })?;
    for (c, &(episodes, updates)) in cells.iter().zip(&counts) {
        let have = (c.rows.episodes.len() as u64, c.rows.updates.len() as u64);
        if have != (episodes, updates) {
            bail!(
                "{}: cell {} has {} episode and {} update rows where its cell row records {episodes} \
                 and {updates}; {}",
                path.display(),
                c.id,
                have.0,
                have.1,
                damaged(path)
            );
        }
    }
    Ok(cells)
}

/// The ids of the cells packed in the study folder `dir` (none without a
/// pack). Reads only the cell rows at the file's start.
pub fn packed_ids(dir: &Path) -> anyhow::Result<BTreeSet<String>> {
    let mut ids = BTreeSet::new();
    for path in cell_files(&pack_path(dir))? {
        read_records(&path, |rec, _| {
            if rec.row != RowKind::Cell {
                return Ok(true);
            }
            ids.insert(rec.cell);
            Ok(false)
        })?;
    }
    Ok(ids)
}

/// The pack of the study folder `dir`, or no cells without one.
pub fn read_study_pack(dir: &Path) -> anyhow::Result<Vec<PackedCell>> {
    let mut cells = Vec::new();
    for path in cell_files(&pack_path(dir))? {
        cells.extend(read_pack(&path)?);
    }
    Ok(cells)
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use super::*;

    /// Two cells whose rows hold what a pack must carry exactly: floats with
    /// no short decimal, tiny and huge magnitudes, missing optional values,
    /// and text with commas, quotes and newlines.
    fn cells() -> Vec<PackedCell> {
        let episode = |episode, length, ret, success| EpisodeRow {
            episode,
            env_steps: 0,
            length,
            ret,
            success,
        };
        let update = |update, episodes, clip_fraction, entropy| UpdateRow {
            update,
            episodes,
            clip_fraction,
            active_clip_fraction: Some(clip_fraction / 3.0),
            policy_objective: Some(-1e-300),
            value_loss: Some(1.0e300),
            entropy,
        };
        vec![
            PackedCell {
                id: "ppo,odd-n15-s0".into(),
                config_toml:
                    "[ppo]\nvalue_coef = 0.5\nentropy_coef = 0.01\nname = \"a, \\\"b\\\"\"\n".into(),
                summary_json: r#"{"completed": true, "episodes": 2}"#.into(),
                rows: RunMetrics {
                    episodes: vec![
                        episode(1, 125.0, 0.1 + 0.2, false),
                        episode(2, 61.0, -0.6632659435272217, true),
                    ],
                    updates: vec![update(1, 1, 1.0 / 3.0, Some(1.0936393218782212))],
                    loss_weights: None,
                },
            },
            PackedCell {
                id: "rb-n20-s1".into(),
                config_toml: String::new(),
                summary_json: "{}".into(),
                rows: RunMetrics {
                    episodes: vec![episode(1, 3.0, 2.0, true)],
                    updates: vec![update(1, 0, 0.0, None), update(2, 1, 0.25, Some(0.5))],
                    loss_weights: None,
                },
            },
        ]
    }

    fn write(dir: &Path, bytes: &[u8]) -> PathBuf {
        let path = dir.join("cell.csv.gz");
        std::fs::write(&path, bytes).unwrap();
        path
    }

    fn same(a: &PackedCell, b: &PackedCell) {
        assert_eq!(
            (&a.id, &a.config_toml, &a.summary_json),
            (&b.id, &b.config_toml, &b.summary_json)
        );
        let eps = |c: &PackedCell| -> Vec<(u64, u64, u64, bool)> {
            c.rows
                .episodes
                .iter()
                .map(|e| (e.episode, e.length.to_bits(), e.ret.to_bits(), e.success))
                .collect()
        };
        assert_eq!(eps(a), eps(b), "{}", a.id);
        let ups = |c: &PackedCell| -> Vec<[Option<u64>; 7]> {
            c.rows
                .updates
                .iter()
                .map(|u| {
                    [
                        Some(u.update),
                        Some(u.episodes),
                        Some(u.clip_fraction.to_bits()),
                        u.active_clip_fraction.map(f64::to_bits),
                        u.policy_objective.map(f64::to_bits),
                        u.value_loss.map(f64::to_bits),
                        u.entropy.map(f64::to_bits),
                    ]
                })
                .collect()
        };
        assert_eq!(ups(a), ups(b), "{}", a.id);
    }

    #[test]
    fn a_pack_gives_back_every_bit_and_the_same_bytes_twice() {
        let dir = tempfile::tempdir().unwrap();
        let bytes = encode(&cells()).unwrap();
        assert_eq!(
            bytes,
            encode(&cells()).unwrap(),
            "packing is not deterministic"
        );
        let path = write(dir.path(), &bytes);
        let back = read_pack(&path).unwrap();
        assert_eq!(back.len(), 2);
        for (a, b) in cells().iter().zip(&back) {
            same(a, b);
        }
        assert_eq!(back[0].metrics().loss_weights, Some((0.5, 0.01)));
        assert_eq!(back[1].metrics().loss_weights, None);
        assert!(back[0].summary().unwrap().completed);
        // A study's pack folder: a file per cell, read back whole.
        write_pack(&pack_path(dir.path()), &cells()).unwrap();
        let ids: Vec<String> = packed_ids(dir.path()).unwrap().into_iter().collect();
        assert_eq!(ids, ["ppo,odd-n15-s0", "rb-n20-s1"]);
        let files = cell_files(&pack_path(dir.path())).unwrap();
        assert_eq!(files.len(), 2, "one file per cell: {files:?}");
        let study = read_study_pack(dir.path()).unwrap();
        for (a, b) in cells().iter().zip(&study) {
            same(a, b);
        }
    }

    #[test]
    fn a_cut_short_pack_is_refused_naming_the_file_and_the_fix() {
        let dir = tempfile::tempdir().unwrap();
        let bytes = encode(&cells()).unwrap();
        let path = write(dir.path(), &bytes[..bytes.len() - 9]);
        let err = format!("{:#}", read_pack(&path).unwrap_err());
        assert!(
            err.contains("damaged or cut short") && err.contains("git checkout"),
            "{err}"
        );
        assert!(err.contains("cell.csv.gz"), "{err}");
    }

    /// `text` as a pack's bytes: the header, then the given lines.
    fn gz(text: &str) -> Vec<u8> {
        let mut e = GzEncoder::new(Vec::new(), Compression::fast());
        e.write_all(COLUMNS.join(",").as_bytes()).unwrap();
        e.write_all(b"\n").unwrap();
        e.write_all(text.as_bytes()).unwrap();
        e.finish().unwrap()
    }

    #[test]
    fn a_lost_row_a_bad_number_or_another_file_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let format = ",format,,,,,,,,,,1,,,\n";
        let cell = "a,cell,,,,,,,,,,2,0,,{}\n";
        let episode = "a,episode,125,1.5,false,,,,,,,,,,\n";
        let cases = [
            (
                format!("{format}{cell}{episode}"),
                "1 episode and 0 update rows where its cell row records 2",
            ),
            (
                format!("{format}{cell}a,episode,125,x,false,,,,,,,,,,\n"),
                "line 4: not a pack row",
            ),
            (
                format!("{format}{cell}b,episode,1,1,true,,,,,,,,,,\n"),
                "which no cell row lists",
            ),
            (format!(",format,,,,,,,,,,9,,,\n{cell}"), "pack format 1"),
            (
                format!("{format}{cell}a,episode,125,1.5,,,,,,,,,,,\n"),
                "episode row without success",
            ),
        ];
        for (text, why) in cases {
            let path = write(dir.path(), &gz(&text));
            let err = format!("{:#}", read_pack(&path).unwrap_err());
            assert!(err.contains(why), "{why}: {err}");
        }
        let mut e = GzEncoder::new(Vec::new(), Compression::fast());
        e.write_all(b"a,b\n1,2\n").unwrap();
        let path = write(dir.path(), &e.finish().unwrap());
        let err = format!("{:#}", read_pack(&path).unwrap_err());
        assert!(err.contains("not a cliplab cells pack"), "{err}");
        let path = write(dir.path(), b"not gzip at all");
        let err = format!("{:#}", read_pack(&path).unwrap_err());
        assert!(err.contains("damaged or cut short"), "{err}");
    }
}

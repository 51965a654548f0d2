//! A study's finished cells in compact files, `<study>/packed/<cell>.csv.bz2`:
//! what `host report` reads from a cell (its episode rows, its update rows,
//! its `config.toml` and `summary.json`), without checkpoints or run
//! directories, so a study can be committed and reported from a clone.
//!
//! # Format 3
//!
//! A file is bzip2 streams one after another, which `bzcat` (and Python's
//! `bz2`, and pandas) read as one text: CSV records of varying length, the
//! first field naming the record. Columnar: each column's values are one
//! record, in row order.
//!
//! - `format,3`: the first record ([`FORMAT`]).
//! - Per cell (one per file as `host pack` writes them): `cell,ID,E,U` (its
//!   id and its numbers of episode and update rows, so a lost value is
//!   noticed), `config_toml,TEXT` and `summary_json,TEXT` (those files
//!   verbatim), then the columns:
//!   - `length`, `return` (E values each), exact: a decimal of at most 9
//!     significant digits is an `f32`'s shortest decimal, read as that
//!     `f32` and widened; a longer one is an `f64`'s. The writer gives an
//!     `f64` that is exactly an `f32` (lengths, and most returns) as
//!     the `f32`'s digits (`-0.66326594` for `-0.6632659435272217`) and any
//!     other as the `f64`'s shortest, padded to 17 digits where it would
//!     read as an `f32` (`125.3` is `1.2530000000000000e2`).
//!   - `success`: `0` or `1`.
//!   - `episodes` (U values): episodes completed when each update ran, as
//!     the step from the update before's count (the first from 0): a run
//!     of `1`s where there is an update per episode.
//!   - `clip_fraction`, `active_clip_fraction`, `policy_objective`,
//!     `value_loss`, `approx_kl`, `entropy` (U values): at the precision of
//!     [`super::metrics::UpdateRow::quantised`] (the clip fractions and the
//!     entropy to 3 decimal places, the losses and the KL to 2 significant
//!     digits) and written as the rounded `f64`'s shortest decimal
//!     (positional, unless that is much longer: below); empty where the run
//!     did not log one (the clip fraction is always there).
//!
//! The `format` record, each cell's three leading records, and each column
//! are bzip2 streams of their own: a column compresses best beside its own
//! values and apart from the others.
//!
//! Rounding the diagnostics is what makes the pack small, and every
//! reader rounds the same way ([`super::metrics::parse_metrics`] for a run
//! directory's `metrics.jsonl`, this module for a pack), so a report from
//! the pack is byte for byte the report from the run directories. Episode
//! rows are never rounded: the claims are decided on them. Returns are the
//! `f64`s the report reads from `metrics.jsonl`, not a re-parse of its
//! text: serde_json's default float parsing can land one unit in the last
//! place off the decimal written (`95.19999694824219` reads as
//! `95.1999969482422`, which is then no `f32` and packs as 15 digits), and
//! the pack keeps what the report computes with.
//!
//! What the report does not read and the pack does not keep stays in the
//! run directories: episode and update numbers (the rows' order gives
//! them), `env_steps`, gradient norms, ratio extremes, timings.
//!
//! # Why this layout: measured
//!
//! Measured 2026-12-24 on the project's 2-vCPU x86-64 VM. The bytes of each
//! column of the faithful study's ppo-n20-s0 (5000 episodes, 5000 updates)
//! alone, gzip -9 / bzip2 -9 (`python3 scripts/pack_digits.py
//! runs/paper-faithful/cells/ppo-n20-s0/metrics.jsonl`; exact: length 1,464
//! / 1,184, return 12,285 / 9,224, success 541 / 510):
//!
//! | column | 2 significant | 3 significant | 3 decimals | 4 decimals |
//! |---|---|---|---|---|
//! | clip_fraction | 5,778 / 4,195 | 8,740 / 6,559 | **6,176 / 4,499** | 9,108 / 7,025 |
//! | active_clip_fraction | 5,331 / 3,954 | 8,337 / 6,284 | **5,312 / 3,903** | 8,326 / 6,259 |
//! | policy_objective | **6,412 / 4,652** | 9,488 / 7,136 | 3,364 / 2,283 | 6,334 / 4,593 |
//! | value_loss | **6,775 / 5,035** | 9,834 / 7,661 | 9,748 / 7,472 | 12,612 / 10,493 |
//! | approx_kl | **5,474 / 3,884** | 8,597 / 6,354 | 2,406 / 1,704 | 5,486 / 3,908 |
//! | entropy | 562 / 498 | 2,300 / 1,577 | **5,401 / 3,763** | 8,577 / 6,447 |
//!
//! Format 3's choice (bold) is 36,698 bytes of columns under bzip2 and
//! 49,876 under gzip; format 2's (3 significant digits, the entropy 4, no
//! approx_kl, gzip) 56,155. The precision follows what each value is and
//! what the report prints: clip fractions are fractions of samples, printed
//! as late means to 3 decimals, so a fixed step of 0.001; the entropy, at
//! most ln 3 = 1.099 nats, also printed to 3 decimals, the same step (4
//! significant digits near ln 3, 3 below 1); the losses and the KL are only
//! plotted, as 100-episode means, and range over decades (a policy
//! objective of 1e-6 to 1e-2), so 2 significant digits, a relative step of
//! 1 to 10% per update that the mean shrinks tenfold. Against the reports
//! of format 2's precision, 6 of the paper study's 260 printed per-seed
//! late values moved by one in the last digit (late clip fractions 0.029 to
//! 0.028, 0.085 to 0.084, 0.030 to 0.031, 0.084 to 0.085; late entropies
//! 1.030 to 1.031, 0.985 to 0.984); no row mean, claim or p-value did, and
//! the learners study's report.md is the same.
//!
//! bzip2 rather than gzip: 27% fewer bytes on these columns, and what takes
//! the committed data of the paper study (130 cells, docs/results/paper),
//! the faithful study (300 cells) and its ablation (80) together under 20
//! MB. Packed, the paper study takes 4,801,419 bytes (7,299,089 in format
//! 2; `cat docs/results/paper/packed/* | wc -c`) and the faithful study's
//! cells 37 to 40 KB each (22 to 23 KB for a floor, whose diagnostics are
//! constant), so its 300 cells and the ablation's 80 come to about 14 MB.
//! xz -9e takes 19 to 38% more than bzip2 on each of format 3's columns
//! (47,500 bytes in all; the script's last two lines): the numbers are a
//! few digits of noise, where the Burrows-Wheeler transform beats LZ77
//! windows. The `bzip2` crate is pure Rust (libbz2-rs-sys).
//! Positional decimals (`0.000627`) rather than the shorter exponent form
//! (`6.27e-4`) where that is at most 3 characters shorter: they compress a
//! little better beside their neighbours.
//!
//! # Format 2
//!
//! Packs of format 2 (gzip members, `<cell>.csv.gz`) hold the same
//! records without `approx_kl`, their diagnostics at 3 significant digits
//! (the entropy 4). They still read, through format 3's rounding (rounded
//! twice, a value can land one step off its direct rounding); `host pack`
//! on the study's run directories rewrites them as format 3 and removes
//! the `.csv.gz` of each cell it writes.
//!
//! # Format 1
//!
//! Packs written before format 2: one gzip-compressed CSV table in long
//! form, a row per record, its kind in a `row` column, and every float at
//! full precision. They still read (module `v1`), their diagnostics through
//! the same rounding, so a committed study of that format reports as its
//! run directories would; `host pack STUDY` rewrites them as format 3. The
//! reader stays because it costs little and is what converts them.
//!
//! CSV and bzip2 rather than Parquet: `bzcat packed/<cell>.csv.bz2 | head`
//! reads it with no Parquet reader, and the `csv` and `bzip2` crates are
//! small, where a Parquet writer brings arrow's dependency tree.

use std::collections::BTreeSet;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use flate2::read::MultiGzDecoder;
use serde::Deserialize;

use super::metrics::{EpisodeRow, RunMetrics, RunSummary, UpdateRow, loss_weights};

/// The pack's folder inside a study folder: `packed/<cell>.csv.bz2`.
pub const PACK_DIR: &str = "packed";
/// The end of a cell file's name.
const CELL_SUFFIX: &str = ".csv.bz2";
/// The end of the name of a cell file of formats 1 and 2 (gzip).
const GZIP_CELL_SUFFIX: &str = ".csv.gz";
/// The version written in the `format` record.
pub const FORMAT: u64 = 3;

/// The columns of a cell, in the order a FORMAT 3 file holds them: the
/// episode columns (one value per episode), then the update columns (one
/// value per update). FORMAT 2 has the same without `approx_kl`.
const EPISODE_COLUMNS: [&str; 3] = ["length", "return", "success"];
const UPDATE_COLUMNS: [&str; 7] = [
    "episodes",
    "clip_fraction",
    "active_clip_fraction",
    "policy_objective",
    "value_loss",
    "approx_kl",
    "entropy",
];

/// An update's diagnostics in the order of [`UPDATE_COLUMNS`] after
/// `episodes`, as their accessors.
const DIAGNOSTICS: [fn(&UpdateRow) -> Option<f64>; 6] = [
    |u| Some(u.clip_fraction),
    |u| u.active_clip_fraction,
    |u| u.policy_objective,
    |u| u.value_loss,
    |u| u.approx_kl,
    |u| u.entropy,
];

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

/// The pack folder of the study in `dir`: one file per cell.
pub fn pack_path(dir: &Path) -> PathBuf {
    dir.join(PACK_DIR)
}

/// A cell's file in a pack folder.
fn cell_file(pack: &Path, id: &str) -> PathBuf {
    pack.join(format!("{id}{CELL_SUFFIX}"))
}

/// The cell files of the pack folder `pack`, in name order (none without
/// one). A cell's older-format file (`<cell>.csv.gz`) beside its current one
/// (`<cell>.csv.bz2`: a repack stopped between writing the new file and
/// removing the old) is left out, so no cell is read twice.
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
        let name = path.to_string_lossy();
        let superseded = name
            .strip_suffix(GZIP_CELL_SUFFIX)
            .is_some_and(|id| Path::new(&format!("{id}{CELL_SUFFIX}")).exists());
        if name.ends_with(CELL_SUFFIX) || (name.ends_with(GZIP_CELL_SUFFIX) && !superseded) {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// A decimal that parses back to `x`'s bits: Rust's shortest round-trip
/// digits, positional unless the exponent form is more than 3 characters
/// shorter (tiny and huge magnitudes). Positional is what a column's
/// neighbours mostly are, and compresses a little better beside them than
/// a mix of the two forms.
fn decimal<T: std::fmt::Display + std::fmt::LowerExp>(x: T) -> String {
    let (plain, exp) = (format!("{x}"), format!("{x:e}"));
    if exp.len() + 3 < plain.len() {
        exp
    } else {
        plain
    }
}

/// Significant digits of a decimal's mantissa: its digits before any
/// exponent, leading zeros not counted, trailing zeros counted.
fn significant_digits(text: &str) -> usize {
    let mantissa = text.split(['e', 'E']).next().unwrap_or("");
    mantissa
        .bytes()
        .filter(u8::is_ascii_digit)
        .skip_while(|&b| b == b'0')
        .count()
}

/// Reads an exact column's value ([`write_exact`]): a decimal of at most 9
/// significant digits is an `f32`'s shortest decimal (widened), a longer
/// one an `f64`'s.
fn read_exact(text: &str) -> Option<f64> {
    if significant_digits(text) <= 9 {
        text.parse::<f32>().ok().map(f64::from)
    } else {
        text.parse::<f64>().ok()
    }
}

/// The shortest decimal [`read_exact`] reads back to `x`'s bits: the
/// `f32`'s shortest decimal where `x` is exactly an `f32` (an episode's
/// return is a mean of the trainer's `f32` rewards, up to 9 digits where
/// the `f64`'s needs 17), else the `f64`'s, padded to 17 significant
/// digits where it would read as an `f32`.
fn write_exact(x: f64) -> anyhow::Result<String> {
    if !x.is_finite() {
        bail!("cannot pack {x}: episode lengths and returns must be finite numbers");
    }
    let narrow = x as f32;
    let mut candidates = Vec::with_capacity(5);
    if f64::from(narrow).to_bits() == x.to_bits() {
        candidates.extend([format!("{narrow}"), format!("{narrow:e}")]);
    }
    candidates.extend([format!("{x}"), format!("{x:e}")]);
    // Stable: of two as short, the f32's, then the positional one.
    candidates.sort_by_key(String::len);
    candidates.push(format!("{x:.16e}"));
    candidates
        .into_iter()
        .find(|text| read_exact(text).map(f64::to_bits) == Some(x.to_bits()))
        .with_context(|| format!("no decimal reads back to {x:e} (a bug in the pack's writer)"))
}

/// One CSV record of `fields` (quoted where they need it).
fn record<I, S>(w: &mut csv::Writer<Vec<u8>>, fields: I) -> anyhow::Result<()>
where
    I: IntoIterator<Item = S>,
    S: AsRef<[u8]>,
{
    w.write_record(fields)
        .context("cannot write a record of the pack")
}

/// `text` bzip2-compressed as one stream (bzip2 records no time or name, so
/// the same text gives the same bytes).
fn bzip2_stream(text: &[u8]) -> anyhow::Result<Vec<u8>> {
    let mut bz = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::best());
    bz.write_all(text)?;
    Ok(bz.finish()?)
}

/// A cell's records, each column of the file as a stream of its own (a
/// column's values compress best beside each other and apart from the
/// other columns).
fn cell_members(c: &PackedCell) -> anyhow::Result<Vec<Vec<u8>>> {
    let writer = || {
        csv::WriterBuilder::new()
            .flexible(true)
            .from_writer(Vec::new())
    };
    let finish = |w: csv::Writer<Vec<u8>>| -> anyhow::Result<Vec<u8>> {
        let text = w
            .into_inner()
            .map_err(|e| anyhow::anyhow!("cannot write the pack: {}", e.error()))?;
        bzip2_stream(&text)
    };
    let mut members = Vec::new();
    let mut w = writer();
    let (episodes, updates) = (c.rows.episodes.len(), c.rows.updates.len());
    record(
        &mut w,
        [
            "cell",
            c.id.as_str(),
            episodes.to_string().as_str(),
            updates.to_string().as_str(),
        ],
    )?;
    record(&mut w, ["config_toml", c.config_toml.as_str()])?;
    record(&mut w, ["summary_json", c.summary_json.as_str()])?;
    members.push(finish(w)?);
    let mut column = |name: &str, values: Vec<String>| -> anyhow::Result<()> {
        let mut w = writer();
        record(&mut w, std::iter::once(name.to_string()).chain(values))?;
        members.push(finish(w)?);
        Ok(())
    };
    let eps = &c.rows.episodes;
    let exact = |f: fn(&EpisodeRow) -> f64| -> anyhow::Result<Vec<String>> {
        eps.iter().map(|e| write_exact(f(e))).collect()
    };
    column(EPISODE_COLUMNS[0], exact(|e| e.length)?)?;
    column(EPISODE_COLUMNS[1], exact(|e| e.ret)?)?;
    column(
        EPISODE_COLUMNS[2],
        eps.iter()
            .map(|e| u8::from(e.success).to_string())
            .collect(),
    )?;
    // The rows as every reader holds them (UpdateRow::quantised).
    let ups: Vec<UpdateRow> = c
        .rows
        .updates
        .iter()
        .cloned()
        .map(UpdateRow::quantised)
        .collect();
    let mut before = 0i128;
    let deltas = ups.iter().map(|u| {
        let delta = i128::from(u.episodes) - before;
        before = i128::from(u.episodes);
        delta.to_string()
    });
    column(UPDATE_COLUMNS[0], deltas.collect())?;
    let optional = |x: Option<f64>| x.map(decimal).unwrap_or_default();
    for (name, value) in UPDATE_COLUMNS[1..].iter().zip(DIAGNOSTICS) {
        column(name, ups.iter().map(|u| optional(value(u))).collect())?;
    }
    Ok(members)
}

/// The pack file of `cells`, in their order: a `format` record, then each
/// cell's records. Packing the same cells gives the same bytes.
pub fn encode(cells: &[PackedCell]) -> anyhow::Result<Vec<u8>> {
    let mut out = bzip2_stream(format!("format,{FORMAT}\n").as_bytes())?;
    for c in cells {
        for member in cell_members(c)? {
            out.extend(member);
        }
    }
    Ok(out)
}

/// Writes each of `cells` to its own file in the pack folder `pack`
/// (through a temporary file: an interrupted write leaves the earlier one).
/// A file per cell keeps every file small and makes a commit of newly
/// finished cells add files rather than rewrite one large one. A cell's
/// file of an older format (`<cell>.csv.gz`) is removed once the new one
/// is written, so the cell is not packed twice.
pub fn write_pack(pack: &Path, cells: &[PackedCell]) -> anyhow::Result<()> {
    std::fs::create_dir_all(pack).with_context(|| format!("cannot create {}", pack.display()))?;
    for c in cells {
        crate::rundir::write_atomic(&cell_file(pack, &c.id), &encode(std::slice::from_ref(c))?)?;
        let older = pack.join(format!("{}{GZIP_CELL_SUFFIX}", c.id));
        if older.exists() {
            std::fs::remove_file(&older)
                .with_context(|| format!("cannot remove {}", older.display()))?;
        }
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

/// Every cell of the pack at `path`, checked: each cell has the number of
/// rows its `cell` record says. Episodes and updates are numbered 1, 2, 3,
/// ... in row order; update diagnostics are read at the precision of
/// [`UpdateRow::quantised`]. Reads FORMATS 3 and 2, and the FORMAT 1 files written
/// before it (module `v1`).
pub fn read_pack(path: &Path) -> anyhow::Result<Vec<PackedCell>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut text = Vec::new();
    // bzip2 streams start "BZh"; gzip members 0x1f 0x8b (formats 1 and 2).
    let unpacked = if bytes.starts_with(b"BZh") {
        bzip2::read::MultiBzDecoder::new(bytes.as_slice()).read_to_end(&mut text)
    } else {
        MultiGzDecoder::new(bytes.as_slice()).read_to_end(&mut text)
    };
    unpacked.with_context(|| damaged(path))?;
    if text.starts_with(b"format,") {
        read_columnar(path, &text)
    } else if text.starts_with(v1::HEADER_START.as_bytes()) {
        v1::read(path, &text)
    } else if text.is_empty() {
        bail!("{}", damaged(path))
    } else {
        bail!(
            "{} is not a cliplab cells pack: it starts neither with a `format` record nor \
             with the columns of a format 1 pack",
            path.display()
        )
    }
}

/// Reads a FORMAT 3 or FORMAT 2 file's text.
fn read_columnar(path: &Path, text: &[u8]) -> anyhow::Result<Vec<PackedCell>> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text);
    let mut records = Records {
        path,
        records: reader.records(),
    };
    let format = records.next("`format`")?.context("empty pack")?;
    let update_columns = update_columns_of(path, &format)?;
    let mut cells: Vec<PackedCell> = Vec::new();
    while let Some(head) = records.next("`cell`")? {
        let (id, episodes, updates) = cell_head(path, &head)?;
        if cells.iter().any(|c| c.id == id) {
            bail!("{}: cell {id} is listed twice", path.display());
        }
        let config_toml = records.field(&id, "config_toml", 1)?[1].to_string();
        let summary_json = records.field(&id, "summary_json", 1)?[1].to_string();
        let mut columns = Vec::new();
        for name in EPISODE_COLUMNS {
            columns.push(records.field(&id, name, episodes)?);
        }
        for &name in &update_columns {
            columns.push(records.field(&id, name, updates)?);
        }
        let cell = CellColumns {
            path,
            id: &id,
            columns,
            update_columns: &update_columns,
        };
        let rows = RunMetrics {
            episodes: cell.episode_rows(episodes)?,
            updates: cell.update_rows(updates)?,
            loss_weights: None,
        };
        cells.push(PackedCell {
            id,
            config_toml,
            summary_json,
            rows,
        });
    }
    Ok(cells)
}

/// The update columns a columnar file of the `format` record's version holds.
fn update_columns_of(path: &Path, format: &csv::StringRecord) -> anyhow::Result<Vec<&'static str>> {
    match format.get(1) {
        Some("3") => Ok(UPDATE_COLUMNS.to_vec()),
        Some("2") => Ok(UPDATE_COLUMNS
            .into_iter()
            .filter(|&c| c != "approx_kl")
            .collect()),
        other => bail!(
            "{}: pack format {}; this cliplab reads pack formats 1 to {FORMAT} (pack the \
             study with the cliplab that reads it, or update this one)",
            path.display(),
            other.unwrap_or("(none)")
        ),
    }
}

/// A `cell,ID,EPISODES,UPDATES` record's id and row counts.
fn cell_head(path: &Path, head: &csv::StringRecord) -> anyhow::Result<(String, usize, usize)> {
    let (Some("cell"), Some(id), Some(episodes), Some(updates), None) = (
        head.get(0),
        head.get(1),
        head.get(2),
        head.get(3),
        head.get(4),
    ) else {
        bail!(
            "{}: a `cell,ID,EPISODES,UPDATES` record was expected, not {:?}",
            path.display(),
            head.iter().take(4).collect::<Vec<_>>()
        );
    };
    let count = |n: &str| {
        n.parse::<usize>()
            .with_context(|| format!("{}: cell {id}: {n:?} is not a row count", path.display()))
    };
    Ok((id.to_string(), count(episodes)?, count(updates)?))
}

/// A columnar file's records, read one at a time; errors name the file.
struct Records<'a> {
    path: &'a Path,
    records: csv::StringRecordsIter<'a, &'a [u8]>,
}

impl Records<'_> {
    /// The next record (`what` names it in an error), `None` at the end.
    fn next(&mut self, what: &str) -> anyhow::Result<Option<csv::StringRecord>> {
        match self.records.next() {
            None => Ok(None),
            Some(rec) => rec
                .with_context(|| {
                    format!("{}: the record {what} does not read", self.path.display())
                })
                .map(Some),
        }
    }

    /// Cell `id`'s next record, which must be `name` with `n` values.
    fn field(&mut self, id: &str, name: &str, n: usize) -> anyhow::Result<csv::StringRecord> {
        let path = self.path;
        let cell = |what: String| format!("{}: cell {id}: {what}", path.display());
        let rec = self
            .next(name)?
            .with_context(|| cell(format!("its `{name}` record is missing; {}", damaged(path))))?;
        if rec.get(0) != Some(name) {
            bail!(
                "{}",
                cell(format!(
                    "`{}` where its `{name}` record was expected",
                    rec.get(0).unwrap_or("")
                ))
            );
        }
        if rec.len() != n + 1 {
            bail!(
                "{}",
                cell(format!(
                    "its `{name}` record has {} values where {n} were expected; {}",
                    rec.len() - 1,
                    damaged(path)
                ))
            );
        }
        Ok(rec)
    }
}

/// One cell's column records (the episode columns, then `update_columns`),
/// each checked to hold its number of values.
struct CellColumns<'a> {
    path: &'a Path,
    id: &'a str,
    columns: Vec<csv::StringRecord>,
    update_columns: &'a [&'static str],
}

impl CellColumns<'_> {
    /// Why value `i` of column `col` does not read as `what`.
    fn bad_value(&self, col: usize, i: usize, what: &str) -> String {
        format!(
            "{}: cell {}: value {} of `{}`: {:?} is not {what}",
            self.path.display(),
            self.id,
            i + 1,
            &self.columns[col][0],
            &self.columns[col][i + 1]
        )
    }

    fn episode_rows(&self, episodes: usize) -> anyhow::Result<Vec<EpisodeRow>> {
        let exact = |col: usize, i: usize| {
            read_exact(&self.columns[col][i + 1])
                .with_context(|| self.bad_value(col, i, "a number"))
        };
        (0..episodes)
            .map(|i| {
                let success = match &self.columns[2][i + 1] {
                    "0" => false,
                    "1" => true,
                    _ => bail!("{}", self.bad_value(2, i, "0 or 1")),
                };
                Ok(EpisodeRow {
                    episode: i as u64 + 1,
                    env_steps: 0,
                    length: exact(0, i)?,
                    ret: exact(1, i)?,
                    success,
                })
            })
            .collect()
    }

    /// The update rows, at the precision every reader keeps.
    fn update_rows(&self, updates: usize) -> anyhow::Result<Vec<UpdateRow>> {
        let first = EPISODE_COLUMNS.len();
        // Each diagnostic's column, found once: `None` where this format
        // has no such column.
        let column_of = |name: &str| {
            self.update_columns
                .iter()
                .position(|&c| c == name)
                .map(|at| first + at)
        };
        // In format 3's order: UPDATE_COLUMNS after `episodes`.
        let [clip, active, objective, value, kl, entropy]: [Option<usize>; 6] =
            std::array::from_fn(|k| column_of(UPDATE_COLUMNS[k + 1]));
        // Update `i`'s value in `col`: `None` where it is empty or absent.
        let diagnostic = |col: Option<usize>, i: usize| -> anyhow::Result<Option<f64>> {
            let Some(col) = col else {
                return Ok(None);
            };
            let text = &self.columns[col][i + 1];
            if text.is_empty() {
                return Ok(None);
            }
            text.parse::<f64>()
                .map(Some)
                .with_context(|| self.bad_value(col, i, "a number"))
        };
        let mut completed = 0u64;
        let mut rows = Vec::with_capacity(updates);
        for i in 0..updates {
            let delta: i64 = self.columns[first][i + 1]
                .parse()
                .with_context(|| self.bad_value(first, i, "a whole number"))?;
            completed = completed
                .checked_add_signed(delta)
                .with_context(|| self.bad_value(first, i, "a step to a count of episodes"))?;
            let row = UpdateRow {
                update: i as u64 + 1,
                episodes: completed,
                clip_fraction: diagnostic(clip, i)?
                    .with_context(|| self.bad_value(first + 1, i, "a number"))?,
                active_clip_fraction: diagnostic(active, i)?,
                policy_objective: diagnostic(objective, i)?,
                value_loss: diagnostic(value, i)?,
                approx_kl: diagnostic(kl, i)?,
                entropy: diagnostic(entropy, i)?,
            };
            rows.push(row.quantised());
        }
        Ok(rows)
    }
}

/// The ids of the cells packed in the study folder `dir` (none without a
/// pack).
pub fn packed_ids(dir: &Path) -> anyhow::Result<BTreeSet<String>> {
    let mut ids = BTreeSet::new();
    for path in cell_files(&pack_path(dir))? {
        ids.extend(read_pack(&path)?.into_iter().map(|c| c.id));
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

/// FORMAT 1 (packs written before FORMAT 2): one gzip-compressed CSV table
/// in long form, a row per record with a `row` column naming its kind
/// (`format`, `cell`, `episode`, `update`) and full-precision floats. Read
/// so that a committed study of that format still reports (its update
/// diagnostics through the same quantiser as every other reader, so the
/// report is the one from its run directories) and so that `host pack`
/// rewrites it as FORMAT 3; never written.
mod v1 {
    use super::*;

    /// How a FORMAT 1 file's text starts (its header's first columns).
    pub(super) const HEADER_START: &str = "cell,row,";

    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
    #[serde(rename_all = "lowercase")]
    enum RowKind {
        #[default]
        Format,
        Cell,
        Episode,
        Update,
    }

    /// One CSV row; the columns a row kind does not use are empty.
    #[derive(Debug, Default, Deserialize)]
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

    /// The format's column names, in order (the CSV header).
    pub(super) const COLUMNS: [&str; 15] = [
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

    /// The cells of a FORMAT 1 file's text, checked as FORMAT 2's are.
    pub(super) fn read(path: &Path, text: &[u8]) -> anyhow::Result<Vec<PackedCell>> {
        let mut r = csv::Reader::from_reader(text);
        let header = r.headers().with_context(|| damaged(path))?.clone();
        let expected = csv::StringRecord::from(COLUMNS.to_vec());
        if header != expected {
            bail!(
                "{} is not a cliplab cells pack: its columns are {:?}, a format 1 pack's are {:?}",
                path.display(),
                header.iter().collect::<Vec<_>>(),
                COLUMNS
            );
        }
        let mut cells: Vec<PackedCell> = Vec::new();
        let mut counts: Vec<(u64, u64)> = Vec::new();
        let mut at: Option<usize> = None;
        let mut first = true;
        let mut raw = csv::StringRecord::new();
        while r.read_record(&mut raw).with_context(|| damaged(path))? {
            let line = raw.position().map_or(0, |p| p.line());
            let here = || format!("{}: line {line}", path.display());
            let rec: Record = raw
                .deserialize(Some(&header))
                .with_context(|| format!("{}: not a pack row", here()))?;
            if first {
                first = false;
                if rec.row != RowKind::Format || rec.episode_rows != Some(1) {
                    bail!(
                        "{}: the first row is not `format` with version 1; this cliplab reads \
                         pack formats 1 to {FORMAT}",
                        path.display()
                    );
                }
                continue;
            }
            if rec.row == RowKind::Cell {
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
                continue;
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
            push_row(&mut cells[i].rows, rec, &here())?;
        }
        if first {
            bail!("{}", damaged(path));
        }
        check_counts(path, &cells, &counts)?;
        Ok(cells)
    }

    /// Adds an episode or update row to its cell's rows (`here` names the
    /// line in errors).
    fn push_row(rows: &mut RunMetrics, rec: Record, here: &str) -> anyhow::Result<()> {
        match rec.row {
            RowKind::Episode => {
                let missing = |what| format!("{here}: episode row without {what}");
                rows.episodes.push(EpisodeRow {
                    episode: rows.episodes.len() as u64 + 1,
                    env_steps: 0,
                    length: rec.length.with_context(|| missing("length"))?,
                    ret: rec.ret.with_context(|| missing("return"))?,
                    success: rec.success.with_context(|| missing("success"))?,
                });
            }
            RowKind::Update => {
                let missing = |what| format!("{here}: update row without {what}");
                let row = UpdateRow {
                    update: rows.updates.len() as u64 + 1,
                    episodes: rec.episodes.with_context(|| missing("episodes"))?,
                    clip_fraction: rec
                        .clip_fraction
                        .with_context(|| missing("clip_fraction"))?,
                    active_clip_fraction: rec.active_clip_fraction,
                    policy_objective: rec.policy_objective,
                    value_loss: rec.value_loss,
                    approx_kl: None,
                    entropy: rec.entropy,
                };
                rows.updates.push(row.quantised());
            }
            RowKind::Format | RowKind::Cell => bail!("{here}: a second format row"),
        }
        Ok(())
    }

    /// Every cell has the rows its cell row records.
    fn check_counts(
        path: &Path,
        cells: &[PackedCell],
        counts: &[(u64, u64)],
    ) -> anyhow::Result<()> {
        for (c, &(episodes, updates)) in cells.iter().zip(counts) {
            let have = (c.rows.episodes.len() as u64, c.rows.updates.len() as u64);
            if have != (episodes, updates) {
                bail!(
                    "{}: cell {} has {} episode and {} update rows where its cell row records \
                     {episodes} and {updates}; {}",
                    path.display(),
                    c.id,
                    have.0,
                    have.1,
                    damaged(path)
                );
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two cells whose rows hold what a pack must carry: returns that are
    /// and are not `f32`s, tiny and huge magnitudes, diagnostics with more
    /// digits than a pack keeps, missing optional values, and text with
    /// commas, quotes and newlines.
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
            approx_kl: Some(clip_fraction / 7.0),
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
                        episode(3, 61.5, 95.1999969482422, true),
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
                    updates: vec![
                        update(1, 0, 0.0, None),
                        update(2, 3, 0.25, Some(0.5)),
                        update(3, 2, 0.125, Some(0.5)),
                    ],
                    loss_weights: None,
                },
            },
        ]
    }

    fn write(dir: &Path, bytes: &[u8]) -> PathBuf {
        let path = dir.join("cell.csv.bz2");
        std::fs::write(&path, bytes).unwrap();
        path
    }

    /// `b` holds `a`'s cell exactly: its texts, every episode bit, and its
    /// update rows as a reader of `a`'s run directory holds them.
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
        let ups = |c: &PackedCell, quantise: bool| -> Vec<[Option<u64>; 8]> {
            c.rows
                .updates
                .iter()
                .cloned()
                .map(|u| if quantise { u.quantised() } else { u })
                .map(|u| u.bits())
                .collect()
        };
        assert_eq!(ups(a, true), ups(b, false), "{}", a.id);
    }

    /// The text of a pack file.
    fn unzip(bytes: &[u8]) -> String {
        let mut text = String::new();
        bzip2::read::MultiBzDecoder::new(bytes)
            .read_to_string(&mut text)
            .unwrap();
        text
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
        // Packed again, the read cells give the same bytes: nothing is lost twice.
        assert_eq!(encode(&back).unwrap(), bytes);
        assert_eq!(back[0].rows.updates[0].clip_fraction, 0.333);
        assert_eq!(back[0].rows.updates[0].entropy, Some(1.094));
        assert_eq!(
            back[1]
                .rows
                .updates
                .iter()
                .map(|u| u.episodes)
                .collect::<Vec<_>>(),
            [0, 3, 2],
            "the episodes counter, even where it steps back"
        );
        assert_eq!(back[0].metrics().loss_weights, Some((0.5, 0.01)));
        assert_eq!(back[1].metrics().loss_weights, None);
        assert!(back[0].summary().unwrap().completed);
        // Columnar, each column's values on one record; returns that are
        // f32s as the f32's shortest decimal.
        let text = unzip(&bytes);
        assert!(
            text.starts_with("format,3\ncell,\"ppo,odd-n15-s0\",3,1\n"),
            "{text}"
        );
        assert!(text.contains("\nlength,125,61,61.5\n"), "{text}");
        assert!(
            text.contains("\nreturn,0.30000000000000004,-0.66326594,95.1999969482422\n"),
            "{text}"
        );
        assert!(text.contains("\nepisodes,0,3,-1\n"), "{text}");
        assert!(text.contains("\nsuccess,0,1,1\n"), "{text}");
        // Diagnostics at their precision: 3 decimals, 2 significant digits.
        assert!(text.contains("\nclip_fraction,0,0.25,0.125\n"), "{text}");
        assert!(text.contains("\napprox_kl,0,0.036,0.018\n"), "{text}");
        assert!(text.contains("\nentropy,,0.5,0.5\n"), "{text}");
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
    fn an_exact_column_reads_back_every_bit_in_the_fewest_digits() {
        let f32s = [
            -0.6632659435272217,
            125.0,
            0.0,
            -0.0,
            f64::from(f32::from_bits(1)),
            f64::from(f32::MAX),
            1.5e20_f32 as f64,
        ];
        for x in f32s {
            let text = write_exact(x).unwrap();
            assert!(significant_digits(&text) <= 9, "{x:e} as {text}");
            assert_eq!(
                read_exact(&text).map(f64::to_bits),
                Some(x.to_bits()),
                "{text}"
            );
        }
        // Not f32s: one unit in the last place beside one, short decimals
        // an f32 would misread, the ends of the f64 range.
        let f64s = [
            95.1999969482422,
            0.1 + 0.2,
            125.3,
            0.5 + f64::EPSILON,
            1e300,
            -5e-324,
            f64::MAX,
            // An f32 whose positional decimal has 10 digits.
            1234567808.0,
        ];
        for x in f64s {
            let text = write_exact(x).unwrap();
            assert_eq!(
                read_exact(&text).map(f64::to_bits),
                Some(x.to_bits()),
                "{x:e} as {text}"
            );
        }
        assert_eq!(write_exact(125.3).unwrap(), "1.2530000000000000e2");
        assert_eq!(write_exact(-0.6632659435272217).unwrap(), "-0.66326594");
        assert_eq!(write_exact(1.5e20_f32 as f64).unwrap(), "1.5e20");
        assert!(write_exact(f64::NAN).is_err());
        assert_eq!(significant_digits("-0.000120e5"), 3);
    }

    #[test]
    fn packing_a_cell_again_replaces_its_file_of_an_older_format() {
        let dir = tempfile::tempdir().unwrap();
        let pack = pack_path(dir.path());
        std::fs::create_dir_all(&pack).unwrap();
        // rb-n20-s1 packed before (format 2, gzip), ppo,odd-n15-s0 not yet.
        let head = "format,2\ncell,rb-n20-s1,0,0\nconfig_toml,\nsummary_json,{}\n";
        let empty = "length\nreturn\nsuccess\nepisodes\nclip_fraction\n\
                     active_clip_fraction\npolicy_objective\nvalue_loss\nentropy\n";
        let older = pack.join("rb-n20-s1.csv.gz");
        std::fs::write(&older, gz(&format!("{head}{empty}"))).unwrap();
        assert_eq!(
            read_study_pack(dir.path()).unwrap()[0].rows.episodes.len(),
            0
        );
        write_pack(&pack, &cells()).unwrap();
        assert!(
            !older.exists(),
            "the format 2 file of a repacked cell stays"
        );
        let study = read_study_pack(dir.path()).unwrap();
        assert_eq!(study.len(), 2);
        for (a, b) in cells().iter().zip(&study) {
            same(a, b);
        }
    }

    #[test]
    fn a_cut_short_pack_is_refused_naming_the_file_and_the_fix() {
        let dir = tempfile::tempdir().unwrap();
        let bytes = encode(&cells()).unwrap();
        // Inside a member, and at the end of one (a whole but shorter gzip file).
        let entropy = cell_members(&cells()[0]).unwrap().pop().unwrap().len();
        let second: usize = cell_members(&cells()[1])
            .unwrap()
            .iter()
            .map(Vec::len)
            .sum();
        let boundary = bytes.len() - second - entropy;
        for cut in [bytes.len() - 9, boundary] {
            let path = write(dir.path(), &bytes[..cut]);
            let err = format!("{:#}", read_pack(&path).unwrap_err());
            assert!(
                err.contains("damaged or cut short") && err.contains("git checkout"),
                "{cut}: {err}"
            );
            assert!(err.contains("cell.csv.bz2"), "{err}");
        }
    }

    /// Asserts that a pack file of `bytes` is refused saying `why`.
    fn refused(dir: &Path, bytes: &[u8], why: &str) {
        let path = write(dir, bytes);
        let err = format!("{:#}", read_pack(&path).unwrap_err());
        assert!(err.contains(why), "{why}: {err}");
    }

    /// `text` gzip-compressed, as a pack file's bytes of formats 1 and 2.
    fn gz(text: &str) -> Vec<u8> {
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        gz.write_all(text.as_bytes()).unwrap();
        gz.finish().unwrap()
    }

    #[test]
    fn a_format_2_file_with_a_lost_value_or_a_bad_number_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let head = "format,2\ncell,a,2,1\nconfig_toml,\nsummary_json,{}\n";
        let columns = |length: &str, success: &str, clip: &str| {
            format!(
                "{head}length,{length}\nreturn,1.5,2\nsuccess,{success}\nepisodes,1\n\
                 clip_fraction,{clip}\nactive_clip_fraction,\npolicy_objective,\n\
                 value_loss,\nentropy,0.5\n"
            )
        };
        let path = write(dir.path(), &gz(&columns("125,61", "0,1", "0.1")));
        let back = read_pack(&path).unwrap();
        assert_eq!(back[0].rows.updates[0].entropy, Some(0.5));
        assert_eq!(back[0].rows.updates[0].value_loss, None);
        assert_eq!(back[0].rows.updates[0].approx_kl, None, "format 2 has none");
        // The same records with an approx_kl column are format 3 (bzip2).
        let v3 = columns("125,61", "0,1", "0.1")
            .replace("format,2", "format,3")
            .replace("value_loss,\n", "value_loss,\napprox_kl,0.0123\n");
        let path = write(dir.path(), &bzip2_stream(v3.as_bytes()).unwrap());
        assert_eq!(
            read_pack(&path).unwrap()[0].rows.updates[0].approx_kl,
            Some(0.012)
        );
        let cases = [
            (
                columns("125", "0,1", "0.1"),
                "`length` record has 1 values where 2",
            ),
            (
                columns("125,x", "0,1", "0.1"),
                "value 2 of `length`: \"x\" is not a number",
            ),
            (columns("125,61", "0,yes", "0.1"), "\"yes\" is not 0 or 1"),
            (columns("125,61", "0,1", ""), "value 1 of `clip_fraction`"),
            (
                format!("{head}return,1,2\n"),
                "`return` where its `length` record",
            ),
            (
                format!("{head}length,1,2\n"),
                "its `return` record is missing",
            ),
            ("format,9\ncell,a,0,0\n".to_string(), "pack format 9"),
            (
                "format,2\nepisode,1\n".to_string(),
                "`cell,ID,EPISODES,UPDATES` record",
            ),
            (
                columns("125,61", "0,1", "0.1").replace("episodes,1", "episodes,-1"),
                "a step to a count of episodes",
            ),
        ];
        for (text, why) in cases {
            refused(dir.path(), &gz(&text), why);
        }
        refused(dir.path(), &gz("a,b\n1,2\n"), "not a cliplab cells pack");
        refused(dir.path(), b"not gzip at all", "damaged or cut short");
        refused(dir.path(), b"BZh9 not bzip2", "damaged or cut short");
    }

    /// A FORMAT 1 file's bytes: its header, then the given lines.
    fn v1_file(text: &str) -> Vec<u8> {
        gz(&format!("{}\n{text}", v1::COLUMNS.join(",")))
    }

    #[test]
    fn a_format_1_pack_reads_through_the_same_quantiser_and_repacks_as_format_3() {
        let dir = tempfile::tempdir().unwrap();
        let text = ",format,,,,,,,,,,1,,,\n\
            a,cell,,,,,,,,,,2,2,\"[ppo]\nvalue_coef = 0.1\nentropy_coef = 0.1\n\",{}\n\
            a,episode,125.0,-0.6632659435272217,false,,,,,,,,,,\n\
            a,episode,61.0,95.1999969482422,true,,,,,,,,,,\n\
            a,update,,,,1,0.04888888888888889,0.022222222222222223,0.0049451917891287145,\
            0.9632407256974116,1.0936393218782212,,,,\n\
            a,update,,,,2,0.0368,,,,,,,,\n";
        let path = write(dir.path(), &v1_file(text));
        let old = read_pack(&path).unwrap();
        let u = &old[0].rows.updates[0];
        assert_eq!(
            (u.clip_fraction, u.active_clip_fraction, u.policy_objective),
            (0.049, Some(0.022), Some(0.0049))
        );
        assert_eq!((u.value_loss, u.entropy), (Some(0.96), Some(1.094)));
        assert_eq!(old[0].rows.episodes[1].ret, 95.1999969482422);
        assert_eq!(old[0].metrics().loss_weights, Some((0.1, 0.1)));
        let path = write(dir.path(), &encode(&old).unwrap());
        assert!(unzip(&std::fs::read(&path).unwrap()).starts_with("format,3\n"));
        same(&old[0], &read_pack(&path).unwrap()[0]);
    }

    #[test]
    fn a_format_1_file_with_a_lost_row_or_a_bad_number_is_refused() {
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
            (
                format!(",format,,,,,,,,,,9,,,\n{cell}"),
                "pack formats 1 to 3",
            ),
            (
                format!("{format}{cell}a,episode,125,1.5,,,,,,,,,,,\n"),
                "episode row without success",
            ),
        ];
        for (text, why) in cases {
            refused(dir.path(), &v1_file(&text), why);
        }
        refused(
            dir.path(),
            &gz("cell,row,other\n"),
            "not a cliplab cells pack",
        );
    }
}

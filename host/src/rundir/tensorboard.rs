//! `RUN/events.out.tfevents.cliplab`: the run's metrics as TensorBoard
//! scalars, so `tensorboard --logdir runs` shows every run (and every cell
//! of a study) as CleanRL's users expect.
//!
//! The file is derived from `metrics.jsonl`, never the other way round: a
//! resumed run rewrites it from the rows the checkpoint kept and appends
//! from there, so it needs no offsets in the checkpoint and works for runs
//! written before it existed.
//!
//! The format is TensorFlow's TFRecord framing of `tensorflow.Event`
//! protocol buffers. The messages are encoded with `prost` and the framing
//! checksum is `crc32c` (both already in the dependency tree through burn);
//! only the framing itself, a dozen lines, is written here.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::write_error::Writing;

/// The file's name. TensorBoard reads any file whose name contains
/// `tfevents`; one fixed name per run directory means a resume replaces it.
pub const EVENTS_FILE: &str = "events.out.tfevents.cliplab";

/// Which `metrics.jsonl` column each scalar comes from, under CleanRL's
/// names where it has one, and the sign it is logged with.
/// `losses/policy_loss` is CleanRL's `pg_loss`: the negated objective the
/// plugin returns. A `success` column reads as 0 or 1.
const EPISODE_SCALARS: [(&str, &str, f64); 3] = [
    ("charts/episodic_return", "return", 1.0),
    ("charts/episodic_length", "length", 1.0),
    ("charts/success", "success", 1.0),
];
const UPDATE_SCALARS: [(&str, &str, f64); 10] = [
    ("losses/policy_loss", "policy_objective", -1.0),
    ("losses/value_loss", "value_loss", 1.0),
    ("losses/entropy", "entropy", 1.0),
    ("losses/approx_kl", "approx_kl", 1.0),
    ("losses/clipfrac", "clip_fraction", 1.0),
    ("losses/active_clipfrac", "active_clip_fraction", 1.0),
    ("losses/ratio_min", "ratio_min", 1.0),
    ("losses/ratio_max", "ratio_max", 1.0),
    ("losses/grad_norm", "grad_norm", 1.0),
    ("charts/SPS", "env_steps_per_s", 1.0),
];

/// A metrics row's step (the run's env steps, CleanRL's `global_step`) and
/// scalars. The live run and a resume's rebuild both go through here, so
/// the two cannot disagree. Rows of other types give `None`; a null
/// (non-finite) value is logged as NaN, as the run had it.
pub fn scalars_of_row(row: &serde_json::Value) -> Option<(u64, Vec<(&'static str, f32)>)> {
    let step = row.get("env_steps")?.as_u64()?;
    let table: &[(&'static str, &str, f64)] = match row.get("type")?.as_str()? {
        "episode" => &EPISODE_SCALARS,
        "update" => &UPDATE_SCALARS,
        _ => return None,
    };
    let scalars = table
        .iter()
        .map(|&(tag, column, sign)| {
            let value = match row.get(column) {
                Some(serde_json::Value::Bool(b)) => f64::from(u8::from(*b)),
                Some(v) => v.as_f64().unwrap_or(f64::NAN),
                None => f64::NAN,
            };
            (tag, (sign * value) as f32)
        })
        .collect();
    Some((step, scalars))
}

/// `tensorflow.Event` with the two payloads written here (field numbers
/// from tensorflow/core/util/event.proto).
#[derive(Clone, PartialEq, prost::Message)]
struct Event {
    #[prost(double, tag = "1")]
    wall_time: f64,
    #[prost(int64, tag = "2")]
    step: i64,
    #[prost(string, optional, tag = "3")]
    file_version: Option<String>,
    #[prost(message, optional, tag = "5")]
    summary: Option<Summary>,
}

/// `tensorflow.Summary` (tensorflow/core/framework/summary.proto).
#[derive(Clone, PartialEq, prost::Message)]
struct Summary {
    #[prost(message, repeated, tag = "1")]
    value: Vec<SummaryValue>,
}

/// `tensorflow.Summary.Value`, the `simple_value` case.
#[derive(Clone, PartialEq, prost::Message)]
struct SummaryValue {
    #[prost(string, tag = "1")]
    tag: String,
    #[prost(float, optional, tag = "2")]
    simple_value: Option<f32>,
}

/// TFRecord's masked CRC-32C: a checksum of data that itself holds
/// checksums must not look like one.
fn masked_crc(bytes: &[u8]) -> u32 {
    let crc = crc32c::crc32c(bytes);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

/// One TFRecord: length, its checksum, the data, the data's checksum.
fn record(data: &[u8]) -> Vec<u8> {
    let len = (data.len() as u64).to_le_bytes();
    let mut out = Vec::with_capacity(data.len() + 16);
    out.extend_from_slice(&len);
    out.extend_from_slice(&masked_crc(&len).to_le_bytes());
    out.extend_from_slice(data);
    out.extend_from_slice(&masked_crc(data).to_le_bytes());
    out
}

fn wall_time() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// An open events file of one run.
pub struct EventFile {
    path: PathBuf,
    out: BufWriter<File>,
}

impl EventFile {
    /// Creates (or replaces) `dir`'s events file, starting with the
    /// version record every reader expects first.
    pub fn create(dir: &Path) -> anyhow::Result<EventFile> {
        let path = dir.join(EVENTS_FILE);
        let file = File::create(&path).writing("create", &path)?;
        let mut events = EventFile {
            path,
            out: BufWriter::new(file),
        };
        events.write(Event {
            wall_time: wall_time(),
            step: 0,
            file_version: Some("brain.Event:2".into()),
            summary: None,
        })?;
        Ok(events)
    }

    fn write(&mut self, event: Event) -> anyhow::Result<()> {
        let data = prost::Message::encode_to_vec(&event);
        Ok(self
            .out
            .write_all(&record(&data))
            .writing("write", &self.path)?)
    }

    /// One event holding `scalars` at `step`.
    pub fn scalars(&mut self, step: u64, scalars: &[(&str, f32)]) -> anyhow::Result<()> {
        let value = scalars
            .iter()
            .map(|&(tag, v)| SummaryValue {
                tag: tag.to_string(),
                simple_value: Some(v),
            })
            .collect();
        self.write(Event {
            wall_time: wall_time(),
            step: i64::try_from(step).unwrap_or(i64::MAX),
            file_version: None,
            summary: Some(Summary { value }),
        })
    }

    pub fn flush(&mut self) -> anyhow::Result<()> {
        Ok(self.out.flush().writing("write", &self.path)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_checksum_is_crc32c_masked() {
        // CRC-32C's standard check value; the reader (tensorboard's own
        // masked_crc32c) is checked in tests/tests/tensorboard_events.rs.
        assert_eq!(crc32c::crc32c(b"123456789"), 0xe306_9283);
        assert_eq!(
            masked_crc(b"123456789"),
            0xe306_9283u32.rotate_right(15).wrapping_add(0xa282_ead8)
        );
    }

    #[test]
    fn a_record_frames_its_data() {
        let r = record(b"abc");
        assert_eq!(r.len(), 8 + 4 + 3 + 4);
        assert_eq!(&r[..8], &3u64.to_le_bytes());
        assert_eq!(&r[12..15], b"abc");
        assert_eq!(&r[15..], &masked_crc(b"abc").to_le_bytes());
    }

    #[test]
    fn rows_give_their_scalars_under_cleanrls_names() {
        let episode = serde_json::json!({
            "type": "episode", "episode": 3, "env_steps": 500,
            "length": 125, "return": -1.5, "success": true,
        });
        let (step, scalars) = scalars_of_row(&episode).unwrap();
        assert_eq!(step, 500);
        assert_eq!(
            scalars,
            [
                ("charts/episodic_return", -1.5),
                ("charts/episodic_length", 125.0),
                ("charts/success", 1.0)
            ]
        );
        let update = serde_json::json!({
            "type": "update", "env_steps": 750, "policy_objective": 0.25,
            "value_loss": null, "clip_fraction": 0.5,
        });
        let (step, scalars) = scalars_of_row(&update).unwrap();
        assert_eq!(step, 750);
        assert_eq!(scalars[0], ("losses/policy_loss", -0.25));
        assert!(scalars[1].1.is_nan(), "a null value is logged as NaN");
        assert_eq!(scalars[4], ("losses/clipfrac", 0.5));
        let other = serde_json::json!({"type": "note", "env_steps": 1});
        assert!(scalars_of_row(&other).is_none());
    }
}

//! Every run writes TensorBoard scalars (`RUN/events.out.tfevents.cliplab`)
//! that TensorBoard itself reads back: each metrics.jsonl row's values at its
//! env steps, under CleanRL's names, with valid record checksums; a resumed
//! run's file equals an uninterrupted run's.
//!
//! The reader is the `tensorboard` package in the project venv
//! (`scripts/python-venv.sh`), its `EventAccumulator` as `tensorboard
//! --logdir` uses it. Needs the release build (`cargo build --release
//! --workspace`).

#[path = "train_support.rs"]
mod support;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use support::{host, ok, train, venv_python};

/// Each tag's (step, value) pairs. TensorBoard stores simple values as
/// f32, so they are compared as f32 (serde_json's f64 parsing of Python's
/// shortest repr may differ from it in the last f64 bit).
type Scalars = BTreeMap<String, Vec<(u64, f32)>>;

/// Checks every record's two masked CRC-32Cs with tensorboard's own
/// function, then prints each tag's scalars as TensorBoard loads them.
const READ_BACK: &str = r#"
import json, struct, sys
from tensorboard.backend.event_processing import event_accumulator
from tensorboard.compat.tensorflow_stub.pywrap_tensorflow import masked_crc32c
path = sys.argv[1]
data = open(path + "/events.out.tfevents.cliplab", "rb").read()
i = records = 0
while i < len(data):
    header = data[i:i + 8]
    (length,) = struct.unpack("<Q", header)
    (crc,) = struct.unpack("<I", data[i + 8:i + 12])
    assert crc == masked_crc32c(header), f"record {records}: header checksum"
    body = data[i + 12:i + 12 + length]
    (crc,) = struct.unpack("<I", data[i + 12 + length:i + 16 + length])
    assert crc == masked_crc32c(body), f"record {records}: data checksum"
    i += 16 + length
    records += 1
acc = event_accumulator.EventAccumulator(path, size_guidance={"scalars": 0})
acc.Reload()
print(json.dumps({
    tag: [[e.step, e.value] for e in acc.Scalars(tag)]
    for tag in acc.Tags()["scalars"]
}))
"#;

fn read_back(python: &str, run: &Path) -> Scalars {
    let out = Command::new(python)
        .args(["-c", READ_BACK])
        .arg(run)
        .output()
        .expect("the venv's python starts");
    ok(&out);
    serde_json::from_slice(&out.stdout).expect("the reader prints JSON")
}

/// The scalars metrics.jsonl says the file must hold: (tag, column, sign).
fn expected(run: &Path) -> Scalars {
    let columns: [(&str, &str, &str, f64); 6] = [
        ("episode", "charts/episodic_return", "return", 1.0),
        ("episode", "charts/episodic_length", "length", 1.0),
        ("episode", "charts/success", "success", 1.0),
        ("update", "losses/policy_loss", "policy_objective", -1.0),
        ("update", "losses/clipfrac", "clip_fraction", 1.0),
        ("update", "losses/entropy", "entropy", 1.0),
    ];
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    let mut want = Scalars::new();
    for line in text.lines() {
        let row: serde_json::Value = serde_json::from_str(line).unwrap();
        for (kind, tag, column, sign) in columns {
            if row["type"] != kind {
                continue;
            }
            let value = match &row[column] {
                serde_json::Value::Bool(b) => f64::from(u8::from(*b)),
                v => v.as_f64().unwrap(),
            };
            let step = row["env_steps"].as_u64().unwrap();
            let logged = (sign * value) as f32;
            want.entry(tag.to_string())
                .or_default()
                .push((step, logged));
        }
    }
    want
}

#[test]
fn tensorboard_reads_every_rows_scalars_back() {
    let python = venv_python();
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    ok(&train(&run, &["--set", "episodes=6"]));
    let got = read_back(&python, &run);
    let want = expected(&run);
    assert!(want["charts/episodic_return"].len() == 6, "{want:?}");
    for (tag, rows) in &want {
        assert_eq!(got.get(tag), Some(rows), "{tag}");
    }
    for tag in [
        "losses/value_loss",
        "losses/approx_kl",
        "losses/grad_norm",
        "charts/SPS",
    ] {
        assert_eq!(
            got.get(tag).map(Vec::len),
            Some(want["losses/clipfrac"].len()),
            "{tag}: one value per update"
        );
    }
}

#[test]
fn a_resumed_runs_events_equal_an_uninterrupted_runs() {
    let python = venv_python();
    let dir = tempfile::tempdir().unwrap();
    let straight = dir.path().join("straight");
    ok(&train(&straight, &["--set", "episodes=8"]));
    let run = dir.path().join("run");
    ok(&train(&run, &["--set", "episodes=4"]));
    ok(&host()
        .args(["train", "--quiet", "--set", "episodes=8", "--resume"])
        .arg(&run)
        .output()
        .unwrap());
    let without_speed = |mut s: Scalars| {
        // Env steps per second is wall-clock: the one column allowed to differ.
        assert!(s.remove("charts/SPS").is_some());
        s
    };
    let resumed = without_speed(read_back(&python, &run));
    assert_eq!(resumed, without_speed(read_back(&python, &straight)));
    assert_eq!(resumed["charts/episodic_return"].len(), 8);
}

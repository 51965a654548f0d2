//! The fused learner (`model.learner = fused`, the MLP's default) against
//! burn's (the reference) through the real `host` binary: the same short
//! trainings give the same episodes and the same update statistics within
//! float rounding, on the paper's MLP preset and on the cpu preset; and
//! burn's batched seed group still gives every seed its single-seed run.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::Path;

use support::{built, host, metrics_without_timing, ok, train};

/// Relative tolerance on update statistics. The two learners compute the
/// same f32 formulas with sums in different orders (gemm's blocking
/// against burn's kernels, a rational tanh against 2 sigmoid(2x) - 1), a
/// few ulps per operation that Adam's 100-odd steps per update carry into
/// the parameters. Measured: at most 7e-8 (ratio_min) over the 4 updates of
/// the paper-mlp run below; the bound leaves two orders of magnitude, while
/// any wrong term of the loss or its gradient moves the statistics by far more.
const TOLERANCE: f64 = 1e-5;

fn paper_mlp(out: &Path, learner: &str) {
    five_episodes(out, "paper-mlp", learner);
}

/// ALR for five episodes of `preset` on `learner` into `out`.
fn five_episodes(out: &Path, preset: &str, learner: &str) {
    let status = host()
        .arg("train")
        .arg("--objective")
        .arg(built("libalr.so"))
        .args(["--preset", preset, "--set", "episodes=5"])
        .args(["--set", &format!("model.learner={learner}")])
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .output()
        .unwrap();
    ok(&status);
}

/// Episode rows equal; update rows equal in their counts and within
/// [`TOLERANCE`] in their statistics.
fn assert_same_run(a: &Path, b: &Path) {
    let (ra, rb) = (metrics_without_timing(a), metrics_without_timing(b));
    assert_eq!(ra.len(), rb.len(), "row counts");
    let mut updates = 0;
    for (x, y) in ra.iter().zip(&rb) {
        assert_eq!(x["type"], y["type"]);
        if x["type"] == "episode" {
            assert_eq!(x, y, "episodes differ");
            continue;
        }
        updates += 1;
        let (xo, yo) = (x.as_object().unwrap(), y.as_object().unwrap());
        assert_eq!(xo.keys().collect::<Vec<_>>(), yo.keys().collect::<Vec<_>>());
        for (k, xv) in xo {
            let yv = &yo[k];
            match (xv.as_f64(), yv.as_f64()) {
                (Some(p), Some(q)) if xv.is_f64() || yv.is_f64() => assert!(
                    (p - q).abs() <= TOLERANCE * (1.0 + q.abs()),
                    "update {}: {k} {p} vs {q}",
                    x["update"]
                ),
                _ => assert_eq!(xv, yv, "update {}: {k}", x["update"]),
            }
        }
    }
    assert!(
        updates >= 3,
        "the runs must update at least 3 times: {updates}"
    );
}

#[test]
fn paper_mlp_trains_the_same_run_on_both_learners() {
    let dir = tempfile::tempdir().unwrap();
    let (fused, burn) = (dir.path().join("fused"), dir.path().join("burn"));
    paper_mlp(&fused, "fused");
    paper_mlp(&burn, "burn");
    let config = std::fs::read_to_string(fused.join("config.toml")).unwrap();
    assert!(config.contains("learner = \"fused\""), "{config}");
    assert_same_run(&fused, &burn);
}

/// The shared torso (both heads' gradients summed into it), one update
/// per episode and the value clip at eps, on both learners.
#[test]
fn paper_faithful_mlp_trains_the_same_run_on_both_learners() {
    let dir = tempfile::tempdir().unwrap();
    let (fused, burn) = (dir.path().join("fused"), dir.path().join("burn"));
    five_episodes(&fused, "paper-faithful-mlp", "fused");
    five_episodes(&burn, "paper-faithful-mlp", "burn");
    let config = std::fs::read_to_string(fused.join("config.toml")).unwrap();
    assert!(config.contains("torso = \"shared\""), "{config}");
    assert_same_run(&fused, &burn);
}

#[test]
fn the_cpu_preset_trains_the_same_run_on_both_learners() {
    let dir = tempfile::tempdir().unwrap();
    let (fused, burn) = (dir.path().join("fused"), dir.path().join("burn"));
    let episodes = ["--set", "episodes=8"];
    ok(&train(
        &fused,
        &[&episodes[..], &["--set", "model.learner=fused"]].concat(),
    ));
    ok(&train(
        &burn,
        &[&episodes[..], &["--set", "model.learner=burn"]].concat(),
    ));
    assert_same_run(&fused, &burn);
}

/// The seed group's batched burn update (one stacked network for all
/// seeds) is the single-seed update of each, bit for bit.
#[test]
fn a_burn_group_gives_every_seed_its_single_seed_run() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("group");
    let burn = ["--set", "model.learner=burn", "--set", "episodes=8"];
    ok(&train(&g, &[&["--seeds", "0..2"][..], &burn[..]].concat()));
    for seed in 0..2u64 {
        let single = dir.path().join(format!("single-{seed}"));
        let s = format!("seed={seed}");
        ok(&train(&single, &[&burn[..], &["--set", &s]].concat()));
        assert_eq!(
            metrics_without_timing(&g.join(format!("seed-{seed}"))),
            metrics_without_timing(&single),
            "seed {seed}"
        );
    }
}

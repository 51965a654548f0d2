//! The report's numbers equal a recomputation, done here, from synthetic run
//! directories in the trainer's format (no training needed).

#[path = "compare_support.rs"]
mod support;

use std::path::Path;

use host::compare::report::build_report;
use host::compare::stats::{Bootstrap, bootstrap_mean, bootstrap_poi};
use host::compare::study::{CellStatus, Study};
use support::*;

const EPISODES: usize = 150;

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Naive recomputations, written independently of the crate's code.
struct Recomputed {
    last: [f64; 3],
    whole: [f64; 3],
    reach05: Option<usize>,
    auc: f64,
}

fn recompute(eps: &[Ep]) -> Recomputed {
    let avg = |e: &[Ep]| {
        [
            mean(&e.iter().map(|x| x.length).collect::<Vec<_>>()),
            mean(&e.iter().map(|x| x.ret).collect::<Vec<_>>()),
            e.iter().filter(|x| x.success).count() as f64 / e.len() as f64,
        ]
    };
    let w = 100.min(eps.len());
    let rate = |end: usize, w: usize| {
        eps[end - w..end].iter().filter(|x| x.success).count() as f64 / w as f64
    };
    let reach05 = (w..=eps.len()).find(|&end| rate(end, w) >= 0.5);
    let auc = mean(
        &(1..=eps.len())
            .map(|end| rate(end, end.min(100)))
            .collect::<Vec<_>>(),
    );
    Recomputed {
        last: avg(&eps[eps.len() - w..]),
        whole: avg(eps),
        reach05,
        auc,
    }
}

fn close(printed: f64, exact: f64, digits: i32) -> bool {
    (printed - exact).abs() <= 0.5 * 10f64.powi(-digits) + 1e-9
}

fn make_study(dir: &Path) -> Study {
    let mut study = Study::new(
        synthetic_grid(&[15, 20], &[0, 1, 2, 3, 4], EPISODES as u64),
        Some("abc".into()),
    );
    for cell in &mut study.cells {
        // One cell crashed: it must be left out of every number.
        let crashed = cell.id == "bad-n20-s3";
        let eps = synthetic_episodes(
            cell.seed * 100 + u64::from(cell.n_pistons),
            EPISODES,
            skill_of(&cell.id),
        );
        write_run(
            &dir.join(cell.rel_dir()),
            &eps,
            &format!("{:0>64}", cell.objective),
            !crashed,
        );
        cell.status = if crashed {
            CellStatus::Crashed
        } else {
            CellStatus::Finished
        };
    }
    study.save(dir).unwrap();
    study
}

#[test]
fn report_numbers_equal_a_recomputation_from_the_metrics() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let study = make_study(dir);
    let files = build_report(dir).unwrap();
    let md = std::fs::read_to_string(&files.markdown).unwrap();

    for n in [15u32, 20] {
        let sec = section(&md, &format!("{n} pistons"));
        let last = table_after(sec, "### Last 100 episodes (mean [95% CI] over seeds)");
        let whole = table_after(sec, "### Whole run (mean [95% CI] over seeds)");
        let speed = table_after(sec, "### Learning speed");
        assert_eq!(
            last.len(),
            3,
            "three rows: good eps 0.05, good eps 0.2, bad"
        );
        let mut per_variant_success = Vec::new();
        for (row_i, slug) in ["good-eps0.05", "good-eps0.2", "bad"].iter().enumerate() {
            let cells: Vec<_> = study
                .cells
                .iter()
                .filter(|c| {
                    c.n_pistons == n
                        && c.id.starts_with(&format!("{slug}-n"))
                        && c.status == CellStatus::Finished
                })
                .collect();
            let rec: Vec<Recomputed> = cells
                .iter()
                .map(|c| {
                    recompute(&synthetic_episodes(
                        c.seed * 100 + u64::from(n),
                        EPISODES,
                        skill_of(&c.id),
                    ))
                })
                .collect();
            assert_eq!(
                last[row_i][1],
                rec.len().to_string(),
                "{slug} n{n}: seed count"
            );
            for (table, pick) in [(&last, 0), (&whole, 1)] {
                for (col, digits) in [(0usize, 1), (1, 2), (2, 3)] {
                    let per_seed: Vec<f64> = rec
                        .iter()
                        .map(|r| if pick == 0 { r.last[col] } else { r.whole[col] })
                        .collect();
                    let (est, lo, hi) = parse_interval(&table[row_i][2 + col]);
                    let exact = mean(&per_seed);
                    assert!(
                        close(est, exact, digits),
                        "{slug} n{n} col {col}: report {est}, recomputed {exact}"
                    );
                    let (min, max) = per_seed
                        .iter()
                        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
                    assert!(
                        lo <= est && est <= hi,
                        "{slug} n{n}: interval [{lo}, {hi}] must hold {est}"
                    );
                    assert!(
                        close(lo.max(min), lo, digits) && close(hi.min(max), hi, digits),
                        "bootstrap means lie within the seeds' range"
                    );
                    // The interval is the statistics module's bootstrap of
                    // the same per-seed values, with the tables' settings.
                    let ci = bootstrap_mean(&per_seed, &Bootstrap::tables()).unwrap();
                    assert!(
                        close(lo, ci.lo, digits) && close(hi, ci.hi, digits),
                        "{slug} n{n} col {col}: report [{lo}, {hi}], bootstrap_mean {ci:?}"
                    );
                }
            }
            // Learning speed: episodes to 0.5 over the seeds that reached it, and the AUC.
            let reached: Vec<f64> = rec
                .iter()
                .filter_map(|r| r.reach05)
                .map(|e| e as f64)
                .collect();
            assert_eq!(
                speed[row_i][2],
                format!("{}/{}", reached.len(), rec.len()),
                "{slug} n{n}: seeds reaching 0.5"
            );
            if reached.is_empty() {
                assert_eq!(speed[row_i][1], "-");
            } else {
                let (est, _, _) = parse_interval(&speed[row_i][1]);
                assert!(
                    close(est, mean(&reached), 0),
                    "{slug} n{n}: episodes to 0.5 {est} vs {}",
                    mean(&reached)
                );
            }
            let (auc, _, _) = parse_interval(&speed[row_i][5]);
            assert!(
                close(auc, mean(&rec.iter().map(|r| r.auc).collect::<Vec<_>>()), 3),
                "{slug} n{n}: AUC"
            );
            per_variant_success.push(rec.iter().map(|r| r.last[2]).collect::<Vec<f64>>());
        }
        // Probability of improvement on last-100 success, recomputed pair by pair.
        let poi = table_after(
            sec,
            "### Probability of improvement: success rate over the last 100 episodes",
        );
        assert_eq!(poi.len(), 3);
        for (row, (a, b)) in poi.iter().zip([(0usize, 1usize), (0, 2), (1, 2)]) {
            let (xs, ys) = (&per_variant_success[a], &per_variant_success[b]);
            let (est, lo, hi) = parse_interval(&row[2]);
            assert!(close(est, pairwise_poi(xs, ys), 2), "PoI {row:?}");
            let pci = bootstrap_poi(xs, ys, &Bootstrap::tables()).unwrap();
            assert!(
                close(lo, pci.lo, 2) && close(hi, pci.hi, 2),
                "PoI {row:?}: bootstrap_poi gives {pci:?}"
            );
            let distinguishable = row[4] == "yes";
            let p: f64 = row[3].parse().unwrap();
            assert_eq!(
                distinguishable,
                (lo > 0.5 || hi < 0.5) && p < 0.05,
                "verdict follows the stated rule: {row:?}"
            );
        }
        // The skilled objective clearly beats the unskilled one with 5 seeds
        // (complete separation gives p = 2/252 and, with the crashed cell, 2/126), and the sentence says so.
        assert_eq!(poi[1][4], "yes", "{:?}", poi[1]);
        assert!(
            sec.contains(&format!(
                "{n} pistons, success rate over the last 100 episodes"
            )),
            "verdict sentence"
        );
        assert!(
            sec.contains("good (eps=0.05) > bad"),
            "verdict names the distinguishable pair"
        );
    }

    // Every file is there; the HTML stands alone with its figures inlined.
    for metric in ["clip_fraction", "length", "return", "success"] {
        for ext in ["svg", "png"] {
            let f = dir.join(format!("report/curves-{metric}.{ext}"));
            assert!(
                std::fs::metadata(&f)
                    .map(|m| m.len() > 1000)
                    .unwrap_or(false),
                "{} missing",
                f.display()
            );
        }
    }
    let html = std::fs::read_to_string(&files.html).unwrap();
    assert!(html.matches("<svg").count() >= 4, "curves inlined");
    assert!(!html.contains("src=\""), "no external images");
    assert!(html.contains("<td>good (eps=0.05)</td>"));
    assert!(md.contains("bad-n20-s3"), "the crashed cell is listed");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&files.json).unwrap()).unwrap();
    assert_eq!(json["bootstrap_resamples"], 10_000);

    // `host report` again: byte-identical (the bootstrap is seeded).
    build_report(dir).unwrap();
    assert_eq!(md, std::fs::read_to_string(&files.markdown).unwrap());
}

#[test]
fn report_of_a_folder_without_a_study_names_the_fix() {
    let tmp = tempfile::tempdir().unwrap();
    let err = build_report(tmp.path()).unwrap_err();
    let msg = format!("{err:#}");
    assert!(
        msg.contains("no study.json") && msg.contains("host compare --out"),
        "{msg}"
    );
}

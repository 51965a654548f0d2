//! A study spread over "machines" without a scheduler: `host compare --plan`,
//! then each cell as its own `host compare run-cell` process with its own
//! TMPDIR and, where `unshare -u` works (root, or user namespaces), its own
//! host name in a UTS namespace; one task SIGKILLed and one SIGTERMed mid-run,
//! a re-plan that lists exactly those two, their rerun (resuming their
//! checkpoints), `collect`, and the report. Every cell's metrics must equal a
//! plain `host compare --jobs 2` of the same study, timing fields aside.
//! And the bad inputs: an index out of range, a study planned by another
//! binary or with another plugin build, a cell already claimed, collect on a
//! folder that is no study.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace`.

#[path = "train_support.rs"]
mod support;

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use support::{built, metrics_without_timing, tiny_study_args};

/// The tiny study, 20 episodes (about 3 s a cell), a checkpoint after
/// every update.
fn study_args(out: &Path) -> Vec<String> {
    let mut args = tiny_study_args(15);
    for arg in ["--episodes", "20", "--set", "checkpoint_every=1", "--out"] {
        args.push(arg.to_string());
    }
    args.push(out.display().to_string());
    args
}

fn host(args: &[String]) -> Output {
    Command::new(built("host")).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn plan(out: &Path) -> Vec<String> {
    let mut args = study_args(out);
    args.push("--plan".into());
    let o = host(&args);
    assert!(o.status.success(), "--plan failed:\n{}", stderr(&o));
    let rows = plan_cells(out);
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim(),
        rows.len().to_string(),
        "--plan prints the row count"
    );
    rows
}

/// The cell ids of plan.tsv, in row order.
fn plan_cells(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("plan.tsv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("index\tcell\ttrainer_args"));
    lines
        .enumerate()
        .map(|(i, l)| {
            let f: Vec<&str> = l.split('\t').collect();
            assert_eq!(f[0], i.to_string(), "{l}");
            assert!(f[2].starts_with("train --objective"), "{l}");
            f[1].to_string()
        })
        .collect()
}

/// Whether `unshare -u` can give a process its own host name here.
fn uts_namespaces_work() -> bool {
    Command::new("unshare")
        .args(["-u", "hostname", "cliplab-probe"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// One "machine": `run-cell` with its own TMPDIR and, if it can, host name.
/// `unshare` and `sh` exec, so the child's pid is run-cell's.
fn start_task(out: &Path, index: usize, node: &str, uts: bool, tmp: &Path) -> Child {
    let tmpdir = tmp.join(format!("tmp-{node}"));
    std::fs::create_dir_all(&tmpdir).unwrap();
    let log = File::create(tmp.join(format!("{node}-{index}.log"))).unwrap();
    let host = built("host");
    let mut cmd = if uts {
        let mut c = Command::new("unshare");
        c.args(["-u", "sh", "-c", "hostname \"$0\" && exec \"$@\"", node]);
        c.arg(&host);
        c
    } else {
        Command::new(&host)
    };
    cmd.args(["compare", "run-cell"])
        .arg(out)
        .args(["--index", &index.to_string()])
        .env("TMPDIR", &tmpdir)
        .env_remove("XDG_RUNTIME_DIR")
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .unwrap()
}

fn wait_for(path: &Path, child: &mut Child) {
    let deadline = Instant::now() + Duration::from_secs(120);
    while !path.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the task ended before {} appeared",
            path.display()
        );
        assert!(
            Instant::now() < deadline,
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The attempt records of one cell, oldest first.
fn records(out: &Path, cell: &str) -> Vec<serde_json::Value> {
    let mut r: Vec<serde_json::Value> = std::fs::read_dir(out.join("attempts").join(cell))
        .unwrap()
        .map(|e| json(&e.unwrap().path()))
        .collect();
    r.sort_by(|a, b| {
        a["started_unix"]
            .as_f64()
            .unwrap()
            .total_cmp(&b["started_unix"].as_f64().unwrap())
    });
    r
}

#[test]
fn cells_run_apart_survive_kill_and_term_and_match_a_plain_study() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    let uts = uts_namespaces_work();
    if !uts {
        eprintln!(
            "unshare -u is not permitted here: tasks share this host name (separate TMPDIRs only)"
        );
    }
    let cells = plan(&out);
    assert_eq!(cells.len(), 4);

    // Rows 0 and 1 on two nodes at once: one SIGKILLed, one SIGTERMed, each
    // once it has saved a checkpoint.
    let mut killed = start_task(&out, 0, "node-a", uts, tmp.path());
    let mut termed = start_task(&out, 1, "node-b", uts, tmp.path());
    for (child, cell) in [(&mut killed, &cells[0]), (&mut termed, &cells[1])] {
        wait_for(
            &out.join("cells").join(cell).join("checkpoints/latest"),
            child,
        );
    }
    killed.kill().unwrap();
    // SAFETY: plain kill(2) of our own child, which has not been reaped yet.
    assert_eq!(unsafe { libc::kill(termed.id() as i32, libc::SIGTERM) }, 0);
    let k = killed.wait().unwrap();
    let t = termed.wait().unwrap();
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(k.signal(), Some(libc::SIGKILL));
    assert_eq!(
        t.code(),
        Some(75),
        "SIGTERM: checkpoint and the requeue status"
    );
    assert_eq!(records(&out, &cells[0])[0]["outcome"], "running");
    assert_eq!(records(&out, &cells[1])[0]["outcome"], "interrupted");

    // Rows 2 and 3 on two more nodes.
    let mut rest: Vec<Child> = (2..4)
        .map(|i| {
            start_task(
                &out,
                i,
                &format!("node-{}", ["c", "d"][i - 2]),
                uts,
                tmp.path(),
            )
        })
        .collect();
    for c in &mut rest {
        assert!(c.wait().unwrap().success(), "rows 2 and 3 finish");
    }

    // A collect now reports what is missing, and the plan lists exactly the two.
    let early = host(&[
        "compare".into(),
        "collect".into(),
        out.display().to_string(),
    ]);
    assert_eq!(early.status.code(), Some(1), "{}", stderr(&early));
    let msg = stderr(&early);
    assert!(msg.contains("2 of 4 cells finished"), "{msg}");
    assert!(
        msg.contains(&format!(
            "failed (see attempts/ and study.json) (1): {}",
            cells[0]
        )),
        "{msg}"
    );
    assert!(
        msg.contains(&format!("(requeue to resume) (1): {}", cells[1])),
        "{msg}"
    );
    let replanned = plan(&out);
    assert_eq!(replanned, vec![cells[0].clone(), cells[1].clone()]);

    // The rerun resumes both from their checkpoints.
    for (i, node) in ["node-e", "node-f"].iter().enumerate() {
        let mut c = start_task(&out, i, node, uts, tmp.path());
        assert!(c.wait().unwrap().success(), "rerun of row {i}");
    }
    for cell in &cells[..2] {
        let r = records(&out, cell);
        assert_eq!(r.len(), 2, "{cell}: {r:?}");
        assert_eq!(r[1]["outcome"], "finished");
        let from = r[1]["resumed_from"].as_str().unwrap_or_default();
        assert!(
            from.contains("checkpoints/update-"),
            "{cell} resumed from {from:?}"
        );
    }

    let collected = host(&[
        "compare".into(),
        "collect".into(),
        out.display().to_string(),
    ]);
    assert!(
        collected.status.success(),
        "collect failed:\n{}",
        stderr(&collected)
    );
    assert!(out.join("report.md").is_file() && out.join("report.json").is_file());
    let study = json(&out.join("study.json"));
    let all = study["cells"].as_array().unwrap();
    assert!(all.iter().all(|c| c["status"] == "finished"), "{study}");
    let outcomes = |id: &str| -> Vec<String> {
        let c = all.iter().find(|c| c["id"] == id).unwrap();
        c["attempts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a["outcome"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(outcomes(&cells[0]), ["killed", "finished"]);
    assert_eq!(outcomes(&cells[1]), ["interrupted", "finished"]);
    assert_eq!(outcomes(&cells[2]), ["finished"]);
    if uts {
        let hosts: Vec<&str> = all
            .iter()
            .flat_map(|c| c["attempts"].as_array().unwrap())
            .map(|a| a["host"].as_str().unwrap())
            .collect();
        for node in ["node-a", "node-b", "node-c", "node-d", "node-e", "node-f"] {
            assert!(hosts.contains(&node), "{node} missing in {hosts:?}");
        }
    }
    // Collecting again folds nothing twice.
    let again = host(&[
        "compare".into(),
        "collect".into(),
        out.display().to_string(),
    ]);
    assert!(again.status.success() && stderr(&again).contains("0 new attempt records"));
    assert_eq!(outcomes(&cells[0]).len(), 2);

    // The same study on one machine.
    let plain_out = tmp.path().join("plain");
    let mut args = study_args(&plain_out);
    args.extend(["--jobs".into(), "2".into()]);
    let plain = host(&args);
    assert!(
        plain.status.success(),
        "plain study failed:\n{}",
        stderr(&plain)
    );
    for cell in &cells {
        let a = metrics_without_timing(&out.join("cells").join(cell));
        let b = metrics_without_timing(&plain_out.join("cells").join(cell));
        assert!(a.len() > 20, "{cell}: {} rows", a.len());
        assert_eq!(a, b, "{cell}: the cluster run differs from the plain study");
    }
    let stats = |dir: &Path| json(&dir.join("report.json"))["pistons"].clone();
    assert!(stats(&out).as_array().is_some_and(|p| !p.is_empty()));
    assert_eq!(
        stats(&out),
        stats(&plain_out),
        "the two reports' statistics differ"
    );
}

/// Bytes of every file under `dir`, for "nothing was overwritten".
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    files.sort();
    files
}

fn run_cell(out: &Path, index: &str) -> Output {
    host(&[
        "compare".into(),
        "run-cell".into(),
        out.display().to_string(),
        "--index".into(),
        index.into(),
    ])
}

fn refused(o: &Output, needle: &str) {
    assert_eq!(o.status.code(), Some(1), "{}", stderr(o));
    assert!(
        stderr(o).contains(needle),
        "expected {needle:?} in:\n{}",
        stderr(o)
    );
}

/// Writes `study` as the study's study.json; `run-cell --index 0` must then
/// be refused with `needle` and leave every file as it was.
fn run_cell_refuses_study(out: &Path, study: &serde_json::Value, needle: &str) {
    std::fs::write(
        out.join("study.json"),
        serde_json::to_string(study).unwrap(),
    )
    .unwrap();
    let before = snapshot(out);
    refused(&run_cell(out, "0"), needle);
    assert_eq!(snapshot(out), before);
}

#[test]
fn bad_input_is_refused_clearly_and_overwrites_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    let cells = plan(&out);
    let before = snapshot(&out);

    refused(&run_cell(&out, "4"), "--index 4 is not a row of");
    assert_eq!(snapshot(&out), before);

    // A cell already claimed by a live task (here: this test holds the lock).
    let claim_dir = out.join("claims").join(&cells[0]);
    std::fs::create_dir_all(&claim_dir).unwrap();
    let lock = File::create(claim_dir.join(".lock")).unwrap();
    lock.try_lock().unwrap();
    std::fs::write(claim_dir.join(".lock"), "pid 1 host node-z\n").unwrap();
    let held = snapshot(&out);
    let o = run_cell(&out, "0");
    refused(&o, &format!("claim of cell {}", cells[0]));
    assert!(
        stderr(&o).contains("pid 1 on host node-z"),
        "{}",
        stderr(&o)
    );
    assert_eq!(snapshot(&out), held);
    // Nor may the study be re-planned while a task trains.
    let mut args = study_args(&out);
    args.push("--plan".into());
    refused(&host(&args), "are being trained");
    drop(lock);
    std::fs::remove_dir_all(out.join("claims")).unwrap();

    // A study planned by another build of host.
    let text = std::fs::read_to_string(out.join("study.json")).unwrap();
    let mut study: serde_json::Value = serde_json::from_str(&text).unwrap();
    let sha = study["sessions"][0]["host_sha256"]
        .as_str()
        .unwrap()
        .to_string();
    assert_eq!(sha.len(), 64);
    study["sessions"][0]["host_sha256"] = "0".repeat(64).into();
    run_cell_refuses_study(&out, &study, "is not the build that planned the study");

    // The same host build, but a plugin other than the one planned (another
    // file whose outputs differ: a rebuild with the same outputs would do).
    study["sessions"][0]["host_sha256"] = sha.into();
    let outputs = study["grid"]["objectives"][0]["behaviour_sha256"].clone();
    assert_eq!(outputs.as_str().map(str::len), Some(64), "{outputs}");
    study["grid"]["objectives"][0]["sha256"] = "1".repeat(64).into();
    study["grid"]["objectives"][0]["behaviour_sha256"] = "2".repeat(64).into();
    run_cell_refuses_study(&out, &study, "and its outputs differ from that build's");
    // Another file with the planned outputs (the same source built in
    // another checkout) is the planned objective: the cell trains.
    study["grid"]["objectives"][0]["behaviour_sha256"] = outputs;
    std::fs::write(
        out.join("study.json"),
        serde_json::to_string(&study).unwrap(),
    )
    .unwrap();
    let o = run_cell(&out, "0");
    assert!(o.status.success(), "{}", stderr(&o));

    // Collect on a folder that is no study.
    let empty = tmp.path().join("not-a-study");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::write(empty.join("notes.txt"), "mine").unwrap();
    let o = host(&[
        "compare".into(),
        "collect".into(),
        empty.display().to_string(),
    ]);
    refused(&o, "it is not a study folder");
    assert_eq!(
        snapshot(&empty),
        vec![(empty.join("notes.txt"), b"mine".to_vec())]
    );
    // And run-cell on a study that was never planned.
    refused(&run_cell(&empty, "0"), "is not a study folder");
}

/// A task starts by removing what dead runs left on its node: a dead run
/// planted by hand (shared-memory file, iceoryx2 root folder, owner file of
/// an exited process) is gone after one `run-cell`. The tiny study's cells
/// step their environments in process, so nothing but run-cell's own sweep
/// can remove it.
#[test]
fn run_cell_sweeps_the_leftovers_of_dead_runs_before_it_trains() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    let cells = plan(&out);
    assert!(!cells.is_empty());

    let run = format!("cluster-sweep-{}", std::process::id());
    let mut exited = Command::new("true").spawn().unwrap();
    let dead_pid = exited.id();
    exited.wait().unwrap();
    abi::runtime_dir::ensure().unwrap();
    let root = abi::wire::run_root(&run);
    std::fs::create_dir_all(root.join("nodes")).unwrap();
    let shm =
        Path::new(abi::wire::SHM_DIR).join(format!("{}test.dynamic", abi::wire::shm_prefix(&run)));
    std::fs::write(&shm, b"x").unwrap();
    let owner = root.with_extension("owner");
    std::fs::write(&owner, format!("run {run}\npid {dead_pid}\nstart 1\n")).unwrap();

    let o = run_cell(&out, "0");
    assert!(o.status.success(), "run-cell failed:\n{}", stderr(&o));
    assert!(
        !shm.exists() && !root.exists() && !owner.exists(),
        "run-cell left the dead run's files: shm {} root {} owner {}",
        shm.exists(),
        root.exists(),
        owner.exists()
    );
}

//! The plugin author's tools through the real `host` binary: `objective
//! check` passes on all seven shipped plugins, `objective eval` round-trips
//! CSV, `objective plot` writes the three files, `install-plugins` copies the
//! libraries so that `plugins/libalr.so` loads.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

use host::objective::{Objective, locate, plot_objectives};

#[path = "train_support.rs"]
mod support;
use support::ok;

fn host() -> Command {
    Command::new(locate::built_plugin_dir().unwrap().join("host"))
}

#[test]
fn check_passes_on_all_seven_plugins() {
    for name in locate::BUILT_IN_PLUGINS {
        let path = locate::built_plugin(name).unwrap();
        let out = host()
            .args(["objective", "check"])
            .arg(&path)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{name}:\n{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            stdout.contains(&format!("name        {name}\n")),
            "{stdout}"
        );
        for check in [
            "finite",
            "derivative",
            "continuity",
            "threads",
            "invalid-params",
        ] {
            assert!(
                stdout.contains(&format!("PASS {check}")),
                "{name}: {check}\n{stdout}"
            );
        }
        assert!(!stdout.contains("FAIL"), "{stdout}");
    }
}

/// `host objective eval <the ppo plugin> ARGS`, fed `stdin`, its output captured.
fn eval_ppo(args: &[&str], stdin: &[u8]) -> Output {
    let mut child = host()
        .args(["objective", "eval"])
        .arg(locate::built_plugin("ppo").unwrap())
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(stdin).unwrap();
    child.wait_with_output().unwrap()
}

#[test]
fn eval_reads_and_writes_csv() {
    let out = eval_ppo(
        &["--param", "eps=0.25"],
        b"r,A\n1.25,1\n1.3,1\n0.5,-2\n1,0\n",
    );
    assert!(out.status.success());
    assert_eq!(
        String::from_utf8(out.stdout).unwrap(),
        "r,A,L,dLdr,active\n1.25,1,1.25,1,0\n1.3,1,1.25,0,1\n0.5,-2,-1.5,-0,1\n1,0,0,0,0\n"
    );
    // A bad row and a bad parameter are clear errors.
    let out = eval_ppo(&[], b"1,1\n1;2\n");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("stdin line 2: expected two fields"));
    let out = eval_ppo(&["--param", "eps=2"], b"");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("eps = 2 is outside its range (0, 1)"));
}

#[test]
fn plot_writes_svg_png_and_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = host()
        .args(["objective", "plot"])
        .arg(locate::built_plugin("ppo").unwrap())
        .arg(locate::built_plugin("alr").unwrap())
        .args(["--param", "eps=0.3", "--out"])
        .arg(dir.path().join("fig1.png"))
        .output()
        .unwrap();
    ok(&out);
    for ext in ["svg", "png"] {
        assert!(
            std::fs::metadata(dir.path().join(format!("fig1.{ext}")))
                .unwrap()
                .len()
                > 1000
        );
    }
    let csv = std::fs::read_to_string(dir.path().join("fig1.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "r,ppo (eps=0.3) A=+1,ppo (eps=0.3) A=-1,alr (eps=0.3 alpha=0.3) A=+1,alr (eps=0.3 alpha=0.3) A=-1,\
         ppo (eps=0.3) dL/dr A=+1,ppo (eps=0.3) dL/dr A=-1,alr (eps=0.3 alpha=0.3) dL/dr A=+1,alr (eps=0.3 alpha=0.3) dL/dr A=-1"
    );
    // r = 2.5 is the last row: PPO clips at 1 + e for A = +1.
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(last[0], 2.5);
    assert!(
        (last[1] - 1.3).abs() < 1e-6 && (last[2] + 2.5).abs() < 1e-6,
        "{last:?}"
    );
    // Its slopes there: 0 where clipped (A = +1 above 1 + e), -1 for A = -1.
    assert!(
        last[5].abs() < 1e-6 && (last[6] + 1.0).abs() < 1e-6,
        "{last:?}"
    );
}

#[test]
fn plot_objectives_library_call() {
    let dir = tempfile::tempdir().unwrap();
    let alr = Objective::load(&locate::built_plugin("alr").unwrap()).unwrap();
    let stem = dir.path().join("nested").join("alr_eps");
    let curves = [(&alr, vec![0.05, 0.3]), (&alr, vec![0.5, 0.3])];
    plot_objectives(&curves, &stem).unwrap();
    let csv = std::fs::read_to_string(stem.with_extension("csv")).unwrap();
    assert_eq!(csv.lines().count(), 502);
    assert!(stem.with_extension("svg").is_file() && stem.with_extension("png").is_file());
}

#[test]
fn install_plugins_copies_loadable_libraries() {
    let dir = tempfile::tempdir().unwrap();
    let dest: PathBuf = dir.path().join("plugins");
    let out = host()
        .arg("install-plugins")
        .arg("--dest")
        .arg(&dest)
        .output()
        .unwrap();
    ok(&out);
    for name in locate::BUILT_IN_PLUGINS {
        let lib = dest.join(locate::library_file_name(name));
        assert_eq!(Objective::load(&lib).unwrap().name(), name);
    }
    assert!(
        !dest
            .join(locate::library_file_name("fixture_panic"))
            .exists(),
        "fixtures are not installed"
    );
    // The documented relative path works from the destination's parent.
    let out = host()
        .current_dir(dir.path())
        .args(["objective", "check", "plugins/libalr.so"])
        .output()
        .unwrap();
    ok(&out);
}

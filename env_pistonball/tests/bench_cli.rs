//! `env-pistonball bench` takes its piston counts from --pistons or --n-pistons, never
//! silently ignoring one of them.

use std::process::Command;

fn bench(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_env-pistonball"))
        .args([
            "bench",
            "--seconds",
            "0.05",
            "--repeats",
            "1",
            "--envs",
            "1",
            "--json",
        ])
        .args(args)
        .output()
        .unwrap()
}

fn counts(out: &std::process::Output) -> Vec<(String, u64)> {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["mode"].as_str().unwrap().to_string(),
                r["n_pistons"].as_u64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn n_pistons_is_honoured() {
    let out = bench(&["--modes", "vector,local", "--n-pistons", "10"]);
    assert_eq!(
        counts(&out),
        vec![("vector".into(), 10), ("local".into(), 10)]
    );
    let out = bench(&["--modes", "local", "--pistons", "3,4"]);
    assert_eq!(counts(&out), vec![("local".into(), 3), ("local".into(), 4)]);
}

#[test]
fn conflicting_or_overridden_options_are_refused() {
    for args in [
        &["--n-pistons", "10", "--pistons", "15"][..],
        &["--set", "obs_mode=pixels"][..],
        &["--n-pistons", "1"][..],
        &["--modes", "rgb"][..],
    ] {
        let out = bench(args);
        assert!(!out.status.success(), "{args:?} accepted");
        assert!(out.stdout.is_empty(), "{args:?}");
        assert!(!out.stderr.is_empty(), "{args:?}: no message");
    }
}

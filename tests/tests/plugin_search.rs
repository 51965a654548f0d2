//! Plugins found by name from any directory: `--objective alr` is
//! libalr.so on the search path (CLIPLAB_PLUGIN_PATH first), a path is a
//! path, the run records the absolute file and the name as given, and a
//! missing plugin reads the same in every command, naming each folder
//! searched. Every command runs in a fresh temporary directory, not the
//! checkout.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use support::{SMALL, built, host, ok};

const PATH_VAR: &str = "CLIPLAB_PLUGIN_PATH";

/// `host` run in `cwd` with no CLIPLAB_PLUGIN_PATH of the caller's.
fn host_in(cwd: &Path) -> Command {
    let mut cmd = host();
    cmd.current_dir(cwd).env_remove(PATH_VAR);
    cmd
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn failed(out: &Output, what: &str) -> String {
    assert!(
        !out.status.success(),
        "{what} succeeded:\n{}",
        String::from_utf8_lossy(&out.stdout)
    );
    stderr(out)
}

/// `[objective]`'s `key = "text"` value in a run's config.toml.
fn recorded(run: &Path, key: &str) -> String {
    let text = std::fs::read_to_string(run.join("config.toml")).unwrap();
    let prefix = format!("{key} = \"");
    let section = text
        .split("[objective]")
        .nth(1)
        .unwrap_or_else(|| panic!("no [objective] in:\n{text}"));
    section
        .lines()
        .find_map(|l| l.strip_prefix(&prefix))
        .and_then(|rest| rest.strip_suffix('"'))
        .unwrap_or_else(|| panic!("config.toml records no objective.{key}:\n{text}"))
        .to_string()
}

fn train_in(cwd: &Path, objective: &str, out: &str) -> Output {
    host_in(cwd)
        .args(["train", "--objective", objective])
        .args(SMALL)
        .args(["--set", "episodes=2", "--quiet", "--out", out])
        .output()
        .unwrap()
}

#[test]
fn a_name_trains_from_any_directory_and_the_run_records_the_absolute_file() {
    let cwd = tempfile::tempdir().unwrap();
    ok(&train_in(cwd.path(), "alr", "run"));
    let run = cwd.path().join("run");
    assert_eq!(recorded(&run, "given"), "alr");
    assert_eq!(recorded(&run, "name"), "alr");
    let path = PathBuf::from(recorded(&run, "path"));
    assert!(
        path.is_absolute(),
        "objective.path {path:?} is not absolute"
    );
    // No ./plugins and no CLIPLAB_PLUGIN_PATH here: the checkout's
    // installed copy if there is one, else cargo's build beside host.
    let built_alr = built("libalr.so");
    let release = built_alr.parent().unwrap();
    let installed = release.join("../../plugins/libalr.so");
    let expected = if installed.is_file() {
        std::fs::canonicalize(installed).unwrap()
    } else {
        built_alr.clone()
    };
    assert_eq!(std::fs::canonicalize(&path).unwrap(), expected);

    // A path is taken as given and recorded absolute.
    std::fs::copy(built("libppo.so"), cwd.path().join("libmine.so")).unwrap();
    ok(&train_in(cwd.path(), "libmine.so", "mine"));
    let mine = cwd.path().join("mine");
    assert_eq!(recorded(&mine, "given"), "libmine.so");
    assert_eq!(
        PathBuf::from(recorded(&mine, "path")),
        cwd.path().join("libmine.so")
    );
}

#[test]
fn the_plugin_path_variable_is_searched_first_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let (empty, first, second) = (
        dir.path().join("empty"),
        dir.path().join("first"),
        dir.path().join("second"),
    );
    for d in [&empty, &first, &second] {
        std::fs::create_dir(d).unwrap();
    }
    // Two different objectives under the name `alr`: the earlier folder wins.
    std::fs::copy(built("libppo.so"), first.join("libalr.so")).unwrap();
    std::fs::copy(built("librb.so"), second.join("libalr.so")).unwrap();
    let var = std::env::join_paths([&empty, &first, &second]).unwrap();
    let check = |var: &std::ffi::OsStr| {
        let out = host_in(dir.path())
            .env(PATH_VAR, var)
            .args(["objective", "check", "alr"])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let text = check(&var);
    let name_line = |text: &str| {
        text.lines()
            .find(|l| l.starts_with("name "))
            .map(|l| l.split_whitespace().nth(1).unwrap_or("").to_string())
            .unwrap_or_else(|| panic!("no name line in:\n{text}"))
    };
    assert_eq!(name_line(&text), "ppo", "{text}");
    assert!(text.contains(&first.join("libalr.so").display().to_string()));
    let var = std::env::join_paths([&second, &first]).unwrap();
    assert_eq!(name_line(&check(&var)), "rb");
}

/// The lines of a not-found message, from `plugin ` to the `fix:` line.
fn not_found_block(text: &str) -> String {
    let start = text
        .find("plugin ")
        .unwrap_or_else(|| panic!("no plugin message in:\n{text}"));
    let block = &text[start..];
    let end = block
        .find("\nfix:")
        .expect("a not-found message says the fix");
    let fix_end = block[end + 1..]
        .find('\n')
        .map_or(block.len(), |i| end + 1 + i);
    block[..fix_end].to_string()
}

#[test]
fn a_missing_plugin_says_what_was_searched_and_reads_the_same_everywhere() {
    let cwd = tempfile::tempdir().unwrap();
    let extra = cwd.path().join("my-plugins");
    std::fs::create_dir(&extra).unwrap();
    let run = |args: &[&str]| {
        host_in(cwd.path())
            .env(PATH_VAR, &extra)
            .args(args)
            .output()
            .unwrap()
    };
    let train = failed(&run(&["train", "--objective", "nosuch"]), "train");
    let block = not_found_block(&train);
    for must in [
        "libnosuch.so".to_string(),
        extra.display().to_string(),
        cwd.path().join("plugins").display().to_string(),
        built("libalr.so").parent().unwrap().display().to_string(),
        "install-plugins".to_string(),
        PATH_VAR.to_string(),
    ] {
        assert!(block.contains(&must), "{must:?} missing from:\n{block}");
    }
    let grid = cwd.path().join("grid.toml");
    std::fs::write(&grid, "[[row]]\nname = \"x\"\nplugin = \"nosuch\"\n").unwrap();
    let others = [
        run(&["compare", "--objectives", "nosuch", "--out", "study"]),
        run(&[
            "compare",
            "--grid",
            "grid.toml",
            "--plan",
            "--out",
            "planned",
        ]),
        run(&["objective", "check", "nosuch"]),
        run(&["objective", "eval", "nosuch"]),
        run(&["objective", "plot", "nosuch", "--out", "p"]),
    ];
    for out in &others {
        let text = failed(out, "a command with a missing plugin");
        assert_eq!(not_found_block(&text), block, "in:\n{text}");
    }
    assert!(
        !cwd.path().join("study").exists(),
        "compare created its study before finding its plugins"
    );

    // A path is not searched for: the message names the file it meant.
    let text = failed(
        &run(&["train", "--objective", "./gone/libalr.so"]),
        "train with a missing path",
    );
    let file = cwd.path().join("gone").join("libalr.so");
    assert!(
        text.contains(&format!("no such file ({})", file.display())),
        "{text}"
    );
}

#[test]
fn grid_files_and_compare_take_names() {
    let cwd = tempfile::tempdir().unwrap();
    std::fs::write(
        cwd.path().join("grid.toml"),
        "[[row]]\nname = \"ppo\"\nplugin = \"ppo\"\n\n[[row]]\nname = \"alr\"\nplugin = \"alr\"\n",
    )
    .unwrap();
    let out = host_in(cwd.path())
        .args(["compare", "--grid", "grid.toml", "--seeds", "0", "--plan"])
        .args(["--n-pistons", "15", "--out", "study"])
        .output()
        .unwrap();
    ok(&out);
    let study: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(cwd.path().join("study/study.json")).unwrap(),
    )
    .unwrap();
    let names: Vec<&str> = study["grid"]["objectives"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["given_path"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["ppo", "alr"]);
}

/// The target, end to end: from a directory outside the checkout,
/// train with `--objective alr`, move the plugin, resume with
/// `--objective NEWPATH`.
#[test]
fn train_by_name_move_the_plugin_and_resume_with_its_new_path() {
    let cwd = tempfile::tempdir().unwrap();
    let mine = cwd.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::copy(built("libalr.so"), mine.join("libalr.so")).unwrap();
    let out = host_in(cwd.path())
        .env(PATH_VAR, &mine)
        .args(["train", "--objective", "alr"])
        .args(SMALL)
        .args(["--set", "episodes=3", "--quiet", "--out", "run"])
        .output()
        .unwrap();
    ok(&out);
    let run = cwd.path().join("run");
    assert_eq!(
        PathBuf::from(recorded(&run, "path")),
        mine.join("libalr.so")
    );
    let new_place = cwd.path().join("moved/libalr.so");
    std::fs::create_dir(new_place.parent().unwrap()).unwrap();
    std::fs::rename(mine.join("libalr.so"), &new_place).unwrap();
    let resume = |extra: &[&str]| {
        host_in(cwd.path())
            .args(["train", "--resume", "run", "--set", "episodes=5", "--quiet"])
            .args(extra)
            .output()
            .unwrap()
    };
    let text = failed(&resume(&[]), "a resume without its plugin");
    assert!(text.contains("--objective"), "{text}");
    ok(&resume(&["--objective", "moved/libalr.so"]));
}

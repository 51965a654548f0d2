//! A study records its `host` binary, its plugins and its directory
//! relative to the study folder, so a committed study.json names no
//! machine's folders (but in the command as the user typed it); it reads back to the same absolute files (a second
//! `host compare` finds the finished study unchanged), and the committed
//! studies with absolute paths still read.
//!
//! Needs the release build of the workspace: `cargo build --release --workspace` first.

#[path = "train_support.rs"]
mod support;

use std::path::Path;
use std::process::Command;

use support::{TINY_SETS, built, ok};

/// `bin/host compare` in `root` of tiny cells (one per seed) into runs/s.
fn tiny_compare(root: &Path, seeds: &str) -> Command {
    let mut cmd = Command::new(root.join("bin/host"));
    cmd.current_dir(root)
        .env_remove("CLIPLAB_PLUGIN_PATH")
        .args(["compare", "--objectives", "plugins/libppo.so"])
        .args(["--seeds", seeds])
        .args(["--n-pistons", "15", "--episodes", "2", "--preset", "cpu"]);
    for set in TINY_SETS {
        cmd.args(["--set", set]);
    }
    cmd.args(["--out", "runs/s"]);
    cmd
}

#[test]
fn a_study_names_no_machine_folder_and_reads_back_to_its_files() {
    let root = tempfile::tempdir().unwrap();
    let root_path = std::fs::canonicalize(root.path()).unwrap();
    for (from, to) in [("host", "bin/host"), ("libppo.so", "plugins/libppo.so")] {
        let to = root_path.join(to);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(built(from), &to).unwrap();
    }
    ok(&tiny_compare(&root_path, "0").output().unwrap());
    let study_file = root_path.join("runs/s/study.json");
    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&study_file).unwrap()).unwrap();
    // The session's command is kept as typed (here with bin/host's
    // absolute path); nothing else may name the folder.
    let mut rest = study.clone();
    let typed = rest["sessions"][0]["command"].take();
    assert_eq!(typed[1], "compare", "{typed}");
    let text = rest.to_string();
    let root_text = root_path.display().to_string();
    assert!(
        !text.contains(&root_text),
        "study.json names the machine's folder {root_text}:\n{text}"
    );
    assert_eq!(
        study["grid"]["objectives"][0]["path"],
        "../../plugins/libppo.so"
    );
    assert_eq!(study["cells"][0]["plugin_path"], "../../plugins/libppo.so");
    assert_eq!(study["sessions"][0]["cwd"], "../..");
    let command = &study["cells"][0]["attempts"][0]["command"];
    assert_eq!(command[0], "<study>/../../bin/host", "{command}");
    let words: Vec<&str> = command
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|w| w.as_str())
        .collect();
    assert!(
        words.contains(&"<study>/../../plugins/libppo.so"),
        "{words:?}"
    );

    // Read back, the paths are the same files: the same command again
    // finds its one cell finished and the plugin unchanged.
    let again = tiny_compare(&root_path, "0").output().unwrap();
    ok(&again);
    let after: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&study_file).unwrap()).unwrap();
    assert_eq!(
        after["cells"], study["cells"],
        "the second run changed a cell"
    );
    assert_eq!(after["grid"], study["grid"]);

    // The whole folder moved (another checkout or machine): the study
    // grows by a seed, trained with the plugin where it is now, and the
    // finished cell is kept as it was.
    let moved_parent = tempfile::tempdir().unwrap();
    let moved = std::fs::canonicalize(moved_parent.path())
        .unwrap()
        .join("moved");
    std::fs::rename(&root_path, &moved).unwrap();
    ok(&tiny_compare(&moved, "0,1").output().unwrap());
    let grown: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(moved.join("runs/s/study.json")).unwrap())
            .unwrap();
    let cells = grown["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2);
    assert_eq!(cells[0], study["cells"][0], "the finished cell changed");
    assert_eq!(cells[1]["status"], "finished");
    assert_eq!(
        cells[1]["attempts"][0]["command"][0],
        "<study>/../../bin/host"
    );
    let config =
        std::fs::read_to_string(moved.join("runs/s/cells/ppo-n15-s1/config.toml")).unwrap();
    let plugin = moved.join("plugins/libppo.so");
    assert!(
        config.contains(&format!("path = \"{}\"", plugin.display())),
        "the new cell did not train with the moved plugin:\n{config}"
    );
}

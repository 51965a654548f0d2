//! The restore recipe of a study committed as packs (docs/results/paper/README.md),
//! shared by the tests that unpack packs (included with `#[path]`).
#![allow(dead_code)]

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is inside the repository")
        .to_path_buf()
}

/// The `cells-*.tar.gz` packs in `dest`, in name order.
pub fn packs(dest: &Path) -> Vec<PathBuf> {
    let mut packs: Vec<PathBuf> = fs::read_dir(dest)
        .expect("dest")
        .map(|e| e.expect("entry").path())
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            name.starts_with("cells-") && name.ends_with(".tar.gz")
        })
        .collect();
    packs.sort();
    packs
}

/// The restore recipe: every cells pack in name order, then the unfinished one.
pub fn restore(dest: &Path, into: &Path) {
    fs::create_dir_all(into).expect("mkdir");
    let mut order = packs(dest);
    let unfinished = dest.join("unfinished.tar.gz");
    if unfinished.is_file() {
        order.push(unfinished);
    }
    for pack in order {
        let status = Command::new("tar")
            .arg("xzf")
            .arg(&pack)
            .arg("-C")
            .arg(into)
            .status()
            .expect("tar starts");
        assert!(status.success(), "tar xzf {}", pack.display());
    }
}

//! The shipped Slurm scripts (contrib/slurm/) on a real one-node Slurm
//! cluster: `contrib/slurm/ci-test.sh` installs Debian's slurmctld, slurmd,
//! slurm-client and munge with apt where they are missing, starts the daemons
//! by hand in a temporary folder, submits a tiny planned study with
//! cells.sbatch, sends one task TERM while it trains (it requeues itself and
//! resumes its checkpoint), runs collect.sbatch, and compares the report with
//! a plain `host compare` of the same study. The script exits non-zero on any
//! difference; this test fails with its output.
//!
//! The daemons must run as root: as another user the test says so on stderr
//! and checks nothing (CI runs as root, so there it always runs).
//!
//! Needs the release build of the workspace: `cargo build --release --workspace`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

#[test]
fn the_shipped_slurm_scripts_run_a_study_with_a_preempted_task_on_a_real_cluster() {
    // SAFETY: geteuid has no preconditions and cannot fail.
    let euid = unsafe { libc::geteuid() };
    if euid != 0 {
        eprintln!(
            "SKIPPED: contrib/slurm/ci-test.sh starts slurmctld and slurmd as root; \
             this test runs as uid {euid}. Run it as root (CI does)."
        );
        return;
    }
    let root = repo_root();
    let out = Command::new("bash")
        .arg(root.join("contrib/slurm/ci-test.sh"))
        .current_dir(&root)
        .output()
        .expect("bash runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "contrib/slurm/ci-test.sh failed ({}):\n{text}",
        out.status
    );
    assert!(
        text.contains("Slurm array, TERM + requeue + resume, and the report: OK"),
        "contrib/slurm/ci-test.sh exited 0 without reaching its last check:\n{text}"
    );
}

//! `host compare`: a study on this machine (`host compare --objectives ...`),
//! or one of the commands that spread a planned study over many machines
//! (`run-cell`, `collect`).

use std::process::ExitCode;

use anyhow::bail;

use super::cli::{CompareArgs, run_compare};
use super::collect::{CollectArgs, run_collect};
use super::run_cell::{RunCellArgs, run_cell};

/// Run a study (objectives x parameters x piston counts x seeds), or plan it
/// for a cluster and run and collect its cells there.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
#[command(after_help = "Examples:\n  \
    host compare --objectives plugins/libppo.so,plugins/libalr.so --seeds 0..3 --n-pistons 15 --out study\n  \
    host compare --objectives plugins/libppo.so --param eps=0.1,0.2 --set ppo.minibatch_size=32 --episodes 500 --out eps-study\n\
    On a cluster (see contrib/slurm/README.md):\n  \
    host compare --objectives plugins/libppo.so,plugins/libalr.so --seeds 0..10 --out /cluster/study --plan\n  \
    host compare run-cell /cluster/study --index 0       one task per row of /cluster/study/plan.tsv\n  \
    host compare collect /cluster/study                  fold the attempts in, then the report")]
pub struct CompareCmd {
    #[command(subcommand)]
    pub cluster: Option<ClusterCmd>,
    #[command(flatten)]
    pub study: Option<CompareArgs>,
}

#[derive(clap::Subcommand, Debug)]
pub enum ClusterCmd {
    /// Train one row of a planned study's plan.tsv (one task of an array job).
    RunCell(RunCellArgs),
    /// Fold the run-cell attempts into study.json, list missing and failed
    /// cells, then build the report.
    Collect(CollectArgs),
}

pub fn run(cmd: CompareCmd) -> anyhow::Result<ExitCode> {
    match (cmd.cluster, cmd.study) {
        (Some(ClusterCmd::RunCell(args)), _) => run_cell(args),
        (Some(ClusterCmd::Collect(args)), _) => run_collect(args),
        (None, Some(args)) => run_compare(args),
        (None, None) => bail!(
            "host compare needs --objectives and --out (a study), or a subcommand: \
             run-cell or collect; see `host compare --help`"
        ),
    }
}

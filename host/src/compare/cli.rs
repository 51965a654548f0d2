use std::process::ExitCode;

#[derive(clap::Args)]
pub struct CompareArgs {}

#[derive(clap::Args)]
pub struct ReportArgs {}

pub fn run_compare(_args: CompareArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("not implemented yet")
}

pub fn run_report(_args: ReportArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("not implemented yet")
}

use std::process::ExitCode;

#[derive(clap::Args)]
pub struct InstallArgs {}

pub fn run(_args: InstallArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("not implemented yet")
}

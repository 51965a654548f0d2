use std::process::ExitCode;

#[derive(clap::Subcommand)]
pub enum ObjectiveCmd {
    /// Conformance check of a plugin.
    Check,
}

pub fn run(_cmd: ObjectiveCmd) -> anyhow::Result<ExitCode> {
    anyhow::bail!("not implemented yet")
}

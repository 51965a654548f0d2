//! `host [train]`'s arguments: one run, a seed group (`--seeds`), or
//! `--resume` of either.

use std::path::PathBuf;

use super::config::Preset;

#[derive(clap::Args, Debug, Clone, Default)]
#[command(after_help = "Examples:\n  \
    host --objective alr\n  \
    host --objective plugins/libppo.so --param eps=0.1 --set episodes=500 --set env.n_pistons=20\n  \
    host --resume runs/20261214-101500-alr --set episodes=4000\n  \
    host --resume runs/20261214-101500-alr --objective /new/place/libalr.so\n  \
    host --objective plugins/libalr.so --seeds 0..8 --out runs/alr-group\n\
    Every --set key, with its default, range and meaning: host config keys")]
pub struct TrainArgs {
    /// The objective plugin: a name looked up on the plugin search path
    /// (`alr` for libalr.so: CLIPLAB_PLUGIN_PATH, ./plugins, the checkout's
    /// plugins/, the build folder) or a path (anything with a `/` or ending
    /// in .so). Required unless --resume; with --resume, the run's plugin
    /// moved elsewhere (accepted if it computes the same numbers).
    #[arg(long, value_name = "NAME|PATH")]
    pub objective: Option<PathBuf>,
    /// Starting point for every setting.
    #[arg(long, value_enum)]
    pub preset: Option<Preset>,
    /// A TOML file of settings applied on top of the preset (a run's own
    /// config.toml works).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// One setting, e.g. `--set episodes=3 --set env.n_pistons=20 --set ppo.lr=3e-4`
    /// (`host config keys` lists them all).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// A plugin parameter, e.g. `--param eps=0.05`.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub param: Vec<String>,
    /// The run directory (default runs/<date>-<time>-<objective>/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// With --out: replace the run already in DIR (its metrics,
    /// checkpoints, curves and summary are deleted first).
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// No progress bar; log lines only.
    #[arg(long)]
    pub quiet: bool,
    /// Also print the resolved configuration (the run's config.toml) to stderr.
    #[arg(long, short = 'v')]
    pub verbose: bool,
    /// Continue the run in DIR from its latest checkpoint (`--set episodes=N`
    /// may extend it; nothing else may change).
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// With --resume, for a run whose config.toml predates
    /// `objective.outputs_sha256`: the outputs fingerprint (`host objective
    /// check` prints it as `outputs`) of the plugin build that trained it. A
    /// rebuilt plugin file (another sha256) is then accepted if its own
    /// outputs are these; `host compare` passes its study's record.
    #[arg(long, value_name = "SHA256", requires = "resume")]
    pub recorded_outputs: Option<String>,
    /// Train a seed group: these seeds of one configuration in one process
    /// with one batched network update (`0..8` is seeds 0 to 7; `0,3,7` a
    /// list; both combine, `0..4,10`). Each seed gets its own run directory
    /// `<out>/seed-<s>/`; `--resume <out>` continues the whole group.
    #[arg(long, value_name = "SEEDS")]
    pub seeds: Option<String>,
}

//! The environment config a worker serves: a file or inline TOML (what the
//! pool passes), then each `--set`, validated.

use anyhow::Context;

use super::ServeArgs;
use crate::config::Config;

/// The config from `--config`/`--config-toml`, then each `--set`.
pub(super) fn load_config(args: &ServeArgs) -> anyhow::Result<Config> {
    let mut config = if let Some(path) = &args.config {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read config file {}", path.display()))?;
        Config::from_toml_str(&text)
            .with_context(|| format!("bad config file {}", path.display()))?
    } else if let Some(text) = &args.config_toml {
        Config::from_toml_str(text).context("bad --config-toml")?
    } else {
        Config::default()
    };
    for kv in &args.set {
        let (key, value) = kv.split_once('=').with_context(|| {
            format!("--set {kv:?}: expected FIELD=VALUE, e.g. --set n_pistons=20")
        })?;
        config
            .set(key, value)
            .with_context(|| format!("--set {kv}"))?;
    }
    config.validate().context("invalid environment config")?;
    Ok(config)
}

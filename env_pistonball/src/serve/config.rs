//! The environment config a worker serves: the text the pool passed (or a
//! file's), then each `--set`, validated.

use anyhow::Context;
use env_worker::ConfigInput;

use crate::config::Config;

/// The config of `input`: its TOML (the defaults if empty), then each `--set`.
pub(super) fn load_config(input: &ConfigInput) -> anyhow::Result<Config> {
    let mut config = if input.toml.trim().is_empty() {
        Config::default()
    } else {
        Config::from_toml_str(&input.toml).context("bad environment config")?
    };
    for (key, value) in input.overrides()? {
        config
            .set(key, value)
            .with_context(|| format!("--set {key}={value}"))?;
    }
    config.validate().context("invalid environment config")?;
    Ok(config)
}

//! Continuing a run (`--resume`): what may be done with a run directory
//! and what `--config RUN/config.toml` takes from it ([`guard`]), the
//! newest checkpoint that loads ([`fallback`]), and the plugin a resumed
//! run trains with ([`plugin`]).

pub mod fallback;
pub mod guard;
pub mod plugin;

//! Pistonball's config as a worker takes it (`env_worker::ConfigInput::load`).

use env_worker::EnvConfig;

use crate::config::{Config, ConfigError};

impl EnvConfig for Config {
    type Error = ConfigError;
    fn from_toml_str(text: &str) -> Result<Config, ConfigError> {
        Config::from_toml_str(text)
    }
    fn set(&mut self, field: &str, value: &str) -> Result<(), ConfigError> {
        Config::set(self, field, value)
    }
    fn validate(&self) -> Result<(), ConfigError> {
        Config::validate(self)
    }
}

//! Environment configuration: every `pistonball_v6` constructor argument with its
//! reference default, the older `local_ratio` term, and the observation mode.
//!
//! A `Config` travels as TOML (files, `--set field=value`, the worker handshake),
//! and `fingerprint()` lets two processes check they run the same game.

use serde::{Deserialize, Serialize};

/// Largest supported piston count. The reference has no upper bound; this one keeps
/// frames (80 + 40 n px wide) and batch buffers of a sane size.
pub const MAX_PISTONS: usize = 64;

/// What each agent observes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObsMode {
    /// Compact per-piston features (f32), see `vector_obs`.
    Vector,
    /// The reference's 457 x 120 x 3 RGB crop (u8).
    Pixels,
    /// The paper's preprocessing: 4 stacked 64 x 64 grayscale frames (u8).
    Pixels64,
    /// What the pixel crop shows, as features (f32), see `local_obs`.
    Local,
}

impl ObsMode {
    pub fn name(self) -> &'static str {
        match self {
            ObsMode::Vector => "vector",
            ObsMode::Pixels => "pixels",
            ObsMode::Pixels64 => "pixels64",
            ObsMode::Local => "local",
        }
    }

    /// Parses a mode name as the config and the command line write it.
    pub fn parse(name: &str) -> Option<ObsMode> {
        match name.trim() {
            "vector" => Some(ObsMode::Vector),
            "pixels" => Some(ObsMode::Pixels),
            "pixels64" => Some(ObsMode::Pixels64),
            "local" => Some(ObsMode::Local),
            _ => None,
        }
    }

    /// Every mode, in the order the docs list them.
    pub const ALL: [ObsMode; 4] = [
        ObsMode::Vector,
        ObsMode::Local,
        ObsMode::Pixels,
        ObsMode::Pixels64,
    ];
}

/// Element type of an observation (one definition, in `abi`, for the
/// environment, the wire and the trainer).
pub use abi::ObsDtype;

/// Shape and size of one agent's observation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObsLayout {
    pub dtype: ObsDtype,
    /// Per agent, row-major.
    pub shape: Vec<usize>,
    pub bytes_per_agent: usize,
}

/// A configuration value that is out of range, unparsable or unknown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("invalid value {value} for `{field}`: allowed {allowed}")]
    OutOfRange {
        field: &'static str,
        value: String,
        allowed: &'static str,
    },
    #[error("cannot parse `{value}` for `{field}`: expected {expected}")]
    Parse {
        field: &'static str,
        value: String,
        expected: &'static str,
    },
    #[error("unknown config field `{0}`; known fields: {known}", known = FIELDS.join(", "))]
    UnknownField(String),
    #[error("invalid config TOML: {0}")]
    Toml(String),
    #[error("invalid batch: {0}")]
    Batch(String),
}

/// The field names, in canonical order.
pub const FIELDS: [&str; 11] = [
    "n_pistons",
    "time_penalty",
    "continuous",
    "random_drop",
    "random_rotate",
    "ball_mass",
    "ball_friction",
    "ball_elasticity",
    "max_cycles",
    "local_ratio",
    "obs_mode",
];

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Number of pistons (agents), 2..=64. Sets the frame width 80 + 40 n.
    pub n_pistons: usize,
    /// Added to every agent's reward on each cycle that does not terminate.
    pub time_penalty: f32,
    /// true: one action in [-1, 1] per piston; false: 0 = down, 1 = hold, 2 = up.
    pub continuous: bool,
    /// Random integer offset of the ball's start (h in [-30, 30], v in [-15, 15]).
    pub random_drop: bool,
    /// Initial angular velocity uniform in (-6 pi, 6 pi) rad/s.
    pub random_rotate: bool,
    /// Ball mass. No effect on the motion (every other body is static or kinematic).
    pub ball_mass: f32,
    /// Ball friction; combined with walls and pistons (0.64) by product.
    pub ball_friction: f32,
    /// Ball elasticity; combined with walls and pistons (0) by product, so no effect.
    pub ball_elasticity: f32,
    /// Truncation after this many cycles (environment steps).
    pub max_cycles: u32,
    /// Weight of the older local reward term (PettingZoo < 1.12); 0 = current reference.
    pub local_ratio: f32,
    /// What each agent observes.
    pub obs_mode: ObsMode,
}

impl Default for Config {
    /// The reference defaults (`pistonball_v6.env()`), vector observations.
    fn default() -> Self {
        Config {
            n_pistons: 20,
            time_penalty: -0.1,
            continuous: true,
            random_drop: true,
            random_rotate: true,
            ball_mass: 0.75,
            ball_friction: 0.3,
            ball_elasticity: 1.5,
            max_cycles: 125,
            local_ratio: 0.0,
            obs_mode: ObsMode::Vector,
        }
    }
}

fn finite(field: &'static str, v: f32) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            field,
            value: v.to_string(),
            allowed: "a finite number",
        })
    }
}

fn parse<T: std::str::FromStr>(
    field: &'static str,
    value: &str,
    expected: &'static str,
) -> Result<T, ConfigError> {
    value.trim().parse().map_err(|_| ConfigError::Parse {
        field,
        value: value.to_string(),
        expected,
    })
}

impl Config {
    /// The paper's settings: 15 pistons, discrete actions, no random drop;
    /// the rest as the reference (random rotation too: the paper does not
    /// change it).
    pub fn paper() -> Self {
        Config {
            n_pistons: 15,
            continuous: false,
            random_drop: false,
            ..Config::default()
        }
    }

    /// Checks every field; the error names the field and its allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(2..=MAX_PISTONS).contains(&self.n_pistons) {
            return Err(ConfigError::OutOfRange {
                field: "n_pistons",
                value: self.n_pistons.to_string(),
                allowed: "an integer in 2..=64",
            });
        }
        finite("time_penalty", self.time_penalty)?;
        for (field, v) in [
            ("ball_mass", self.ball_mass),
            ("ball_friction", self.ball_friction),
            ("ball_elasticity", self.ball_elasticity),
        ] {
            let ok = v.is_finite()
                && if field == "ball_mass" {
                    v > 0.0
                } else {
                    v >= 0.0
                };
            if !ok {
                return Err(ConfigError::OutOfRange {
                    field,
                    value: v.to_string(),
                    allowed: if field == "ball_mass" {
                        "a finite number > 0"
                    } else {
                        "a finite number >= 0"
                    },
                });
            }
        }
        if self.max_cycles == 0 {
            return Err(ConfigError::OutOfRange {
                field: "max_cycles",
                value: "0".into(),
                allowed: "an integer >= 1",
            });
        }
        if !(self.local_ratio.is_finite() && (0.0..=1.0).contains(&self.local_ratio)) {
            return Err(ConfigError::OutOfRange {
                field: "local_ratio",
                value: self.local_ratio.to_string(),
                allowed: "a number in [0, 1]",
            });
        }
        Ok(())
    }

    /// Sets one field from text, as `--set field=value` does. Validates the result.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
        const F32: &str = "a number";
        const BOOL: &str = "true or false";
        let mut next = self.clone();
        match key.trim() {
            "n_pistons" => next.n_pistons = parse("n_pistons", value, "an integer in 2..=64")?,
            "time_penalty" => next.time_penalty = parse("time_penalty", value, F32)?,
            "continuous" => next.continuous = parse("continuous", value, BOOL)?,
            "random_drop" => next.random_drop = parse("random_drop", value, BOOL)?,
            "random_rotate" => next.random_rotate = parse("random_rotate", value, BOOL)?,
            "ball_mass" => next.ball_mass = parse("ball_mass", value, F32)?,
            "ball_friction" => next.ball_friction = parse("ball_friction", value, F32)?,
            "ball_elasticity" => next.ball_elasticity = parse("ball_elasticity", value, F32)?,
            "max_cycles" => next.max_cycles = parse("max_cycles", value, "an integer >= 1")?,
            "local_ratio" => next.local_ratio = parse("local_ratio", value, F32)?,
            "obs_mode" => {
                next.obs_mode = ObsMode::parse(value).ok_or_else(|| ConfigError::Parse {
                    field: "obs_mode",
                    value: value.to_string(),
                    expected: "vector, local, pixels or pixels64",
                })?
            }
            other => return Err(ConfigError::UnknownField(other.to_string())),
        }
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Parses TOML; missing fields take the reference defaults. Validates the result.
    pub fn from_toml_str(s: &str) -> Result<Config, ConfigError> {
        let config: Config = toml::from_str(s).map_err(|e| ConfigError::Toml(e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// The canonical TOML form: every field, in declaration order.
    pub fn to_toml_string(&self) -> String {
        // Serialising a plain struct of numbers, bools and a unit enum cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// FNV-1a (64-bit) of the canonical TOML form: stable across processes, builds
    /// and platforms, unlike std's randomly keyed hasher.
    pub fn fingerprint(&self) -> u64 {
        abi::fnv1a64(self.to_toml_string().as_bytes())
    }

    /// Actions per piston in discrete mode (down, hold, up).
    pub const N_DISCRETE_ACTIONS: usize = 3;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_round_trip_and_fingerprint() {
        let c = Config::paper();
        let s = c.to_toml_string();
        assert_eq!(Config::from_toml_str(&s).unwrap(), c);
        assert_eq!(
            c.fingerprint(),
            Config::from_toml_str(&s).unwrap().fingerprint()
        );
        assert_ne!(c.fingerprint(), Config::default().fingerprint());
    }

    #[test]
    fn canonical_form_is_readable_and_stable() {
        let s = Config::paper().to_toml_string();
        assert!(s.starts_with("n_pistons = 15\n"), "{s}");
        assert!(
            s.contains("time_penalty = -0.1\n"),
            "shortest float form: {s}"
        );
        assert!(s.contains("obs_mode = \"vector\""), "{s}");
        // The fingerprint is a pure function of this text (FNV-1a, no random keys).
        assert_eq!(Config::paper().fingerprint(), Config::paper().fingerprint());
    }

    #[test]
    fn partial_toml_takes_defaults() {
        let c = Config::from_toml_str("n_pistons = 7\nobs_mode = \"pixels64\"\n").unwrap();
        assert_eq!(c.n_pistons, 7);
        assert_eq!(c.obs_mode, ObsMode::Pixels64);
        assert_eq!(c.max_cycles, 125);
    }
}

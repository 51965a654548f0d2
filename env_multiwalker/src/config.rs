//! Environment configuration: every `multiwalker_v9` constructor argument with
//! its reference default (docs/spec/multiwalker-reference.md, 1.1), plus how
//! the episode cap is reported.
//!
//! `render_mode` is left out: the physics does not depend on it and this
//! crate renders nothing.

use serde::{Deserialize, Serialize};

use crate::consts::{TERRAIN_GRASS, TERRAIN_STARTPAD, TERRAIN_STEP, start_x};

/// The reference's `MAX_AGENTS`. It is unused there; here it bounds the
/// batch buffers and keeps the package (`n / 1.75` scaled) a sane size.
pub const MAX_WALKERS: usize = 40;

/// Longest terrain accepted: 199 segments is the default, and each segment is
/// a collider, so this only guards against typos that would build millions.
pub const MAX_TERRAIN_LENGTH: usize = 100_000;

/// A configuration value that is out of range, unparsable or unknown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("invalid value {value} for `{field}`: allowed {allowed}")]
    OutOfRange {
        field: &'static str,
        value: String,
        allowed: String,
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
pub const FIELDS: [&str; 12] = [
    "n_walkers",
    "position_noise",
    "angle_noise",
    "forward_reward",
    "terminate_reward",
    "fall_reward",
    "shared_reward",
    "terminate_on_fall",
    "remove_on_fall",
    "terrain_length",
    "max_cycles",
    "max_cycles_truncates",
];

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Walkers (agents) `walker_0 .. walker_{n-1}`, left to right; 1..=40.
    pub n_walkers: usize,
    /// Std of the Gaussian noise on observation entries 24-29.
    pub position_noise: f64,
    /// Std of the Gaussian noise on observation entry 30.
    pub angle_noise: f64,
    /// Scales the package-progress reward (130 / 30 per metre at 1.0).
    pub forward_reward: f64,
    /// Added to every agent on failure (and to a fallen walker when
    /// `terminate_on_fall` is false).
    pub terminate_reward: f64,
    /// Added to a walker whose hull touched anything but the package.
    pub fall_reward: f64,
    /// Every agent gets the mean reward (true) or its own (false).
    pub shared_reward: bool,
    /// One fallen walker ends the episode for all.
    pub terminate_on_fall: bool,
    /// A fallen walker's bodies leave the world.
    pub remove_on_fall: bool,
    /// Terrain points (14/30 m apart); the goal is 10 points before the end.
    pub terrain_length: usize,
    /// Episode cap in steps.
    pub max_cycles: u32,
    /// How the cap is reported: false as termination (v9, the reference this
    /// port follows), true as truncation (v10, which lets a critic bootstrap).
    pub max_cycles_truncates: bool,
}

impl Default for Config {
    /// The reference defaults (`multiwalker_v9.parallel_env()`).
    fn default() -> Self {
        Config {
            n_walkers: 3,
            position_noise: 1e-3,
            angle_noise: 1e-3,
            forward_reward: 1.0,
            terminate_reward: -100.0,
            fall_reward: -10.0,
            shared_reward: true,
            terminate_on_fall: true,
            remove_on_fall: true,
            terrain_length: 200,
            max_cycles: 500,
            max_cycles_truncates: false,
        }
    }
}

fn out_of_range(field: &'static str, value: impl ToString, allowed: String) -> ConfigError {
    ConfigError::OutOfRange {
        field,
        value: value.to_string(),
        allowed,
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
    /// The fewest terrain points for `n_walkers`: the last walker must stand
    /// on the terrain and the package must start short of the goal, else an
    /// episode would end (or fall off) before its first step.
    pub fn min_terrain_length(n_walkers: usize) -> usize {
        let last_walker = start_x(n_walkers.saturating_sub(1));
        let package = (0..n_walkers).map(start_x).sum::<f64>() / n_walkers.max(1) as f64;
        // Points needed so that (L - 1) * step covers the walker with a
        // start pad to spare, and (L - GRASS) * step lies past the package.
        let by_walker = (last_walker / TERRAIN_STEP).floor() as usize + 1 + TERRAIN_STARTPAD / 2;
        let by_goal = (package / TERRAIN_STEP).floor() as usize + 1 + TERRAIN_GRASS;
        by_walker.max(by_goal).max(TERRAIN_STARTPAD + 1)
    }

    /// Checks every field; the error names the field, its value and the
    /// allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(1..=MAX_WALKERS).contains(&self.n_walkers) {
            return Err(out_of_range(
                "n_walkers",
                self.n_walkers,
                format!("an integer in 1..={MAX_WALKERS}"),
            ));
        }
        for (field, v) in [
            ("position_noise", self.position_noise),
            ("angle_noise", self.angle_noise),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(out_of_range(field, v, "a finite number >= 0".into()));
            }
        }
        for (field, v) in [
            ("forward_reward", self.forward_reward),
            ("terminate_reward", self.terminate_reward),
            ("fall_reward", self.fall_reward),
        ] {
            if !v.is_finite() {
                return Err(out_of_range(field, v, "a finite number".into()));
            }
        }
        let min_len = Config::min_terrain_length(self.n_walkers);
        if !(min_len..=MAX_TERRAIN_LENGTH).contains(&self.terrain_length) {
            return Err(out_of_range(
                "terrain_length",
                self.terrain_length,
                format!(
                    "an integer in {min_len}..={MAX_TERRAIN_LENGTH} for n_walkers = {}",
                    self.n_walkers
                ),
            ));
        }
        if self.max_cycles == 0 {
            return Err(out_of_range(
                "max_cycles",
                0,
                format!("an integer in 1..={}", u32::MAX),
            ));
        }
        Ok(())
    }

    /// Sets one field from text, as `--set field=value` does, and validates
    /// the result; on error `self` is unchanged.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
        const NUM: &str = "a number";
        const BOOL: &str = "true or false";
        const INT: &str = "a non-negative integer";
        let mut next = self.clone();
        match key.trim() {
            "n_walkers" => next.n_walkers = parse("n_walkers", value, INT)?,
            "position_noise" => next.position_noise = parse("position_noise", value, NUM)?,
            "angle_noise" => next.angle_noise = parse("angle_noise", value, NUM)?,
            "forward_reward" => next.forward_reward = parse("forward_reward", value, NUM)?,
            "terminate_reward" => next.terminate_reward = parse("terminate_reward", value, NUM)?,
            "fall_reward" => next.fall_reward = parse("fall_reward", value, NUM)?,
            "shared_reward" => next.shared_reward = parse("shared_reward", value, BOOL)?,
            "terminate_on_fall" => {
                next.terminate_on_fall = parse("terminate_on_fall", value, BOOL)?
            }
            "remove_on_fall" => next.remove_on_fall = parse("remove_on_fall", value, BOOL)?,
            "terrain_length" => next.terrain_length = parse("terrain_length", value, INT)?,
            "max_cycles" => next.max_cycles = parse("max_cycles", value, INT)?,
            "max_cycles_truncates" => {
                next.max_cycles_truncates = parse("max_cycles_truncates", value, BOOL)?
            }
            other => return Err(ConfigError::UnknownField(other.to_string())),
        }
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Parses TOML; missing fields take the reference defaults. Validates the
    /// result.
    pub fn from_toml_str(s: &str) -> Result<Config, ConfigError> {
        let config: Config = toml::from_str(s).map_err(|e| ConfigError::Toml(e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// The canonical TOML form: every field, in declaration order.
    pub fn to_toml_string(&self) -> String {
        // A plain struct of numbers and bools always serialises.
        toml::to_string(self).unwrap_or_default()
    }

    /// The package's length in metres, the unit of observation entries 24-29.
    pub fn package_length(&self) -> f64 {
        crate::consts::PACKAGE_LENGTH / crate::consts::SCALE * self.package_scale()
    }

    /// The reference's `package_scale`: the package grows with the team.
    pub fn package_scale(&self) -> f64 {
        self.n_walkers as f64 / 1.75
    }

    /// The package x beyond which the episode ends as a success.
    pub fn goal_x(&self) -> f64 {
        (self.terrain_length - TERRAIN_GRASS) as f64 * TERRAIN_STEP
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn expect_out_of_range(config: &Config, field: &str, value: &str) {
        match config.validate() {
            Err(ConfigError::OutOfRange {
                field: f,
                value: v,
                allowed,
            }) => {
                assert_eq!(f, field);
                assert_eq!(v, value);
                assert!(!allowed.is_empty());
            }
            other => panic!("{field} = {value}: expected OutOfRange, got {other:?}"),
        }
    }

    #[test]
    fn the_defaults_are_the_reference_defaults_and_valid() {
        let c = Config::default();
        c.validate().unwrap();
        assert_eq!(c.n_walkers, 3);
        assert_eq!(c.terrain_length, 200);
        assert_eq!(c.max_cycles, 500);
        assert!((c.package_length() - 240.0 / 30.0 * 3.0 / 1.75).abs() < 1e-12);
        assert!((c.goal_x() - 190.0 * 14.0 / 30.0).abs() < 1e-12);
    }

    #[test]
    fn every_numeric_field_is_range_checked() {
        let base = Config::default();
        let cases: Vec<(Config, &str, String)> = vec![
            (
                Config {
                    n_walkers: 0,
                    ..base.clone()
                },
                "n_walkers",
                "0".into(),
            ),
            (
                Config {
                    n_walkers: 41,
                    ..base.clone()
                },
                "n_walkers",
                "41".into(),
            ),
            (
                Config {
                    position_noise: -1e-3,
                    ..base.clone()
                },
                "position_noise",
                "-0.001".into(),
            ),
            (
                Config {
                    position_noise: f64::NAN,
                    ..base.clone()
                },
                "position_noise",
                "NaN".into(),
            ),
            (
                Config {
                    angle_noise: -1.0,
                    ..base.clone()
                },
                "angle_noise",
                "-1".into(),
            ),
            (
                Config {
                    angle_noise: f64::INFINITY,
                    ..base.clone()
                },
                "angle_noise",
                "inf".into(),
            ),
            (
                Config {
                    forward_reward: f64::NAN,
                    ..base.clone()
                },
                "forward_reward",
                "NaN".into(),
            ),
            (
                Config {
                    terminate_reward: f64::NEG_INFINITY,
                    ..base.clone()
                },
                "terminate_reward",
                "-inf".into(),
            ),
            (
                Config {
                    fall_reward: f64::INFINITY,
                    ..base.clone()
                },
                "fall_reward",
                "inf".into(),
            ),
            (
                Config {
                    terrain_length: 10,
                    ..base.clone()
                },
                "terrain_length",
                "10".into(),
            ),
            (
                Config {
                    terrain_length: MAX_TERRAIN_LENGTH + 1,
                    ..base.clone()
                },
                "terrain_length",
                (MAX_TERRAIN_LENGTH + 1).to_string(),
            ),
            (
                Config {
                    max_cycles: 0,
                    ..base.clone()
                },
                "max_cycles",
                "0".into(),
            ),
        ];
        for (config, field, value) in &cases {
            expect_out_of_range(config, field, value);
        }
    }

    #[test]
    fn the_terrain_must_hold_the_team_and_put_the_goal_past_the_package() {
        for n in 1..=MAX_WALKERS {
            let min = Config::min_terrain_length(n);
            let ok = Config {
                n_walkers: n,
                terrain_length: min,
                ..Config::default()
            };
            ok.validate().unwrap();
            let package_x = (0..n).map(start_x).sum::<f64>() / n as f64;
            assert!(ok.goal_x() > package_x, "n = {n}");
            assert!((min - 1) as f64 * TERRAIN_STEP > start_x(n - 1), "n = {n}");
            let short = Config {
                terrain_length: min - 1,
                ..ok
            };
            expect_out_of_range(&short, "terrain_length", &(min - 1).to_string());
        }
        // The reference's default length fits the default team with room.
        assert!(Config::min_terrain_length(3) < 200);
    }

    #[test]
    fn set_parses_validates_and_leaves_the_config_alone_on_error() {
        let mut c = Config::default();
        c.set("n_walkers", "5").unwrap();
        c.set("shared_reward", "false").unwrap();
        c.set("fall_reward", "-3.5").unwrap();
        assert_eq!(
            (c.n_walkers, c.shared_reward, c.fall_reward),
            (5, false, -3.5)
        );
        let before = c.clone();
        assert!(matches!(
            c.set("n_walkers", "many"),
            Err(ConfigError::Parse {
                field: "n_walkers",
                ..
            })
        ));
        assert!(matches!(
            c.set("n_walkers", "-1"),
            Err(ConfigError::Parse { .. })
        ));
        assert!(matches!(
            c.set("remove_on_fall", "yes"),
            Err(ConfigError::Parse { .. })
        ));
        assert!(matches!(
            c.set("max_cycles", "0"),
            Err(ConfigError::OutOfRange {
                field: "max_cycles",
                ..
            })
        ));
        assert!(matches!(
            c.set("hardcore", "true"),
            Err(ConfigError::UnknownField(_))
        ));
        assert_eq!(c, before);
        for field in FIELDS {
            let value = toml::Value::try_from(&before).unwrap()[field].to_string();
            c.set(field, value.trim_matches('"')).unwrap();
        }
        assert_eq!(
            c, before,
            "every listed field is settable from its own TOML text"
        );
    }

    #[test]
    fn toml_round_trips_takes_defaults_and_rejects_unknown_or_bad_fields() {
        let c = Config {
            n_walkers: 4,
            position_noise: 0.0,
            ..Config::default()
        };
        let text = c.to_toml_string();
        assert!(text.starts_with("n_walkers = 4\n"), "{text}");
        assert_eq!(Config::from_toml_str(&text).unwrap(), c);
        let partial = Config::from_toml_str("max_cycles = 50\n").unwrap();
        assert_eq!(
            partial,
            Config {
                max_cycles: 50,
                ..Config::default()
            }
        );
        assert!(matches!(
            Config::from_toml_str("hardcore = true\n"),
            Err(ConfigError::Toml(_))
        ));
        assert!(matches!(
            Config::from_toml_str("n_walkers = 99\n"),
            Err(ConfigError::OutOfRange {
                field: "n_walkers",
                ..
            })
        ));
    }
}

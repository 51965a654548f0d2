//! A plugin's parameters as the host sees them: the table, range checks and
//! `name=value` overrides.

use std::fmt::Write as _;

/// One parameter of a loaded plugin (copied out of its descriptor).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    pub name: String,
    pub default: f64,
    pub min: f64,
    pub max: f64,
    pub min_exclusive: bool,
    pub max_exclusive: bool,
    pub help: String,
}

impl ParamSpec {
    /// Whether `value` is finite and inside the declared range.
    pub fn accepts(&self, value: f64) -> bool {
        let above_min = if self.min_exclusive {
            value > self.min
        } else {
            value >= self.min
        };
        let below_max = if self.max_exclusive {
            value < self.max
        } else {
            value <= self.max
        };
        value.is_finite() && above_min && below_max
    }

    /// `(0, 1)`, `(0, 10]`, ...
    pub fn range_text(&self) -> String {
        let open = if self.min_exclusive { '(' } else { '[' };
        let close = if self.max_exclusive { ')' } else { ']' };
        format!("{open}{}, {}{close}", self.min, self.max)
    }

    /// The smallest and largest accepted values: the bounds themselves when
    /// inclusive, otherwise a step of 1e-6 of the range inside them.
    pub fn extremes(&self) -> (f64, f64) {
        let step = (self.max - self.min).abs() * 1e-6;
        let lo = if self.min_exclusive {
            self.min + step.max(f64::MIN_POSITIVE)
        } else {
            self.min
        };
        let hi = if self.max_exclusive {
            self.max - step.max(f64::MIN_POSITIVE)
        } else {
            self.max
        };
        (lo, hi)
    }
}

/// A parameter problem; every message ends with the plugin's parameter table.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    #[error("plugin {plugin} has no parameter named {name:?}; use one of:\n{table}")]
    Unknown {
        plugin: String,
        name: String,
        table: String,
    },
    #[error(
        "plugin {plugin}: parameter {name} = {value} is outside its range {range}; pick a value in range:\n{table}"
    )]
    OutOfRange {
        plugin: String,
        name: String,
        value: f64,
        range: String,
        table: String,
    },
    #[error("plugin {plugin}: parameter {name} is given twice; give each at most once:\n{table}")]
    Duplicate {
        plugin: String,
        name: String,
        table: String,
    },
    #[error(
        "plugin {plugin} takes {expected} parameter values, got {got} (resolve them with Objective::resolve_params):\n{table}"
    )]
    WrongCount {
        plugin: String,
        expected: usize,
        got: usize,
        table: String,
    },
    #[error("parameter override {text:?} is not of the form name=value (for example eps=0.1)")]
    Syntax { text: String },
}

/// The parameter table for messages and `host objective check`.
pub fn table_text(params: &[ParamSpec]) -> String {
    if params.is_empty() {
        return "  (this plugin has no parameters)".to_owned();
    }
    let width = params.iter().map(|p| p.name.len()).max().unwrap_or(0);
    let mut out = String::new();
    for p in params {
        let _ = writeln!(
            out,
            "  {:width$}  default {:<8} range {:<10} {}",
            p.name,
            p.default,
            p.range_text(),
            p.help
        );
    }
    out.truncate(out.trim_end().len());
    out
}

/// Parses `name=value` (as given to `--param`).
pub fn parse_override(text: &str) -> Result<(String, f64), ParamError> {
    let syntax = || ParamError::Syntax {
        text: text.to_owned(),
    };
    let (name, value) = text.split_once('=').ok_or_else(syntax)?;
    let name = name.trim();
    let value: f64 = value.trim().parse().map_err(|_| syntax())?;
    if name.is_empty() {
        return Err(syntax());
    }
    Ok((name.to_owned(), value))
}

/// Defaults overridden by `overrides`, in table order.
pub(crate) fn resolve(
    plugin: &str,
    params: &[ParamSpec],
    overrides: &[(String, f64)],
) -> Result<Vec<f64>, ParamError> {
    let mut values: Vec<f64> = params.iter().map(|p| p.default).collect();
    let mut seen = vec![false; params.len()];
    for (name, value) in overrides {
        let index =
            params
                .iter()
                .position(|p| &p.name == name)
                .ok_or_else(|| ParamError::Unknown {
                    plugin: plugin.to_owned(),
                    name: name.clone(),
                    table: table_text(params),
                })?;
        if std::mem::replace(&mut seen[index], true) {
            return Err(ParamError::Duplicate {
                plugin: plugin.to_owned(),
                name: name.clone(),
                table: table_text(params),
            });
        }
        values[index] = *value;
    }
    check_values(plugin, params, &values)?;
    Ok(values)
}

/// Checks a full value array against the table.
pub(crate) fn check_values(
    plugin: &str,
    params: &[ParamSpec],
    values: &[f64],
) -> Result<(), ParamError> {
    if values.len() != params.len() {
        return Err(ParamError::WrongCount {
            plugin: plugin.to_owned(),
            expected: params.len(),
            got: values.len(),
            table: table_text(params),
        });
    }
    for (spec, &value) in params.iter().zip(values) {
        if !spec.accepts(value) {
            return Err(ParamError::OutOfRange {
                plugin: plugin.to_owned(),
                name: spec.name.clone(),
                value,
                range: spec.range_text(),
                table: table_text(params),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eps() -> ParamSpec {
        ParamSpec {
            name: "eps".into(),
            default: 0.2,
            min: 0.0,
            max: 1.0,
            min_exclusive: true,
            max_exclusive: true,
            help: "clip range".into(),
        }
    }

    #[test]
    fn open_bounds_are_refused() {
        let p = eps();
        assert!(p.accepts(0.5) && !p.accepts(0.0) && !p.accepts(1.0) && !p.accepts(f64::NAN));
        let (lo, hi) = p.extremes();
        assert!(p.accepts(lo) && p.accepts(hi) && lo < 1e-5 && hi > 1.0 - 1e-5);
    }

    #[test]
    fn overrides_resolve_and_errors_carry_the_table() {
        let params = [eps()];
        assert_eq!(
            resolve("x", &params, &[("eps".into(), 0.1)]).unwrap(),
            vec![0.1]
        );
        let err = resolve("x", &params, &[("epsilon".into(), 0.1)])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("no parameter named \"epsilon\"") && err.contains("(0, 1)"),
            "{err}"
        );
        let err = resolve("x", &params, &[("eps".into(), 1.0)])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("outside its range (0, 1)") && err.contains("clip range"),
            "{err}"
        );
        assert!(parse_override("eps=0.3").is_ok() && parse_override("eps").is_err());
    }
}

//! Why a training step stopped: one type for the rollout, the update and the
//! objective's calls, so the trainer tells a non-finite number (save the
//! last good state, then stop) from any other failure with one `match`.

use std::fmt;

#[derive(Debug)]
pub enum StepError {
    /// A NaN or an infinity in the ratios, the objective's outputs, a loss
    /// term or the gradient.
    NonFinite {
        /// Where, e.g. "value loss" or the plugin's own report.
        what: String,
        /// The update it happened in, once known.
        update: Option<u64>,
    },
    /// Anything else: a plugin failure, a device error.
    Failed(anyhow::Error),
}

impl StepError {
    /// A non-finite value in `what`.
    pub fn non_finite(what: impl Into<String>) -> StepError {
        StepError::NonFinite {
            what: what.into(),
            update: None,
        }
    }

    /// The same error, as one of update `update`.
    pub fn in_update(self, update: u64) -> StepError {
        match self {
            StepError::NonFinite { what, .. } => StepError::NonFinite {
                what,
                update: Some(update),
            },
            failed => failed.context(|| format!("update {update}")),
        }
    }

    /// Adds context to a failure (a non-finite value says where already).
    pub fn context(self, context: impl FnOnce() -> String) -> StepError {
        match self {
            StepError::Failed(e) => StepError::Failed(e.context(context())),
            non_finite => non_finite,
        }
    }
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepError::NonFinite { what, update } => {
                write!(f, "non-finite value in {what}")?;
                if let Some(u) = update {
                    write!(f, " during update {u}")?;
                }
                Ok(())
            }
            StepError::Failed(e) => write!(f, "{e:#}"),
        }
    }
}

impl std::error::Error for StepError {}

impl From<anyhow::Error> for StepError {
    fn from(e: anyhow::Error) -> StepError {
        StepError::Failed(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_where_and_the_update() {
        let e = StepError::non_finite("value loss").in_update(7);
        assert_eq!(
            e.to_string(),
            "non-finite value in value loss during update 7"
        );
        let e = StepError::from(anyhow::anyhow!("plugin failed")).in_update(2);
        assert_eq!(e.to_string(), "update 2: plugin failed");
    }
}

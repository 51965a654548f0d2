//! The update's non-finite checks, one call each. Every check first lets
//! the test hook ([`super::fault_injection`]) replace its quantity (the
//! first sample of a per-sample one), so the end-to-end tests reach each
//! check a healthy run never trips, then refuses a NaN or an infinity with
//! a [`StepError::NonFinite`] naming the quantity (and the sample). In a
//! seed group each check runs inside [`for_seed`], so the hook poisons only
//! the seed it names and the error is that seed's.

use super::error::StepError;
use super::fault_injection;

/// The scalar at the check point `point` (`value_loss`, `entropy`, `loss`,
/// `gradient`), named as the point with spaces (`value loss`).
pub fn quantity(point: &str, x: &mut f64) -> Result<(), StepError> {
    fault_injection::poison(point, x);
    if x.is_finite() {
        Ok(())
    } else {
        Err(StepError::non_finite(point.replace('_', " ")))
    }
}

/// A minibatch's value loss, then its entropy.
pub fn loss_terms(value_loss: &mut f64, entropy: &mut f64) -> Result<(), StepError> {
    quantity("value_loss", value_loss)?;
    quantity("entropy", entropy)
}

/// A minibatch's ratios, before the objective sees them; the error names
/// the first bad sample and its value.
pub fn ratios(ratio: &mut [f32]) -> Result<(), StepError> {
    fault_injection::poison("ratio", &mut ratio[0]);
    match ratio.iter().position(|r| !r.is_finite()) {
        Some(i) => Err(StepError::non_finite(format!(
            "ratio (sample {i} of the minibatch: {})",
            ratio[i]
        ))),
        None => Ok(()),
    }
}

/// What the objective returned for a minibatch (`l`, then `dL/dr`); the
/// error names the first bad sample.
pub fn objective_output(l: &mut [f32], g: &[f32]) -> Result<(), StepError> {
    let n = l.len();
    fault_injection::poison("objective", &mut l[0]);
    match l.iter().chain(g).position(|x| !x.is_finite()) {
        Some(i) => Err(StepError::non_finite(format!(
            "objective output (sample {})",
            i % n
        ))),
        None => Ok(()),
    }
}

/// `check` of seed `seed` of a group: the hook sees that seed's numbers.
pub fn for_seed<T>(
    seed: u64,
    check: impl FnOnce() -> Result<T, StepError>,
) -> Result<T, StepError> {
    fault_injection::enter_seed(seed);
    check()
}

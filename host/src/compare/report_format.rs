//! How the report prints its numbers, shared by the generic report
//! (report.rs) and the paper study's tables and figures (paper_report.rs):
//! the decimals of each column, the form of an interval, the points of a
//! learning curve. Both print the same table columns, so both read them here.

use super::stats::Interval;

/// Points per learning curve.
pub const CURVE_POINTS: usize = 200;

/// Decimals of the length, return and success columns (as the paper prints them).
pub const DIGITS: (usize, usize, usize) = (1, 2, 3);

/// `12.3 [10.1, 14.0]` with `digits` decimals.
pub fn fmt_interval(i: &Interval, digits: usize) -> String {
    format!(
        "{:.d$} [{:.d$}, {:.d$}]",
        i.estimate,
        i.lo,
        i.hi,
        d = digits
    )
}

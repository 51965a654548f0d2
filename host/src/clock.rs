//! Wall-clock dates in the two forms the tools write, by the `time` crate.

use time::OffsetDateTime;
use time::macros::format_description;

fn utc(unix_s: i64) -> OffsetDateTime {
    OffsetDateTime::from_unix_timestamp(unix_s).unwrap_or(OffsetDateTime::UNIX_EPOCH)
}

/// `YYYY-MM-DD HH:MM:SS UTC` for Unix seconds (before 1970 or past year
/// 9999: the epoch).
pub fn format_utc(unix_s: f64) -> String {
    let fmt = format_description!("[year]-[month]-[day] [hour]:[minute]:[second] UTC");
    utc(unix_s.max(0.0) as i64)
        .format(fmt)
        .unwrap_or_else(|_| "1970-01-01 00:00:00 UTC".into())
}

/// `YYYYMMDD-HHMMSS` (UTC) for Unix seconds, the stamp of a run folder name.
pub fn folder_stamp(unix_s: i64) -> String {
    let fmt = format_description!("[year][month][day]-[hour][minute][second]");
    utc(unix_s)
        .format(fmt)
        .unwrap_or_else(|_| "19700101-000000".into())
}

/// Seconds since the Unix epoch, now.
pub fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_forms_by_hand() {
        assert_eq!(format_utc(0.0), "1970-01-01 00:00:00 UTC");
        assert_eq!(format_utc(1_700_000_000.0), "2023-11-14 22:13:20 UTC");
        // 2000-02-29 (a leap day of a century year) and 2026-12-14.
        assert_eq!(folder_stamp(951_782_400 + 3_661), "20000229-010101");
        assert_eq!(folder_stamp(20_801 * 86_400), "20261214-000000");
    }
}

//! What each session of `host compare` did: how many cells ended in it and
//! for how long it ran.
//!
//! Both come from the cells' attempts: an attempt belongs to the session
//! during which it started. A session that ends normally also records its
//! exact wall time in `study.json`; one that is stopped (SIGTERM, a closed
//! terminal, the end of a sitting) never gets to, and a long study is mostly
//! such sessions. A stopped session ran at least until its last attempt
//! ended; time after that (cells still training when it stopped) is not
//! known, so its wall time is a lower bound.

use super::study::{Attempt, Session, Study};

/// One session's account.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionAccount {
    /// Cell attempts that ended (finished or crashed) during the session.
    pub cells_ended: usize,
    /// Wall time: exact for a session that ended normally, a lower bound
    /// (up to its last ended attempt) for a stopped one.
    pub wall_s: f64,
    /// The session was stopped before it could record its end.
    pub stopped: bool,
}

/// The accounts of `study.sessions`, in order.
pub fn session_accounts(study: &Study) -> Vec<SessionAccount> {
    let attempts: Vec<&Attempt> = study.cells.iter().flat_map(|c| &c.attempts).collect();
    accounts_of(&study.sessions, &attempts)
}

fn accounts_of(sessions: &[Session], attempts: &[&Attempt]) -> Vec<SessionAccount> {
    sessions
        .iter()
        .enumerate()
        .map(|(i, session)| {
            let start = session.started_unix;
            let next = sessions
                .get(i + 1)
                .map_or(f64::INFINITY, |s| s.started_unix);
            let ends: Vec<f64> = attempts
                .iter()
                .filter(|a| a.started_unix >= start && a.started_unix < next)
                .filter_map(|a| a.wall_s.map(|w| a.started_unix + w))
                .collect();
            SessionAccount {
                cells_ended: ends.len(),
                wall_s: session
                    .wall_s
                    .unwrap_or_else(|| ends.iter().copied().fold(start, f64::max) - start),
                stopped: session.wall_s.is_none(),
            }
        })
        .collect()
}

/// Total wall time over all sessions (stopped ones counted to their last
/// ended attempt) and the number of stopped sessions.
pub fn total_wall(accounts: &[SessionAccount]) -> (f64, usize) {
    let total = accounts.iter().fold(0.0, |sum, a| sum + a.wall_s);
    (total, accounts.iter().filter(|a| a.stopped).count())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::study::AttemptOutcome;

    fn session(started_unix: f64, wall_s: Option<f64>) -> Session {
        Session {
            command: vec!["host".into(), "compare".into()],
            cwd: "/w".into(),
            started_unix,
            wall_s,
            jobs: 2,
            host_sha256: None,
        }
    }

    fn attempt(started_unix: f64, wall_s: Option<f64>, outcome: AttemptOutcome) -> Attempt {
        Attempt {
            started_unix,
            wall_s,
            outcome,
            exit: None,
            stderr_tail: String::new(),
            command: vec![],
            host: None,
            cpu_model: None,
        }
    }

    #[test]
    fn a_stopped_session_is_counted_from_the_attempts_that_started_in_it() {
        let sessions = [
            session(1000.0, None),
            session(5000.0, Some(300.0)),
            session(6000.0, None),
        ];
        let attempts = [
            // Session 1: two cells ended (the later at 1400 + 900 = 2300,
            // 1300 s after the start), one was still training when it was
            // stopped.
            attempt(1100.0, Some(800.0), AttemptOutcome::Finished),
            attempt(1400.0, Some(900.0), AttemptOutcome::Crashed),
            attempt(2400.0, None, AttemptOutcome::Interrupted),
            // Session 2 ended normally: its recorded wall time is kept.
            attempt(5000.0, Some(300.0), AttemptOutcome::Finished),
            // Session 3: stopped before any cell ended.
            attempt(6000.0, None, AttemptOutcome::Running),
        ];
        let refs: Vec<&Attempt> = attempts.iter().collect();
        let accounts = accounts_of(&sessions, &refs);
        assert_eq!(
            accounts,
            [
                SessionAccount {
                    cells_ended: 2,
                    wall_s: 1300.0,
                    stopped: true
                },
                SessionAccount {
                    cells_ended: 1,
                    wall_s: 300.0,
                    stopped: false
                },
                SessionAccount {
                    cells_ended: 0,
                    wall_s: 0.0,
                    stopped: true
                },
            ]
        );
        let (total, stopped) = total_wall(&accounts);
        assert_eq!((total, stopped), (1600.0, 2));
        // No sessions: zero, printed as 0 rather than the -0 an empty f64 sum gives.
        assert_eq!(format!("{:.0}", total_wall(&[]).0), "0");
    }
}

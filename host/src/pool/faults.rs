//! Counting a pool's lost workers for the run's metrics.

use super::PoolEvent;

/// (crashed, timed out) workers among `events`.
pub fn count(events: &[PoolEvent]) -> (u64, u64) {
    events.iter().fold((0, 0), |(died, hung), e| match e {
        PoolEvent::WorkerDied { .. } => (died + 1, hung),
        PoolEvent::WorkerHung { .. } => (died, hung + 1),
        PoolEvent::WorkerReplaced { .. } => (died, hung),
    })
}

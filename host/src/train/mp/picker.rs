//! Which MP-MAPPO path collects the next batch. `surrogate` takes the path
//! with the best score on the batch just learnt from (the performance
//! difference estimate of which path is now best; ties keep the current
//! path, then go to the lowest index); `round_robin` goes 0, 1, ..., K - 1,
//! 0, ...; `fixed` is path 0 always.

use serde::{Deserialize, Serialize};

/// Which path collects the next batch (`mp.pick`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MpPick {
    /// The path with the best surrogate score on the batch just learnt from.
    Surrogate,
    /// 0, 1, ..., K - 1, 0, ...
    RoundRobin,
    /// Path 0 always (a test fixture and a sanity baseline).
    Fixed,
}

/// The picker's state: a checkpoint holds it, so a resume picks as the
/// uninterrupted run would.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PickerState {
    /// The path that collects the next batch.
    pub current: usize,
    /// Batches each path collected.
    pub counts: Vec<u64>,
    /// Times the collecting path changed from one batch to the next.
    pub switches: u64,
}

/// One pick, as the run directory records it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pick {
    pub collected: usize,
    pub next: usize,
    pub switched: bool,
}

impl PickerState {
    pub fn new(paths: usize) -> PickerState {
        PickerState {
            current: 0,
            counts: vec![0; paths],
            switches: 0,
        }
    }

    /// Books the batch the current path collected and picks the next one
    /// (`scores` per path; only `surrogate` reads them).
    pub fn advance(&mut self, rule: MpPick, scores: &[f64]) -> Pick {
        let collected = self.current;
        let k = self.counts.len();
        self.counts[collected] += 1;
        let next = match rule {
            MpPick::Fixed => 0,
            MpPick::RoundRobin => (collected + 1) % k,
            MpPick::Surrogate => best(scores, collected),
        };
        let switched = next != collected;
        self.switches += u64::from(switched);
        self.current = next;
        Pick {
            collected,
            next,
            switched,
        }
    }
}

/// The argmax of `scores`: `current` where it is among the best, else the
/// lowest best index. A NaN score never wins.
pub fn best(scores: &[f64], current: usize) -> usize {
    let top = scores
        .iter()
        .copied()
        .filter(|s| !s.is_nan())
        .fold(f64::NEG_INFINITY, f64::max);
    if scores.get(current) == Some(&top) {
        return current;
    }
    scores.iter().position(|&s| s == top).unwrap_or(current)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_keep_the_current_path_then_the_lowest_index() {
        assert_eq!(best(&[1.0, 2.0, 2.0], 2), 2);
        assert_eq!(best(&[1.0, 2.0, 2.0], 0), 1);
        assert_eq!(best(&[3.0, 3.0], 1), 1);
        assert_eq!(best(&[3.0, 3.0], 0), 0);
        assert_eq!(best(&[f64::NAN, 0.5], 0), 1);
        assert_eq!(best(&[-1.0, -2.0, 5.0], 0), 2);
    }

    #[test]
    fn round_robin_goes_0_1_0_1_and_counts_switches() {
        let mut p = PickerState::new(2);
        let picks: Vec<usize> = (0..4)
            .map(|_| p.advance(MpPick::RoundRobin, &[0.0, 0.0]).collected)
            .collect();
        assert_eq!(picks, [0, 1, 0, 1]);
        assert_eq!(p.counts, [2, 2]);
        assert_eq!(p.switches, 4);
    }

    #[test]
    fn fixed_stays_on_path_0_and_surrogate_follows_the_scores() {
        let mut p = PickerState::new(3);
        assert_eq!(p.advance(MpPick::Fixed, &[0.0, 9.0, 1.0]).next, 0);
        let pick = p.advance(MpPick::Surrogate, &[0.0, 9.0, 1.0]);
        assert_eq!((pick.collected, pick.next, pick.switched), (0, 1, true));
        let pick = p.advance(MpPick::Surrogate, &[9.0, 9.0, 1.0]);
        assert_eq!((pick.collected, pick.next, pick.switched), (1, 1, false));
        assert_eq!((p.counts.clone(), p.switches), (vec![2, 1, 0], 1));
    }
}

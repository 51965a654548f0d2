//! What a policy acts in: a discrete set of actions (a categorical head over
//! its logits) or a box of continuous ones (a diagonal Gaussian head,
//! [`super::gaussian`]), and the actions a rollout records in either.
//!
//! The objective plugins never see the action space: they get ratios
//! r = exp(logp_new - logp_old) and advantages, whatever distribution the
//! log-probabilities come from.

use std::ops::Range;

use anyhow::{anyhow, bail};
use rand_pcg::Pcg64;

use burn::tensor::Tensor;

use super::categorical;
use super::gaussian::{self, ActionBounds};
use crate::vecenv::AnnouncedActions;

/// The action space of one agent.
#[derive(Clone, Debug, PartialEq)]
pub enum ActionSpace {
    /// One of `n` actions (discrete Pistonball: down, hold, up).
    Discrete { n: usize },
    /// A vector in a box, one Gaussian dimension per coordinate.
    Continuous(ActionBounds),
}

impl ActionSpace {
    /// Pistonball's: 3 discrete actions, or one value in [-1, 1].
    pub fn pistonball(continuous: bool) -> ActionSpace {
        if continuous {
            ActionSpace::Continuous(
                ActionBounds::new(vec![-1.0], vec![1.0]).expect("[-1, 1] is a box"),
            )
        } else {
            ActionSpace::Discrete { n: 3 }
        }
    }

    /// The space environments announce as `actions`.
    pub fn of_announced(actions: &AnnouncedActions) -> anyhow::Result<ActionSpace> {
        Ok(match actions {
            AnnouncedActions::Discrete { n } => ActionSpace::Discrete { n: *n },
            AnnouncedActions::Continuous { low, high } => {
                ActionSpace::Continuous(ActionBounds::new(low.clone(), high.clone())?)
            }
        })
    }

    /// This space as the wire announces one (and writes it in errors).
    pub fn announced(&self) -> AnnouncedActions {
        match self {
            ActionSpace::Discrete { n } => AnnouncedActions::Discrete { n: *n },
            ActionSpace::Continuous(b) => AnnouncedActions::Continuous {
                low: b.low().to_vec(),
                high: b.high().to_vec(),
            },
        }
    }

    /// Outputs of the actor head: the logits, or the Gaussian's means.
    pub fn head_outputs(&self) -> usize {
        match self {
            ActionSpace::Discrete { n } => *n,
            ActionSpace::Continuous(b) => b.dim(),
        }
    }

    pub fn is_continuous(&self) -> bool {
        matches!(self, ActionSpace::Continuous(_))
    }

    /// Actions of this space with no samples yet, room for `n`.
    pub fn actions_with_capacity(&self, n: usize) -> Actions {
        match self {
            ActionSpace::Discrete { .. } => Actions::Discrete(Vec::with_capacity(n)),
            ActionSpace::Continuous(b) => Actions::Continuous {
                values: Vec::with_capacity(n * b.dim()),
                dim: b.dim(),
            },
        }
    }
}

/// The actions of a rollout or a minibatch, one per sample: indices, or the
/// Gaussian's draws (unclipped: what the policy's log-probability is of),
/// `dim` floats per sample, sample-major.
#[derive(Clone, Debug, PartialEq)]
pub enum Actions {
    Discrete(Vec<i64>),
    Continuous { values: Vec<f32>, dim: usize },
}

impl Actions {
    /// Samples held.
    pub fn len(&self) -> usize {
        match self {
            Actions::Discrete(a) => a.len(),
            Actions::Continuous { values, dim } => values.len() / (*dim).max(1),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The indices, for the learners that handle discrete actions only.
    pub fn discrete(&self) -> Option<&[i64]> {
        match self {
            Actions::Discrete(a) => Some(a),
            Actions::Continuous { .. } => None,
        }
    }

    /// The samples `idx`, in that order.
    pub fn pick(&self, idx: &[usize]) -> Actions {
        match self {
            Actions::Discrete(a) => Actions::Discrete(idx.iter().map(|&i| a[i]).collect()),
            Actions::Continuous { values, dim } => Actions::Continuous {
                values: idx
                    .iter()
                    .flat_map(|&i| &values[i * dim..(i + 1) * dim])
                    .copied()
                    .collect(),
                dim: *dim,
            },
        }
    }

    /// Keeps the first `n` samples.
    pub fn truncate(&mut self, n: usize) {
        match self {
            Actions::Discrete(a) => a.truncate(n),
            Actions::Continuous { values, dim } => values.truncate(n * *dim),
        }
    }
}

/// A policy's head on the host, for choosing actions from the actor's
/// outputs (the rollout's and the evaluation's inference).
pub struct ActionHead {
    space: ActionSpace,
    /// The Gaussian's log standard deviations (empty for a categorical
    /// head): a parameter, read once per rollout since no update runs
    /// during one.
    log_std: Vec<f32>,
}

impl ActionHead {
    /// The head acting in `space` of a network whose Gaussian head has
    /// these log standard deviations (`ActorCritic::log_std`; None for a
    /// categorical head); refuses a head of the other kind or size.
    pub fn of(log_std: Option<Tensor<1>>, space: &ActionSpace) -> anyhow::Result<ActionHead> {
        let gaussian = log_std.is_some();
        let log_std = match log_std {
            Some(t) => t
                .into_data()
                .convert::<f32>()
                .try_into_vec::<f32>()
                .map_err(|e| anyhow!("reading the log standard deviations: {e:?}"))?,
            None => Vec::new(),
        };
        match space {
            ActionSpace::Discrete { .. } => {
                if gaussian {
                    bail!("a Gaussian policy cannot act in a discrete action space");
                }
            }
            ActionSpace::Continuous(bounds) => {
                if log_std.len() != bounds.dim() {
                    bail!(
                        "the policy acts in {} continuous dimensions, the environment's box has {}",
                        log_std.len(),
                        bounds.dim()
                    );
                }
            }
        }
        Ok(ActionHead {
            space: space.clone(),
            log_std,
        })
    }

    /// The actor's outputs per agent.
    pub fn outputs(&self) -> usize {
        self.space.head_outputs()
    }

    /// The environment's floats for the recorded actions `samples` (of
    /// this head's space), appended to `out`: an index as a float, or the
    /// draw clipped to the box, as [`ActionHead::choose`] sent them.
    pub fn executed(&self, actions: &Actions, samples: Range<usize>, out: &mut Vec<f32>) {
        match (&self.space, actions) {
            (ActionSpace::Discrete { .. }, Actions::Discrete(chosen)) => {
                out.extend(chosen[samples].iter().map(|&a| a as f32))
            }
            (ActionSpace::Continuous(bounds), Actions::Continuous { values, dim }) => {
                for i in samples {
                    out.extend(bounds.clip(&values[i * dim..(i + 1) * dim]));
                }
            }
            _ => unreachable!("internal: recorded actions of another action space"),
        }
    }

    /// One agent's action from its row of actor outputs: a draw (or, when
    /// `greedy`, the most likely action: the mode, or the Gaussian's mean).
    /// Appends what the environment executes to `env_actions` (an index
    /// as a float, or the draw clipped to the box) and, when given, what
    /// the update learns from to `recorded` (the index, or the unclipped
    /// draw); returns the log-probability of the recorded action.
    pub fn choose(
        &self,
        row: &[f32],
        greedy: bool,
        rng: &mut Pcg64,
        env_actions: &mut Vec<f32>,
        recorded: Option<&mut Actions>,
    ) -> f64 {
        match &self.space {
            ActionSpace::Discrete { .. } => {
                let (a, logp) = categorical::choose(row, greedy, rng);
                env_actions.push(a as f32);
                match recorded {
                    Some(Actions::Discrete(chosen)) => chosen.push(a as i64),
                    Some(other) => unreachable!("internal: a discrete choice into {other:?}"),
                    None => {}
                }
                logp
            }
            ActionSpace::Continuous(bounds) => {
                let act = gaussian::act(row, &self.log_std, bounds, greedy, rng);
                env_actions.extend_from_slice(&act.executed);
                match recorded {
                    Some(Actions::Continuous { values, .. }) => {
                        values.extend_from_slice(&act.sampled)
                    }
                    Some(other) => unreachable!("internal: a continuous choice into {other:?}"),
                    None => {}
                }
                act.logp
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picking_and_truncating_keep_each_samples_floats_together() {
        let cont = Actions::Continuous {
            values: vec![0.0, 0.5, 1.0, 1.5, 2.0, 2.5],
            dim: 2,
        };
        assert_eq!(cont.len(), 3);
        assert_eq!(
            cont.pick(&[2, 0]),
            Actions::Continuous {
                values: vec![2.0, 2.5, 0.0, 0.5],
                dim: 2
            }
        );
        let mut cut = cont.clone();
        cut.truncate(1);
        assert_eq!(cut.len(), 1);

        let disc = Actions::Discrete(vec![2, 0, 1]);
        assert_eq!(disc.pick(&[1, 2]), Actions::Discrete(vec![0, 1]));
        assert_eq!(disc.discrete(), Some(&[2, 0, 1][..]));
        assert_eq!(cont.discrete(), None);
    }

    #[test]
    fn pistonballs_spaces() {
        assert_eq!(ActionSpace::pistonball(false).head_outputs(), 3);
        let c = ActionSpace::pistonball(true);
        assert!(c.is_continuous());
        assert_eq!(c.head_outputs(), 1);
        assert_eq!(c.actions_with_capacity(4).len(), 0);
    }
}

//! Adam over the flat parameter array, step for step burn's `Adam` (the
//! same update, in the same f32 operations), and its state moved in and out
//! of burn's optimiser record so that checkpoints, `--resume` and the burn
//! learner read it as their own.

use burn::optim::ModuleOptimizer;

use super::kernels::adam_step;
use crate::train::model::ActorCritic;
use crate::train::optim_record::{self, Moments, param_ids};

/// Adam's state for every parameter, laid out as the flat parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatAdam {
    pub beta_1: f32,
    pub beta_2: f32,
    pub epsilon: f32,
    /// Steps taken (burn keeps one count per parameter; they are always equal).
    pub time: usize,
    pub moment_1: Vec<f32>,
    pub moment_2: Vec<f32>,
    /// burn's module path of each parameter, carried through (see
    /// [`Moments::paths`]).
    paths: Vec<Option<String>>,
}

/// burn's Adam defaults, which the trainer keeps but for epsilon.
const BETA_1: f32 = 0.9;
const BETA_2: f32 = 0.999;

impl FlatAdam {
    /// The state of `optim` for `model`'s parameters (fresh if it has not
    /// stepped), for `len` flat parameters.
    pub fn from_burn(
        optim: &ModuleOptimizer,
        model: &ActorCritic,
        epsilon: f32,
        len: usize,
    ) -> anyhow::Result<FlatAdam> {
        let mut adam = FlatAdam {
            beta_1: BETA_1,
            beta_2: BETA_2,
            epsilon,
            time: 0,
            moment_1: vec![0.0; len],
            moment_2: vec![0.0; len],
            paths: Vec::new(),
        };
        if let Some(m) = optim_record::read_moments(optim, &param_ids(model))? {
            anyhow::ensure!(
                m.moment_1.len() == len && m.moment_2.len() == len,
                "internal: the optimiser's state has {} elements for {len} parameters",
                m.moment_1.len()
            );
            adam.time = m.time;
            adam.moment_1 = m.moment_1;
            adam.moment_2 = m.moment_2;
            adam.paths = m.paths;
        }
        Ok(adam)
    }

    /// burn's optimiser holding this state for `model`'s parameters;
    /// `fresh` is a new optimiser of the run's configuration.
    pub fn to_burn(
        &self,
        model: &ActorCritic,
        fresh: ModuleOptimizer,
    ) -> anyhow::Result<ModuleOptimizer> {
        if self.time == 0 {
            return Ok(fresh);
        }
        optim_record::write_moments(
            &param_ids(model),
            Moments {
                time: self.time,
                moment_1: self.moment_1.clone(),
                moment_2: self.moment_2.clone(),
                paths: self.paths.clone(),
            },
            fresh,
        )
    }

    /// One Adam step of `params` along `grads` with learning rate `lr`.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32], lr: f64) {
        self.time += 1;
        let t = i32::try_from(self.time).unwrap_or(i32::MAX);
        let (b1, b2) = (self.beta_1, self.beta_2);
        let bias_correction2_sqrt = (1.0 - b2.powi(t)).sqrt();
        let combined = bias_correction2_sqrt / (1.0 - b1.powi(t));
        let eps = self.epsilon * bias_correction2_sqrt;
        adam_step(
            params,
            grads,
            (&mut self.moment_1, &mut self.moment_2),
            (b1, b2),
            (combined, eps, lr as f32),
        );
    }
}

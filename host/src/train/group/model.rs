//! S seeds' MLPs as one network whose parameters carry a leading seed axis:
//! a linear layer is one batched matmul `[S, n, d_in] x [S, d_in, d_out]`,
//! so a minibatch step of the whole group costs about as many framework
//! operations as one seed's (the per-operation overhead dominates at the
//! paper's sizes). Seed s's slice of every parameter only ever meets seed
//! s's samples, so its gradient is exactly the gradient of seed s's loss.
//!
//! The per-seed networks stay the record ([`stack`] builds a group from
//! them, [`unstack`] writes the group's values back under the seeds' own
//! parameter ids), so checkpoints, `--resume` and `host eval` see plain
//! single-seed runs.

use anyhow::bail;
use burn::module::{Module, Param, ParamId};
use burn::nn::Linear;
use burn::tensor::Tensor;

use crate::train::config::{TanhImpl, Torso};
use crate::train::model::{ActorCritic, Mlp, Towers, split_towers};

/// A linear layer per seed: `weight` `[S, d_in, d_out]`, `bias` `[S, 1, d_out]`.
#[derive(Module, Debug)]
pub struct GroupLinear {
    weight: Param<Tensor<3>>,
    bias: Param<Tensor<3>>,
}

impl GroupLinear {
    fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        x.matmul(self.weight.val()) + self.bias.val()
    }

    fn stack(layers: &[&Linear]) -> anyhow::Result<GroupLinear> {
        let mut weights = Vec::with_capacity(layers.len());
        let mut biases = Vec::with_capacity(layers.len());
        for l in layers {
            let Some(bias) = &l.bias else {
                bail!("internal: a trainer layer without a bias");
            };
            weights.push(l.weight.val().detach());
            let b = bias.val().detach();
            let d = b.dims()[0];
            biases.push(b.reshape([1, d]).detach());
        }
        Ok(GroupLinear {
            weight: Param::from_tensor(Tensor::stack::<3>(weights, 0).detach()),
            bias: Param::from_tensor(Tensor::stack::<3>(biases, 0).detach()),
        })
    }

    /// Seed `s`'s layer, under the parameter ids of `own`.
    fn seed(&self, s: usize, own: &Linear) -> Linear {
        let [_, d_in, d_out] = self.weight.dims();
        let w = self
            .weight
            .val()
            .detach()
            .narrow(0, s, 1)
            .reshape([d_in, d_out])
            .detach();
        let b = self
            .bias
            .val()
            .detach()
            .narrow(0, s, 1)
            .reshape([d_out])
            .detach();
        let mut layer = own.clone();
        layer.weight = with_id(Param::from_tensor(w), own.weight.id);
        layer.bias = own
            .bias
            .as_ref()
            .map(|ob| with_id(Param::from_tensor(b), ob.id));
        layer
    }
}

fn with_id<const D: usize>(mut p: Param<Tensor<D>>, id: ParamId) -> Param<Tensor<D>> {
    p.id = id;
    p
}

/// [`Mlp`] with a leading seed axis on every parameter, in the same layer order.
#[derive(Module, Debug)]
pub struct GroupMlp {
    actor: Vec<GroupLinear>,
    actor_head: GroupLinear,
    critic: Vec<GroupLinear>,
    critic_head: GroupLinear,
    #[module(skip)]
    tanh: TanhImpl,
    #[module(skip)]
    torso: Torso,
}

impl GroupMlp {
    /// `obs` `[S, n, obs_len]`; returns logits `[S, n, 3]` and values `[S, n]`.
    pub fn forward(&self, obs: Tensor<3>) -> (Tensor<3>, Tensor<2>) {
        let [s, n, _] = obs.dims();
        let (logits, value) = self.towers().forward(obs, self.tanh, GroupLinear::forward);
        (logits, value.reshape([s, n]))
    }

    fn towers(&self) -> Towers<'_, GroupLinear> {
        Towers {
            actor: &self.actor,
            actor_head: &self.actor_head,
            critic: &self.critic,
            critic_head: &self.critic_head,
            torso: self.torso,
        }
    }

    /// Seeds in the group.
    pub fn seeds(&self) -> usize {
        self.actor_head.weight.dims()[0]
    }
}

fn mlp(model: &ActorCritic) -> anyhow::Result<&Mlp> {
    match model {
        ActorCritic::Mlp(m) => Ok(m),
        ActorCritic::Cnn(_) => bail!(
            "seed groups train the MLP only (model.kind = mlp, env.obs_mode = vector): train CNN seeds one per process"
        ),
    }
}

/// The group of `models` (seed order), on their device; the networks must
/// share one shape.
pub fn stack(models: &[&ActorCritic]) -> anyhow::Result<GroupMlp> {
    let mlps = models
        .iter()
        .map(|m| mlp(m))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let Some(first) = mlps.first() else {
        bail!("internal: an empty seed group");
    };
    let shapes =
        |m: &Mlp| -> Vec<[usize; 2]> { m.layers().iter().map(|l| l.weight.dims()).collect() };
    if mlps.iter().any(|m| shapes(m) != shapes(first)) {
        bail!("internal: the networks of a seed group differ in shape");
    }
    let n_layers = first.layers().len();
    let mut group = Vec::with_capacity(n_layers);
    for i in 0..n_layers {
        let layers: Vec<&Linear> = mlps.iter().map(|m| m.layers()[i]).collect();
        group.push(GroupLinear::stack(&layers)?);
    }
    let (actor, actor_head, critic, critic_head) =
        split_towers(group, first.depth(), first.torso());
    Ok(GroupMlp {
        actor,
        actor_head,
        critic,
        critic_head,
        tanh: first.tanh_impl(),
        torso: first.torso(),
    })
}

/// The seeds' networks with the group's values; `own` (seed order) gives
/// each its structure and parameter ids.
pub fn unstack(group: &GroupMlp, own: &[&ActorCritic]) -> anyhow::Result<Vec<ActorCritic>> {
    let layers = group.towers().layers();
    own.iter()
        .enumerate()
        .map(|(s, model)| {
            let m = mlp(model)?;
            let seeds: Vec<Linear> = m
                .layers()
                .iter()
                .zip(&layers)
                .map(|(l, g)| g.seed(s, l))
                .collect();
            Ok(ActorCritic::Mlp(m.with_layers(seeds)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::config::{ModelKind, TrainConfig};
    use crate::train::optim_record::param_ids;
    use burn::tensor::{Device, TensorData};
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    fn net(seed: u64, dev: &Device) -> ActorCritic {
        let cfg = TrainConfig::default().model;
        ActorCritic::new(
            ModelKind::Mlp,
            &cfg,
            15,
            &mut Pcg64::seed_from_u64(seed),
            dev,
        )
    }

    fn host(t: Tensor<2>) -> Vec<f32> {
        t.into_data().try_into_vec::<f32>().unwrap()
    }

    #[test]
    fn group_forward_is_each_seeds_forward() {
        let dev = Device::flex();
        let nets: Vec<ActorCritic> = (0..3).map(|s| net(s, &dev)).collect();
        let refs: Vec<&ActorCritic> = nets.iter().collect();
        let group = stack(&refs).unwrap();
        assert_eq!(group.seeds(), 3);
        let n = 5;
        let xs: Vec<f32> = (0..3 * n * 15).map(|i| (i as f32 * 0.37).sin()).collect();
        let obs = Tensor::<3>::from_data(TensorData::new(xs.clone(), [3, n, 15]), &dev);
        let (logits, values) = group.forward(obs);
        for (s, net) in nets.iter().enumerate() {
            let own = Tensor::<2>::from_data(
                TensorData::new(xs[s * n * 15..(s + 1) * n * 15].to_vec(), [n, 15]),
                &dev,
            );
            let (l1, v1) = net.forward(own);
            let lg = host(logits.clone().narrow(0, s, 1).reshape([n, 3]));
            let vg = host(values.clone().narrow(0, s, 1));
            for (a, b) in host(l1).iter().zip(&lg) {
                assert!((a - b).abs() <= 1e-6, "seed {s} logits {a} vs {b}");
            }
            let v1 = v1.into_data().try_into_vec::<f32>().unwrap();
            for (a, b) in v1.iter().zip(&vg) {
                assert!((a - b).abs() <= 1e-6, "seed {s} values {a} vs {b}");
            }
        }
    }

    #[test]
    fn unstack_gives_back_the_seeds_networks_and_ids() {
        let dev = Device::flex();
        let nets: Vec<ActorCritic> = (0..2).map(|s| net(s, &dev)).collect();
        let refs: Vec<&ActorCritic> = nets.iter().collect();
        let group = stack(&refs).unwrap();
        let back = unstack(&group, &refs).unwrap();
        for (a, b) in nets.iter().zip(&back) {
            assert_eq!(param_ids(a), param_ids(b));
            let obs = Tensor::<2>::from_data(TensorData::new(vec![0.3f32; 15], [1, 15]), &dev);
            assert_eq!(host(a.forward(obs.clone()).0), host(b.forward(obs).0));
        }
    }
}

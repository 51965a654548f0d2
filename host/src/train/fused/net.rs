//! The MLP actor-critic as flat arrays: every parameter of the burn network
//! in one `Vec<f32>` (burn's visiting order), its forward pass, and its
//! backward pass written out layer by layer.

use anyhow::{anyhow, bail};
use burn::module::Param;
use burn::nn::Linear;
use burn::tensor::{Tensor, TensorData};

use super::kernels::{Mat, add_column_sums, fill_rows, matmul, tanh_in_place, through_tanh};
use crate::train::config::Torso;
use crate::train::model::{ActorCritic, Mlp};

/// Where one linear layer's parameters sit in the flat arrays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerAt {
    pub d_in: usize,
    pub d_out: usize,
    /// Offset of the weight, `[d_in, d_out]` row-major (y = x W, as burn).
    pub weight: usize,
    /// Offset of the bias, `[d_out]`.
    pub bias: usize,
}

impl LayerAt {
    fn w<'a>(&self, p: &'a [f32]) -> &'a [f32] {
        &p[self.weight..self.weight + self.d_in * self.d_out]
    }
    fn b<'a>(&self, p: &'a [f32]) -> &'a [f32] {
        &p[self.bias..self.bias + self.d_out]
    }
}

/// One tower: its tanh torso layers, then its linear head (a shared
/// torso's critic tower is its head alone).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tower {
    pub layers: Vec<LayerAt>,
}

impl Tower {
    fn torso(&self) -> &[LayerAt] {
        &self.layers[..self.layers.len() - 1]
    }
    fn head(&self) -> &LayerAt {
        &self.layers[self.layers.len() - 1]
    }
}

/// An MLP's parameters, flat, with the layout of its two towers.
#[derive(Clone, Debug)]
pub struct FlatMlp {
    pub params: Vec<f32>,
    pub actor: Tower,
    pub critic: Tower,
    /// `Shared`: the critic head reads the actor torso's output.
    pub torso: Torso,
}

/// Activations kept from a forward pass for the backward one, and the
/// backward pass's scratch, reused from minibatch to minibatch.
#[derive(Default)]
pub struct Workspace {
    /// Per tower, each torso layer's output (after tanh), `[n, d_out]`.
    hidden: [Vec<Vec<f32>>; 2],
    /// Per tower, the head's output: logits `[n, A]`, values `[n, 1]`.
    pub out: [Vec<f32>; 2],
    /// Gradients w.r.t. a layer's output and input.
    d_out: Vec<f32>,
    d_in: Vec<f32>,
    /// A shared torso: the critic head's gradient w.r.t. the torso's output.
    d_shared: Vec<f32>,
}

impl FlatMlp {
    /// The parameters of `model`'s MLP (the fused learner is for the MLP only).
    pub fn from_model(model: &ActorCritic) -> anyhow::Result<FlatMlp> {
        let ActorCritic::Mlp(mlp) = model else {
            bail!(
                "the fused learner (model.learner = \"fused\") trains the MLP only; \
                 use model.learner = \"burn\" for the CNN"
            );
        };
        let depth = mlp.depth();
        let mut params = Vec::new();
        let mut at = Vec::new();
        for layer in mlp.layers() {
            let [d_in, d_out] = layer.weight.dims();
            let weight = params.len();
            params.extend(read(layer.weight.val(), "a weight")?);
            let bias = params.len();
            match &layer.bias {
                Some(b) => params.extend(read(b.val(), "a bias")?),
                None => bail!("internal: a trainer layer without a bias"),
            }
            at.push(LayerAt {
                d_in,
                d_out,
                weight,
                bias,
            });
        }
        let critic = at.split_off(depth + 1);
        Ok(FlatMlp {
            params,
            actor: Tower { layers: at },
            critic: Tower { layers: critic },
            torso: mlp.torso(),
        })
    }

    /// `model` with these parameter values, under its own parameter ids
    /// (so its optimiser state and checkpoints stay attached).
    pub fn write_into(&self, model: &ActorCritic) -> anyhow::Result<ActorCritic> {
        let ActorCritic::Mlp(mlp) = model else {
            bail!("internal: the fused learner met a CNN");
        };
        let layers: Vec<Linear> = mlp
            .layers()
            .into_iter()
            .zip(self.actor.layers.iter().chain(&self.critic.layers))
            .map(|(own, at)| {
                let mut layer = own.clone();
                let w = at.w(&self.params).to_vec();
                layer.weight = own.weight.clone().map(|t| {
                    Tensor::from_data(TensorData::new(w, [at.d_in, at.d_out]), &t.device())
                        .require_grad()
                });
                let b = at.b(&self.params).to_vec();
                layer.bias = own.bias.clone().map(|p: Param<Tensor<1>>| {
                    p.map(|t| {
                        Tensor::from_data(TensorData::new(b, [at.d_out]), &t.device())
                            .require_grad()
                    })
                });
                layer
            })
            .collect();
        Ok(ActorCritic::Mlp(Mlp::with_layers(mlp, layers)))
    }

    /// Number of actions (the actor head's width).
    pub fn n_actions(&self) -> usize {
        self.actor.head().d_out
    }

    /// Input width.
    pub fn obs_len(&self) -> usize {
        self.actor.layers[0].d_in
    }

    /// The forward pass on `n` rows of `obs`: logits in `ws.out[0]`
    /// (`[n, A]`), values in `ws.out[1]` (`[n]`); keeps the activations
    /// for [`FlatMlp::backward`].
    pub fn forward(&self, obs: &[f32], n: usize, ws: &mut Workspace) {
        self.tower_forward(0, obs, n, ws);
        match self.torso {
            Torso::Separate => self.tower_forward(1, obs, n, ws),
            Torso::Shared => {
                let Workspace { hidden, out, .. } = ws;
                let h = hidden[0].last().map_or(obs, Vec::as_slice);
                linear(&self.params, self.critic.head(), h, n, &mut out[1]);
            }
        }
    }

    fn tower(&self, t: usize) -> &Tower {
        if t == 0 { &self.actor } else { &self.critic }
    }

    /// Tower `t`'s (0 actor, 1 critic) torso and head on `obs`.
    fn tower_forward(&self, t: usize, obs: &[f32], n: usize, ws: &mut Workspace) {
        let tower = self.tower(t);
        let hidden = &mut ws.hidden[t];
        hidden.resize_with(tower.torso().len(), Vec::new);
        for (l, layer) in tower.torso().iter().enumerate() {
            let (before, rest) = hidden.split_at_mut(l);
            let input = if l == 0 { obs } else { &before[l - 1] };
            let out = &mut rest[0];
            linear(&self.params, layer, input, n, out);
            tanh_in_place(out);
        }
        let input = hidden.last().map_or(obs, Vec::as_slice);
        linear(&self.params, tower.head(), input, n, &mut ws.out[t]);
    }

    /// Adds to `grads` (laid out as `params`) the gradient of a loss whose
    /// gradients w.r.t. the logits and the values are `d_logits` (`[n, A]`)
    /// and `d_values` (`[n]`), for the forward pass last run on `obs`. A
    /// shared torso takes the sum of both heads' gradients w.r.t. its
    /// output.
    pub fn backward(
        &self,
        obs: &[f32],
        n: usize,
        d_heads: [&[f32]; 2],
        ws: &mut Workspace,
        grads: &mut [f32],
    ) {
        match self.torso {
            Torso::Separate => {
                for (t, d_head) in d_heads.into_iter().enumerate() {
                    self.seed_head_grad(t, n, d_head, ws);
                    self.tower_backward(t, obs, n, false, ws, grads);
                }
            }
            Torso::Shared => {
                // The critic head first; its input is the torso's output.
                let head = self.critic.head();
                let Workspace {
                    hidden, d_shared, ..
                } = ws;
                let h = hidden[0].last().map_or(obs, Vec::as_slice);
                let dv = &d_heads[1][..n * head.d_out];
                layer_weight_grads(head, h, n, dv, grads);
                d_shared.resize(n * head.d_in, 0.0);
                layer_input_grad(&self.params, head, n, dv, d_shared);
                self.seed_head_grad(0, n, d_heads[0], ws);
                self.tower_backward(0, obs, n, true, ws, grads);
            }
        }
    }

    /// Tower `t`'s head output gradient (`n` rows of `d_head`) into
    /// `ws.d_out`, where [`FlatMlp::tower_backward`] starts.
    fn seed_head_grad(&self, t: usize, n: usize, d_head: &[f32], ws: &mut Workspace) {
        ws.d_out.clear();
        ws.d_out
            .extend_from_slice(&d_head[..n * self.tower(t).head().d_out]);
    }

    /// Tower `t`'s backward pass from its head's output gradient in
    /// `ws.d_out` ([`FlatMlp::seed_head_grad`]); with `add_shared` the
    /// torso's output also gets `ws.d_shared` (the other head's gradient
    /// w.r.t. it).
    fn tower_backward(
        &self,
        t: usize,
        obs: &[f32],
        n: usize,
        add_shared: bool,
        ws: &mut Workspace,
        grads: &mut [f32],
    ) {
        let tower = self.tower(t);
        let hidden = &ws.hidden[t];
        for (l, layer) in tower.layers.iter().enumerate().rev() {
            let is_head = l + 1 == tower.layers.len();
            if !is_head {
                // Through tanh: d z = d h (1 - h^2), h the layer's output.
                through_tanh(&mut ws.d_out, &hidden[l]);
            }
            let input = if l == 0 { obs } else { &hidden[l - 1] };
            layer_weight_grads(layer, input, n, &ws.d_out, grads);
            if l > 0 {
                ws.d_in.resize(n * layer.d_in, 0.0);
                layer_input_grad(&self.params, layer, n, &ws.d_out, &mut ws.d_in);
                std::mem::swap(&mut ws.d_out, &mut ws.d_in);
                if is_head && add_shared {
                    for (d, s) in ws.d_out.iter_mut().zip(&ws.d_shared) {
                        *d += s;
                    }
                }
            }
        }
    }
}

/// dW += x^T dz and db += the column sums of dz, for `n` rows of the
/// layer's input `x` and of its output gradient `dz`.
fn layer_weight_grads(layer: &LayerAt, x: &[f32], n: usize, dz: &[f32], grads: &mut [f32]) {
    let (d_in, d_out) = (layer.d_in, layer.d_out);
    matmul(
        &mut grads[layer.weight..layer.weight + d_in * d_out],
        Mat::new(x, n, d_in).t(),
        Mat::new(dz, n, d_out),
        true,
    );
    add_column_sums(&mut grads[layer.bias..layer.bias + d_out], dz);
}

/// dx = dz W^T, the gradient w.r.t. the layer's input, into `dx`
/// (`[n, d_in]`, overwritten).
fn layer_input_grad(params: &[f32], layer: &LayerAt, n: usize, dz: &[f32], dx: &mut [f32]) {
    let w = Mat::new(layer.w(params), layer.d_in, layer.d_out);
    matmul(dx, Mat::new(dz, n, layer.d_out), w.t(), false);
}

/// `out = x W + b` for `n` rows of `x`.
fn linear(params: &[f32], layer: &LayerAt, x: &[f32], n: usize, out: &mut Vec<f32>) {
    out.resize(n * layer.d_out, 0.0);
    fill_rows(out, layer.b(params));
    matmul(
        out,
        Mat::new(x, n, layer.d_in),
        Mat::new(layer.w(params), layer.d_in, layer.d_out),
        true,
    );
}

fn read<const D: usize>(t: Tensor<D>, what: &str) -> anyhow::Result<Vec<f32>> {
    t.into_data()
        .try_into_vec::<f32>()
        .map_err(|e| anyhow!("reading {what} of the network: {e:?}"))
}

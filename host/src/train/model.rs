//! The actor-critic shared by every piston: an MLP for `vector` observations
//! and the paper's CNN for `pixels64`.
//!
//! Models are plain burn 0.22 modules (no backend type parameter): the device
//! they are created on (`device::train_device()`) decides the backend.
//!
//! Weights are initialised from the trainer's own seeded RNG (not burn's
//! process-global one, whose draws depend on when a lazy parameter is first
//! touched), so the same seed gives the same network on every backend.

use burn::module::{Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig2d};
use burn::tensor::activation::{relu, sigmoid, tanh};
use burn::tensor::{Device, Tensor, TensorData};
use rand::Rng;
use rand_pcg::Pcg64;

use super::action::ActionSpace;
use super::categorical::N_ACTIONS;
use super::config::{ModelConfig, ModelKind, TanhImpl, Torso};
use super::gaussian::{LogStd, normal};

/// An actor head and a critic head over `layers` tanh layers: separate
/// actor and critic torsos, or (`Torso::Shared`) one torso that feeds both
/// heads, whose layers are then the actor's and `critic` is empty. For
/// continuous actions the actor head gives the Gaussian's means and
/// `log_std` its state-independent log standard deviations.
#[derive(Module, Debug)]
pub struct Mlp {
    actor: Vec<Linear>,
    actor_head: Linear,
    critic: Vec<Linear>,
    critic_head: Linear,
    log_std: Option<LogStd>,
    #[module(skip)]
    tanh: TanhImpl,
    #[module(skip)]
    torso: Torso,
}

/// tanh, computed as `how` says. burn-flex evaluates `tanh` with libm's
/// scalar `tanhf`, which took two thirds of a cpu-preset training's perf
/// samples (README, "Training throughput"); its sigmoid costs one `expf` per
/// element.
pub(crate) fn tanh_of<const D: usize>(x: Tensor<D>, how: TanhImpl) -> Tensor<D> {
    match how {
        TanhImpl::Libm => tanh(x),
        // tanh(x) = 2 sigmoid(2x) - 1; autodiff differentiates it through
        // sigmoid's own backward. Absolute error near 1e-7 (f32 rounding
        // near sigmoid's 0.5), exactly +-1 where sigmoid saturates.
        TanhImpl::Sigmoid => sigmoid(x.mul_scalar(2.0)).mul_scalar(2.0).sub_scalar(1.0),
    }
}

/// The paper's network: Conv 32/64/128 (3x3, pad 1), each ReLU + MaxPool 2,
/// flatten (128 x 8 x 8), Linear 512 + ReLU, then the actor and critic heads.
#[derive(Module, Debug)]
pub struct Cnn {
    c1: Conv2d,
    c2: Conv2d,
    c3: Conv2d,
    pool: MaxPool2d,
    fc: Linear,
    actor: Linear,
    critic: Linear,
    log_std: Option<LogStd>,
    #[module(skip)]
    order: PoolOrder,
}

/// Where the CNN's ReLU sits relative to each 2x2 max-pool. Both orders are
/// the same function with the same gradients, bit for bit: max and ReLU are
/// both monotone, so relu(max v) = max(relu v) exactly, and the gradient
/// reaches the same element of each window (the first maximum) or, where
/// the window's maximum is <= 0, is zero either way. Pooling first applies
/// the ReLU (forward and backward) to a quarter of the elements; the other
/// order is kept for the benchmark that measures the difference
/// (`host bench backend`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PoolOrder {
    #[default]
    PoolThenRelu,
    ReluThenPool,
}

// The CNN variant is larger; there is one network per trainer, so boxing
// would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Module, Debug)]
pub enum ActorCritic {
    Mlp(Mlp),
    Cnn(Cnn),
}

/// The CNN's input: 4 stacked 64 x 64 frames.
pub const CNN_INPUT: [usize; 3] = [4, 64, 64];

impl ActorCritic {
    /// A new network for observations of `obs_len` elements and discrete
    /// Pistonball's three actions.
    pub fn new(
        kind: ModelKind,
        cfg: &ModelConfig,
        obs_len: usize,
        rng: &mut Pcg64,
        dev: &Device,
    ) -> Self {
        let space = ActionSpace::Discrete { n: N_ACTIONS };
        Self::for_actions(kind, cfg, obs_len, &space, rng, dev)
    }

    /// A new network for observations of `obs_len` elements acting in
    /// `space`: a categorical head of its logits, or a Gaussian head of
    /// means with learned log standard deviations (initially 0, std 1).
    /// The log standard deviations draw nothing from `rng`, so a continuous
    /// network's layers are those of the discrete one of its head's size.
    pub fn for_actions(
        kind: ModelKind,
        cfg: &ModelConfig,
        obs_len: usize,
        space: &ActionSpace,
        rng: &mut Pcg64,
        dev: &Device,
    ) -> Self {
        let mut init = Init {
            rng,
            orthogonal: cfg.orthogonal_init,
            actor_head_gain: cfg.actor_head_gain,
            dev,
        };
        let head = space.head_outputs();
        let log_std = match space {
            ActionSpace::Discrete { .. } => None,
            ActionSpace::Continuous(bounds) => Some(LogStd::zeros(bounds.dim(), dev)),
        };
        match kind {
            ModelKind::Cnn => ActorCritic::Cnn(Cnn::new(cfg.cnn_hidden, head, log_std, &mut init)),
            ModelKind::Mlp | ModelKind::Auto => {
                ActorCritic::Mlp(Mlp::new(obs_len, cfg, head, log_std, &mut init))
            }
        }
    }

    /// `obs` is `[B, obs_len]` (pixels already scaled to [0, 1]); returns
    /// the actor head's outputs `[B, k]` (logits of the k actions, or the
    /// Gaussian's k means) and values `[B]`.
    pub fn forward(&self, obs: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
        match self {
            ActorCritic::Mlp(m) => m.forward(obs),
            ActorCritic::Cnn(c) => c.forward(obs),
        }
    }

    /// The Gaussian head's log standard deviations `[k]`; None for a
    /// categorical head.
    pub fn log_std(&self) -> Option<Tensor<1>> {
        let log_std = match self {
            ActorCritic::Mlp(m) => &m.log_std,
            ActorCritic::Cnn(c) => &c.log_std,
        };
        log_std.as_ref().map(|l| l.log_std.val())
    }

    /// Whether the policy is a Gaussian over continuous actions.
    pub fn is_continuous(&self) -> bool {
        match self {
            ActorCritic::Mlp(m) => m.log_std.is_some(),
            ActorCritic::Cnn(c) => c.log_std.is_some(),
        }
    }
}

const SQRT_2: f64 = std::f64::consts::SQRT_2;
const CRITIC_HEAD_GAIN: f64 = 1.0;

impl Mlp {
    fn new(
        obs_len: usize,
        cfg: &ModelConfig,
        head: usize,
        log_std: Option<LogStd>,
        init: &mut Init,
    ) -> Self {
        let (hidden, layers) = (cfg.hidden, cfg.layers);
        let torso = |init: &mut Init| {
            (0..layers)
                .map(|i| init.linear(if i == 0 { obs_len } else { hidden }, hidden, SQRT_2))
                .collect::<Vec<_>>()
        };
        let actor = torso(init);
        let actor_head = init.linear(hidden, head, init.actor_head_gain);
        let critic = match cfg.torso {
            Torso::Separate => torso(init),
            Torso::Shared => Vec::new(),
        };
        let critic_head = init.linear(hidden, 1, CRITIC_HEAD_GAIN);
        Mlp {
            actor,
            actor_head,
            critic,
            critic_head,
            log_std,
            tanh: cfg.tanh,
            torso: cfg.torso,
        }
    }

    fn forward(&self, obs: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
        let n = obs.dims()[0];
        let (logits, value) = self.towers().forward(obs, self.tanh, |l, x| l.forward(x));
        (logits, value.reshape([n]))
    }
}

/// The layers of an MLP's actor and critic torsos and their heads, for any
/// layer type: a seed's [`Linear`] on `[n, d]` or a seed group's batched
/// layer on `[S, n, d]` (`super::group::model`), so both networks are one
/// function. With a shared torso `critic` is empty and the critic head
/// reads the actor torso's output.
pub(crate) struct Towers<'a, L> {
    pub actor: &'a [L],
    pub actor_head: &'a L,
    pub critic: &'a [L],
    pub critic_head: &'a L,
    pub torso: Torso,
}

impl<'a, L> Towers<'a, L> {
    /// Logits and the critic's output (last axis of size 1), each torso
    /// layer followed by tanh; `apply` runs one layer.
    pub fn forward<const D: usize>(
        &self,
        obs: Tensor<D>,
        tanh: TanhImpl,
        apply: impl Fn(&L, Tensor<D>) -> Tensor<D>,
    ) -> (Tensor<D>, Tensor<D>) {
        let torso = |layers: &[L], mut x: Tensor<D>| {
            for layer in layers {
                x = tanh_of(apply(layer, x), tanh);
            }
            x
        };
        let (a, c) = match self.torso {
            Torso::Separate => (torso(self.actor, obs.clone()), torso(self.critic, obs)),
            Torso::Shared => {
                let h = torso(self.actor, obs);
                (h.clone(), h)
            }
        };
        (apply(self.actor_head, a), apply(self.critic_head, c))
    }

    /// The layers in visiting order: actor torso, actor head, critic torso,
    /// critic head.
    pub fn layers(&self) -> Vec<&'a L> {
        let mut out: Vec<&'a L> = self.actor.iter().collect();
        out.push(self.actor_head);
        out.extend(self.critic.iter());
        out.push(self.critic_head);
        out
    }
}

/// Layers in [`Towers::layers`]'s order back into (actor torso, actor head,
/// critic torso, critic head), for torsos of `depth` layers each (a shared
/// torso's are all the actor's).
pub(crate) fn split_towers<L>(
    mut layers: Vec<L>,
    depth: usize,
    torso: Torso,
) -> (Vec<L>, L, Vec<L>, L) {
    let critic_depth = match torso {
        Torso::Separate => depth,
        Torso::Shared => 0,
    };
    assert_eq!(
        layers.len(),
        depth + critic_depth + 2,
        "internal: layer count"
    );
    let mut critic = layers.split_off(depth + 1);
    let critic_head = critic.pop().expect("counted above");
    let actor_head = layers.pop().expect("counted above");
    (layers, actor_head, critic, critic_head)
}

impl Mlp {
    /// The layers in visiting order (actor torso, actor head, critic torso,
    /// critic head): what a seed group stacks (`super::group::model`).
    pub(crate) fn layers(&self) -> Vec<&Linear> {
        self.towers().layers()
    }

    fn towers(&self) -> Towers<'_, Linear> {
        Towers {
            actor: &self.actor,
            actor_head: &self.actor_head,
            critic: &self.critic,
            critic_head: &self.critic_head,
            torso: self.torso,
        }
    }

    /// The same network with `layers` (in [`Mlp::layers`]'s order, as many
    /// as it has) in place of its own.
    pub(crate) fn with_layers(&self, layers: Vec<Linear>) -> Mlp {
        let (actor, actor_head, critic, critic_head) =
            split_towers(layers, self.depth(), self.torso);
        Mlp {
            actor,
            actor_head,
            critic,
            critic_head,
            log_std: self.log_std.clone(),
            tanh: self.tanh,
            torso: self.torso,
        }
    }

    /// Layers in each torso.
    pub(crate) fn depth(&self) -> usize {
        self.actor.len()
    }

    pub(crate) fn tanh_impl(&self) -> TanhImpl {
        self.tanh
    }

    /// Separate or shared torso.
    pub(crate) fn torso(&self) -> Torso {
        self.torso
    }

    /// Sets a Gaussian head's log standard deviations (tests start them
    /// off their initial 0 so that nothing passes by being at 0).
    #[cfg(test)]
    pub(crate) fn set_log_std_for_tests(&mut self, values: &[f32], dev: &Device) {
        let log_std = self.log_std.as_mut().expect("a Gaussian head");
        log_std.log_std = Param::from_tensor(Tensor::from_data(
            TensorData::new(values.to_vec(), [values.len()]),
            dev,
        ));
    }
}

impl Cnn {
    fn new(hidden: usize, head: usize, log_std: Option<LogStd>, init: &mut Init) -> Self {
        let c1 = init.conv(CNN_INPUT[0], 32);
        let c2 = init.conv(32, 64);
        let c3 = init.conv(64, 128);
        let fc = init.linear(128 * 8 * 8, hidden, SQRT_2);
        let actor = init.linear(hidden, head, init.actor_head_gain);
        let critic = init.linear(hidden, 1, CRITIC_HEAD_GAIN);
        Cnn {
            c1,
            c2,
            c3,
            pool: MaxPool2dConfig::new([2, 2]).init(),
            fc,
            actor,
            critic,
            log_std,
            order: PoolOrder::default(),
        }
    }

    /// The same network with ReLU and max-pool in `order`.
    pub(crate) fn with_pool_order(mut self, order: PoolOrder) -> Cnn {
        self.order = order;
        self
    }

    /// ReLU and 2x2 max-pool of one convolution's output, in `self.order`.
    fn relu_pool(&self, x: Tensor<4>) -> Tensor<4> {
        match self.order {
            PoolOrder::PoolThenRelu => relu(self.pool.forward(x)),
            PoolOrder::ReluThenPool => self.pool.forward(relu(x)),
        }
    }

    fn forward(&self, obs: Tensor<2>) -> (Tensor<2>, Tensor<1>) {
        let n = obs.dims()[0];
        let x: Tensor<4> = obs.reshape([n, CNN_INPUT[0], CNN_INPUT[1], CNN_INPUT[2]]);
        let x = self.relu_pool(self.c1.forward(x));
        let x = self.relu_pool(self.c2.forward(x));
        let x = self.relu_pool(self.c3.forward(x));
        let h = relu(self.fc.forward(x.flatten::<2>(1, 3)));
        (
            self.actor.forward(h.clone()),
            self.critic.forward(h).reshape([n]),
        )
    }
}

/// Builds layers with weights from the trainer's RNG.
struct Init<'a> {
    rng: &'a mut Pcg64,
    orthogonal: bool,
    /// The actor head's orthogonal gain (`model.actor_head_gain`).
    actor_head_gain: f64,
    dev: &'a Device,
}

impl Init<'_> {
    fn linear(&mut self, d_in: usize, d_out: usize, gain: f64) -> Linear {
        let mut layer = LinearConfig::new(d_in, d_out).init(self.dev);
        // burn stores Linear weights as [d_in, d_out] (y = x W).
        let w = if self.orthogonal {
            orthogonal(d_in, d_out, gain, self.rng)
        } else {
            uniform(d_in * d_out, (1.0 / d_in as f64).sqrt(), self.rng)
        };
        layer.weight = Param::from_tensor(Tensor::from_data(
            TensorData::new(w, [d_in, d_out]),
            self.dev,
        ));
        let b = if self.orthogonal {
            vec![0.0; d_out]
        } else {
            uniform(d_out, (1.0 / d_in as f64).sqrt(), self.rng)
        };
        layer.bias = Some(Param::from_tensor(Tensor::from_data(
            TensorData::new(b, [d_out]),
            self.dev,
        )));
        layer
    }

    fn conv(&mut self, c_in: usize, c_out: usize) -> Conv2d {
        let mut layer = Conv2dConfig::new([c_in, c_out], [3, 3])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .init(self.dev);
        let fan_in = c_in * 9;
        // As torch's orthogonal_ on a conv weight: rows are output channels.
        let w = if self.orthogonal {
            transpose(&orthogonal(fan_in, c_out, SQRT_2, self.rng), fan_in, c_out)
        } else {
            uniform(c_out * fan_in, (1.0 / fan_in as f64).sqrt(), self.rng)
        };
        layer.weight = Param::from_tensor(Tensor::from_data(
            TensorData::new(w, [c_out, c_in, 3, 3]),
            self.dev,
        ));
        let b = if self.orthogonal {
            vec![0.0; c_out]
        } else {
            uniform(c_out, (1.0 / fan_in as f64).sqrt(), self.rng)
        };
        layer.bias = Some(Param::from_tensor(Tensor::from_data(
            TensorData::new(b, [c_out]),
            self.dev,
        )));
        layer
    }
}

fn uniform(n: usize, bound: f64, rng: &mut Pcg64) -> Vec<f32> {
    (0..n)
        .map(|_| rng.random_range(-bound..bound) as f32)
        .collect()
}

/// A `rows x cols` row-major matrix with orthonormal columns (rows >= cols)
/// or orthonormal rows (rows < cols), times `gain`: Gram-Schmidt on a
/// Gaussian matrix, as torch's `orthogonal_` does with QR.
pub fn orthogonal(rows: usize, cols: usize, gain: f64, rng: &mut Pcg64) -> Vec<f32> {
    // Work on the tall orientation: `k` vectors of length `len`, k <= len.
    let (k, len) = if rows >= cols {
        (cols, rows)
    } else {
        (rows, cols)
    };
    let mut vecs: Vec<Vec<f64>> = (0..k)
        .map(|_| (0..len).map(|_| normal(rng)).collect())
        .collect();
    for i in 0..k {
        let (done, rest) = vecs.split_at_mut(i);
        let v = &mut rest[0];
        for u in done.iter() {
            let dot: f64 = v.iter().zip(u).map(|(a, b)| a * b).sum();
            v.iter_mut().zip(u).for_each(|(a, b)| *a -= dot * b);
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-12);
        v.iter_mut().for_each(|x| *x /= norm);
    }
    let mut out = vec![0.0f32; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            // Column c is vector c (tall), or row r is vector r (wide).
            let v = if rows >= cols { vecs[c][r] } else { vecs[r][c] };
            out[r * cols + c] = (v * gain) as f32;
        }
    }
    out
}

fn transpose(m: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut out = vec![0.0; m.len()];
    for r in 0..rows {
        for c in 0..cols {
            out[c * rows + r] = m[r * cols + c];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn gram(m: &[f32], rows: usize, cols: usize, by_columns: bool) -> Vec<f64> {
        let k = if by_columns { cols } else { rows };
        let mut g = vec![0.0; k * k];
        for i in 0..k {
            for j in 0..k {
                g[i * k + j] = if by_columns {
                    (0..rows)
                        .map(|r| f64::from(m[r * cols + i]) * f64::from(m[r * cols + j]))
                        .sum()
                } else {
                    (0..cols)
                        .map(|c| f64::from(m[i * cols + c]) * f64::from(m[j * cols + c]))
                        .sum()
                };
            }
        }
        g
    }

    #[test]
    fn orthogonal_matrices_have_gain_squared_gram() {
        let mut rng = Pcg64::seed_from_u64(3);
        for (rows, cols, by_columns) in [(15, 64, false), (64, 3, true), (64, 64, true)] {
            let gain = 1.5;
            let m = orthogonal(rows, cols, gain, &mut rng);
            let g = gram(&m, rows, cols, by_columns);
            let k = if by_columns { cols } else { rows };
            for i in 0..k {
                for j in 0..k {
                    let want = if i == j { gain * gain } else { 0.0 };
                    assert!(
                        (g[i * k + j] - want).abs() < 1e-4,
                        "{rows}x{cols} [{i},{j}] = {}",
                        g[i * k + j]
                    );
                }
            }
        }
    }

    #[test]
    fn same_seed_same_network_and_shapes() {
        let dev = Device::flex();
        let cfg = super::super::config::TrainConfig::default().model;
        let obs = Tensor::<2>::from_data(TensorData::new(vec![0.25f32; 2 * 15], [2, 15]), &dev);
        let out = |seed| {
            let net = ActorCritic::new(
                ModelKind::Mlp,
                &cfg,
                15,
                &mut Pcg64::seed_from_u64(seed),
                &dev,
            );
            let (logits, v) = net.forward(obs.clone());
            assert_eq!(logits.dims(), [2, 3]);
            assert_eq!(v.dims(), [2]);
            let mut all = logits.into_data().try_into_vec::<f32>().unwrap();
            all.extend(v.into_data().try_into_vec::<f32>().unwrap());
            all
        };
        assert_eq!(out(1), out(1));
        assert_ne!(out(1), out(2));
    }

    /// Every parameter's gradient, in visiting order.
    fn param_grads(m: &Cnn, grads: &burn::optim::GradientsParams) -> Vec<Vec<f32>> {
        struct G<'a>(&'a burn::optim::GradientsParams, Vec<Vec<f32>>);
        impl burn::module::ModuleVisitor for G<'_> {
            fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
                let g = self
                    .0
                    .get::<D>(p.id)
                    .expect("every parameter has a gradient");
                self.1.push(g.into_data().try_into_vec::<f32>().unwrap());
            }
        }
        let mut v = G(grads, Vec::new());
        m.visit(&mut v);
        v.1
    }

    #[test]
    fn pooling_before_relu_is_the_same_network_bit_for_bit() {
        let dev = Device::flex().autodiff();
        let cfg = super::super::config::TrainConfig::default().model;
        let ActorCritic::Cnn(first) =
            ActorCritic::new(ModelKind::Cnn, &cfg, 0, &mut Pcg64::seed_from_u64(3), &dev)
        else {
            panic!("asked for the CNN");
        };
        let len: usize = CNN_INPUT.iter().product();
        // Three random observations and an all-zero one, whose windows are
        // ties of equal values everywhere.
        let mut rng = Pcg64::seed_from_u64(4);
        let mut xs: Vec<f32> = (0..3 * len)
            .map(|_| rand::Rng::random_range(&mut rng, 0.0..1.0))
            .collect();
        xs.extend(std::iter::repeat_n(0.0, len));
        let run = |order: PoolOrder| {
            let net = first.clone().with_pool_order(order);
            let obs = Tensor::<2>::from_data(TensorData::new(xs.clone(), [4, len]), &dev);
            let (logits, values) = net.forward(obs);
            let loss = logits.clone().sum() + values.clone().mul_scalar(0.7).sum();
            let grads = burn::optim::GradientsParams::from_grads(loss.backward(), &net);
            let host = |t: Tensor<2>| t.into_data().try_into_vec::<f32>().unwrap();
            (
                host(logits),
                host(values.reshape([4, 1])),
                param_grads(&net, &grads),
            )
        };
        let (l_pool, v_pool, g_pool) = run(PoolOrder::PoolThenRelu);
        let (l_relu, v_relu, g_relu) = run(PoolOrder::ReluThenPool);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&l_pool), bits(&l_relu), "logits");
        assert_eq!(bits(&v_pool), bits(&v_relu), "values");
        assert_eq!(g_pool.len(), g_relu.len());
        for (k, (a, b)) in g_pool.iter().zip(&g_relu).enumerate() {
            assert!(a.iter().any(|&x| x != 0.0), "parameter {k} got no gradient");
            assert_eq!(bits(a), bits(b), "gradient of parameter {k}");
        }
    }

    #[test]
    fn sigmoid_tanh_matches_tanh_and_its_gradient() {
        let dev = Device::flex().autodiff();
        let xs: Vec<f32> = (-2000..=2000).map(|i| i as f32 * 0.01).collect();
        let n = xs.len();
        let values_and_grads = |how: TanhImpl| {
            let x = Tensor::<1>::from_data(TensorData::new(xs.clone(), [n]), &dev).require_grad();
            let y = tanh_of(x.clone(), how);
            let grads = y.clone().sum().backward();
            let g = x
                .grad(&grads)
                .unwrap()
                .into_data()
                .try_into_vec::<f32>()
                .unwrap();
            (y.into_data().try_into_vec::<f32>().unwrap(), g)
        };
        let (y_fast, g_fast) = values_and_grads(TanhImpl::Sigmoid);
        let (y_exact, g_exact) = values_and_grads(TanhImpl::Libm);
        for i in 0..n {
            let exact = f64::from(xs[i]).tanh();
            assert!(
                (f64::from(y_exact[i]) - exact).abs() < 1e-7,
                "libm at {}",
                xs[i]
            );
            assert!(
                (f64::from(y_fast[i]) - exact).abs() < 3e-7,
                "sigmoid tanh at {}: {} vs {exact}",
                xs[i],
                y_fast[i]
            );
            let slope = 1.0 - exact * exact;
            for (what, g) in [("libm", g_exact[i]), ("sigmoid", g_fast[i])] {
                assert!(
                    (f64::from(g) - slope).abs() < 1e-6,
                    "{what} gradient at {}: {g} vs {slope}",
                    xs[i]
                );
            }
        }
        // Saturation is exact, not NaN.
        assert_eq!(y_fast[0], -1.0);
        assert_eq!(y_fast[n - 1], 1.0);
    }

    #[test]
    fn a_shared_torso_is_one_set_of_torso_parameters_feeding_both_heads() {
        let dev = Device::flex().autodiff();
        let (obs_len, h) = (15, 64);
        let torso_params = obs_len * h + h + h * h + h;
        let heads = h * N_ACTIONS + N_ACTIONS + h + 1;
        for (torso, torsos) in [(Torso::Separate, 2), (Torso::Shared, 1)] {
            let cfg = ModelConfig {
                torso,
                ..super::super::config::TrainConfig::default().model
            };
            let net = ActorCritic::new(
                ModelKind::Mlp,
                &cfg,
                obs_len,
                &mut Pcg64::seed_from_u64(2),
                &dev,
            );
            assert_eq!(net.num_params(), torsos * torso_params + heads, "{torso:?}");
            // The value alone reaches the torso's first layer only when shared.
            let obs = Tensor::<2>::from_data(
                TensorData::new(vec![0.3f32; 2 * obs_len], [2, obs_len]),
                &dev,
            );
            let (_, v) = net.forward(obs);
            let grads = burn::optim::GradientsParams::from_grads(v.sum().backward(), &net);
            let ActorCritic::Mlp(mlp) = &net else {
                panic!("asked for the MLP");
            };
            let first = grads.get::<2>(mlp.layers()[0].weight.id);
            assert_eq!(first.is_some(), torso == Torso::Shared, "{torso:?}");
        }
    }

    #[test]
    fn a_continuous_head_gives_means_and_learned_log_stds_in_both_networks() {
        use super::super::gaussian::ActionBounds;
        let dev = Device::flex();
        let cfg = ModelConfig {
            cnn_hidden: 16,
            ..super::super::config::TrainConfig::default().model
        };
        let space =
            ActionSpace::Continuous(ActionBounds::new(vec![-1.0; 2], vec![1.0; 2]).unwrap());
        for (kind, obs_len) in [(ModelKind::Mlp, 15), (ModelKind::Cnn, 4 * 64 * 64)] {
            let build = |space: &ActionSpace| {
                ActorCritic::for_actions(
                    kind,
                    &cfg,
                    obs_len,
                    space,
                    &mut Pcg64::seed_from_u64(4),
                    &dev,
                )
            };
            let net = build(&space);
            assert!(net.is_continuous());
            let obs = Tensor::<2>::from_data(
                TensorData::new(vec![0.5f32; 3 * obs_len], [3, obs_len]),
                &dev,
            );
            let (means, v) = net.forward(obs);
            assert_eq!(means.dims(), [3, 2], "{kind:?}");
            assert_eq!(v.dims(), [3]);
            let log_std = net
                .log_std()
                .unwrap()
                .into_data()
                .try_into_vec::<f32>()
                .unwrap();
            assert_eq!(log_std, [0.0, 0.0], "{kind:?}: CleanRL's initial log std");
            // A learned parameter: 2 more than the discrete network with a
            // head of the same size.
            let discrete = build(&ActionSpace::Discrete { n: 2 });
            assert!(!discrete.is_continuous() && discrete.log_std().is_none());
            assert_eq!(net.num_params(), discrete.num_params() + 2, "{kind:?}");
        }
    }

    #[test]
    fn cnn_shapes() {
        let dev = Device::flex();
        let cfg = ModelConfig {
            cnn_hidden: 16,
            ..super::super::config::TrainConfig::default().model
        };
        let net = ActorCritic::new(
            ModelKind::Cnn,
            &cfg,
            4 * 64 * 64,
            &mut Pcg64::seed_from_u64(0),
            &dev,
        );
        let obs = Tensor::<2>::from_data(
            TensorData::new(vec![0.5f32; 2 * 4 * 64 * 64], [2, 4 * 64 * 64]),
            &dev,
        );
        let (logits, v) = net.forward(obs);
        assert_eq!(logits.dims(), [2, 3]);
        assert_eq!(v.dims(), [2]);
    }
}

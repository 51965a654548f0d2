//! A seed group's minibatch loss: the loss of [`crate::train::update::minibatch_loss`]
//! for every seed at once, as a `[S]` tensor (seed s's entry depends on seed
//! s's parameters and samples only), with one objective call for the group.
//! A non-finite value is charged to the seed whose samples produced it.

use burn::tensor::activation::{log_softmax, softmax};
use burn::tensor::{Device, Int, Tensor, TensorData};

use super::model::GroupMlp;
use crate::train::config::PpoConfig;
use crate::train::error::StepError;
use crate::train::finite;
use crate::train::objective::ClipObjective;
use crate::train::update::{Minibatch, MinibatchStats, ObjectiveOut, minibatch_stats};

/// Why a group step stopped: one seed's non-finite value, or a failure of
/// the whole group (a plugin error, a device error).
#[derive(Debug)]
pub enum GroupError {
    Seed { member: usize, error: StepError },
    Failed(anyhow::Error),
}

impl From<anyhow::Error> for GroupError {
    fn from(e: anyhow::Error) -> Self {
        GroupError::Failed(e)
    }
}

fn host(t: Tensor<2>, what: &str) -> anyhow::Result<Vec<f32>> {
    t.into_data()
        .try_into_vec::<f32>()
        .map_err(|e| anyhow::anyhow!("reading {what} back from the device: {e:?}"))
}

fn flat<T: Copy>(mbs: &[Minibatch], f: impl Fn(&Minibatch) -> &[T]) -> Vec<T> {
    mbs.iter().flat_map(|m| f(m).iter().copied()).collect()
}

/// What the loss needs besides the network and the minibatches.
pub struct LossArgs<'a> {
    pub objective: &'a dyn ClipObjective,
    pub cfg: &'a PpoConfig,
    pub dev: &'a Device,
    /// The seed of each member (fault injection picks one by it).
    pub seeds: &'a [u64],
}

/// Per seed: the loss (`[S]`, on the autodiff device) and its statistics.
/// Every minibatch has the same length.
pub fn group_loss(
    model: &GroupMlp,
    mbs: &[Minibatch],
    args: &LossArgs,
) -> Result<(Tensor<1>, Vec<MinibatchStats>), GroupError> {
    let (s, n, d) = (mbs.len(), mbs[0].len(), mbs[0].obs_len);
    let dev = args.dev;
    let obs = Tensor::<3>::from_data(TensorData::new(flat(mbs, |m| &m.obs), [s, n, d]), dev);
    // A seed group's stacked network has a categorical head only
    // (`group::check_config` refuses continuous actions).
    let Some(actions) = mbs
        .iter()
        .map(|m| m.actions.discrete())
        .collect::<Option<Vec<_>>>()
    else {
        return Err(GroupError::Failed(anyhow::anyhow!(
            "internal: continuous actions in a seed group's batched update"
        )));
    };
    let actions: Vec<i64> = actions.concat();
    let actions = Tensor::<3, Int>::from_data(TensorData::new(actions, [s, n, 1]), dev);
    let old_logp = Tensor::<2>::from_data(TensorData::new(flat(mbs, |m| &m.old_logp), [s, n]), dev);
    let (logits, values) = model.forward(obs);
    let logp_all = log_softmax(logits.clone(), 2);
    let logp: Tensor<2> = logp_all.clone().gather(2, actions).reshape([s, n]);
    let entropy: Tensor<2> = (softmax(logits, 2) * logp_all)
        .sum_dim(2)
        .reshape([s, n])
        .neg()
        .mean_dim(1);
    let ratio = (logp - old_logp).exp();
    let r_host = checked_ratios(host(ratio.clone().detach(), "ratios")?, n, args.seeds)?;
    let adv = flat(mbs, |m| &m.adv);
    let (out, objective_s) = evaluate(&r_host, &adv, n, args)?;
    let g = Tensor::<2>::from_data(TensorData::new(out.g.clone(), [s, n]), dev).detach();
    let policy_term = (g * ratio).mean_dim(1).neg();
    let value_loss = group_value_loss(values, mbs, args.cfg.value_clip, dev);
    let loss = policy_term + value_loss.clone().mul_scalar(args.cfg.value_coef)
        - entropy.clone().mul_scalar(args.cfg.entropy_coef);
    let v_host = host(value_loss.detach(), "value losses")?;
    let e_host = host(entropy.detach(), "entropies")?;
    let mut stats = Vec::with_capacity(s);
    for k in 0..s {
        let part = |xs: &[f32]| xs[k * n..(k + 1) * n].to_vec();
        let own = ObjectiveOut {
            l: part(&out.l),
            g: part(&out.g),
            active: out.active[k * n..(k + 1) * n].to_vec(),
        };
        let mut st = minibatch_stats(
            &r_host[k * n..(k + 1) * n],
            &own,
            args.objective.clip_range(),
        );
        st.value_loss = f64::from(v_host[k]);
        st.entropy = f64::from(e_host[k]);
        st.objective_s = objective_s / s as f64;
        finite::for_seed(args.seeds[k], || {
            finite::loss_terms(&mut st.value_loss, &mut st.entropy)
        })
        .map_err(|error| GroupError::Seed { member: k, error })?;
        stats.push(st);
    }
    Ok((loss.reshape([s]), stats))
}

/// The ratios, each seed's first one poisoned where a test asks; the first
/// seed with a non-finite ratio is the error.
fn checked_ratios(mut r: Vec<f32>, n: usize, seeds: &[u64]) -> Result<Vec<f32>, GroupError> {
    for (k, &seed) in seeds.iter().enumerate() {
        let part = &mut r[k * n..(k + 1) * n];
        finite::for_seed(seed, || finite::ratios(part))
            .map_err(|error| GroupError::Seed { member: k, error })?;
    }
    Ok(r)
}

/// One objective call for the whole group. If the plugin reports a
/// non-finite output, each seed's samples are evaluated alone to find whose.
fn evaluate(
    r: &[f32],
    adv: &[f32],
    n: usize,
    args: &LossArgs,
) -> Result<(ObjectiveOut, f64), GroupError> {
    let named = |e: StepError| e.context(|| format!("objective `{}`", args.objective.name()));
    let mut out = ObjectiveOut::new(r.len());
    let started = std::time::Instant::now();
    let called = args
        .objective
        .eval(r, adv, &mut out.l, &mut out.g, &mut out.active);
    let objective_s = started.elapsed().as_secs_f64();
    match called.map_err(named) {
        Ok(()) => {}
        Err(StepError::Failed(e)) => return Err(GroupError::Failed(e)),
        Err(StepError::NonFinite { .. }) => return Err(whose_output(r, adv, n, args)),
    }
    for (k, &seed) in args.seeds.iter().enumerate() {
        let range = k * n..(k + 1) * n;
        let (l, g) = (&mut out.l[range.clone()], &out.g[range]);
        finite::for_seed(seed, || finite::objective_output(l, g))
            .map_err(|error| GroupError::Seed { member: k, error })?;
    }
    Ok((out, objective_s))
}

/// The first seed whose samples alone make the objective report a
/// non-finite output.
fn whose_output(r: &[f32], adv: &[f32], n: usize, args: &LossArgs) -> GroupError {
    for k in 0..args.seeds.len() {
        let range = k * n..(k + 1) * n;
        let mut out = ObjectiveOut::new(n);
        match args.objective.eval(
            &r[range.clone()],
            &adv[range],
            &mut out.l,
            &mut out.g,
            &mut out.active,
        ) {
            Ok(()) => continue,
            Err(error @ StepError::NonFinite { .. }) => {
                return GroupError::Seed { member: k, error };
            }
            Err(StepError::Failed(e)) => return GroupError::Failed(e),
        }
    }
    GroupError::Failed(anyhow::anyhow!(
        "objective `{}` reported a non-finite output for the group but for no seed alone",
        args.objective.name()
    ))
}

/// Eq. 20's clipped value loss per seed, `[S, 1]`.
fn group_value_loss(values: Tensor<2>, mbs: &[Minibatch], clip: f64, dev: &Device) -> Tensor<2> {
    let [s, n] = values.dims();
    let targets = Tensor::<2>::from_data(TensorData::new(flat(mbs, |m| &m.targets), [s, n]), dev);
    if clip > 0.0 {
        let old_v =
            Tensor::<2>::from_data(TensorData::new(flat(mbs, |m| &m.old_values), [s, n]), dev);
        let e = clip as f32;
        let clipped = old_v.clone() + (values.clone() - old_v).clamp(-e, e);
        let plain = (values - targets.clone()).powi_scalar(2);
        plain
            .max_pair((clipped - targets).powi_scalar(2))
            .mean_dim(1)
    } else {
        (values - targets).powi_scalar(2).mean_dim(1)
    }
}

use burn::module::{Module, Param};
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use super::*;
use crate::train::objective::InlinePpoClip;
use crate::train::update::checked_objective;

fn tensor1(v: &[f32], dev: &Device) -> Tensor<1> {
    Tensor::from_data(TensorData::new(v.to_vec(), [v.len()]), dev)
}

fn tensor2(v: &[f32], rows: usize, dev: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(v.to_vec(), [rows, v.len() / rows]), dev)
}

fn host(t: Tensor<1>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().unwrap()
}

// The hand-computed case: D = 2, mean (0.5, -1), log_std (0, ln 2), so
// std (1, 2), and the action (1.5, 0).
const MEAN: [f32; 2] = [0.5, -1.0];
const LOG_STD: [f32; 2] = [0.0, std::f32::consts::LN_2];
const ACTION: [f32; 2] = [1.5, 0.0];

#[test]
fn log_prob_and_entropy_match_the_closed_forms_by_hand() {
    // Each dimension: -z^2 / 2 - log_std - 0.5 ln(2 pi), z = (a - mean) / std,
    // 0.5 ln(2 pi) = 0.9189385332.
    //   dim 0: z = (1.5 - 0.5) / 1 = 1:    -0.5   - 0        - 0.9189385332 = -1.4189385332
    //   dim 1: z = (0 - (-1)) / 2 = 0.5:   -0.125 - 0.6931472 - 0.9189385332 = -1.7370857138
    //   sum: -3.1560242470
    let lp = log_prob(&MEAN, &LOG_STD, &ACTION);
    assert!((lp - -3.156_024_247_0).abs() < 1e-7, "{lp}");
    // Entropy: sum(log_std + 0.5 ln(2 pi e)), 0.5 ln(2 pi e) = 1.4189385332:
    //   (0 + 1.4189385332) + (0.6931471806 + 1.4189385332) = 3.5310242470
    let h = entropy(&LOG_STD);
    assert!((h - 3.531_024_247_0).abs() < 1e-7, "{h}");
    // At the mean only the normalisers remain: -(0 + ln 2) - 2 * 0.9189385332.
    let at_mean = log_prob(&MEAN, &LOG_STD, &MEAN);
    assert!((at_mean - -2.531_024_247_0).abs() < 1e-7, "{at_mean}");
}

#[test]
fn the_burn_forms_equal_the_host_forms() {
    let dev = Device::flex();
    let mut rng = Pcg64::seed_from_u64(3);
    let (b, d) = (64, 3);
    let mean: Vec<f32> = (0..b * d).map(|_| rng.random_range(-2.0..2.0)).collect();
    let log_std: Vec<f32> = (0..d).map(|_| rng.random_range(-1.0..0.7)).collect();
    let actions: Vec<f32> = (0..b * d).map(|_| rng.random_range(-3.0..3.0)).collect();
    let lp = host(log_prob_tensor(
        tensor2(&mean, b, &dev),
        tensor1(&log_std, &dev),
        tensor2(&actions, b, &dev),
    ));
    assert_eq!(lp.len(), b);
    for (i, &got) in lp.iter().enumerate() {
        let rows = i * d..(i + 1) * d;
        let want = log_prob(&mean[rows.clone()], &log_std, &actions[rows]);
        assert!(
            (f64::from(got) - want).abs() < 1e-5 * (1.0 + want.abs()),
            "row {i}: {got} vs {want}"
        );
    }
    let h = host(entropy_tensor(tensor1(&log_std, &dev)));
    let want = entropy(&log_std);
    assert_eq!(h.len(), 1);
    assert!((f64::from(h[0]) - want).abs() < 1e-5, "{} vs {want}", h[0]);
    // The hand-computed case through the tensors too.
    let lp = host(log_prob_tensor(
        tensor2(&MEAN, 1, &dev),
        tensor1(&LOG_STD, &dev),
        tensor2(&ACTION, 1, &dev),
    ));
    assert!((f64::from(lp[0]) - -3.156_024_247).abs() < 1e-5, "{lp:?}");
}

#[test]
fn the_log_std_parameter_starts_at_zero() {
    let dev = Device::flex();
    let p = LogStd::zeros(4, &dev);
    assert_eq!(p.to_host(), vec![0.0; 4]);
    // std 1 in each of 4 dimensions: 4 * 0.5 ln(2 pi e).
    let h = host(entropy_tensor(p.log_std.val()));
    assert!((f64::from(h[0]) - 4.0 * 1.418_938_533_2).abs() < 1e-5);
}

#[test]
fn draws_have_the_policy_mean_and_standard_deviation() {
    let n = 20_000;
    let mut rng = Pcg64::seed_from_u64(11);
    let draws: Vec<Vec<f32>> = (0..n).map(|_| sample(&MEAN, &LOG_STD, &mut rng)).collect();
    let nf = n as f64;
    let col = |j: usize| draws.iter().map(move |a| f64::from(a[j]));
    let mut centred = Vec::new();
    for j in 0..2 {
        let sigma = f64::from(LOG_STD[j]).exp();
        let m = col(j).sum::<f64>() / nf;
        let sd = (col(j).map(|x| (x - m).powi(2)).sum::<f64>() / (nf - 1.0)).sqrt();
        // Standard errors: sigma / sqrt(n) of the mean, about
        // sigma / sqrt(2n) of the standard deviation; allow 4 of each.
        let se_mean = sigma / nf.sqrt();
        let se_sd = sigma / (2.0 * nf).sqrt();
        assert!(
            (m - f64::from(MEAN[j])).abs() < 4.0 * se_mean,
            "dim {j}: mean {m}"
        );
        assert!((sd - sigma).abs() < 4.0 * se_sd, "dim {j}: sd {sd}");
        centred.push(col(j).map(|x| (x - m) / sd).collect::<Vec<f64>>());
    }
    // Independent dimensions: the correlation's standard error is 1 / sqrt(n).
    let rho = centred[0]
        .iter()
        .zip(&centred[1])
        .map(|(x, y)| x * y)
        .sum::<f64>()
        / (nf - 1.0);
    assert!(rho.abs() < 4.0 / nf.sqrt(), "correlation {rho}");
}

#[test]
fn a_seed_fixes_the_draws() {
    let draws = |seed| {
        let mut rng = Pcg64::seed_from_u64(seed);
        (0..100)
            .map(|_| sample(&MEAN, &LOG_STD, &mut rng))
            .collect::<Vec<_>>()
    };
    assert_eq!(draws(5), draws(5));
    assert_ne!(draws(5), draws(6));
}

#[test]
fn greedy_takes_the_mean() {
    let bounds = ActionBounds::new(vec![-1.0; 2], vec![1.0; 2]).unwrap();
    let mut rng = Pcg64::seed_from_u64(0);
    let a = act(&MEAN, &LOG_STD, &bounds, true, &mut rng);
    assert_eq!(a.sampled, MEAN.to_vec());
    assert_eq!(a.executed, MEAN.to_vec());
    assert_eq!(a.logp, log_prob(&MEAN, &LOG_STD, &MEAN));
}

#[test]
fn bounds_clip_as_np_clip_and_refuse_an_empty_box() {
    let bounds = ActionBounds::new(vec![-1.0, -1.0, 0.0], vec![1.0, 1.0, 0.5]).unwrap();
    assert_eq!(bounds.clip(&[1.7, -0.3, -2.0]), vec![1.0, -0.3, 0.0]);
    assert_eq!(bounds.clip(&[-1.0, 1.0, 0.5]), vec![-1.0, 1.0, 0.5]);
    assert!(bounds.clip(&[f32::NAN, 0.0, 0.0])[0].is_nan());
    let err = ActionBounds::new(vec![0.0, 2.0], vec![1.0, 1.0]).unwrap_err();
    assert!(err.to_string().contains("dimension 1"), "{err}");
    assert!(ActionBounds::new(vec![0.0], vec![1.0, 1.0]).is_err());
    assert!(ActionBounds::new(vec![f32::NAN], vec![1.0]).is_err());
}

#[test]
fn an_out_of_bounds_draw_is_executed_clipped_with_the_unclipped_log_prob() {
    // Dimension 0 centred at 5 (std 1) lands above 1 but for a 3e-5 chance;
    // dimension 1 at 0 with std 0.05 stays inside.
    let mean = [5.0, 0.0];
    let log_std = [0.0, 0.05f32.ln()];
    let bounds = ActionBounds::new(vec![-1.0; 2], vec![1.0; 2]).unwrap();
    let mut rng = Pcg64::seed_from_u64(2);
    for _ in 0..50 {
        let a = act(&mean, &log_std, &bounds, false, &mut rng);
        assert!(a.sampled[0] > 1.0, "{a:?}");
        assert_eq!(a.executed, vec![1.0, a.sampled[1]]);
        assert_eq!(a.logp, log_prob(&mean, &log_std, &a.sampled));
        // The clipped action's log-probability would be far off: it sits
        // 4 standard deviations below the mean.
        let of_executed = log_prob(&mean, &log_std, &a.executed);
        assert!((a.logp - of_executed).abs() > 1.0, "{a:?}");
    }
}

/// A policy's parameters for the gradient test: the means as a `[B, D]`
/// leaf (what the actor's head would output) and the log standard deviations.
#[derive(Module, Debug)]
struct Head {
    mean: Param<Tensor<2>>,
    log_std: LogStd,
}

struct GradCase {
    head: Head,
    actions: Tensor<2>,
    old_logp: Tensor<1>,
    adv: Vec<f32>,
    dev: Device,
}

/// `b` samples of a 2-dimensional policy whose ratios spread over both
/// sides of the clip range: actions drawn from the policy, old
/// log-probabilities the current ones shifted by up to +-0.5.
fn grad_case(b: usize, seed: u64) -> GradCase {
    let dev = Device::flex().autodiff();
    let d = 2;
    let mut rng = Pcg64::seed_from_u64(seed);
    let mean: Vec<f32> = (0..b * d).map(|_| rng.random_range(-1.0..1.0)).collect();
    let log_std: Vec<f32> = vec![-0.4, 0.3];
    let mut actions = Vec::with_capacity(b * d);
    let mut old_logp = Vec::with_capacity(b);
    for i in 0..b {
        let m = &mean[i * d..(i + 1) * d];
        let a = sample(m, &log_std, &mut rng);
        old_logp.push((log_prob(m, &log_std, &a) + rng.random_range(-0.5..0.5)) as f32);
        actions.extend(a);
    }
    let adv = (0..b).map(|_| rng.random_range(-2.0..2.0)).collect();
    let head = Head {
        mean: Param::from_tensor(tensor2(&mean, b, &dev)),
        log_std: LogStd {
            log_std: Param::from_tensor(tensor1(&log_std, &dev)),
        },
    };
    GradCase {
        head,
        actions: tensor2(&actions, b, &dev),
        old_logp: tensor1(&old_logp, &dev),
        adv,
        dev,
    }
}

impl GradCase {
    fn ratio(&self) -> Tensor<1> {
        let logp = log_prob_tensor(
            self.head.mean.val(),
            self.head.log_std.log_std.val(),
            self.actions.clone(),
        );
        (logp - self.old_logp.clone()).exp()
    }

    /// The gradients of `loss` w.r.t. the means and the log standard deviations.
    fn grads(&self, loss: Tensor<1>) -> (Vec<f32>, Vec<f32>) {
        let grads = GradientsParams::from_grads(loss.backward(), &self.head);
        let flat = |g: Option<Vec<f32>>| g.expect("a gradient for each parameter");
        let mean = grads
            .get::<2>(self.head.mean.id)
            .map(|g| g.into_data().try_into_vec::<f32>().unwrap());
        let log_std = grads
            .get::<1>(self.head.log_std.log_std.id)
            .map(|g| g.into_data().try_into_vec::<f32>().unwrap());
        (flat(mean), flat(log_std))
    }
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> (f32, f32) {
    assert_eq!(a.len(), b.len());
    let diff = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    (diff, b.iter().map(|y| y.abs()).fold(0.0, f32::max))
}

#[test]
fn injected_gradient_equals_the_direct_ppo_gradient_for_the_gaussian() {
    let case = grad_case(512, 17);
    let eps = 0.2f32;
    let n = case.adv.len();

    // The trainer's way: dL/dr from the objective on the host, detached,
    // injected through -mean(g * r).
    let ratio = case.ratio();
    let mut r_host = host(ratio.clone().detach());
    let (out, _) = checked_objective(&InlinePpoClip { eps }, &mut r_host, &case.adv).unwrap();
    let active = out.active.iter().filter(|&&a| a != 0).count() as f64 / n as f64;
    assert!(
        active > 0.05,
        "the test must exercise clipped samples: {active}"
    );
    let g = Tensor::<1>::from_data(TensorData::new(out.g.clone(), [n]), &case.dev).detach();
    let injected = case.grads((g * ratio).mean().neg());

    // The PPO clip loss written directly: autodiff through min and clamp.
    let ratio = case.ratio();
    let adv = tensor1(&case.adv, &case.dev);
    let clipped = ratio.clone().clamp(1.0 - eps, 1.0 + eps) * adv.clone();
    let direct_loss = (ratio * adv).min_pair(clipped).mean().neg();
    let direct_value = f64::from(direct_loss.clone().into_scalar::<f32>());
    let objective = out.l.iter().map(|&x| f64::from(x)).sum::<f64>() / n as f64;
    assert!(
        (direct_value + objective).abs() < 1e-5,
        "{direct_value} vs {objective}"
    );
    let direct = case.grads(direct_loss);

    for (what, a, b) in [
        ("mean", &injected.0, &direct.0),
        ("log_std", &injected.1, &direct.1),
    ] {
        let (diff, scale) = max_abs_diff(a, b);
        assert!(
            scale > 1e-4,
            "{what}: gradients must be non-trivial: {scale}"
        );
        assert!(
            diff <= 1e-5 * scale.max(1.0),
            "{what}: max abs difference {diff} (scale {scale})"
        );
    }
}

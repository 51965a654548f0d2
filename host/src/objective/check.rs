//! `host objective check`: the conformance checks a plugin author runs before
//! training. Each check reports pass or fail with every problem found (the
//! CLI lists the first few and the count, all of them with `--verbose`).
//!
//! Probed parameter sets (printed by the CLI before the checks): the
//! defaults; each parameter at each end of its declared range with the
//! others at their defaults; all parameters at their low ends; all at their
//! high ends (duplicates dropped). An inclusive end is probed as declared; an
//! exclusive end is moved inside by 1e-6 of the range (`ParamSpec::extremes`),
//! so `eps` in (0, 1) is probed at 1e-6, its default and 0.999999.
//!
//! The derivative check, per probed set, advantage A in {-2, -0.5, 0.5, 2}
//! and point r (a log grid over [0.01, 100], a linear one over [0.5, 2], and
//! ratios packed around r = 1, each clip border and each change of the
//! active flag): central differences D(h) = (L(r + h) - L(r - h)) / 2h at
//! power-of-two steps h halving from r / 16 (near a branch point, from half
//! the distance to it, at least 1e-5) down to the f32 spacing at r, so both
//! ends are exact f32s. Ridders' tableau of Richardson extrapolations of
//! those differences gives an estimate of dL/dr with its own error estimate;
//! the rounding of each f32 L (one f32 spacing) is carried through it as a
//! bound. Entries built on steps too large for the h^2 expansion (the
//! function's own scale, e.g. e for a soft clip tanh((r - 1) / e)) disagree
//! with the smaller steps and are dropped; of the rest, the one with the
//! smallest error plus rounding is kept, and the plugin's dL/dr must lie
//! within 2 x (error + rounding) + 8 f32 epsilons of |dL/dr| of it. So a
//! steep objective is judged as precisely as f32 lets its L be resolved and
//! no more: where that is loose the point is counted as such in the report.
//! Steps whose ends do not share the centre's active flag (a kink lies where
//! the branch changes) are not used; a point with fewer than 3 usable steps
//! is skipped, as are kinks and declared non-smooth points.

use std::sync::Barrier;

use abi::ffi;

use super::{Objective, table_text};

/// One check's verdict.
#[derive(Debug, Clone)]
pub struct CheckOutcome {
    pub name: &'static str,
    pub passed: bool,
    /// What was checked when it passed; the problem count and the first
    /// problem when it failed.
    pub detail: String,
    /// Every problem found, in the order found (empty when it passed).
    pub problems: Vec<String>,
}

impl CheckOutcome {
    fn new(name: &'static str, problems: Vec<String>, ok_detail: String) -> CheckOutcome {
        match problems.first() {
            None => CheckOutcome {
                name,
                passed: true,
                detail: ok_detail,
                problems,
            },
            Some(first) => CheckOutcome {
                name,
                passed: false,
                detail: format!("{} problem(s); first: {first}", problems.len()),
                problems,
            },
        }
    }
}

/// The advantages every check uses: both signs, small and large, and zero.
const ADVANTAGES: [f32; 7] = [-10.0, -1.0, -1e-3, 0.0, 1e-3, 1.0, 10.0];
const THREADS: usize = 8;

/// Runs every check on `objective`.
pub fn run_checks(objective: &Objective) -> Vec<CheckOutcome> {
    let probes: Vec<Probe> = parameter_sets(objective)
        .into_iter()
        .map(|set| Probe::new(objective, set))
        .collect();
    vec![
        check_finite(objective, &probes),
        check_zero_advantage(objective, &probes),
        check_derivative(objective, &probes),
        check_continuity(objective, &probes),
        check_threads(objective),
        check_invalid_params(objective),
    ]
}

/// A human description of the plugin (the descriptor).
pub fn describe(objective: &Objective) -> String {
    format!(
        "plugin      {}\nname        {}\nversion     {}\nabi         {}.{}\nsha256      {}\noutputs     {} (sha256 of its outputs on a fixed probe: equal for a rebuild of the same objective)\ndescription {}\nparameters\n{}",
        objective.path().display(),
        objective.name(),
        objective.version(),
        ffi::ABI_MAJOR,
        objective.abi_minor(),
        objective.sha256(),
        super::behaviour_sha256(objective),
        objective.description(),
        table_text(objective.params())
    )
}

/// The parameter sets every check probes, one per line, with how they were
/// chosen (for the report).
pub fn probed_sets_text(objective: &Objective) -> String {
    let sets = parameter_sets(objective);
    let mut text = format!(
        "probed parameter sets ({}): the defaults, each parameter at each end of its declared range (an exclusive end moved inside by 1e-6 of the range), all at their low ends, all at their high ends",
        sets.len()
    );
    for set in &sets {
        text.push_str("\n  ");
        text.push_str(&show(objective, set));
    }
    text
}

/// The defaults, each parameter at each of its extremes, and all at once.
pub(super) fn parameter_sets(objective: &Objective) -> Vec<Vec<f64>> {
    let defaults: Vec<f64> = objective.params().iter().map(|p| p.default).collect();
    let mut sets = vec![defaults.clone()];
    let extremes: Vec<(f64, f64)> = objective.params().iter().map(|p| p.extremes()).collect();
    for (i, &(lo, hi)) in extremes.iter().enumerate() {
        for v in [lo, hi] {
            let mut set = defaults.clone();
            set[i] = v;
            sets.push(set);
        }
    }
    sets.push(extremes.iter().map(|e| e.0).collect());
    sets.push(extremes.iter().map(|e| e.1).collect());
    sets.dedup();
    sets.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    sets.dedup();
    sets
}

/// One parameter set and the ratios where a plugin's branches meet for it:
/// r = 1 (where every update starts), the clip borders 1 - e and 1 + e when
/// the plugin has an `eps` parameter (the SDK's name for the clip range), and
/// every place where the active-clip flag changes for A = +-1 on [0.001, 5],
/// so that borders under other names are found too. `dense` holds the ratios
/// packed around those points, where a hole in a branch is most likely and a
/// coarse grid steps over it.
struct Probe {
    set: Vec<f64>,
    centres: Vec<f32>,
    dense: Vec<f32>,
}

impl Probe {
    fn new(objective: &Objective, set: Vec<f64>) -> Probe {
        let mut centres = vec![1.0f32];
        if let Some(eps) = objective
            .params()
            .iter()
            .position(|p| p.name == "eps")
            .map(|i| set[i])
        {
            centres.extend([(1.0 - eps) as f32, (1.0 + eps) as f32]);
        }
        // A plugin that fails here fails the finite check, which reports it.
        for adv in [-1.0f32, 1.0] {
            centres.extend(flag_changes(objective, &set, adv).unwrap_or_default());
        }
        centres.retain(|c| *c > 0.0 && c.is_finite());
        sort_dedup(&mut centres);
        let dense = dense_ratios(&centres);
        Probe {
            set,
            centres,
            dense,
        }
    }

    /// The distance from `r` to the nearest centre.
    fn distance(&self, r: f64) -> f64 {
        self.centres
            .iter()
            .map(|&c| (r - f64::from(c)).abs())
            .fold(f64::INFINITY, f64::min)
    }
}

fn sort_dedup(values: &mut Vec<f32>) {
    values.sort_by(f32::total_cmp);
    values.dedup();
}

/// Ratios around each centre c: c and its 8 nearest f32 neighbours on each
/// side, c +- 10^-k for k = 1..7, and c +- m 1e-5 and c +- m 1e-4 for
/// m = 1..20 (so every interval (c, c + 1e-4), (c - 1e-4, c) holds ten
/// points). Only positive ratios are kept.
fn dense_ratios(centres: &[f32]) -> Vec<f32> {
    let mut out = Vec::new();
    for &c in centres {
        let (mut up, mut down) = (c, c);
        out.push(c);
        for _ in 0..8 {
            up = up.next_up();
            down = down.next_down();
            out.extend([up, down]);
        }
        let c = f64::from(c);
        let mut offsets: Vec<f64> = (1..=7).map(|k| 10f64.powi(-k)).collect();
        offsets.extend((1..=20).map(|m| m as f64 * 1e-5));
        offsets.extend((1..=20).map(|m| m as f64 * 1e-4));
        for d in offsets {
            out.extend([(c + d) as f32, (c - d) as f32]);
        }
    }
    out.retain(|r| *r > 0.0 && r.is_finite());
    sort_dedup(&mut out);
    out
}

fn show(objective: &Objective, params: &[f64]) -> String {
    objective.params_label(params)
}

/// Outputs of one batch.
struct Batch {
    loss: Vec<f32>,
    dloss: Vec<f32>,
    active: Vec<u8>,
}

fn eval(
    objective: &Objective,
    ratio: &[f32],
    adv: &[f32],
    params: &[f64],
) -> Result<Batch, String> {
    let n = ratio.len();
    let mut batch = Batch {
        loss: vec![0.0; n],
        dloss: vec![0.0; n],
        active: vec![0; n],
    };
    objective
        .eval(
            ratio,
            adv,
            params,
            &mut batch.loss,
            &mut batch.dloss,
            Some(&mut batch.active),
        )
        .map_err(|e| e.to_string())?;
    Ok(batch)
}

/// `n` ratios log-spaced over [lo, hi].
fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..n)
        .map(|i| (a + (b - a) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// The coarse grid of the continuity check and of the border search.
fn continuity_grid() -> Vec<f32> {
    (1..=5000).map(|i| (i as f64 * 1e-3) as f32).collect()
}

/// Every ratio of the finite and zero-advantage checks for one probe: a log
/// grid over [1e-6, 100], a linear one over [0.5, 1.5], the extremes, and the
/// probe's dense ratios.
fn sweep_ratios(probe: &Probe) -> Vec<f32> {
    let mut ratios: Vec<f32> = log_grid(1e-6, 100.0, 2000)
        .into_iter()
        .map(|r| r as f32)
        .collect();
    ratios.extend((0..=2000).map(|i| 0.5 + i as f32 / 2000.0));
    ratios.extend([1e-6, 1.0, 100.0]);
    ratios.extend_from_slice(&probe.dense);
    sort_dedup(&mut ratios);
    ratios
}

fn check_finite(objective: &Objective, probes: &[Probe]) -> CheckOutcome {
    let mut problems = Vec::new();
    let mut points = 0usize;
    for probe in probes {
        let ratios = sweep_ratios(probe);
        let (r, a): (Vec<f32>, Vec<f32>) = ADVANTAGES
            .iter()
            .flat_map(|&a| ratios.iter().map(move |&r| (r, a)))
            .unzip();
        points += r.len();
        if let Err(e) = eval(objective, &r, &a, &probe.set) {
            problems.push(format!("with {}: {e}", show(objective, &probe.set)));
        }
    }
    CheckOutcome::new(
        "finite",
        problems,
        format!(
            "L and dL/dr finite at {points} points (r in [1e-6, 100], packed around r = 1 and each clip border; A in {ADVANTAGES:?}) over {} parameter sets",
            probes.len()
        ),
    )
}

/// The built-ins' convention (docs/spec/objectives.md): A == 0 gives L = 0,
/// dL/dr = 0 and an inactive clip, whatever r. Checked for +0 and -0.
fn check_zero_advantage(objective: &Objective, probes: &[Probe]) -> CheckOutcome {
    let mut problems = Vec::new();
    let mut points = 0usize;
    for probe in probes {
        let ratios = sweep_ratios(probe);
        for zero in [0.0f32, -0.0] {
            let a = vec![zero; ratios.len()];
            points += ratios.len();
            let batch = match eval(objective, &ratios, &a, &probe.set) {
                Ok(b) => b,
                Err(e) => {
                    problems.push(format!("with {}: {e}", show(objective, &probe.set)));
                    continue;
                }
            };
            for (i, &r) in ratios.iter().enumerate() {
                let (l, d, act) = (batch.loss[i], batch.dloss[i], batch.active[i]);
                if l != 0.0 || d != 0.0 || act != 0 {
                    problems.push(format!(
                        "with {}: at r = {r}, A = {zero}: L = {l}, dL/dr = {d}, active = {act}; A = 0 must give L = 0, dL/dr = 0 and active = 0",
                        show(objective, &probe.set)
                    ));
                }
            }
        }
    }
    CheckOutcome::new(
        "zero-advantage",
        problems,
        format!("A = 0 (and -0) gives L = 0, dL/dr = 0, active = 0 at {points} points"),
    )
}

/// The signs and sizes of A the derivative check probes.
const DERIVATIVE_ADVANTAGES: [f32; 4] = [-2.0, -0.5, 0.5, 2.0];
/// The largest step of a sweep, relative to the ratio: h <= r / 16.
const MAX_RELATIVE_STEP: f64 = 1.0 / 16.0;
/// The fewest steps a sweep needs: two central differences give one
/// extrapolation and its error estimate; three give a second opinion.
const MIN_STEPS: usize = 3;
/// How many times its own error estimate (truncation and rounding) the
/// extrapolated difference may differ from the plugin's dL/dr.
const SAFETY: f64 = 2.0;
/// A tolerance above this share of |dL/dr| + 1e-3 means f32 could not
/// resolve the derivative there: the point still counts, but as `loose`.
const LOOSE: f64 = 0.1;

/// The steps of one point's sweep: powers of two from the largest at most
/// `h_max` (and r / 16) down to the f32 spacing at `c`, largest first. Both
/// ends c - h and c + h of a power-of-two step at least that spacing are
/// f32s themselves, so each difference is exactly central (a step whose end
/// rounds, across a power of two, is dropped with all larger ones).
fn sweep_steps(c: f32, h_max: f64) -> Vec<f64> {
    let spacing = f64::from(c.next_up() - c);
    let top = h_max.min(MAX_RELATIVE_STEP * f64::from(c));
    if top.is_nan() || top < spacing {
        return Vec::new();
    }
    let mut h = 2f64.powi(top.log2().floor() as i32);
    let mut steps = Vec::new();
    while h >= spacing {
        steps.push(h);
        h /= 2.0;
    }
    steps
}

/// The gap between `x` and the next f32 away from zero: twice the rounding
/// bound of an f32 result of that size, the noise allowed in each L.
fn f32_spacing(x: f64) -> f64 {
    let x = (x.abs() as f32).max(f32::MIN_POSITIVE);
    f64::from(x.next_up() - x)
}

/// One point's extrapolated derivative.
#[derive(Debug, Clone, Copy)]
struct Extrapolated {
    /// The Richardson estimate of dL/dr.
    value: f64,
    /// Its truncation error estimate: how far it moved from the two
    /// lower-order entries it was built from (Ridders' estimate).
    truncation: f64,
    /// A bound on what the rounding of every L it uses (one f32 spacing
    /// each) can move it by, carried through the extrapolation.
    rounding: f64,
    /// The smallest step it uses.
    step: f64,
}

impl Extrapolated {
    fn tolerance(&self, d: f64) -> f64 {
        SAFETY * (self.truncation + self.rounding) + 8.0 * f64::from(f32::EPSILON) * d.abs()
    }
}

/// Ridders' method on central differences at halving steps: `diffs[i]` is
/// the difference quotient at step h_0 / 2^i with its rounding bound. The
/// tableau's entry (i, j) removes the h^2 .. h^(2j) terms:
/// T(i, j) = T(i, j-1) + (T(i, j-1) - T(i-1, j-1)) / (4^j - 1), and its error
/// estimate is the larger of its distances to T(i, j-1) and T(i-1, j-1).
///
/// An entry is kept only when every smaller step agrees with it: once the
/// steps are small enough for the h^2 expansion to hold (the function's own
/// scale, e.g. e for tanh((r - 1) / e)), halving the step shrinks a
/// difference's error about 4-fold, up to its rounding. Steps far larger
/// than that scale give differences that agree with each other (all near 0
/// across a steep step, say, or doubling at each halving) but not with the
/// small steps, and the entries built on them are thrown out. Of the entries kept, the one with the smallest error
/// estimate plus rounding bound wins: large steps carry truncation, small
/// ones rounding, and the best lies between. None kept: f32 cannot resolve
/// the derivative at this point.
fn richardson(diffs: &[(f64, f64)], steps: &[f64]) -> Option<Extrapolated> {
    let n = diffs.len();
    let mut value = vec![vec![0.0f64; n]; n];
    let mut rounding = vec![vec![0.0f64; n]; n];
    let mut best: Option<Extrapolated> = None;
    let total = |e: &Extrapolated| e.truncation + e.rounding;
    for i in 0..n {
        (value[i][0], rounding[i][0]) = diffs[i];
        let mut fac = 1.0;
        for j in 1..=i {
            fac *= 4.0;
            value[i][j] = value[i][j - 1] + (value[i][j - 1] - value[i - 1][j - 1]) / (fac - 1.0);
            rounding[i][j] = (fac * rounding[i][j - 1] + rounding[i - 1][j - 1]) / (fac - 1.0);
            let truncation = (value[i][j] - value[i][j - 1])
                .abs()
                .max((value[i][j] - value[i - 1][j - 1]).abs());
            let candidate = Extrapolated {
                value: value[i][j],
                truncation,
                rounding: rounding[i][j],
                step: steps[i],
            };
            if best.is_some_and(|b| total(&candidate) >= total(&b)) {
                continue;
            }
            // The largest step it uses is h_(i-j). If the h^2 expansion
            // holds there, each halving of the step shrinks the difference's
            // error |D_k - f'| at least 4-fold (2-fold allowed here), and
            // |f' - T| is within the error estimate: so every smaller step's
            // D_k must lie within that shrinking distance of T, give or take
            // the estimate and the roundings.
            let base = i - j;
            let far = (diffs[base].0 - candidate.value).abs() + truncation + diffs[base].1;
            let agrees = diffs[base + 1..].iter().enumerate().all(|(m, &(d, rho))| {
                (d - candidate.value).abs()
                    <= 2.0 * far * 0.25f64.powi(m as i32 + 1)
                        + truncation
                        + candidate.rounding
                        + rho
            });
            if agrees {
                best = Some(candidate);
            }
        }
    }
    best
}

/// One point of the derivative check: its ratio and its sweep's steps.
struct SweepPoint {
    r: f32,
    steps: Vec<f64>,
}

/// The derivative check's points for one probe: a log grid over [0.01, 100]
/// and a linear one over [0.5, 2], each with steps up to r / 16, and the
/// probe's dense ratios, whose steps start at half the distance to the
/// nearest branch point (but at least 1e-5) and sweep down from there.
fn derivative_points(probe: &Probe) -> Vec<SweepPoint> {
    let mut coarse: Vec<f32> = log_grid(1e-2, 100.0, 400)
        .into_iter()
        .map(|r| r as f32)
        .collect();
    coarse.extend((0..=600).map(|i| (0.5 + 1.5 * i as f64 / 600.0) as f32));
    sort_dedup(&mut coarse);
    let mut points: Vec<SweepPoint> = coarse
        .into_iter()
        .map(|r| SweepPoint {
            r,
            steps: sweep_steps(r, f64::INFINITY),
        })
        .collect();
    points.extend(probe.dense.iter().map(|&r| SweepPoint {
        r,
        steps: sweep_steps(r, (probe.distance(f64::from(r)) / 2.0).max(1e-5)),
    }));
    points.retain(|p| p.steps.len() >= MIN_STEPS);
    points
}

/// The derivative check's counts, for its report.
#[derive(Default)]
struct DerivativeStats {
    compared: usize,
    loose: usize,
    skipped: usize,
    unresolved: usize,
    relative_tolerances: Vec<f64>,
}

fn check_derivative(objective: &Objective, probes: &[Probe]) -> CheckOutcome {
    let mut problems = Vec::new();
    let mut stats = DerivativeStats::default();
    for probe in probes {
        let points = derivative_points(probe);
        // Per point and advantage: r, then c - h and c + h for each step.
        let (mut r, mut a, mut offsets) = (Vec::new(), Vec::new(), Vec::new());
        for &adv in &DERIVATIVE_ADVANTAGES {
            for point in &points {
                offsets.push(r.len());
                r.push(point.r);
                for &h in &point.steps {
                    let c = f64::from(point.r);
                    r.extend([(c - h) as f32, (c + h) as f32]);
                }
                a.resize(r.len(), adv);
            }
        }
        let batch = match eval(objective, &r, &a, &probe.set) {
            Ok(b) => b,
            Err(e) => {
                problems.push(format!("with {}: {e}", show(objective, &probe.set)));
                continue;
            }
        };
        for (k, &at) in offsets.iter().enumerate() {
            let point = &points[k % points.len()];
            let c = f64::from(r[at]);
            // The steps usable here: from the smallest up, as long as both
            // ends keep the centre's active flag (a kink lies where the
            // branch changes: stay away from those) and are exactly central.
            let flag = batch.active[at];
            let mut usable = 0;
            for (j, &h) in point.steps.iter().enumerate().rev() {
                let (m, p) = (at + 1 + 2 * j, at + 2 + 2 * j);
                let central = f64::from(r[p]) - c == h && c - f64::from(r[m]) == h;
                if !central || batch.active[m] != flag || batch.active[p] != flag {
                    break;
                }
                usable += 1;
            }
            if usable < MIN_STEPS {
                stats.skipped += 1;
                continue;
            }
            let first = point.steps.len() - usable;
            let diffs: Vec<(f64, f64)> = (first..point.steps.len())
                .map(|j| {
                    let (lm, lp) = (
                        f64::from(batch.loss[at + 1 + 2 * j]),
                        f64::from(batch.loss[at + 2 + 2 * j]),
                    );
                    let h = point.steps[j];
                    let noise = f32_spacing(lm.abs().max(lp.abs()));
                    ((lp - lm) / (2.0 * h), noise / h)
                })
                .collect();
            let Some(estimate) = richardson(&diffs, &point.steps[first..]) else {
                stats.unresolved += 1;
                continue;
            };
            let d = f64::from(batch.dloss[at]);
            let tolerance = estimate.tolerance(d);
            stats.compared += 1;
            if tolerance > LOOSE * (d.abs() + 1e-3) {
                stats.loose += 1;
            } else {
                stats.relative_tolerances.push(tolerance / (d.abs() + 1e-3));
            }
            if (estimate.value - d).abs() > tolerance {
                problems.push(format!(
                    "with {}: at r = {}, A = {}: dL/dr = {d} but the extrapolated central difference gives {} +- {:.3e} (truncation {:.1e}, rounding {:.1e}, steps down to {:.2e})",
                    show(objective, &probe.set),
                    r[at],
                    a[at],
                    estimate.value,
                    tolerance,
                    estimate.truncation,
                    estimate.rounding,
                    estimate.step,
                ));
            }
        }
    }
    let median = {
        let t = &mut stats.relative_tolerances;
        t.sort_by(f64::total_cmp);
        t.get(t.len() / 2).copied().unwrap_or(f64::NAN)
    };
    CheckOutcome::new(
        "derivative",
        problems,
        format!(
            "dL/dr matches Richardson-extrapolated central differences (steps halving from r/16 down to the f32 spacing; tolerance {SAFETY} x the estimate's own truncation and rounding error) at {} points (r in [0.01, 100], packed around r = 1 and each clip border; A in {DERIVATIVE_ADVANTAGES:?}); median tolerance {median:.1e} x (|dL/dr| + 1e-3); {} points where f32 resolves dL/dr only to over {LOOSE} x that; {} points skipped next to a branch change and {} where no step sweep converged in f32",
            stats.compared, stats.loose, stats.skipped, stats.unresolved
        ),
    )
}

/// Where the active flag changes on the continuity grid for advantage `adv`:
/// for each change, the last f32 with the left-hand flag.
fn flag_changes(objective: &Objective, set: &[f64], adv: f32) -> Result<Vec<f32>, String> {
    let ratios = continuity_grid();
    let batch = eval(objective, &ratios, &vec![adv; ratios.len()], set)?;
    let mut changes = Vec::new();
    for i in 0..ratios.len() - 1 {
        if batch.active[i] != batch.active[i + 1] {
            changes.push(bisect_flip(objective, set, adv, ratios[i], ratios[i + 1])?);
        }
    }
    Ok(changes)
}

/// The largest f32 in [lo, hi) whose active flag equals `flag_lo`, by
/// bisection on the f32 grid (between two points with different flags).
fn bisect_flip(
    objective: &Objective,
    set: &[f64],
    adv: f32,
    mut lo: f32,
    mut hi: f32,
) -> Result<f32, String> {
    let flag = |r: f32| eval(objective, &[r], &[adv], set).map(|b| b.active[0]);
    let flag_lo = flag(lo)?;
    while lo.next_up() < hi {
        let mid = midpoint(lo, hi);
        if flag(mid)? == flag_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// An f32 strictly between `lo` and `hi` (which are at least two f32 apart).
fn midpoint(lo: f32, hi: f32) -> f32 {
    let mid = lo + (hi - lo) / 2.0;
    if mid <= lo {
        lo.next_up()
    } else if mid >= hi {
        hi.next_down()
    } else {
        mid
    }
}

/// How far apart L may be at two neighbouring f32 ratios: a continuous L
/// moves by a few of its own ulps there; 1e-5 relative is far above that and
/// far below any jump worth reporting.
fn jump_tolerance(l: f64) -> f64 {
    1e-5 * (1.0 + l.abs())
}

/// Whether L jumps in [lo, hi], judged on L alone: repeatedly halves the
/// interval, keeping the half over which L changes more, until the two ends
/// are neighbouring f32s. A continuous L then changes by next to nothing;
/// a jump keeps its full size at every level. Returns the jump's ends.
fn refine_jump(
    objective: &Objective,
    set: &[f64],
    adv: f32,
    mut lo: f32,
    mut hi: f32,
) -> Result<Option<(f32, f64, f64)>, String> {
    let loss = |r: &[f32]| -> Result<Vec<f64>, String> {
        let b = eval(objective, r, &vec![adv; r.len()], set)?;
        Ok(b.loss.iter().map(|&l| f64::from(l)).collect())
    };
    let ends = loss(&[lo, hi])?;
    let (mut l_lo, mut l_hi) = (ends[0], ends[1]);
    while lo.next_up() < hi {
        let mid = midpoint(lo, hi);
        let l_mid = loss(&[mid])?[0];
        if (l_mid - l_lo).abs() >= (l_hi - l_mid).abs() {
            (hi, l_hi) = (mid, l_mid);
        } else {
            (lo, l_lo) = (mid, l_mid);
        }
    }
    Ok(((l_hi - l_lo).abs() > jump_tolerance(l_lo)).then_some((lo, l_lo, l_hi)))
}

/// Continuity of L in r, judged on L alone (a plugin's own dL/dr is what the
/// derivative check tests, so it must not decide here). On the grid (step
/// 1e-3 on [0.001, 5], plus the dense ratios) an interval is a suspect when L
/// changes over it much faster than over both neighbouring intervals, or
/// when the active flag changes in it; each suspect is then refined down to
/// neighbouring f32s, and only a change that survives is a jump.
fn check_continuity(objective: &Objective, probes: &[Probe]) -> CheckOutcome {
    let mut problems = Vec::new();
    let mut suspects = 0usize;
    for probe in probes {
        let mut ratios = continuity_grid();
        ratios.extend(probe.dense.iter().filter(|&&r| r <= 5.0));
        sort_dedup(&mut ratios);
        for adv in [-2.0f32, -1.0, 1.0, 2.0] {
            let a = vec![adv; ratios.len()];
            let batch = match eval(objective, &ratios, &a, &probe.set) {
                Ok(b) => b,
                Err(e) => {
                    problems.push(format!("with {}: {e}", show(objective, &probe.set)));
                    continue;
                }
            };
            let l: Vec<f64> = batch.loss.iter().map(|&v| f64::from(v)).collect();
            let slope = |i: usize| (l[i + 1] - l[i]).abs() / f64::from(ratios[i + 1] - ratios[i]);
            let n = ratios.len() - 1;
            for i in 0..n {
                let dr = f64::from(ratios[i + 1] - ratios[i]);
                let left = if i > 0 { slope(i - 1) } else { 0.0 };
                let right = if i + 1 < n { slope(i + 1) } else { 0.0 };
                let steep =
                    (l[i + 1] - l[i]).abs() > 2.0 * left.max(right) * dr + jump_tolerance(l[i]);
                if !steep && batch.active[i] == batch.active[i + 1] {
                    continue;
                }
                suspects += 1;
                match refine_jump(objective, &probe.set, adv, ratios[i], ratios[i + 1]) {
                    Err(e) => problems.push(e),
                    Ok(None) => {}
                    Ok(Some((at, from, to))) => problems.push(format!(
                        "with {}: A = {adv}: L jumps from {from} to {to} between r = {at} and the next f32",
                        show(objective, &probe.set)
                    )),
                }
            }
        }
    }
    CheckOutcome::new(
        "continuity",
        problems,
        format!(
            "L continuous in r on [0.001, 5] (grid step 1e-3, packed around r = 1 and each clip border): {suspects} steep or branch-changing intervals refined to neighbouring f32s, none a jump"
        ),
    )
}

fn check_threads(objective: &Objective) -> CheckOutcome {
    let params: Vec<f64> = objective.params().iter().map(|p| p.default).collect();
    let n = 1 << 16;
    let r: Vec<f32> = (0..n)
        .map(|i| 0.2 + 1.6 * ((i * 7919) % n) as f32 / n as f32)
        .collect();
    let a: Vec<f32> = (0..n).map(|i| ADVANTAGES[i % ADVANTAGES.len()]).collect();
    let reference = match eval(objective, &r, &a, &params) {
        Ok(b) => b,
        Err(e) => return CheckOutcome::new("threads", vec![e], String::new()),
    };
    let barrier = Barrier::new(THREADS);
    let problems: Vec<String> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..THREADS)
            .map(|t| {
                let (barrier, r, a, params, reference) = (&barrier, &r, &a, &params, &reference);
                scope.spawn(move || {
                    let mut problems = Vec::new();
                    for round in 0..4 {
                        barrier.wait();
                        match eval(objective, r, a, params) {
                            Err(e) => problems.push(format!("thread {t}: {e}")),
                            Ok(b) => {
                                let same = bits(&b.loss) == bits(&reference.loss)
                                    && bits(&b.dloss) == bits(&reference.dloss)
                                    && b.active == reference.active;
                                if !same {
                                    problems.push(format!(
                                        "thread {t}, round {round}: results differ from the single-threaded call"
                                    ));
                                }
                            }
                        }
                    }
                    problems
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| {
                h.join()
                    .unwrap_or_else(|_| vec!["a check thread panicked".into()])
            })
            .collect()
    });
    CheckOutcome::new(
        "threads",
        problems,
        format!("{THREADS} threads x 4 concurrent calls of {n} samples give bit-identical results"),
    )
}

fn bits(values: &[f32]) -> Vec<u32> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// Values a parameter must refuse.
fn bad_values(spec: &super::ParamSpec) -> Vec<f64> {
    let span = (spec.max - spec.min).abs().max(1.0);
    let mut values = vec![
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        spec.min - span,
        spec.max + span,
    ];
    if spec.min_exclusive {
        values.push(spec.min);
    }
    if spec.max_exclusive {
        values.push(spec.max);
    }
    values
}

fn check_invalid_params(objective: &Objective) -> CheckOutcome {
    let defaults: Vec<f64> = objective.params().iter().map(|p| p.default).collect();
    let (r, a) = ([1.0f32, 1.5], [1.0f32, -1.0]);
    let mut problems = Vec::new();
    let mut tried = 0usize;
    let plugin_refuses = |values: &[f64], what: String| -> Option<String> {
        let (mut loss, mut dloss) = ([0.0f32; 2], [0.0f32; 2]);
        match objective.call_raw(&r, &a, values, &mut loss, &mut dloss, None) {
            Ok(outcome) if outcome.status == ffi::STATUS_INVALID_ARGUMENT => None,
            Ok(outcome) => Some(format!(
                "{what}: the plugin returned status {} ({}), expected {} (invalid argument)",
                outcome.status,
                ffi::status_name(outcome.status),
                ffi::STATUS_INVALID_ARGUMENT
            )),
            Err(e) => Some(e.to_string()),
        }
    };
    for (i, spec) in objective.params().iter().enumerate() {
        for value in bad_values(spec) {
            tried += 1;
            let mut values = defaults.clone();
            values[i] = value;
            problems.extend(plugin_refuses(&values, format!("{} = {value}", spec.name)));
            if objective
                .resolve_params(&[(spec.name.clone(), value)])
                .is_ok()
            {
                problems.push(format!("{} = {value}: the host accepted it", spec.name));
            }
        }
    }
    let mut extra = defaults.clone();
    extra.push(0.5);
    tried += 1;
    problems.extend(plugin_refuses(
        &extra,
        format!(
            "{} parameter values instead of {}",
            extra.len(),
            defaults.len()
        ),
    ));
    CheckOutcome::new(
        "invalid-params",
        problems,
        format!(
            "{tried} invalid parameter inputs refused by the plugin (status invalid argument) and the host"
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of `f` at `c` over `steps`, with L rounded to f32
    /// as a plugin returns it, and their rounding bounds.
    fn diffs(f: impl Fn(f64) -> f64, c: f32, steps: &[f64]) -> Vec<(f64, f64)> {
        let c = f64::from(c);
        steps
            .iter()
            .map(|&h| {
                let (lm, lp) = (f(c - h) as f32, f(c + h) as f32);
                let (lm, lp) = (f64::from(lm), f64::from(lp));
                let noise = f32_spacing(lm.abs().max(lp.abs()));
                ((lp - lm) / (2.0 * h), noise / h)
            })
            .collect()
    }

    #[test]
    fn a_smooth_function_is_extrapolated_to_within_its_error_estimate() {
        let steps = sweep_steps(1.5, f64::INFINITY);
        let e = richardson(&diffs(f64::sin, 1.5, &steps), &steps).unwrap();
        let truth = 1.5f64.cos();
        assert!((e.value - truth).abs() <= e.tolerance(truth), "{e:?}");
        assert!(e.tolerance(truth) < 1e-4, "{e:?}");
    }

    /// The soft clip at eps = 1e-6: steps far above eps see L as a
    /// step of height 2 eps, whose differences agree on a slope near 0; the
    /// extrapolation must not keep them (dL/dr = 1 at r = 1).
    #[test]
    fn steps_far_above_the_functions_scale_are_not_trusted() {
        let eps = 1e-6;
        let f = |r: f64| 1.0 + eps * ((r - 1.0) / eps).tanh();
        let steps = sweep_steps(1.0, f64::INFINITY);
        let e = richardson(&diffs(f, 1.0, &steps), &steps).unwrap();
        assert!((e.value - 1.0).abs() <= e.tolerance(1.0), "{e:?}");
        // And a derivative of the wrong sign is still told apart.
        assert!((e.value + 1.0).abs() > e.tolerance(-1.0), "{e:?}");
    }

    #[test]
    fn every_step_is_a_power_of_two_with_exact_f32_ends() {
        for c in [0.01f32, 0.7, 1.0, 1.9999, 37.0] {
            let steps = sweep_steps(c, f64::INFINITY);
            assert!(steps.len() >= MIN_STEPS, "{c}");
            for h in steps {
                assert_eq!(h.log2().fract(), 0.0);
                let c = f64::from(c);
                assert!(h <= c / 16.0);
                assert_eq!(f64::from((c - h) as f32), c - h, "{c} - {h}");
            }
        }
    }
}

//! `host objective check`: the conformance checks a plugin author runs before
//! training. Each check reports pass or fail with the first problem found.

use std::sync::Barrier;

use abi::ffi;

use super::{Objective, table_text};

/// One check's verdict.
#[derive(Debug, Clone)]
pub struct CheckOutcome {
    pub name: &'static str,
    pub passed: bool,
    pub detail: String,
}

impl CheckOutcome {
    fn new(name: &'static str, problems: Vec<String>, ok_detail: String) -> CheckOutcome {
        match problems.first() {
            None => CheckOutcome {
                name,
                passed: true,
                detail: ok_detail,
            },
            Some(first) => CheckOutcome {
                name,
                passed: false,
                detail: format!("{} problem(s); first: {first}", problems.len()),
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

fn check_derivative(objective: &Objective, probes: &[Probe]) -> CheckOutcome {
    let mut coarse = log_grid(1e-2, 100.0, 400);
    coarse.extend((0..=600).map(|i| 0.5 + 1.5 * i as f64 / 600.0));
    let signs = [-2.0f32, -0.5, 0.5, 2.0];
    let mut problems = Vec::new();
    let mut compared = 0usize;
    for probe in probes {
        // (centre, step) pairs: the coarse grid with a relative step of 1e-3;
        // the dense ratios with a step that reaches at most halfway to the
        // nearest branch point (but at least 1e-5, below which f32 rounding
        // swamps the difference; a step across a flagged kink is skipped).
        let mut centres: Vec<(f64, f64)> = coarse.iter().map(|&c| (c, 1e-3 * c)).collect();
        centres.extend(probe.dense.iter().map(|&c| {
            let c = f64::from(c);
            let h = (probe.distance(c) / 2.0).min(1e-3 * c).max(1e-5);
            (c, h)
        }));
        centres.retain(|&(c, h)| c - h > 0.0);
        let mut r = Vec::new();
        let mut a = Vec::new();
        for &adv in &signs {
            for &(c, h) in &centres {
                r.extend([(c - h) as f32, c as f32, (c + h) as f32]);
                a.extend([adv; 3]);
            }
        }
        let batch = match eval(objective, &r, &a, &probe.set) {
            Ok(b) => b,
            Err(e) => {
                problems.push(format!("with {}: {e}", show(objective, &probe.set)));
                continue;
            }
        };
        for i in (0..r.len()).step_by(3) {
            // A kink lies where the branch changes: stay away from those.
            if batch.active[i] != batch.active[i + 1] || batch.active[i + 1] != batch.active[i + 2]
            {
                continue;
            }
            let (lm, lp) = (f64::from(batch.loss[i]), f64::from(batch.loss[i + 2]));
            let width = f64::from(r[i + 2]) - f64::from(r[i]);
            let fd = (lp - lm) / width;
            let d = f64::from(batch.dloss[i + 1]);
            let rounding = 4.0 * f64::from(f32::EPSILON) * lm.abs().max(lp.abs()) / width;
            compared += 1;
            if (fd - d).abs() > 2e-3 * (1.0 + d.abs()) + rounding {
                problems.push(format!(
                    "with {}: at r = {}, A = {}: dL/dr = {d} but central difference gives {fd}",
                    show(objective, &probe.set),
                    r[i + 1],
                    a[i + 1]
                ));
            }
        }
    }
    CheckOutcome::new(
        "derivative",
        problems,
        format!(
            "dL/dr matches central differences at {compared} points (packed around r = 1 and each clip border) away from branch changes"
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

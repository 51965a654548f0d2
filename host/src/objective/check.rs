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
    let sets = parameter_sets(objective);
    vec![
        check_finite(objective, &sets),
        check_derivative(objective, &sets),
        check_continuity(objective, &sets),
        check_threads(objective),
        check_invalid_params(objective),
    ]
}

/// A human description of the plugin (the descriptor).
pub fn describe(objective: &Objective) -> String {
    format!(
        "plugin      {}\nname        {}\nversion     {}\nabi         {}.{}\nsha256      {}\ndescription {}\nparameters\n{}",
        objective.path().display(),
        objective.name(),
        objective.version(),
        ffi::ABI_MAJOR,
        objective.abi_minor(),
        objective.sha256(),
        objective.description(),
        table_text(objective.params())
    )
}

/// The defaults, each parameter at each of its extremes, and all at once.
fn parameter_sets(objective: &Objective) -> Vec<Vec<f64>> {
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

fn check_finite(objective: &Objective, sets: &[Vec<f64>]) -> CheckOutcome {
    let mut ratios: Vec<f32> = log_grid(1e-6, 100.0, 2000)
        .into_iter()
        .map(|r| r as f32)
        .collect();
    ratios.extend((0..=2000).map(|i| 0.5 + i as f32 / 2000.0));
    ratios.extend([1e-6, 1.0, 100.0]);
    let (r, a): (Vec<f32>, Vec<f32>) = ADVANTAGES
        .iter()
        .flat_map(|&a| ratios.iter().map(move |&r| (r, a)))
        .unzip();
    let problems: Vec<String> = sets
        .iter()
        .filter_map(|set| {
            eval(objective, &r, &a, set)
                .err()
                .map(|e| format!("with {}: {e}", show(objective, set)))
        })
        .collect();
    CheckOutcome::new(
        "finite",
        problems,
        format!(
            "L and dL/dr finite at {} points (r in [1e-6, 100], A in {ADVANTAGES:?}) for {} parameter sets",
            r.len(),
            sets.len()
        ),
    )
}

fn check_derivative(objective: &Objective, sets: &[Vec<f64>]) -> CheckOutcome {
    let mut centres = log_grid(1e-2, 100.0, 400);
    centres.extend((0..=600).map(|i| 0.5 + 1.5 * i as f64 / 600.0));
    let signs = [-2.0f32, -0.5, 0.5, 2.0];
    let mut problems = Vec::new();
    let mut compared = 0usize;
    for set in sets {
        let mut r = Vec::new();
        let mut a = Vec::new();
        for &adv in &signs {
            for &c in &centres {
                let h = 1e-3 * c;
                r.extend([(c - h) as f32, c as f32, (c + h) as f32]);
                a.extend([adv; 3]);
            }
        }
        let batch = match eval(objective, &r, &a, set) {
            Ok(b) => b,
            Err(e) => {
                problems.push(format!("with {}: {e}", show(objective, set)));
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
                    show(objective, set),
                    r[i + 1],
                    a[i + 1]
                ));
            }
        }
    }
    CheckOutcome::new(
        "derivative",
        problems,
        format!("dL/dr matches central differences at {compared} points away from branch changes"),
    )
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
        let mid = lo + (hi - lo) / 2.0;
        let mid = if mid <= lo {
            lo.next_up()
        } else if mid >= hi {
            hi.next_down()
        } else {
            mid
        };
        if flag(mid)? == flag_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

fn check_continuity(objective: &Objective, sets: &[Vec<f64>]) -> CheckOutcome {
    let step = 1e-3f64;
    let ratios: Vec<f32> = (1..=5000).map(|i| (i as f64 * step) as f32).collect();
    let mut problems = Vec::new();
    let mut borders = 0usize;
    for set in sets {
        for adv in [-2.0f32, -1.0, 1.0, 2.0] {
            let a = vec![adv; ratios.len()];
            let batch = match eval(objective, &ratios, &a, set) {
                Ok(b) => b,
                Err(e) => {
                    problems.push(format!("with {}: {e}", show(objective, set)));
                    continue;
                }
            };
            for i in 0..ratios.len() - 1 {
                let (l0, l1) = (f64::from(batch.loss[i]), f64::from(batch.loss[i + 1]));
                let slope = f64::from(batch.dloss[i].abs().max(batch.dloss[i + 1].abs()));
                let dr = f64::from(ratios[i + 1] - ratios[i]);
                if (l1 - l0).abs() > 2.0 * slope * dr + 1e-5 * (1.0 + l0.abs()) {
                    problems.push(format!(
                        "with {}: A = {adv}: L jumps from {l0} at r = {} to {l1} at r = {}",
                        show(objective, set),
                        ratios[i],
                        ratios[i + 1]
                    ));
                }
                if batch.active[i] == batch.active[i + 1] {
                    continue;
                }
                // The branch changes in (r_i, r_i+1): compare L on both sides
                // of the change, one f32 step apart.
                borders += 1;
                let outcome =
                    bisect_flip(objective, set, adv, ratios[i], ratios[i + 1]).and_then(|left| {
                        let right = left.next_up();
                        eval(objective, &[left, right], &[adv, adv], set).map(|b| (left, right, b))
                    });
                match outcome {
                    Err(e) => problems.push(e),
                    Ok((left, right, b)) => {
                        let (l0, l1) = (f64::from(b.loss[0]), f64::from(b.loss[1]));
                        let slope = f64::from(b.dloss[0].abs().max(b.dloss[1].abs()));
                        let gap = 2.0 * slope * f64::from(right - left) + 1e-5 * (1.0 + l0.abs());
                        if (l1 - l0).abs() > gap {
                            problems.push(format!(
                                "with {}: A = {adv}: L jumps from {l0} to {l1} where the branch changes at r = {left}",
                                show(objective, set)
                            ));
                        }
                    }
                }
            }
        }
    }
    CheckOutcome::new(
        "continuity",
        problems,
        format!(
            "L continuous in r on [0.001, 5] (grid step 1e-3) and across {borders} branch changes"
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

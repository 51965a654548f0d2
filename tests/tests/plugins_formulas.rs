//! Every built-in plugin against reference values computed here from
//! `docs/spec/objectives.md` (std `tanh`, `sech^2 = 1 - tanh^2`, the
//! spec's table written out again; nothing from `abi::clip`), plus central
//! finite differences of dL/dr away from the kinks. The C plugin is tested the
//! same way, both as cargo builds it and compiled standalone from its source.

use std::path::{Path, PathBuf};

use host::objective::{Objective, locate};

#[path = "../../abi/tests/support/c_compiler.rs"]
mod c_compiler;
use c_compiler::build_plugin;

#[derive(Clone, Copy, PartialEq, Debug)]
enum Kind {
    Ppo,
    Rb,
    Ppos,
    Alr,
    PpoAlr,
    RbAlr,
    DualClip,
}

/// `(value, slope)` of the activated ratio f(r) = e / tanh(e) tanh(r - 1) + 1.
fn activated(r: f64, e: f64) -> (f64, f64) {
    let k = e / e.tanh();
    let t = (r - 1.0).tanh();
    (k * t + 1.0, k * (1.0 - t * t))
}

fn unclipped(kind: Kind, r: f64, e: f64) -> (f64, f64) {
    match kind {
        Kind::Alr | Kind::PpoAlr | Kind::RbAlr => activated(r, e),
        _ => (r, 1.0),
    }
}

/// F(r) outside [1-e, 1+e]; `side` = -1 below, +1 above.
fn clip_fn(kind: Kind, r: f64, e: f64, a: f64, side: f64) -> (f64, f64) {
    let t = (r - 1.0).tanh();
    match kind {
        Kind::Ppo | Kind::PpoAlr | Kind::DualClip => (1.0 + side * e, 0.0),
        Kind::Rb | Kind::RbAlr => (-a * r + (1.0 + a) * (1.0 + side * e), -a),
        Kind::Ppos | Kind::Alr => (-a * t + 1.0 + side * (e + a * e.tanh()), -a * (1.0 - t * t)),
    }
}

/// The full clipping function F(r) of the spec's table.
fn clip_everywhere(kind: Kind, r: f64, e: f64, a: f64) -> f64 {
    if r < 1.0 - e {
        clip_fn(kind, r, e, a, -1.0).0
    } else if r > 1.0 + e {
        clip_fn(kind, r, e, a, 1.0).0
    } else {
        unclipped(kind, r, e).0
    }
}

/// `(L, dL/dr, active)` by the spec's closed-form branches. `p2` is alpha,
/// or the dual-clip bound c for `DualClip`.
fn reference(kind: Kind, r: f32, adv: f32, e: f64, p2: f64) -> (f64, f64, bool) {
    if adv == 0.0 {
        return (0.0, 0.0, false);
    }
    let (lo, hi) = ((1.0 - e) as f32, (1.0 + e) as f32);
    let (rr, aa) = (f64::from(r), f64::from(adv));
    let alpha = if kind == Kind::DualClip { 0.0 } else { p2 };
    let ((v, s), active) = if adv > 0.0 && r > hi {
        (clip_fn(kind, rr, e, alpha, 1.0), true)
    } else if adv < 0.0 && r < lo {
        (clip_fn(kind, rr, e, alpha, -1.0), true)
    } else if kind == Kind::DualClip && adv < 0.0 && r > p2 as f32 {
        ((p2, 0.0), true)
    } else {
        (unclipped(kind, rr, e), false)
    };
    (aa * v, aa * s, active)
}

/// The definition itself, min(U A, F A) (dual clip: max(that, c A)), to prove
/// the branch reference above right wherever r is not on a border.
fn by_definition(kind: Kind, r: f64, adv: f64, e: f64, p2: f64) -> f64 {
    let alpha = if kind == Kind::DualClip { 0.0 } else { p2 };
    let l = (unclipped(kind, r, e).0 * adv).min(clip_everywhere(kind, r, e, alpha) * adv);
    if kind == Kind::DualClip && adv < 0.0 {
        l.max(p2 * adv)
    } else {
        l
    }
}

fn ratios(e: f64, c: f64) -> Vec<f32> {
    let mut r: Vec<f32> = (0..200)
        .map(|i| (1e-6f64.ln() + (100f64.ln() - 1e-6f64.ln()) * i as f64 / 199.0).exp() as f32)
        .collect();
    r.extend((0..=200).map(|i| 0.5 + i as f32 / 200.0));
    for border in [(1.0 - e) as f32, (1.0 + e) as f32, 1.0, c as f32] {
        r.extend([border, border.next_up(), border.next_down()]);
    }
    r.extend([1e-6, 10.0, 100.0]);
    r
}

const ADVANTAGES: [f32; 7] = [-2.0, -1.0, -0.3, 0.0, 0.3, 1.0, 2.0];

fn close(got: f32, want: f64) -> bool {
    (f64::from(got) - want).abs() <= 1e-5 * want.abs() + 1e-12
}

fn check_against_reference(objective: &Objective, kind: Kind, second: &[f64]) {
    let mut points = 0;
    for e in [0.05, 0.2, 0.5] {
        for &p2 in second {
            let params: Vec<f64> = if objective.params().len() == 1 {
                vec![e]
            } else {
                vec![e, p2]
            };
            let rs = ratios(e, p2);
            let (r, a): (Vec<f32>, Vec<f32>) = ADVANTAGES
                .iter()
                .flat_map(|&a| rs.iter().map(move |&r| (r, a)))
                .unzip();
            let n = r.len();
            let (mut loss, mut dloss, mut active) = (vec![0.0; n], vec![0.0; n], vec![0u8; n]);
            objective
                .eval(&r, &a, &params, &mut loss, &mut dloss, Some(&mut active))
                .unwrap();
            for i in 0..n {
                let (l, d, act) = reference(kind, r[i], a[i], e, p2);
                let on_border = [(1.0 - e) as f32, (1.0 + e) as f32, p2 as f32].contains(&r[i]);
                if !on_border {
                    let def = by_definition(kind, f64::from(r[i]), f64::from(a[i]), e, p2);
                    assert!(
                        (def - l).abs() <= 1e-9 * (1.0 + l.abs()),
                        "reference itself is off at r={} A={}",
                        r[i],
                        a[i]
                    );
                }
                let at = format!("{kind:?} e={e} p2={p2} r={} A={}", r[i], a[i]);
                assert!(close(loss[i], l), "{at}: L = {} want {l}", loss[i]);
                assert!(close(dloss[i], d), "{at}: dL/dr = {} want {d}", dloss[i]);
                assert_eq!(active[i] == 1, act, "{at}: active flag");
            }
            points += n;
        }
    }
    assert!(points >= 1000 * 3, "too few points: {points}");
}

/// Central differences of the plugin's own L, at least 10 steps from kinks.
fn check_finite_differences(objective: &Objective, second: f64) {
    for e in [0.05, 0.2, 0.5] {
        let params: Vec<f64> = if objective.params().len() == 1 {
            vec![e]
        } else {
            vec![e, second]
        };
        let h = 1e-3f64;
        let kinks = [1.0 - e, 1.0 + e, second];
        let centres: Vec<f64> = (0..3000)
            .map(|i| 0.05 + 4.0 * i as f64 / 3000.0)
            .filter(|c| kinks.iter().all(|k| (c - k).abs() > 10.0 * h))
            .collect();
        for adv in [-1.5f32, -0.5, 0.5, 1.5] {
            let mut r = Vec::new();
            for &c in &centres {
                r.extend([(c - h) as f32, c as f32, (c + h) as f32]);
            }
            let a = vec![adv; r.len()];
            let (mut loss, mut dloss) = (vec![0.0; r.len()], vec![0.0; r.len()]);
            objective
                .eval(&r, &a, &params, &mut loss, &mut dloss, None)
                .unwrap();
            for i in (0..r.len()).step_by(3) {
                let width = f64::from(r[i + 2]) - f64::from(r[i]);
                let fd = (f64::from(loss[i + 2]) - f64::from(loss[i])) / width;
                let d = f64::from(dloss[i + 1]);
                assert!(
                    (fd - d).abs() <= 1e-3 * (1.0 + d.abs()),
                    "{} e={e} A={adv} r={}: dL/dr = {d}, central difference {fd}",
                    objective.name(),
                    r[i + 1]
                );
            }
        }
    }
}

fn load(name: &str) -> Objective {
    Objective::load(&locate::built_plugin(name).unwrap()).unwrap()
}

macro_rules! plugin_tests {
    ($($test:ident: $name:literal, $kind:expr, $second:expr;)*) => {$(
        #[test]
        fn $test() {
            let objective = load($name);
            assert_eq!(objective.name(), $name);
            check_against_reference(&objective, $kind, &$second);
            check_finite_differences(&objective, $second[0]);
        }
    )*};
}

plugin_tests! {
    ppo_matches_the_spec: "ppo", Kind::Ppo, [0.3];
    rb_matches_the_spec: "rb", Kind::Rb, [0.3, 1.0];
    ppos_matches_the_spec: "ppos", Kind::Ppos, [0.3, 1.0];
    alr_matches_the_spec: "alr", Kind::Alr, [0.3, 1.0];
    ppo_alr_matches_the_spec: "ppo_alr", Kind::PpoAlr, [0.3];
    rb_alr_matches_the_spec: "rb_alr", Kind::RbAlr, [0.3, 1.0];
    dualclip_c_matches_the_spec: "dualclip", Kind::DualClip, [3.0, 1.5];
}

/// Compiles `dualclip.c` on its own with the system C compiler, as a plugin
/// author would, and tests that library exactly like the cargo-built one.
#[test]
fn dualclip_c_standalone_build_matches_the_spec() {
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("../plugins/dualclip_c/dualclip.c");
    let dir = tempfile::tempdir().unwrap();
    let lib: PathBuf = dir.path().join("libdualclip_standalone.so");
    let status = build_plugin(2, ["-Wall", "-Werror"], &source, &lib);
    assert!(
        status.success(),
        "dualclip.c must build standalone against the header"
    );
    let objective = Objective::load(&lib).unwrap();
    assert_eq!(objective.name(), "dualclip");
    check_against_reference(&objective, Kind::DualClip, &[3.0, 1.5]);
    check_finite_differences(&objective, 3.0);
}

/// The host's inline benchmark path runs the same formula as the plugins:
/// bit-identical outputs.
#[test]
fn inline_formula_is_bit_identical_to_the_plugins() {
    let r: Vec<f32> = (0..5000).map(|i| 1e-3 + i as f32 * 7e-4).collect();
    let a: Vec<f32> = (0..5000)
        .map(|i| ADVANTAGES[i % ADVANTAGES.len()])
        .collect();
    for (name, _) in abi::clip::BUILTINS {
        let objective = load(name);
        let inline = host::objective::bench::inline_objective(name).unwrap();
        let params: Vec<f64> = objective.params().iter().map(|p| p.default).collect();
        let n = r.len();
        let (mut l1, mut d1, mut c1) = (vec![0.0; n], vec![0.0; n], vec![0u8; n]);
        let (mut l2, mut d2, mut c2) = (vec![0.0; n], vec![0.0; n], vec![0u8; n]);
        objective
            .eval(&r, &a, &params, &mut l1, &mut d1, Some(&mut c1))
            .unwrap();
        inline(&r, &a, &params, &mut l2, &mut d2, Some(&mut c2));
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&l1), bits(&l2), "{name}: L");
        assert_eq!(bits(&d1), bits(&d2), "{name}: dL/dr");
        assert_eq!(c1, c2, "{name}: active");
    }
}

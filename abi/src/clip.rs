//! The closed-form clipped surrogates of the six built-in objectives
//! (`docs/spec/objectives.md`), shared by the plugins and the host's
//! inline benchmark path.
//!
//! Every objective is `L(r, A) = min(U(r) A, F(r) A)`, to be maximised, and is
//! computed with the spec's branches instead of a floating-point `min()`, so a
//! value next to a border cannot take the wrong slope:
//!
//! ```text
//! A == 0                ->  L = 0,        dL/dr = 0
//! A > 0 and r > 1 + e   ->  L = A F(r),   dL/dr = A F'(r)   (active clip)
//! A < 0 and r < 1 - e   ->  L = A F(r),   dL/dr = A F'(r)   (active clip)
//! otherwise             ->  L = A U(r),   dL/dr = A U'(r)
//! ```
//!
//! The borders are compared in `f32` against `(1 ± e) as f32`, so a ratio of
//! exactly `1.0f32 + e` takes the inner branch and its derivative. Values are
//! computed in `f64` and rounded to `f32` once.
//!
//! The ALR objectives use the activated ratio `f(r) = k tanh(r - 1) + 1` with
//! `k = e / tanh(e)`, and the two hybrids (PPO+ALR, PPO-RB+ALR) use `U = f(r)`
//! as PPO-ALR does: "ALR" means replace `r` by `f(r)`, then clip.

/// One sample's outputs, the plugin's per-sample result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// `L(r, A)`, the surrogate to maximise.
    pub loss: f32,
    /// `dL/dr`.
    pub dloss_dratio: f32,
    /// True where the clipping branch, not `U`, sets `L`.
    pub active: bool,
}

impl Sample {
    /// The `A == 0` result.
    pub const ZERO: Sample = Sample {
        loss: 0.0,
        dloss_dratio: 0.0,
        active: false,
    };
}

/// `(tanh x, sech^2 x)` from one exponential, without overflow for any
/// finite x. With `t = exp(-2|x|)`: `tanh|x| = (1 - t) / (1 + t)` and
/// `sech^2 x = 4 t / (1 + t)^2`. Near 0, `1 - t` comes from `expm1` (no
/// cancellation); far from 0, `t` comes from `exp` (no underflow to 1 - 1).
#[inline(always)]
pub fn tanh_sech2(x: f64) -> (f64, f64) {
    let two_x = -2.0 * x.abs();
    let (t, one_minus_t) = if two_x > -1.0 {
        let m = two_x.exp_m1();
        (1.0 + m, -m)
    } else {
        let t = two_x.exp();
        (t, 1.0 - t)
    };
    let one_plus_t = 1.0 + t;
    let tanh_abs = one_minus_t / one_plus_t;
    let sech2 = 4.0 * t / (one_plus_t * one_plus_t);
    (tanh_abs.copysign(x), sech2)
}

/// `sech^2 x` without overflow.
#[inline]
pub fn sech2(x: f64) -> f64 {
    tanh_sech2(x).1
}

/// `k(e) = e / tanh(e)`, the activated ratio's slope at r = 1.
#[inline]
pub fn activation_slope(eps: f64) -> f64 {
    eps / eps.tanh()
}

/// The activated ratio `f(r) = k tanh(r - 1) + 1` and `f'(r) = k sech^2(r - 1)`.
#[inline]
pub fn activated_ratio(r: f64, eps: f64) -> (f64, f64) {
    let k = activation_slope(eps);
    let (t, s) = tanh_sech2(r - 1.0);
    (k * t + 1.0, k * s)
}

/// The parameters of one call, with the per-call constants computed once.
#[derive(Debug, Clone, Copy)]
pub struct ClipParams {
    pub eps: f64,
    pub alpha: f64,
    /// `e / tanh(e)`.
    pub k: f64,
    /// `tanh(e)`.
    pub tanh_eps: f64,
    /// `(1 - e) as f32`, the lower border.
    pub lo: f32,
    /// `(1 + e) as f32`, the upper border.
    pub hi: f32,
}

impl ClipParams {
    pub fn new(eps: f64, alpha: f64) -> ClipParams {
        let tanh_eps = eps.tanh();
        ClipParams {
            eps,
            alpha,
            k: eps / tanh_eps,
            tanh_eps,
            lo: (1.0 - eps) as f32,
            hi: (1.0 + eps) as f32,
        }
    }

    /// From a parameter array laid out as `[eps]` or `[eps, alpha]` (the
    /// tables [`crate::sdk::EPS`] and [`crate::sdk::ALPHA`]). The SDK has
    /// checked the length before this is called; a missing alpha is 0.
    pub fn from_params(params: &[f64]) -> ClipParams {
        let eps = params.first().copied().unwrap_or(f64::NAN);
        let alpha = params.get(1).copied().unwrap_or(0.0);
        ClipParams::new(eps, alpha)
    }
}

/// The unclipped term U.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unclipped {
    /// `U = r`.
    Ratio,
    /// `U = f(r)`, the activated ratio.
    Activated,
}

/// The clipping function F outside `[1 - e, 1 + e]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clip {
    /// PPO: `1 - e` below, `1 + e` above.
    Constant,
    /// PPO-RB: `-a r + (1 + a)(1 ∓ e)`.
    Rollback,
    /// PPOS: `-a tanh(r - 1) + 1 ∓ (e + a tanh e)`.
    TanhRollback,
}

/// One of the six objectives: a choice of U and F.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClipFamily {
    pub unclipped: Unclipped,
    pub clip: Clip,
    /// Whether the objective has the `alpha` parameter.
    pub uses_alpha: bool,
}

pub const PPO: ClipFamily = ClipFamily {
    unclipped: Unclipped::Ratio,
    clip: Clip::Constant,
    uses_alpha: false,
};
pub const RB: ClipFamily = ClipFamily {
    unclipped: Unclipped::Ratio,
    clip: Clip::Rollback,
    uses_alpha: true,
};
pub const PPOS: ClipFamily = ClipFamily {
    unclipped: Unclipped::Ratio,
    clip: Clip::TanhRollback,
    uses_alpha: true,
};
pub const ALR: ClipFamily = ClipFamily {
    unclipped: Unclipped::Activated,
    clip: Clip::TanhRollback,
    uses_alpha: true,
};
pub const PPO_ALR: ClipFamily = ClipFamily {
    unclipped: Unclipped::Activated,
    clip: Clip::Constant,
    uses_alpha: false,
};
pub const RB_ALR: ClipFamily = ClipFamily {
    unclipped: Unclipped::Activated,
    clip: Clip::Rollback,
    uses_alpha: true,
};

/// The six built-ins by plugin name.
pub const BUILTINS: [(&str, ClipFamily); 6] = [
    ("ppo", PPO),
    ("rb", RB),
    ("ppos", PPOS),
    ("alr", ALR),
    ("ppo_alr", PPO_ALR),
    ("rb_alr", RB_ALR),
];

/// The built-in objective with this plugin name.
pub fn builtin(name: &str) -> Option<ClipFamily> {
    BUILTINS.iter().find(|(n, _)| *n == name).map(|(_, f)| *f)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Branch {
    Inner,
    Below,
    Above,
}

impl ClipFamily {
    /// One sample of `L` and `dL/dr` by the closed-form branches.
    #[inline(always)]
    pub fn sample(self, p: &ClipParams, r: f32, adv: f32) -> Sample {
        if adv == 0.0 {
            return Sample::ZERO;
        }
        let branch = if adv > 0.0 && r > p.hi {
            Branch::Above
        } else if adv < 0.0 && r < p.lo {
            Branch::Below
        } else {
            Branch::Inner
        };
        let r64 = f64::from(r);
        let (value, slope) = match branch {
            Branch::Inner => self.unclipped_term(p, r64),
            Branch::Below => self.clip_term(p, r64, -1.0),
            Branch::Above => self.clip_term(p, r64, 1.0),
        };
        let a = f64::from(adv);
        Sample {
            loss: (a * value) as f32,
            dloss_dratio: (a * slope) as f32,
            active: branch != Branch::Inner,
        }
    }

    /// `(U(r), U'(r))`.
    #[inline(always)]
    fn unclipped_term(self, p: &ClipParams, r: f64) -> (f64, f64) {
        match self.unclipped {
            Unclipped::Ratio => (r, 1.0),
            Unclipped::Activated => {
                let (t, s) = tanh_sech2(r - 1.0);
                (p.k * t + 1.0, p.k * s)
            }
        }
    }

    /// `(F(r), F'(r))` outside the range; `side` is -1 below, +1 above.
    #[inline(always)]
    fn clip_term(self, p: &ClipParams, r: f64, side: f64) -> (f64, f64) {
        let border = 1.0 + side * p.eps;
        match self.clip {
            Clip::Constant => (border, 0.0),
            Clip::Rollback => (-p.alpha * r + (1.0 + p.alpha) * border, -p.alpha),
            Clip::TanhRollback => {
                let (t, s) = tanh_sech2(r - 1.0);
                (
                    -p.alpha * t + border + side * p.alpha * p.tanh_eps,
                    -p.alpha * s,
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tanh_sech2_matches_std_and_never_overflows() {
        for &x in &[
            -800.0, -20.0, -1.0, -1e-9, 0.0, 1e-9, 0.3, 1.0, 5.0, 99.0, 800.0,
        ] {
            let (t, s) = tanh_sech2(x);
            let expect_t: f64 = x.tanh();
            assert!(
                (t - expect_t).abs() <= 1e-15 * expect_t.abs().max(1e-300),
                "tanh {x}"
            );
            let expect_s = 1.0 / x.cosh().powi(2);
            assert!(
                s.is_finite() && (s - expect_s).abs() <= 1e-14 * expect_s.max(1e-300),
                "sech2 {x}"
            );
        }
    }

    #[test]
    fn activated_ratio_facts_from_the_spec() {
        // Slope at r = 1 is k(e); at the borders 2e / sinh(2e).
        assert!((activation_slope(0.2) - 1.0133).abs() < 1e-4);
        let (_, slope) = activated_ratio(1.2, 0.2);
        assert!((slope - 0.4 / 0.4f64.sinh()).abs() < 1e-12 && (slope - 0.9738).abs() < 1e-4);
    }

    #[test]
    fn border_takes_inner_branch() {
        let p = ClipParams::new(0.2, 0.3);
        let at_hi = PPO.sample(&p, 1.0 + 0.2f32, 1.0);
        assert_eq!((at_hi.dloss_dratio, at_hi.active), (1.0, false));
        let above = PPO.sample(&p, f32::from_bits((1.2f32).to_bits() + 1), 1.0);
        assert_eq!((above.dloss_dratio, above.active), (0.0, true));
    }
}

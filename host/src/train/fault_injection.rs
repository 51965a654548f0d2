//! Test-only hook: lets the end-to-end tests (`tests/tests/train_nonfinite.rs`)
//! reach every non-finite check of the update, which a healthy model and
//! plugin never trip. Inert unless `CLIPLAB_INJECT_NONFINITE` is set:
//!
//! ```text
//! CLIPLAB_INJECT_NONFINITE=<point>@<update>[:<value>]
//! ```
//!
//! `point` is one of `ratio`, `objective`, `value_loss`, `entropy`, `loss`,
//! `gradient` (the checks of [`super::finite`], in the order an update runs
//! them); `update` the 1-based update whose every minibatch sees it;
//! `value` is `nan` (default), `inf` or `-inf`. The value replaces the
//! checked quantity (the first sample where it is per-sample) right before
//! its check.
//!
//! `<point>@<update>[:<value>]#<seed>` limits it to the run with that seed:
//! in a seed group (`host train --seeds`) only that seed sees it.
//!
//! `interrupt@<update>#<seed>` is no number but a Ctrl-C: it arrives in a
//! seed group just as that seed starts collecting the batch of `update`,
//! after the seeds before it in the group have collected theirs (the
//! moment `tests/tests/train_group.rs` needs, which a real signal hits
//! only by chance).

use std::cell::Cell;
use std::sync::OnceLock;

pub const VAR: &str = "CLIPLAB_INJECT_NONFINITE";
const POINTS: [&str; 6] = [
    "ratio",
    "objective",
    "value_loss",
    "entropy",
    "loss",
    "gradient",
];

#[derive(Debug)]
struct Spec {
    point: String,
    update: u64,
    value: f32,
    seed: Option<u64>,
}

thread_local! {
    static CURRENT_UPDATE: Cell<u64> = const { Cell::new(0) };
    static CURRENT_SEED: Cell<Option<u64>> = const { Cell::new(None) };
}

/// The point that raises the Ctrl-C flag instead of poisoning a number.
const INTERRUPT: &str = "interrupt";

fn parse(text: &str) -> Result<Spec, String> {
    let (text, seed) = match text.split_once('#') {
        Some((t, seed)) => (
            t,
            Some(
                seed.parse()
                    .map_err(|_| format!("seed `{seed}` is not a number"))?,
            ),
        ),
        None => (text, None),
    };
    let (point, rest) = text.split_once('@').ok_or("no `@<update>`")?;
    let (update, value) = rest.split_once(':').unwrap_or((rest, "nan"));
    if !POINTS.contains(&point) && point != INTERRUPT {
        return Err(format!(
            "unknown point `{point}` (one of {POINTS:?}, or {INTERRUPT})"
        ));
    }
    let value = match value {
        "nan" => f32::NAN,
        "inf" => f32::INFINITY,
        "-inf" => f32::NEG_INFINITY,
        v => return Err(format!("value `{v}` is not nan, inf or -inf")),
    };
    let update = update
        .parse()
        .map_err(|_| format!("update `{update}` is not a number"))?;
    Ok(Spec {
        point: point.to_string(),
        update,
        value,
        seed,
    })
}

fn spec() -> Option<&'static Spec> {
    static SPEC: OnceLock<Option<Spec>> = OnceLock::new();
    SPEC.get_or_init(|| {
        let text = std::env::var(VAR).ok()?;
        match parse(&text) {
            Ok(s) => Some(s),
            // A typo must not let a test pass silently with nothing injected.
            Err(e) => panic!("{VAR}={text}: {e}; expected <point>@<update>[:nan|inf|-inf]"),
        }
    })
    .as_ref()
}

/// Records which update the checks below belong to (called by `update`).
pub fn enter_update(update: u64) {
    if spec().is_some() {
        CURRENT_UPDATE.with(|c| c.set(update));
    }
}

/// Records which seed's numbers the checks below see (a group sets it per
/// seed; a single run once).
pub fn enter_seed(seed: u64) {
    if spec().is_some() {
        CURRENT_SEED.with(|c| c.set(Some(seed)));
    }
}

/// Overwrites `x` with the injected value if `point` is the one asked for
/// in the current update.
pub fn poison<T: From<f32>>(point: &str, x: &mut T) {
    if let Some(s) = spec()
        && s.point == point
        && CURRENT_UPDATE.with(Cell::get) == s.update
        && s.seed
            .is_none_or(|want| CURRENT_SEED.with(Cell::get) == Some(want))
    {
        *x = T::from(s.value);
    }
}

/// In a seed group, before seed `seed` collects the batch of update
/// `update` (1-based): raises the Ctrl-C flag if that is the injected moment.
pub fn interrupt_before_collect(seed: u64, update: u64) {
    if let Some(s) = spec()
        && s.point == INTERRUPT
        && s.update == update
        && s.seed.is_none_or(|want| want == seed)
    {
        super::interrupt::request_interrupt();
    }
}

#[cfg(test)]
mod tests {
    use super::parse;

    #[test]
    fn parses_points_updates_and_values() {
        let s = parse("gradient@3:-inf").unwrap();
        assert_eq!((s.point.as_str(), s.update), ("gradient", 3));
        assert_eq!(s.value, f32::NEG_INFINITY);
        assert!(parse("loss@1").unwrap().value.is_nan());
        assert!(parse("los@1").unwrap_err().contains("unknown point"));
        assert!(parse("loss").is_err());
        assert!(parse("loss@x").is_err());
        assert!(parse("loss@1:0").is_err());
        let s = parse("ratio@2:inf#7").unwrap();
        assert_eq!((s.update, s.seed), (2, Some(7)));
        assert!(parse("ratio@2").unwrap().seed.is_none());
        assert!(parse("ratio@2#x").is_err());
        let s = parse("interrupt@3#1").unwrap();
        assert_eq!(
            (s.point.as_str(), s.update, s.seed),
            ("interrupt", 3, Some(1))
        );
    }
}

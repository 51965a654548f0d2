//! The plugin author's SDK.
//!
//! A plugin is a per-sample function plus a parameter table; one macro,
//! [`export_objective!`](crate::export_objective), generates the static
//! descriptor, the `eval` entry and the exported `cliplab_objective_entry`
//! symbol:
//!
//! ```no_run
//! use abi::clip::{ClipParams, Sample, PPO};
//!
//! fn ppo(r: f32, adv: f32, p: &ClipParams) -> Sample {
//!     PPO.sample(p, r, adv)
//! }
//!
//! abi::export_objective! {
//!     name: "ppo",
//!     description: "PPO's clipped surrogate min(r A, clip(r, 1-e, 1+e) A).",
//!     params: [abi::sdk::EPS],
//!     prepare: ClipParams::from_params,   // optional: per-call constants
//!     sample: ppo,                        // fn(r, A, &prepared) -> Sample
//! }
//! ```
//!
//! Without `prepare`, `sample` is `fn(f32, f32, &[f64]) -> Sample` and gets the
//! parameter values in table order:
//!
//! ```no_run
//! use abi::clip::{ClipParams, Sample, PPO};
//!
//! fn ppo(r: f32, adv: f32, params: &[f64]) -> Sample {
//!     PPO.sample(&ClipParams::from_params(params), r, adv)
//! }
//!
//! abi::export_objective! {
//!     name: "ppo",
//!     description: "PPO's clipped surrogate min(r A, clip(r, 1-e, 1+e) A).",
//!     params: [abi::sdk::EPS],
//!     sample: ppo,
//! }
//! ```
//!
//! The generated `eval` checks the arguments
//! and the parameter values against the table (returning
//! `CLIPLAB_STATUS_INVALID_ARGUMENT` with a message), and catches any panic in
//! the plugin's code, returning `CLIPLAB_STATUS_PANIC` with the panic message:
//! a panic must never cross the `extern "C"` boundary (since Rust 1.81 that
//! aborts the host). Build plugins with `panic = "unwind"` (the workspace's
//! release profile does) or nothing can be caught.
//!
//! A new plugin crate in this workspace is a `crate-type = ["cdylib"]`
//! library with a `[profile.release.package.<crate>]` entry in the workspace
//! `Cargo.toml` (`debug = false`, `strip = "debuginfo"`, as the built-ins
//! have): the `.so` links its own copy of std, whose debug info would
//! otherwise make it about 10 MB instead of 0.6 MB. The panic message the
//! generated `eval` returns needs no debug info.

use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::clip::Sample;
use crate::ffi::{self, EvalArgs, ParamDesc, Status};

/// A parameter descriptor, usable in a `const` table.
pub const fn param(
    name: &'static CStr,
    help: &'static CStr,
    default_value: f64,
    min: f64,
    max: f64,
    flags: u32,
) -> ParamDesc {
    ParamDesc {
        name: name.as_ptr(),
        help: help.as_ptr(),
        default_value,
        min,
        max,
        flags,
        reserved: 0,
    }
}

/// `eps`: the clip range, default 0.2, in (0, 1). Always the first parameter.
pub const EPS: ParamDesc = param(
    c"eps",
    c"clip range e: the ratio is clipped outside [1 - e, 1 + e]",
    0.2,
    0.0,
    1.0,
    ffi::PARAM_MIN_EXCLUSIVE | ffi::PARAM_MAX_EXCLUSIVE,
);

/// `alpha`: the rollback strength, default 0.3, in (0, 10]. Second parameter.
pub const ALPHA: ParamDesc = param(
    c"alpha",
    c"rollback strength a: slope of the rollback outside the clip range",
    0.3,
    0.0,
    10.0,
    ffi::PARAM_MIN_EXCLUSIVE,
);

/// Whether `value` is finite and inside the descriptor's declared range.
pub fn param_accepts(desc: &ParamDesc, value: f64) -> bool {
    let above_min = if desc.flags & ffi::PARAM_MIN_EXCLUSIVE != 0 {
        value > desc.min
    } else {
        value >= desc.min
    };
    let below_max = if desc.flags & ffi::PARAM_MAX_EXCLUSIVE != 0 {
        value < desc.max
    } else {
        value <= desc.max
    };
    value.is_finite() && above_min && below_max
}

/// Computes every sample with `sample` and writes the outputs. `active` may be
/// absent. All slices have the length of `ratio` (the caller checked). This is
/// the loop every SDK plugin runs, and the host's inline benchmark path too.
#[inline(always)]
pub fn fill_samples(
    ratio: &[f32],
    advantage: &[f32],
    loss: &mut [f32],
    dloss_dratio: &mut [f32],
    active: Option<&mut [u8]>,
    mut sample: impl FnMut(f32, f32) -> Sample,
) {
    let inputs = ratio.iter().zip(advantage);
    match active {
        Some(active) => {
            for (((&r, &a), l), (d, c)) in inputs
                .zip(loss.iter_mut())
                .zip(dloss_dratio.iter_mut().zip(active.iter_mut()))
            {
                let s = sample(r, a);
                *l = s.loss;
                *d = s.dloss_dratio;
                *c = u8::from(s.active);
            }
        }
        None => {
            for (((&r, &a), l), d) in inputs.zip(loss.iter_mut()).zip(dloss_dratio.iter_mut()) {
                let s = sample(r, a);
                *l = s.loss;
                *d = s.dloss_dratio;
            }
        }
    }
}

/// The host's buffers of one call, as checked slices.
pub struct Buffers<'a> {
    pub ratio: &'a [f32],
    pub advantage: &'a [f32],
    pub params: &'a [f64],
    pub loss: &'a mut [f32],
    pub dloss_dratio: &'a mut [f32],
    pub active: Option<&'a mut [u8]>,
}

impl Buffers<'_> {
    /// Fills every output with `sample(r, A)`.
    #[inline(always)]
    pub fn fill(&mut self, sample: impl FnMut(f32, f32) -> Sample) {
        fill_samples(
            self.ratio,
            self.advantage,
            self.loss,
            self.dloss_dratio,
            self.active.as_deref_mut(),
            sample,
        );
    }
}

/// A failure a plugin reports: a status and a message.
#[derive(Debug, Clone)]
pub struct Failure {
    pub status: Status,
    pub message: String,
}

impl Failure {
    pub fn invalid(message: impl Into<String>) -> Failure {
        Failure {
            status: ffi::STATUS_INVALID_ARGUMENT,
            message: message.into(),
        }
    }
}

/// Makes a slice from a host pointer, allowing NULL when `len == 0`.
///
/// # Safety
/// When `len > 0` and `ptr` is non-null, `ptr` must point to `len` valid,
/// initialised elements that outlive `'a`.
unsafe fn host_slice<'a, T>(ptr: *const T, len: usize, what: &str) -> Result<&'a [T], Failure> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(Failure::invalid(format!("{what} is NULL but n = {len}")));
    }
    // SAFETY: non-null and, by the ABI, valid for `len` elements for the call.
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// Mutable twin of [`host_slice`].
///
/// # Safety
/// As [`host_slice`], and the memory must not be aliased during `'a`.
unsafe fn host_slice_mut<'a, T>(
    ptr: *mut T,
    len: usize,
    what: &str,
) -> Result<&'a mut [T], Failure> {
    if len == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(Failure::invalid(format!("{what} is NULL but n = {len}")));
    }
    // SAFETY: non-null and, by the ABI, valid and exclusive for the call.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, len) })
}

/// Checks the argument struct and the parameter values against `table`.
///
/// # Safety
/// `args` must be NULL or point to a host-filled `cliplab_eval_args` whose
/// pointers obey the ABI.
unsafe fn checked_buffers<'a>(
    args: *const EvalArgs,
    table: &[ParamDesc],
) -> Result<Buffers<'a>, Failure> {
    if args.is_null() {
        return Err(Failure::invalid("eval args pointer is NULL"));
    }
    // SAFETY: non-null; the host passes a valid struct. Read the size first:
    // only a struct at least as large as ABI 1.0's may be read in full.
    let size = unsafe { std::ptr::addr_of!((*args).struct_size).read() } as usize;
    if size < ffi::EVAL_ARGS_V1_SIZE {
        return Err(Failure::invalid(format!(
            "eval args struct_size is {size} bytes, ABI 1.0 needs at least {}",
            ffi::EVAL_ARGS_V1_SIZE
        )));
    }
    // SAFETY: the struct is large enough for every 1.0 field.
    let a = unsafe { &*args };
    if a.n_params != table.len() {
        return Err(Failure::invalid(format!(
            "got {} parameter values, this objective has {}",
            a.n_params,
            table.len()
        )));
    }
    // SAFETY (all five): the ABI makes these arrays valid for n (n_params)
    // elements for the duration of the call, inputs and outputs disjoint.
    let params = unsafe { host_slice(a.params, a.n_params, "params")? };
    let ratio = unsafe { host_slice(a.ratio, a.n, "ratio")? };
    let advantage = unsafe { host_slice(a.advantage, a.n, "advantage")? };
    let loss = unsafe { host_slice_mut(a.loss, a.n, "loss")? };
    let dloss_dratio = unsafe { host_slice_mut(a.dloss_dratio, a.n, "dloss_dratio")? };
    let active = if a.active_clip.is_null() {
        None
    } else {
        // SAFETY: non-null active_clip is valid for n bytes.
        Some(unsafe { host_slice_mut(a.active_clip, a.n, "active_clip")? })
    };
    for (desc, &value) in table.iter().zip(params) {
        if !param_accepts(desc, value) {
            // SAFETY: the table is the plugin's own static with NUL-terminated names.
            let name = unsafe { CStr::from_ptr(desc.name) }.to_string_lossy();
            return Err(Failure::invalid(format!(
                "parameter {name} = {value} is outside its range {}",
                range_text(desc)
            )));
        }
    }
    Ok(Buffers {
        ratio,
        advantage,
        params,
        loss,
        dloss_dratio,
        active,
    })
}

/// `(0, 1)`, `(0, 10]` and so on.
pub fn range_text(desc: &ParamDesc) -> String {
    let open = if desc.flags & ffi::PARAM_MIN_EXCLUSIVE != 0 {
        '('
    } else {
        '['
    };
    let close = if desc.flags & ffi::PARAM_MAX_EXCLUSIVE != 0 {
        ')'
    } else {
        ']'
    };
    format!("{open}{}, {}{close}", desc.min, desc.max)
}

/// Writes `message` NUL-terminated into the host's buffer, truncated on a
/// UTF-8 boundary to fit.
///
/// # Safety
/// `args` must be NULL or a valid host struct of at least the 1.0 size.
unsafe fn report(args: *const EvalArgs, message: &str) {
    if args.is_null() {
        return;
    }
    // SAFETY: non-null; only called after the size was checked or with the
    // size check itself failing, in which case we only read the 1.0 fields
    // when the struct is large enough.
    let size = unsafe { std::ptr::addr_of!((*args).struct_size).read() } as usize;
    if size < ffi::EVAL_ARGS_V1_SIZE {
        return;
    }
    // SAFETY: the struct has every 1.0 field.
    let a = unsafe { &*args };
    if a.error_message.is_null() || a.error_message_capacity == 0 {
        return;
    }
    let mut len = message.len().min(a.error_message_capacity - 1);
    while !message.is_char_boundary(len) {
        len -= 1;
    }
    // SAFETY: the host's buffer holds error_message_capacity bytes, and we
    // write len + 1 <= capacity of them.
    unsafe {
        std::ptr::copy_nonoverlapping(message.as_ptr(), a.error_message.cast::<u8>(), len);
        a.error_message.add(len).write(0 as c_char);
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic with a non-string payload".to_owned()
    }
}

/// The body of every generated `eval`: checks the arguments, runs `compute`
/// and turns its failures and panics into a status and a message.
///
/// # Safety
/// `args` must be what the host passed to `eval`.
#[doc(hidden)]
pub unsafe fn dispatch(
    args: *const EvalArgs,
    table: &[ParamDesc],
    compute: impl FnOnce(Buffers<'_>) -> Result<(), Failure>,
) -> Status {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: forwarded from the caller's contract.
        let buffers = unsafe { checked_buffers(args, table) }?;
        compute(buffers)
    }));
    let failure = match outcome {
        Ok(Ok(())) => return ffi::STATUS_OK,
        Ok(Err(failure)) => failure,
        Err(payload) => Failure {
            status: ffi::STATUS_PANIC,
            message: format!("plugin panicked: {}", panic_message(&*payload)),
        },
    };
    // Formatting the message cannot panic past here in practice; guard anyway
    // so that not even an allocation failure's panic crosses the boundary.
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: as above.
        unsafe { report(args, &failure.message) }
    }));
    failure.status
}

/// Exports a clip objective: see the [module docs](crate::sdk).
#[macro_export]
macro_rules! export_objective {
    (
        name: $name:literal,
        description: $description:literal,
        params: [$($param:expr),* $(,)?],
        prepare: $prepare:path,
        sample: $sample:path $(,)?
    ) => {
        $crate::export_objective!(@descriptor $name, $description, [$($param),*]);
        $crate::export_objective!(@eval $sample, |params| $prepare(params));
    };
    (
        name: $name:literal,
        description: $description:literal,
        params: [$($param:expr),* $(,)?],
        sample: $sample:path $(,)?
    ) => {
        $crate::export_objective!(@descriptor $name, $description, [$($param),*]);
        // The parameters as they are: `&prepared` is a `&&[f64]`, which
        // `$sample` takes as its `&[f64]`.
        $crate::export_objective!(@eval $sample, |params| params);
    };
    // The entry's eval: `$prepared` (of `$params`, the call's parameter
    // values) is computed once per call, then `$sample` fills every sample.
    (@eval $sample:path, |$params:ident| $prepared:expr) => {
        unsafe extern "C" fn __cliplab_eval(args: *const $crate::ffi::EvalArgs) -> $crate::ffi::Status {
            // SAFETY: `args` is what the host passed, as the ABI requires.
            unsafe {
                $crate::sdk::dispatch(args, __CLIPLAB_PARAMS, |mut buffers| {
                    let $params = buffers.params;
                    let prepared = $prepared;
                    buffers.fill(#[inline(always)] |r, a| $sample(r, a, &prepared));
                    Ok(())
                })
            }
        }
    };
    (@descriptor $name:literal, $description:literal, [$($param:expr),*]) => {
        const __CLIPLAB_PARAMS: &[$crate::ffi::ParamDesc] = &[$($param),*];

        static __CLIPLAB_DESCRIPTOR: $crate::ffi::ObjectiveDescriptor = $crate::ffi::ObjectiveDescriptor {
            abi_major: $crate::ffi::ABI_MAJOR,
            abi_minor: $crate::ffi::ABI_MINOR,
            struct_size: ::std::mem::size_of::<$crate::ffi::ObjectiveDescriptor>(),
            param_desc_size: ::std::mem::size_of::<$crate::ffi::ParamDesc>(),
            name: concat!($name, "\0").as_ptr().cast(),
            version: concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast(),
            description: concat!($description, "\0").as_ptr().cast(),
            params: if __CLIPLAB_PARAMS.is_empty() {
                ::std::ptr::null()
            } else {
                __CLIPLAB_PARAMS.as_ptr()
            },
            n_params: __CLIPLAB_PARAMS.len(),
            eval: Some(__cliplab_eval),
        };

        /// The plugin's entry symbol (see `cliplab_objective.h`).
        #[unsafe(no_mangle)]
        pub extern "C" fn cliplab_objective_entry() -> *const $crate::ffi::ObjectiveDescriptor {
            &__CLIPLAB_DESCRIPTOR
        }
    };
}

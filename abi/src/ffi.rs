//! Rust mirror of `abi/include/cliplab_objective.h` (ABI 1.0).
//!
//! The header is the normative contract; these types must match it field for
//! field (the `layout` test compiles the header with the system C compiler and
//! compares every size and `offsetof`). Read the header for the rules.

use std::ffi::c_char;

/// ABI major version: a plugin with another major is refused (see
/// [`abi_version_is_compatible`]).
pub const ABI_MAJOR: u32 = 1;
/// ABI minor version: later minors only append struct fields.
pub const ABI_MINOR: u32 = 0;
/// The one symbol a plugin exports, NUL-terminated for `dlsym`.
pub const ENTRY_SYMBOL: &[u8] = b"cliplab_objective_entry\0";

/// Whether this host can use a plugin whose descriptor reports
/// `abi_major.abi_minor`: the header's `cliplab_abi_version_is_compatible()`,
/// which is the rule; `abi/tests/version_compat.rs` compares the two on a
/// table of versions.
///
/// Only the major version decides: within one major, a newer plugin only
/// appends struct fields this host does not read, and for an older one the
/// host checks `struct_size` before reading an appended field.
pub const fn abi_version_is_compatible(abi_major: u32, abi_minor: u32) -> bool {
    let _ = abi_minor;
    abi_major == ABI_MAJOR
}

/// `eval`'s return codes.
pub type Status = i32;
pub const STATUS_OK: Status = 0;
pub const STATUS_INVALID_ARGUMENT: Status = 1;
pub const STATUS_NUMERIC_ERROR: Status = 2;
pub const STATUS_PANIC: Status = 3;
pub const STATUS_INTERNAL: Status = 4;

/// A human name for a status code, for error messages.
pub fn status_name(status: Status) -> &'static str {
    match status {
        STATUS_OK => "ok",
        STATUS_INVALID_ARGUMENT => "invalid argument",
        STATUS_NUMERIC_ERROR => "numeric error",
        STATUS_PANIC => "panic",
        STATUS_INTERNAL => "internal error",
        _ => "unknown status code",
    }
}

/// `cliplab_param_desc.flags`: the value must be > min.
pub const PARAM_MIN_EXCLUSIVE: u32 = 1;
/// `cliplab_param_desc.flags`: the value must be < max.
pub const PARAM_MAX_EXCLUSIVE: u32 = 2;
/// Every flag bit ABI 1.0 defines.
pub const PARAM_KNOWN_FLAGS: u32 = PARAM_MIN_EXCLUSIVE | PARAM_MAX_EXCLUSIVE;

/// `cliplab_param_desc`: one tunable parameter.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct ParamDesc {
    pub name: *const c_char,
    pub help: *const c_char,
    pub default_value: f64,
    pub min: f64,
    pub max: f64,
    pub flags: u32,
    pub reserved: u32,
}

/// `cliplab_eval_args`: the arguments of one `eval` call, owned by the host.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct EvalArgs {
    pub struct_size: u32,
    pub reserved: u32,
    pub n: usize,
    pub ratio: *const f32,
    pub advantage: *const f32,
    pub params: *const f64,
    pub n_params: usize,
    pub loss: *mut f32,
    pub dloss_dratio: *mut f32,
    pub active_clip: *mut u8,
    pub error_message: *mut c_char,
    pub error_message_capacity: usize,
}

/// `cliplab_eval_fn`. `None` is the C NULL pointer.
pub type EvalFn = Option<unsafe extern "C" fn(args: *const EvalArgs) -> Status>;

/// `cliplab_objective`: the plugin's static descriptor.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct ObjectiveDescriptor {
    pub abi_major: u32,
    pub abi_minor: u32,
    pub struct_size: usize,
    pub param_desc_size: usize,
    pub name: *const c_char,
    pub version: *const c_char,
    pub description: *const c_char,
    pub params: *const ParamDesc,
    pub n_params: usize,
    pub eval: EvalFn,
}

/// `cliplab_objective_entry_fn`, the type of the exported entry symbol.
pub type EntryFn = unsafe extern "C" fn() -> *const ObjectiveDescriptor;

/// `CLIPLAB_OBJECTIVE_V1_SIZE`: the bytes a 1.0 reader needs.
pub const OBJECTIVE_V1_SIZE: usize =
    std::mem::offset_of!(ObjectiveDescriptor, eval) + std::mem::size_of::<EvalFn>();
/// `CLIPLAB_PARAM_DESC_V1_SIZE`.
pub const PARAM_DESC_V1_SIZE: usize =
    std::mem::offset_of!(ParamDesc, reserved) + std::mem::size_of::<u32>();
/// `CLIPLAB_EVAL_ARGS_V1_SIZE`.
pub const EVAL_ARGS_V1_SIZE: usize =
    std::mem::offset_of!(EvalArgs, error_message_capacity) + std::mem::size_of::<usize>();

// SAFETY: a descriptor and its parameter table are immutable statics whose
// pointers only point to other immutable statics (the ABI's ownership rule),
// so sharing references to them between threads is sound.
unsafe impl Sync for ObjectiveDescriptor {}
// SAFETY: as above; the pointed-to data is never written.
unsafe impl Send for ObjectiveDescriptor {}
// SAFETY: as above.
unsafe impl Sync for ParamDesc {}
// SAFETY: as above.
unsafe impl Send for ParamDesc {}

/// Offsets and sizes of every field, in declaration order, as
/// `(struct.field, value)` pairs: the layout test prints the same list from
/// C's `sizeof`/`offsetof` and compares.
pub fn layout_table() -> Vec<(&'static str, usize)> {
    use std::mem::{offset_of, size_of};
    vec![
        ("sizeof(cliplab_param_desc)", size_of::<ParamDesc>()),
        ("cliplab_param_desc.name", offset_of!(ParamDesc, name)),
        ("cliplab_param_desc.help", offset_of!(ParamDesc, help)),
        (
            "cliplab_param_desc.default_value",
            offset_of!(ParamDesc, default_value),
        ),
        ("cliplab_param_desc.min", offset_of!(ParamDesc, min)),
        ("cliplab_param_desc.max", offset_of!(ParamDesc, max)),
        ("cliplab_param_desc.flags", offset_of!(ParamDesc, flags)),
        (
            "cliplab_param_desc.reserved",
            offset_of!(ParamDesc, reserved),
        ),
        ("sizeof(cliplab_eval_args)", size_of::<EvalArgs>()),
        (
            "cliplab_eval_args.struct_size",
            offset_of!(EvalArgs, struct_size),
        ),
        ("cliplab_eval_args.reserved", offset_of!(EvalArgs, reserved)),
        ("cliplab_eval_args.n", offset_of!(EvalArgs, n)),
        ("cliplab_eval_args.ratio", offset_of!(EvalArgs, ratio)),
        (
            "cliplab_eval_args.advantage",
            offset_of!(EvalArgs, advantage),
        ),
        ("cliplab_eval_args.params", offset_of!(EvalArgs, params)),
        ("cliplab_eval_args.n_params", offset_of!(EvalArgs, n_params)),
        ("cliplab_eval_args.loss", offset_of!(EvalArgs, loss)),
        (
            "cliplab_eval_args.dloss_dratio",
            offset_of!(EvalArgs, dloss_dratio),
        ),
        (
            "cliplab_eval_args.active_clip",
            offset_of!(EvalArgs, active_clip),
        ),
        (
            "cliplab_eval_args.error_message",
            offset_of!(EvalArgs, error_message),
        ),
        (
            "cliplab_eval_args.error_message_capacity",
            offset_of!(EvalArgs, error_message_capacity),
        ),
        (
            "sizeof(cliplab_objective)",
            size_of::<ObjectiveDescriptor>(),
        ),
        (
            "cliplab_objective.abi_major",
            offset_of!(ObjectiveDescriptor, abi_major),
        ),
        (
            "cliplab_objective.abi_minor",
            offset_of!(ObjectiveDescriptor, abi_minor),
        ),
        (
            "cliplab_objective.struct_size",
            offset_of!(ObjectiveDescriptor, struct_size),
        ),
        (
            "cliplab_objective.param_desc_size",
            offset_of!(ObjectiveDescriptor, param_desc_size),
        ),
        (
            "cliplab_objective.name",
            offset_of!(ObjectiveDescriptor, name),
        ),
        (
            "cliplab_objective.version",
            offset_of!(ObjectiveDescriptor, version),
        ),
        (
            "cliplab_objective.description",
            offset_of!(ObjectiveDescriptor, description),
        ),
        (
            "cliplab_objective.params",
            offset_of!(ObjectiveDescriptor, params),
        ),
        (
            "cliplab_objective.n_params",
            offset_of!(ObjectiveDescriptor, n_params),
        ),
        (
            "cliplab_objective.eval",
            offset_of!(ObjectiveDescriptor, eval),
        ),
        ("CLIPLAB_OBJECTIVE_V1_SIZE", OBJECTIVE_V1_SIZE),
        ("CLIPLAB_PARAM_DESC_V1_SIZE", PARAM_DESC_V1_SIZE),
        ("CLIPLAB_EVAL_ARGS_V1_SIZE", EVAL_ARGS_V1_SIZE),
    ]
}

/// Path of the C header, for build scripts and tests that compile C against it.
pub const HEADER_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/include");

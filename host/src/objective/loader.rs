//! Loading a clip-objective plugin: every check of the ABI's load-time rules,
//! in the order the ABI fixes, each failure its own error.
//!
//! The library is leaked, never closed: unloading Rust cdylibs crashes on
//! thread exit on some platforms, and the ABI promises plugins that the host
//! never unloads them.

use std::ffi::{CStr, c_char};
use std::path::{Path, PathBuf};

use abi::ffi::{self, EntryFn, ObjectiveDescriptor, ParamDesc, Status};
use sha2::{Digest, Sha256};

use super::params::{self, ParamError, ParamSpec};

/// Why a plugin could not be loaded. Each message names the file and the fix.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error(
        "plugin {path}: no such file; build the plugins (cargo build --workspace --release) and run `host install-plugins`, or give the path of a .so"
    )]
    NotFound { path: PathBuf },
    #[error("plugin {path}: cannot read the file: {source}")]
    Unreadable {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "plugin {path}: not a loadable shared library ({reason}); a plugin is a .so built as a cdylib or with `cc -shared -fPIC`"
    )]
    NotALibrary { path: PathBuf, reason: String },
    #[error(
        "plugin {path}: it calls a symbol that no loaded library defines ({reason}); link the library that defines it into the plugin, or remove the call"
    )]
    UnresolvedSymbol { path: PathBuf, reason: String },
    #[error(
        "plugin {path}: the library does not export the entry symbol `cliplab_objective_entry` ({reason}); define it as in abi/include/cliplab_objective.h (Rust: abi::export_objective!)"
    )]
    MissingEntry { path: PathBuf, reason: String },
    #[error(
        "plugin {path}: cliplab_objective_entry() returned NULL; it must return a pointer to a static descriptor"
    )]
    NullDescriptor { path: PathBuf },
    #[error(
        "plugin {path}: built for ABI major version {found}, this host speaks {expected} (cliplab_abi_version_is_compatible() is false); rebuild the plugin against the current abi/include/cliplab_objective.h"
    )]
    AbiMajorMismatch {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    #[error(
        "plugin {path}: descriptor struct_size is {size} bytes, ABI {major}.0 needs at least {needed}; set struct_size = sizeof(cliplab_objective)"
    )]
    DescriptorTooSmall {
        path: PathBuf,
        size: usize,
        needed: usize,
        major: u32,
    },
    #[error(
        "plugin {path}: param_desc_size is {size} bytes, ABI 1.0 needs at least {needed}; set param_desc_size = sizeof(cliplab_param_desc)"
    )]
    ParamDescTooSmall {
        path: PathBuf,
        size: usize,
        needed: usize,
    },
    #[error(
        "plugin {path}: the descriptor's {field} is NULL; it must point to a NUL-terminated UTF-8 string"
    )]
    NullString { path: PathBuf, field: String },
    #[error("plugin {path}: the descriptor's {field} is not valid UTF-8 ({reason})")]
    InvalidUtf8 {
        path: PathBuf,
        field: String,
        reason: String,
    },
    #[error("plugin {path}: the objective's name is empty; give it a short name such as \"alr\"")]
    EmptyName { path: PathBuf },
    #[error("plugin {path}: n_params is {n_params} but params is NULL")]
    NullParams { path: PathBuf, n_params: usize },
    #[error("plugin {path}: parameter {name:?}: {problem}")]
    BadParam {
        path: PathBuf,
        name: String,
        problem: String,
    },
    #[error("plugin {path}: the descriptor's eval is NULL; point it to the plugin's eval function")]
    NullEval { path: PathBuf },
}

/// A loaded, validated plugin. Cheap to share between threads.
pub struct Objective {
    pub(super) path: PathBuf,
    pub(super) name: String,
    pub(super) version: String,
    pub(super) description: String,
    pub(super) params: Vec<ParamSpec>,
    pub(super) abi_minor: u32,
    pub(super) sha256: String,
    pub(super) eval_fn: unsafe extern "C" fn(*const ffi::EvalArgs) -> Status,
}

impl std::fmt::Debug for Objective {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Objective")
            .field("path", &self.path)
            .field("name", &self.name)
            .field("version", &self.version)
            .field("params", &self.params)
            .finish_non_exhaustive()
    }
}

/// dlopens the plugin (eagerly bound, kept loaded for the process's life),
/// with dlerror()'s reason as the error.
fn open_library(shown: &Path, load_path: &Path) -> Result<&'static libloading::Library, LoadError> {
    // SAFETY: loading runs the library's initialisers, arbitrary foreign
    // code; that is what loading a plugin means. The user chose the file.
    // Eager binding (RTLD_NOW): an unresolved symbol is this error, not
    // a `symbol lookup error` that kills the process at its first call.
    let library = unsafe {
        libloading::os::unix::Library::open(
            Some(load_path),
            libloading::os::unix::RTLD_NOW | libloading::os::unix::RTLD_LOCAL,
        )
    }
    .map(libloading::Library::from)
    .map_err(|e| {
        // libloading puts dlerror()'s text (which names the missing
        // symbol) in the error's source.
        let mut reason = e.to_string();
        let mut cause = std::error::Error::source(&e);
        while let Some(c) = cause {
            reason = format!("{reason}: {c}");
            cause = c.source();
        }
        let path = shown.to_path_buf();
        if reason.contains("undefined symbol") {
            LoadError::UnresolvedSymbol { path, reason }
        } else {
            LoadError::NotALibrary { path, reason }
        }
    })?;
    Ok(Box::leak(Box::new(library)))
}

impl Objective {
    /// Finds the plugin `given` names (a name on the plugin search path or
    /// a path, see [`super::search`]) and loads it from its absolute path.
    pub fn find(given: &Path) -> anyhow::Result<Objective> {
        let located = super::search::locate(given)?;
        Ok(Objective::load(&located.path)?)
    }

    /// Loads and validates the plugin at `path`.
    pub fn load(path: &Path) -> Result<Objective, LoadError> {
        let shown = path.to_path_buf();
        if !path.is_file() {
            return Err(LoadError::NotFound { path: shown });
        }
        let bytes = std::fs::read(path).map_err(|source| LoadError::Unreadable {
            path: shown.clone(),
            source,
        })?;
        let sha256 = hex(&Sha256::digest(&bytes));
        drop(bytes);
        // A bare file name would make dlopen search the system library path
        // instead of the current folder: always give it a path.
        let load_path = std::fs::canonicalize(path).unwrap_or_else(|_| Path::new(".").join(path));

        let library = open_library(&shown, &load_path)?;
        // SAFETY: the ABI fixes the entry symbol's type as EntryFn.
        let entry: EntryFn = unsafe { library.get::<EntryFn>(ffi::ENTRY_SYMBOL) }
            .map(|symbol| *symbol)
            .map_err(|e| LoadError::MissingEntry {
                path: shown.clone(),
                reason: e.to_string(),
            })?;
        // SAFETY: the entry function takes nothing and returns a pointer to a
        // static; the library is never unloaded, so the pointer stays valid.
        let descriptor = unsafe { entry() };
        if descriptor.is_null() {
            return Err(LoadError::NullDescriptor { path: shown });
        }
        // SAFETY: non-null pointer to the plugin's static descriptor; read
        // the fixed prefix (versions, size) before anything else.
        let (major, minor, size) = unsafe {
            (
                std::ptr::addr_of!((*descriptor).abi_major).read(),
                std::ptr::addr_of!((*descriptor).abi_minor).read(),
                std::ptr::addr_of!((*descriptor).struct_size).read(),
            )
        };
        if !ffi::abi_version_is_compatible(major, minor) {
            return Err(LoadError::AbiMajorMismatch {
                path: shown,
                found: major,
                expected: ffi::ABI_MAJOR,
            });
        }
        if size < ffi::OBJECTIVE_V1_SIZE {
            return Err(LoadError::DescriptorTooSmall {
                path: shown,
                size,
                needed: ffi::OBJECTIVE_V1_SIZE,
                major,
            });
        }
        // SAFETY: the plugin says the struct holds at least every 1.0 field.
        let desc: ObjectiveDescriptor = unsafe { descriptor.read() };
        if desc.param_desc_size < ffi::PARAM_DESC_V1_SIZE {
            return Err(LoadError::ParamDescTooSmall {
                path: shown,
                size: desc.param_desc_size,
                needed: ffi::PARAM_DESC_V1_SIZE,
            });
        }
        let name = plugin_string(&shown, "name", desc.name)?;
        let version = plugin_string(&shown, "version", desc.version)?;
        let description = plugin_string(&shown, "description", desc.description)?;
        if name.is_empty() {
            return Err(LoadError::EmptyName { path: shown });
        }
        let params = read_params(&shown, &desc)?;
        let Some(eval_fn) = desc.eval else {
            return Err(LoadError::NullEval { path: shown });
        };
        Ok(Objective {
            path: shown,
            name,
            version,
            description,
            params,
            abi_minor: minor,
            sha256,
            eval_fn,
        })
    }

    /// The path the plugin was loaded from, as given.
    pub fn path(&self) -> &Path {
        &self.path
    }
    pub fn name(&self) -> &str {
        &self.name
    }
    pub fn version(&self) -> &str {
        &self.version
    }
    pub fn description(&self) -> &str {
        &self.description
    }
    /// The ABI minor version the plugin was built with.
    pub fn abi_minor(&self) -> u32 {
        self.abi_minor
    }
    pub fn params(&self) -> &[ParamSpec] {
        &self.params
    }
    /// Hex SHA-256 of the library file as it was loaded.
    pub fn sha256(&self) -> String {
        self.sha256.clone()
    }

    /// Defaults overridden by `overrides` (name, value); unknown names or
    /// out-of-range values are an error whose message includes the plugin's
    /// parameter table.
    pub fn resolve_params(&self, overrides: &[(String, f64)]) -> Result<Vec<f64>, ParamError> {
        params::resolve(&self.label(), &self.params, overrides)
    }

    /// `name (path)`, how messages name the plugin.
    pub fn label(&self) -> String {
        format!("{} ({})", self.name, self.path.display())
    }

    /// `name (p1=v1, p2=v2)`, for legends and reports.
    pub fn params_label(&self, values: &[f64]) -> String {
        let changed: Vec<String> = self
            .params
            .iter()
            .zip(values)
            .map(|(p, v)| format!("{}={v}", p.name))
            .collect();
        if changed.is_empty() {
            self.name.clone()
        } else {
            format!("{} ({})", self.name, changed.join(", "))
        }
    }
}

/// Reads one descriptor string.
fn plugin_string(path: &Path, field: &str, ptr: *const c_char) -> Result<String, LoadError> {
    if ptr.is_null() {
        return Err(LoadError::NullString {
            path: path.to_path_buf(),
            field: field.to_owned(),
        });
    }
    // SAFETY: the ABI requires a NUL-terminated string owned by the plugin and
    // valid forever; the library is never unloaded.
    let bytes = unsafe { CStr::from_ptr(ptr) };
    bytes
        .to_str()
        .map(str::to_owned)
        .map_err(|e| LoadError::InvalidUtf8 {
            path: path.to_path_buf(),
            field: field.to_owned(),
            reason: e.to_string(),
        })
}

/// Reads and validates the parameter table, stepping by `param_desc_size`.
fn read_params(path: &Path, desc: &ObjectiveDescriptor) -> Result<Vec<ParamSpec>, LoadError> {
    if desc.n_params == 0 {
        return Ok(Vec::new());
    }
    if desc.params.is_null() {
        return Err(LoadError::NullParams {
            path: path.to_path_buf(),
            n_params: desc.n_params,
        });
    }
    let mut specs: Vec<ParamSpec> = Vec::with_capacity(desc.n_params);
    for index in 0..desc.n_params {
        // SAFETY: the plugin declares n_params entries of param_desc_size
        // bytes each (>= the 1.0 size, checked), in its static memory.
        let raw: ParamDesc = unsafe {
            desc.params
                .cast::<u8>()
                .add(index * desc.param_desc_size)
                .cast::<ParamDesc>()
                .read_unaligned()
        };
        let name = plugin_string(path, &format!("params[{index}].name"), raw.name)?;
        let help = plugin_string(path, &format!("params[{index}].help"), raw.help)?;
        let bad = |problem: String| LoadError::BadParam {
            path: path.to_path_buf(),
            name: name.clone(),
            problem,
        };
        if name.is_empty() || !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_') {
            return Err(bad(
                "names must be non-empty and use only [A-Za-z0-9_]".into()
            ));
        }
        if specs.iter().any(|s| s.name == name) {
            return Err(bad(
                "the name is used twice; parameter names must be unique".into(),
            ));
        }
        if raw.flags & !ffi::PARAM_KNOWN_FLAGS != 0 {
            return Err(bad(format!(
                "unknown flag bits {:#x}; ABI 1.0 defines only 0x1 and 0x2",
                raw.flags
            )));
        }
        for (what, value) in [
            ("default", raw.default_value),
            ("min", raw.min),
            ("max", raw.max),
        ] {
            if !value.is_finite() {
                return Err(bad(format!(
                    "{what} is {value}; min, default and max must be finite"
                )));
            }
        }
        if raw.min > raw.max {
            return Err(bad(format!(
                "min {} > max {}; the range must have min <= max",
                raw.min, raw.max
            )));
        }
        let spec = ParamSpec {
            name: name.clone(),
            default: raw.default_value,
            min: raw.min,
            max: raw.max,
            min_exclusive: raw.flags & ffi::PARAM_MIN_EXCLUSIVE != 0,
            max_exclusive: raw.flags & ffi::PARAM_MAX_EXCLUSIVE != 0,
            help,
        };
        if !spec.accepts(spec.default) {
            return Err(bad(format!(
                "default {} is outside the declared range {}; need min <= default <= max",
                spec.default,
                spec.range_text()
            )));
        }
        specs.push(spec);
    }
    Ok(specs)
}

/// Lower-case hex of `bytes` (how hashes are written).
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

// The trainer shares one Objective between threads.
const _: () = {
    const fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Objective>();
};

//! The system C compiler, as the tests that compile C against
//! `abi/include/cliplab_objective.h` call it (included with `#[path]` by the
//! abi tests and by `cliplab-tests`): the `cc` crate finds it for the
//! triples the workspace is built for (`abi::BUILD_TARGET`, `BUILD_HOST`),
//! since these tests run outside a build script.

#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::Path;
use std::process::{Command, ExitStatus};

/// The compiler at `opt_level`, already given `-std=c11` and the ABI
/// header's folder; the caller adds its flags, the source and the output.
pub fn c_compiler(opt_level: u32) -> Command {
    let tool = cc::Build::new()
        .target(abi::BUILD_TARGET)
        .host(abi::BUILD_HOST)
        .opt_level(opt_level)
        .cargo_metadata(false)
        .try_get_compiler()
        .expect("a C compiler (cc) is needed to compile C against the ABI header");
    let mut cmd = tool.to_command();
    cmd.args(["-std=c11", "-I", abi::ffi::HEADER_DIR]);
    cmd
}

/// Builds the C plugin `source` into the shared library `lib` at
/// `opt_level`, with `flags` (`-D...`, warnings) and libm, as a plugin
/// author would.
pub fn build_plugin(
    opt_level: u32,
    flags: impl IntoIterator<Item = impl AsRef<OsStr>>,
    source: &Path,
    lib: &Path,
) -> ExitStatus {
    c_compiler(opt_level)
        .args(["-shared", "-fPIC"])
        .args(flags)
        .arg(source)
        .arg("-o")
        .arg(lib)
        .arg("-lm")
        .status()
        .expect("run the C compiler")
}

//! Compiles `dualclip.c`, the plugin itself, against the ABI header.
//!
//! rustc exports only Rust-defined symbols from a cdylib, so the C file's
//! `cliplab_objective_entry` is renamed at compile time and `src/lib.rs`
//! re-exports it under the ABI's name. The C file stays a complete plugin that
//! also builds standalone with `cc -shared` (the tests do both).
fn main() {
    println!("cargo:rerun-if-changed=dualclip.c");
    println!("cargo:rerun-if-changed=../../abi/include/cliplab_objective.h");
    cc::Build::new()
        .file("dualclip.c")
        .include("../../abi/include")
        .std("c11")
        .warnings(true)
        .extra_warnings(true)
        .warnings_into_errors(true)
        .define("cliplab_objective_entry", "cliplab_dualclip_c_entry")
        .compile("dualclip_c");
}

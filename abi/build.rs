//! Records the target triple so that tests (here and in `cliplab-tests`) can
//! drive the `cc` crate's compiler outside a build script.
fn main() {
    let target = std::env::var("TARGET").unwrap_or_default();
    let host = std::env::var("HOST").unwrap_or_default();
    println!("cargo:rustc-env=CLIPLAB_BUILD_TARGET={target}");
    println!("cargo:rustc-env=CLIPLAB_BUILD_HOST={host}");
    println!("cargo:rerun-if-changed=build.rs");
}

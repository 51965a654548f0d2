//! The header's `cliplab_abi_version_is_compatible()` and the loader's
//! `abi::ffi::abi_version_is_compatible` are one rule: a C program built with
//! the header prints its verdict for a table of versions and the Rust function
//! must agree on every row. Also: the header's prototype of
//! `cliplab_objective_entry` makes the C compiler refuse an entry point with
//! the wrong signature.

use std::path::Path;
use std::process::{Command, Output};

use abi::ffi;

#[path = "support/c_compiler.rs"]
mod c_compiler;
use c_compiler::c_compiler;

/// Versions around the current one, the extremes and an unreleased 0.x.
fn versions() -> Vec<(u32, u32)> {
    let (major, minor) = (ffi::ABI_MAJOR, ffi::ABI_MINOR);
    let mut table = vec![
        (major, minor),
        (major, minor + 1),
        (major, 0),
        (major, u32::MAX),
        (major - 1, minor),
        (major + 1, 0),
        (major + 1, minor),
        (0, 0),
        (u32::MAX, 0),
        (u32::MAX, u32::MAX),
    ];
    if minor > 0 {
        table.push((major, minor - 1));
    }
    table
}

/// Compiles `source` (C11, warnings as errors) with the header on the include
/// path; `link` builds an executable, otherwise only an object file.
fn compile(dir: &Path, name: &str, source: &str, link: bool) -> (Output, std::path::PathBuf) {
    let src = dir.join(format!("{name}.c"));
    let out = dir.join(name);
    std::fs::write(&src, source).expect("write the C source");
    let mut cmd = c_compiler(0);
    cmd.args(["-Wall", "-Wextra", "-Werror"]);
    if !link {
        cmd.arg("-c");
    }
    let output = cmd
        .arg(&src)
        .arg("-o")
        .arg(&out)
        .output()
        .expect("run the C compiler");
    (output, out)
}

#[test]
fn c_and_rust_compatibility_rules_agree() {
    let table = versions();
    let mut program = String::from(
        "#include <stdio.h>\n#include <inttypes.h>\n#include \"cliplab_objective.h\"\nint main(void) {\n",
    );
    for (major, minor) in &table {
        program.push_str(&format!(
            "  printf(\"%\" PRIu32 \" %\" PRIu32 \" %d\\n\", (uint32_t){major}u, (uint32_t){minor}u, \
             (int)cliplab_abi_version_is_compatible({major}u, {minor}u));\n"
        ));
    }
    program.push_str("  return 0;\n}\n");
    let dir = tempfile::tempdir().expect("tempdir");
    let (output, exe) = compile(dir.path(), "compat", &program, true);
    assert!(
        output.status.success(),
        "the compatibility program must compile cleanly:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let run = Command::new(&exe).output().expect("run the compat program");
    assert!(run.status.success());
    let stdout = String::from_utf8(run.stdout).expect("utf-8");
    let from_c: Vec<(u32, u32, bool)> = stdout
        .lines()
        .map(|line| {
            let fields: Vec<&str> = line.split(' ').collect();
            assert_eq!(fields.len(), 3, "line {line:?}");
            (
                fields[0].parse().expect("major"),
                fields[1].parse().expect("minor"),
                fields[2] == "1",
            )
        })
        .collect();
    assert_eq!(from_c.len(), table.len(), "{stdout}");
    for ((major, minor), (c_major, c_minor, c_verdict)) in table.iter().zip(&from_c) {
        assert_eq!((*major, *minor), (*c_major, *c_minor));
        assert_eq!(
            ffi::abi_version_is_compatible(*major, *minor),
            *c_verdict,
            "version {major}.{minor}: C says {c_verdict}"
        );
    }
    // The table holds both verdicts, so a constant function on either side fails.
    assert!(from_c.iter().any(|row| row.2));
    assert!(from_c.iter().any(|row| !row.2));
}

#[test]
fn the_header_prototype_checks_the_entry_signature() {
    let dir = tempfile::tempdir().expect("tempdir");
    let good = "#include \"cliplab_objective.h\"\n\
        static const cliplab_objective D;\n\
        CLIPLAB_EXPORT const cliplab_objective *cliplab_objective_entry(void) { return &D; }\n";
    let (output, _) = compile(dir.path(), "good", good, false);
    assert!(
        output.status.success(),
        "a correct entry point must compile:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    // An entry that takes an argument or returns the wrong type conflicts
    // with the header's declaration.
    for (name, definition) in [
        (
            "takes_arg",
            "CLIPLAB_EXPORT const cliplab_objective *cliplab_objective_entry(int x) { (void)x; return 0; }",
        ),
        (
            "wrong_return",
            "CLIPLAB_EXPORT int cliplab_objective_entry(void) { return 0; }",
        ),
    ] {
        let source = format!("#include \"cliplab_objective.h\"\n{definition}\n");
        let (output, _) = compile(dir.path(), name, &source, false);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            !output.status.success(),
            "{name}: a wrong entry signature must not compile"
        );
        assert!(
            stderr.contains("cliplab_objective_entry"),
            "{name}: {stderr}"
        );
    }
}

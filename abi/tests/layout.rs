//! The Rust mirror types match the C header: every struct size, field offset
//! and `*_V1_SIZE` macro is compared with what the system C compiler reports
//! for `abi/include/cliplab_objective.h`.

use std::process::Command;

use abi::ffi;

#[path = "support/c_compiler.rs"]
mod c_compiler;
use c_compiler::c_compiler;

/// `"sizeof(T)"` stays as is, `"T.field"` becomes `offsetof(T, field)`, and a
/// macro name is used verbatim.
fn c_expression(name: &str) -> String {
    match name.split_once('.') {
        Some((ty, field)) => format!("offsetof({ty}, {field})"),
        None => name.to_owned(),
    }
}

#[test]
fn rust_layout_matches_the_c_compiler() {
    let table = ffi::layout_table();
    let mut program = String::from(
        "#include <stdio.h>\n#include <stddef.h>\n#include \"cliplab_objective.h\"\nint main(void) {\n",
    );
    for (name, _) in &table {
        program.push_str(&format!(
            "  printf(\"%s %zu\\n\", \"{name}\", (size_t)({}));\n",
            c_expression(name)
        ));
    }
    program.push_str("  return 0;\n}\n");

    let dir = tempfile::tempdir().expect("tempdir");
    let source = dir.path().join("layout.c");
    let exe = dir.path().join("layout");
    std::fs::write(&source, program).expect("write layout.c");
    let status = c_compiler(0)
        .arg("-Wall")
        .arg("-Werror")
        .arg(&source)
        .arg("-o")
        .arg(&exe)
        .status()
        .expect("run the C compiler");
    assert!(
        status.success(),
        "the header must compile cleanly with -Wall -Werror"
    );
    let output = Command::new(&exe).output().expect("run the layout program");
    assert!(output.status.success());
    let stdout = String::from_utf8(output.stdout).expect("utf-8");
    let from_c: Vec<(String, usize)> = stdout
        .lines()
        .map(|line| {
            let (name, value) = line.rsplit_once(' ').expect("name value");
            (name.to_owned(), value.parse().expect("number"))
        })
        .collect();
    assert_eq!(from_c.len(), table.len());
    let mismatches: Vec<String> = table
        .iter()
        .zip(&from_c)
        .filter(|((_, rust), (_, c))| rust != c)
        .map(|((name, rust), (_, c))| format!("{name}: Rust {rust}, C {c}"))
        .collect();
    assert!(
        mismatches.is_empty(),
        "layout mismatches:\n{}",
        mismatches.join("\n")
    );
}

#[test]
fn descriptor_begins_with_versions_and_size() {
    // The first three fields are the ABI's fixed prefix in every major version.
    assert_eq!(std::mem::offset_of!(ffi::ObjectiveDescriptor, abi_major), 0);
    assert_eq!(std::mem::offset_of!(ffi::ObjectiveDescriptor, abi_minor), 4);
    assert_eq!(
        std::mem::offset_of!(ffi::ObjectiveDescriptor, struct_size),
        8
    );
}

//! The README stays a page a user reads once, and its links and commands stay true:
//! at most 300 lines; every relative markdown link in README.md, docs/guide/*.md and
//! docs/measurements/*.md names a file or folder that exists; and the test command in
//! README's "The two commands" block is the one `.ci/run` runs, so the command a user
//! copies is the command CI proves. Reads files only: needs no build.

use std::fs;
use std::path::{Path, PathBuf};

const README_MAX_LINES: usize = 300;

/// Command 1 of the README, pinned: users copy it from there, and `.ci/run` names the
/// README's commands. Change it here and in the README together.
const COMMAND_1: &str = "cargo build --workspace --release --all-targets --locked && target/release/host install-plugins && target/release/host --objective plugins/libalr.so";

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ is inside the repository")
        .to_path_buf()
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

/// The text outside fenced code blocks, with inline code spans blanked, line by line:
/// what a markdown renderer would turn into links.
fn prose_lines(markdown: &str) -> Vec<String> {
    let mut in_fence = false;
    // Indented code starts after a blank line (it cannot interrupt a paragraph).
    let mut code_may_start = true;
    let mut lines = Vec::new();
    for line in markdown.lines() {
        let trimmed = line.trim_start();
        if trimmed.starts_with("```") || trimmed.starts_with("~~~") {
            in_fence = !in_fence;
            lines.push(String::new());
            continue;
        }
        let indented_code = (line.starts_with("    ") || line.starts_with('\t')) && code_may_start;
        code_may_start = trimmed.is_empty() || indented_code;
        if in_fence || indented_code {
            lines.push(String::new());
            continue;
        }
        let mut out = String::with_capacity(line.len());
        let mut in_code = false;
        for c in line.chars() {
            if c == '`' {
                in_code = !in_code;
                out.push(' ');
            } else if !in_code {
                out.push(c);
            }
        }
        lines.push(out);
    }
    lines
}

/// Every link target in `markdown`: inline `[text](target)` and `![alt](target)`
/// (a title after the target is dropped, `<target>` unwrapped) and reference
/// definitions `[label]: target`, each with its 1-based line number.
fn link_targets(markdown: &str) -> Vec<(usize, String)> {
    let mut targets = Vec::new();
    for (n, line) in prose_lines(markdown).iter().enumerate() {
        let trimmed = line.trim_start();
        if trimmed.starts_with('[')
            && let Some(close) = trimmed.find(']')
            && trimmed[close + 1..].starts_with(':')
        {
            let rest = trimmed[close + 2..].trim();
            if let Some(target) = rest.split_whitespace().next() {
                targets.push((n + 1, target.trim_matches(['<', '>']).to_string()));
            }
            continue;
        }
        let mut rest = line.as_str();
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let end = after.find(')').unwrap_or(after.len());
            let inside = after[..end].trim();
            let target = inside.split_whitespace().next().unwrap_or("");
            targets.push((n + 1, target.trim_matches(['<', '>']).to_string()));
            rest = &after[end..];
        }
    }
    targets
}

/// `target` as a path relative to the file that links it, or None where it is not a
/// local file link (a web address, a mail link, an anchor in the same page).
fn local_path(target: &str) -> Option<&str> {
    let lower = target.to_ascii_lowercase();
    if lower.starts_with("http://") || lower.starts_with("https://") || lower.starts_with("mailto:")
    {
        return None;
    }
    let path = target.split('#').next().unwrap_or("");
    (!path.is_empty()).then_some(path)
}

/// The broken relative links of one markdown file, as `file:line: target` lines.
fn broken_links(file: &Path) -> Vec<String> {
    let text = read(file);
    let dir = file.parent().expect("a file has a folder");
    link_targets(&text)
        .into_iter()
        .filter_map(|(line, target)| {
            let path = local_path(&target)?;
            (!dir.join(path).exists()).then(|| format!("{}:{line}: {target}", file.display()))
        })
        .collect()
}

/// README.md, docs/guide/*.md and docs/measurements/*.md.
fn checked_pages(root: &Path) -> Vec<PathBuf> {
    let mut pages = vec![root.join("README.md")];
    for folder in ["docs/guide", "docs/measurements"] {
        let mut found: Vec<PathBuf> = fs::read_dir(root.join(folder))
            .unwrap_or_else(|e| panic!("read {folder}: {e}"))
            .map(|e| e.expect("folder entry").path())
            .filter(|p| p.extension().is_some_and(|x| x == "md"))
            .collect();
        found.sort();
        assert!(!found.is_empty(), "{folder} has no pages");
        pages.extend(found);
    }
    pages
}

/// The command lines (not comments, not blank) of the first sh block after the
/// "## The two commands" heading.
fn two_commands(readme: &str) -> Vec<String> {
    let start = readme
        .find("\n## The two commands\n")
        .expect("README has a \"## The two commands\" section");
    let section = &readme[start..];
    let open = section
        .find("```sh\n")
        .expect("the section has an sh block")
        + "```sh\n".len();
    let close = section[open..]
        .find("\n```")
        .expect("the sh block is closed")
        + open;
    section[open..close]
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(String::from)
        .collect()
}

#[test]
fn the_readme_is_at_most_300_lines() {
    let lines = read(&repo_root().join("README.md")).lines().count();
    assert!(
        lines <= README_MAX_LINES,
        "README.md has {lines} lines, more than {README_MAX_LINES}: move the detail into docs/guide/ \
         or docs/measurements/ and link it"
    );
}

#[test]
fn every_relative_link_of_the_readme_and_the_guides_resolves() {
    let root = repo_root();
    let pages = checked_pages(&root);
    let links: usize = pages.iter().map(|p| link_targets(&read(p)).len()).sum();
    assert!(
        links > 20,
        "only {links} links found in {pages:?}: is the parser broken?"
    );
    let mut broken = Vec::new();
    for page in &pages {
        broken.extend(broken_links(page));
    }
    assert!(
        broken.is_empty(),
        "links to files that do not exist:\n{}",
        broken.join("\n")
    );
}

#[test]
fn the_readme_test_command_is_the_one_ci_runs() {
    let root = repo_root();
    let commands = two_commands(&read(&root.join("README.md")));
    assert_eq!(
        commands.len(),
        2,
        "\"The two commands\" block holds {commands:?}"
    );
    assert_eq!(
        commands[0], COMMAND_1,
        "README's command 1 changed; change COMMAND_1 in this test with it"
    );
    let ci = read(&root.join(".ci/run"));
    assert!(
        ci.lines().any(|l| l.trim() == commands[1]),
        "README's test command\n  {}\nis not a line of .ci/run",
        commands[1]
    );
}

#[test]
fn the_link_parser_finds_links_and_skips_code() {
    let page = "See [a](a.md#x), ![img](p/i.png \"title\") and [web](https://e.org/x).\n\
                `[not](code.md)` and [b](<b.md>).\n\
                \n    [indented](code.md)\n\
                ```sh\n[in](fence.md)\n```\n\
                [ref]: docs/r.md\n";
    let targets: Vec<String> = link_targets(page).into_iter().map(|(_, t)| t).collect();
    assert_eq!(
        targets,
        ["a.md#x", "p/i.png", "https://e.org/x", "b.md", "docs/r.md"],
        "{targets:?}"
    );
    let local: Vec<&str> = targets
        .iter()
        .filter_map(|t| local_path(t.as_str()))
        .collect();
    assert_eq!(local, ["a.md", "p/i.png", "b.md", "docs/r.md"]);
    assert_eq!(local_path("#same-page"), None);
}

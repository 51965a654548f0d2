//! Finding the plugin a command names: `--objective alr` is looked up as
//! `libalr.so` along a search path, `--objective some/dir/libx.so` (any
//! text with a `/`, or ending in `.so`) is that file.
//!
//! The search path, in order: each folder of `CLIPLAB_PLUGIN_PATH`
//! (colon separated, like `PATH`); `./plugins`, where `host
//! install-plugins` copies them by default; the `plugins/` folder of the
//! checkout this `host` was built in (so a name works from any directory);
//! and the folder cargo built the plugins in, beside this `host`.
//!
//! Every command that takes a plugin (train, compare, grid files, objective
//! check/eval/plot) resolves it here, so a missing plugin reads the same
//! everywhere and says what was searched.

use std::ffi::OsString;
use std::fmt;
use std::path::{Path, PathBuf};

use super::locate::{built_plugin_dir, library_file_name};

/// The environment variable holding extra plugin folders.
pub const PLUGIN_PATH_VAR: &str = "CLIPLAB_PLUGIN_PATH";

/// Where `host install-plugins` writes when given no `--dest`.
pub const INSTALL_DIR: &str = "plugins";

/// One folder of the search path and why it is on it.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchDir {
    pub dir: PathBuf,
    pub why: String,
}

/// A plugin as the user named it and the file that name resolved to.
#[derive(Clone, Debug, PartialEq)]
pub struct Located {
    /// The text as given (`alr`, `plugins/libalr.so`).
    pub given: String,
    /// The file, absolute.
    pub path: PathBuf,
}

/// A plugin that is not where its name or path says.
#[derive(Debug)]
pub struct PluginNotFound {
    given: String,
    /// The file a path named, absolute; None for a name.
    file: Option<PathBuf>,
    searched: Vec<SearchDir>,
    path_var_set: bool,
}

/// Whether `given` names a file rather than a plugin to look up.
pub fn is_path(given: &Path) -> bool {
    given.as_os_str().as_encoded_bytes().contains(&b'/')
        || given
            .extension()
            .is_some_and(|e| e == std::env::consts::DLL_EXTENSION)
}

/// The search path for plugin names, in order (folders that do not exist
/// are listed too: the not-found message shows where it looked).
pub fn search_dirs() -> Vec<SearchDir> {
    search_dirs_from(std::env::var_os(PLUGIN_PATH_VAR), built_plugin_dir().ok())
}

fn search_dirs_from(path_var: Option<OsString>, built: Option<PathBuf>) -> Vec<SearchDir> {
    let mut dirs: Vec<SearchDir> = Vec::new();
    let mut push = |dir: PathBuf, why: String| {
        let dir = absolute(&dir);
        if !dirs.iter().any(|d| d.dir == dir) {
            dirs.push(SearchDir { dir, why });
        }
    };
    if let Some(var) = &path_var {
        for entry in std::env::split_paths(var).filter(|p| !p.as_os_str().is_empty()) {
            push(entry, format!("from {PLUGIN_PATH_VAR}"));
        }
    }
    push(
        PathBuf::from(INSTALL_DIR),
        "./plugins, where `host install-plugins` copies them".into(),
    );
    if let Some(built) = built {
        if let Some(checkout) = checkout_of(&built) {
            push(
                checkout.join(INSTALL_DIR),
                "the install folder of the checkout this host was built in".into(),
            );
        }
        push(
            built,
            "where cargo built them, beside this host executable".into(),
        );
    }
    dirs
}

/// `<checkout>` for a cargo output folder `<checkout>/target/<profile>`.
fn checkout_of(built: &Path) -> Option<PathBuf> {
    let target = built.parent()?;
    (target.file_name()? == "target").then(|| target.parent().map(Path::to_path_buf))?
}

/// `path` made absolute against the current directory (without resolving
/// links: the user's own spelling of the folders stays readable).
fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

/// Resolves `given` (a name or a path) to an existing plugin file.
pub fn locate(given: &Path) -> Result<Located, PluginNotFound> {
    locate_in(given, &search_dirs())
}

fn locate_in(given: &Path, dirs: &[SearchDir]) -> Result<Located, PluginNotFound> {
    let shown = given.display().to_string();
    let not_found = |file: Option<PathBuf>| PluginNotFound {
        given: shown.clone(),
        file,
        searched: dirs.to_vec(),
        path_var_set: std::env::var_os(PLUGIN_PATH_VAR).is_some(),
    };
    if is_path(given) {
        let file = absolute(given);
        if !file.is_file() {
            return Err(not_found(Some(file)));
        }
        return Ok(Located {
            given: shown.clone(),
            path: file,
        });
    }
    let file_name = library_file_name(&shown);
    dirs.iter()
        .map(|d| d.dir.join(&file_name))
        .find(|candidate| candidate.is_file())
        .map(|path| Located {
            given: shown.clone(),
            path,
        })
        .ok_or_else(|| not_found(None))
}

impl std::error::Error for PluginNotFound {}

impl fmt::Display for PluginNotFound {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let install = "build and install the plugins (`cargo build --workspace --release` then \
                       `target/release/host install-plugins` in the checkout)";
        let listed = |f: &mut fmt::Formatter<'_>| -> fmt::Result {
            if !self.path_var_set {
                writeln!(f, "  ({PLUGIN_PATH_VAR} is not set)")?;
            }
            for d in &self.searched {
                writeln!(f, "  {} ({})", d.dir.display(), d.why)?;
            }
            Ok(())
        };
        match &self.file {
            Some(file) => {
                writeln!(
                    f,
                    "plugin {}: no such file ({}). A plugin name without a `/` or `.so` \
                     (e.g. `alr` for libalr.so) is looked up in:",
                    self.given,
                    file.display()
                )?;
                listed(f)?;
                write!(
                    f,
                    "fix: give the path of an existing .so, or a plugin's name; {install}; or add \
                     the plugin's folder to {PLUGIN_PATH_VAR}"
                )
            }
            None => {
                writeln!(
                    f,
                    "plugin {} not found: no {} in any folder searched:",
                    self.given,
                    library_file_name(&self.given)
                )?;
                listed(f)?;
                write!(
                    f,
                    "fix: {install}; or give the plugin's path (with a `/`, e.g. ./libx.so); or \
                     add its folder to {PLUGIN_PATH_VAR} (colon separated)"
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(path: &Path) -> SearchDir {
        SearchDir {
            dir: path.to_path_buf(),
            why: "test".into(),
        }
    }

    #[test]
    fn names_and_paths_are_told_apart() {
        assert!(!is_path(Path::new("alr")));
        assert!(!is_path(Path::new("rb_alr")));
        assert!(is_path(Path::new("libalr.so")));
        assert!(is_path(Path::new("./alr")));
        assert!(is_path(Path::new("plugins/libalr.so")));
        assert!(is_path(Path::new("/abs/libx.so")));
    }

    #[test]
    fn a_name_is_found_in_the_first_folder_that_has_it() {
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        std::fs::write(b.path().join(library_file_name("x")), b"b").unwrap();
        let dirs = [dir(a.path()), dir(b.path())];
        let found = locate_in(Path::new("x"), &dirs).unwrap();
        assert_eq!(found.path, b.path().join(library_file_name("x")));
        assert_eq!(found.given, "x");
        std::fs::write(a.path().join(library_file_name("x")), b"a").unwrap();
        let found = locate_in(Path::new("x"), &dirs).unwrap();
        assert_eq!(found.path, a.path().join(library_file_name("x")));
    }

    #[test]
    fn a_missing_name_lists_every_folder_searched() {
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let dirs = [dir(a.path()), dir(b.path())];
        let text = locate_in(Path::new("nope"), &dirs).unwrap_err().to_string();
        for d in [a.path(), b.path()] {
            assert!(text.contains(&d.display().to_string()), "{text}");
        }
        assert!(text.contains(&library_file_name("nope")), "{text}");
        assert!(text.contains(PLUGIN_PATH_VAR), "{text}");
        assert!(text.contains("install-plugins"), "{text}");
    }

    #[test]
    fn a_path_is_never_searched_for() {
        let a = tempfile::tempdir().unwrap();
        std::fs::write(a.path().join("libx.so"), b"a").unwrap();
        let err = locate_in(Path::new("elsewhere/libx.so"), &[dir(a.path())]).unwrap_err();
        assert!(err.to_string().contains("no such file"), "{err}");
    }

    #[test]
    fn the_search_path_starts_with_the_variable_then_the_install_folders() {
        let var = std::env::join_paths(["/one", "", "/two"]).unwrap();
        let built = PathBuf::from("/repo/target/release");
        let dirs: Vec<PathBuf> = search_dirs_from(Some(var), Some(built))
            .into_iter()
            .map(|d| d.dir)
            .collect();
        let cwd_plugins = absolute(Path::new(INSTALL_DIR));
        assert_eq!(
            dirs,
            [
                PathBuf::from("/one"),
                PathBuf::from("/two"),
                cwd_plugins,
                PathBuf::from("/repo/plugins"),
                PathBuf::from("/repo/target/release"),
            ]
        );
    }
}

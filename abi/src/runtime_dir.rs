//! The per-user runtime folder that holds every run's iceoryx2 root folder.
//!
//! One folder per user, mode 0700, so users never share (or block) each
//! other's files: the first of
//! 1. `$XDG_RUNTIME_DIR/cliplab`, when that folder is set, ours, and short enough;
//! 2. `$TMPDIR/cliplab-<uid>` (`/tmp` without TMPDIR), when short enough
//!    and not taken (a folder of another user, a file or a link: anybody
//!    can create that name in a shared temporary folder);
//! 3. `/tmp/cliplab-<uid>-<hash of TMPDIR>`, the hash cut to fit, or, while
//!    that name is taken, the same with `.1`, `.2`, ... after the uid.
//!
//! "Short enough": iceoryx2 puts each event's Unix socket at
//! `<folder>/<run tag>/<prefix><u128 id>.event`, and a socket path has at
//! most 107 bytes, so the folder may have at most [`MAX_DIR_LEN`] bytes.
//! Host and workers compute the same folder from the same environment.

use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Bytes a run adds after the user folder in its longest socket path:
/// '/', the 16-character run tag, '/', the 21-byte file prefix, a u128 in
/// decimal (39 digits) and ".event" (checked against `wire` in a test).
pub const RUN_PATH_TAIL: usize = 1 + 16 + 1 + 21 + 39 + ".event".len();
/// Longest Unix socket path (`sun_path` is 108 bytes with its NUL).
pub const MAX_SOCKET_PATH: usize = 107;
/// Longest user folder that keeps every socket path of a run in bounds.
pub const MAX_DIR_LEN: usize = MAX_SOCKET_PATH - RUN_PATH_TAIL;

/// This process's effective user id.
pub fn uid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

fn fits(dir: &Path) -> bool {
    dir.as_os_str().len() <= MAX_DIR_LEN
}

/// FNV-1a, 64 bits: a short stable name for a long path.
fn fnv(bytes: &[u8]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for &byte in bytes {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

/// The user folder for these environment values (pure; see the module doc).
pub fn choose(xdg_runtime_dir: Option<&Path>, temp_dir: &Path, uid: u32) -> PathBuf {
    if let Some(xdg) = xdg_runtime_dir.filter(|p| p.is_absolute()) {
        let owned = std::fs::metadata(xdg).is_ok_and(|m| m.is_dir() && m.uid() == uid);
        let dir = xdg.join("cliplab");
        if owned && fits(&dir) {
            return dir;
        }
    }
    // Absent (ensure() creates it), or already this user's folder.
    let usable = |dir: &Path| match std::fs::symlink_metadata(dir) {
        Err(_) => true,
        Ok(m) => m.is_dir() && m.uid() == uid,
    };
    let dir = temp_dir.join(format!("cliplab-{uid}"));
    if fits(&dir) && usable(&dir) {
        return dir;
    }
    let hash = format!("{:016x}", fnv(temp_dir.as_os_str().as_encoded_bytes()));
    let mut last = PathBuf::new();
    for attempt in 0..64 {
        let stem = match attempt {
            0 => format!("/tmp/cliplab-{uid}"),
            n => format!("/tmp/cliplab-{uid}.{n}"),
        };
        let room = MAX_DIR_LEN.saturating_sub(stem.len() + 1).min(hash.len());
        last = if room == 0 {
            PathBuf::from(stem)
        } else {
            PathBuf::from(format!("{stem}-{}", &hash[..room]))
        };
        if usable(&last) {
            break;
        }
    }
    // 64 names all taken: ensure() says whose the last one is.
    last
}

/// This user's runtime folder (not created; see [`ensure`]).
pub fn user_dir() -> PathBuf {
    let xdg = std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from);
    choose(xdg.as_deref(), &std::env::temp_dir(), uid())
}

/// Creates the user folder (0700) if needed and checks it is a folder of
/// this user, not a link, and not open to others (tightened if it is).
pub fn ensure() -> Result<PathBuf, String> {
    let dir = user_dir();
    match std::fs::DirBuilder::new().mode(0o700).create(&dir) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => {
            return Err(format!(
                "cannot create the runtime folder {}: {e}; set TMPDIR to a folder you can write",
                dir.display()
            ));
        }
    }
    let meta = std::fs::symlink_metadata(&dir)
        .map_err(|e| format!("cannot read the runtime folder {}: {e}", dir.display()))?;
    if !meta.is_dir() || meta.uid() != uid() {
        return Err(format!(
            "the runtime folder {} is not a folder of uid {} (owner uid {}); \
             remove it, or set TMPDIR (or XDG_RUNTIME_DIR) to a folder of your own",
            dir.display(),
            uid(),
            meta.uid()
        ));
    }
    if meta.mode() & 0o077 != 0 {
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700))
            .map_err(|e| format!("cannot make {} owner-only: {e}", dir.display()))?;
    }
    Ok(dir)
}

/// Takes group and other permissions off this user's files in `files`.
///
/// iceoryx2 0.10 creates one segment per node prefix with global access
/// (`GlobalManagementSegment`, the `…node.0_10_0.global_mgmt` file, mode
/// 0666) and has no setting for it; every other segment is 0600. Files
/// being set up (mode 0200, "not initialised yet") have no such bits and
/// are left alone, so this cannot race iceoryx2's initialisation.
pub fn restrict_to_owner(files: &[PathBuf]) -> Result<(), String> {
    let me = uid();
    for path in files {
        let Ok(meta) = std::fs::metadata(path) else {
            continue;
        };
        if meta.uid() == me && meta.mode() & 0o077 != 0 {
            let mode = meta.mode() & 0o700;
            std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode))
                .map_err(|e| format!("cannot make {} owner-only: {e}", path.display()))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_always_fit_the_socket_limit() {
        let short = choose(None, Path::new("/tmp"), 1000);
        assert_eq!(short, PathBuf::from("/tmp/cliplab-1000"));
        let long = "/home/somebody/a/rather/long/temporary/folder/name";
        let a = choose(None, Path::new(long), 1000);
        let b = choose(None, Path::new(&format!("{long}2")), 1000);
        assert!(fits(&a) && fits(&b), "{a:?} {b:?}");
        assert!(a.starts_with("/tmp") && a != b, "{a:?} {b:?}");
        let huge_uid = choose(None, Path::new(long), u32::MAX);
        assert!(fits(&huge_uid), "{huge_uid:?}");
        // A runtime folder that is not ours is not used.
        let c = choose(Some(Path::new("/")), Path::new("/tmp"), u32::MAX);
        assert_eq!(c, PathBuf::from(format!("/tmp/cliplab-{}", u32::MAX)));
    }

    /// Somebody else's `cliplab-<uid>` in a shared temporary folder (here a
    /// file, and as root a folder given to another uid) is stepped around,
    /// to a private folder that is ours.
    #[test]
    fn a_taken_folder_is_stepped_around() {
        // Short enough that `<tmp>/cliplab-<uid>` fits MAX_DIR_LEN.
        let tmp = PathBuf::from(format!("/tmp/c{:03}", std::process::id() % 1000));
        std::fs::create_dir_all(&tmp).unwrap();
        let uid = 60_000 + std::process::id() % 1000;
        let taken = tmp.join(format!("cliplab-{uid}"));
        assert_eq!(choose(None, &tmp, uid), taken, "free: the plain name");
        std::fs::write(&taken, b"not a folder").unwrap();
        let first = choose(None, &tmp, uid);
        assert!(first.starts_with("/tmp") && first != taken, "{first:?}");
        assert!(fits(&first));
        if self::uid() == 0 {
            // The fallback taken too, by a folder of another user.
            std::fs::create_dir_all(&first).unwrap();
            std::os::unix::fs::chown(&first, Some(uid + 1), None).unwrap();
            let second = choose(None, &tmp, uid);
            assert!(
                second != first && second != taken && fits(&second),
                "{second:?}"
            );
            std::fs::remove_dir(&first).unwrap();
        }
        std::fs::remove_dir_all(&tmp).unwrap();
    }

    #[test]
    fn run_path_tail_matches_the_wire_paths() {
        let run = "some-run";
        let tail = crate::wire::worst_case_socket_path_len(run) - user_dir().as_os_str().len();
        assert_eq!(tail, RUN_PATH_TAIL);
    }
}

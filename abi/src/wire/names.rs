//! Run names: which are usable, and the run's own iceoryx2 root folder and
//! file prefix derived from one (so two runs never meet).

use std::path::PathBuf;

use super::error::WireError;

/// Longest run name (it appears in file names and service names).
pub const MAX_RUN_NAME_LEN: usize = 48;

/// Checks that a run name is usable in file and service names.
pub fn validate_run_name(run_name: &str) -> Result<(), WireError> {
    let ok_chars = run_name
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if run_name.is_empty() || run_name.len() > MAX_RUN_NAME_LEN || !ok_chars {
        return Err(WireError(format!(
            "run name {run_name:?} is not usable: use 1 to {MAX_RUN_NAME_LEN} characters from A-Z, a-z, 0-9, '-' and '_'"
        )));
    }
    Ok(())
}

/// A fixed-length tag of the run name (FNV-1a, 64 bits, hex).
///
/// iceoryx2 puts each event's Unix socket at `<root>/<prefix><u128 id>.event`,
/// and a socket path is limited to 107 bytes. With the run name itself in both
/// the root folder and the prefix, names longer than about 24 characters
/// failed with `ResourceCreationFailed`; the tag keeps the paths' length
/// independent of the name's.
fn run_tag(run_name: &str) -> String {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in run_name.bytes() {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{hash:016x}")
}

/// The run's iceoryx2 root folder: `<user runtime folder>/<tag of the run
/// name>/` (see [`crate::runtime_dir`]).
pub fn run_root(run_name: &str) -> PathBuf {
    crate::runtime_dir::user_dir().join(run_tag(run_name))
}

/// The prefix of the run's files in `/dev/shm` (unique to the run name).
pub fn shm_prefix(run_name: &str) -> String {
    format!("clp_{}_", run_tag(run_name))
}

/// Longest Unix socket path (`sun_path` is 108 bytes with its NUL).
pub const MAX_SOCKET_PATH: usize = 107;

/// The longest event-socket path iceoryx2 can make for this run: root folder,
/// '/', prefix, a u128 in decimal (at most 39 digits) and ".event".
pub fn worst_case_socket_path_len(run_name: &str) -> usize {
    run_root(run_name).as_os_str().len() + 1 + shm_prefix(run_name).len() + 39 + ".event".len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_names_are_checked() {
        assert!(validate_run_name("run-1_a").is_ok());
        assert!(validate_run_name("").is_err());
        assert!(validate_run_name("a/b").is_err());
        assert!(validate_run_name(&"x".repeat(MAX_RUN_NAME_LEN + 1)).is_err());
        // The longest allowed name keeps every socket path in bounds, and
        // different names get different folders and prefixes.
        let longest = "x".repeat(MAX_RUN_NAME_LEN);
        assert!(worst_case_socket_path_len(&longest) <= MAX_SOCKET_PATH);
        assert_ne!(shm_prefix("run-a"), shm_prefix("run-b"));
        assert_ne!(run_root("run-a"), run_root("run-b"));
    }
}

//! The one error every writer of a run's files returns: the file, what was
//! being done to it, and the `std::io::Error` that stopped it. The full-disk
//! hint ([`crate::train::resume::guard::full_disk_hint`]) is keyed on this type and
//! its error kind, so it fires the same for the checkpoint writer, the
//! metrics and TensorBoard logs, the action journal and the curves.
//!
//! Libraries that pass on only the text of an I/O error (plotters' drawing
//! errors) get their kind back at their one edge, [`WriteError::from_text`].

use std::io::ErrorKind;
use std::path::{Path, PathBuf};

/// A write to `path` failed. Displays as "cannot ACTION PATH"; the cause
/// is its source, so `{:#}` shows it once.
#[derive(Debug, thiserror::Error)]
#[error("cannot {action} {}", path.display())]
pub struct WriteError {
    action: &'static str,
    path: PathBuf,
    #[source]
    source: std::io::Error,
}

impl WriteError {
    /// `action` ("write", "create", "rename ... to") failed on `path`.
    pub fn new(action: &'static str, path: &Path, source: std::io::Error) -> WriteError {
        WriteError {
            action,
            path: path.to_path_buf(),
            source,
        }
    }

    /// For a library that hands back only a message: the error kind is read
    /// from the text (a full disk or quota, in `Display` or `Debug` form of
    /// the `std::io::Error` it had), the text kept as the cause.
    pub fn from_text(action: &'static str, path: &Path, text: String) -> WriteError {
        WriteError::new(action, path, std::io::Error::new(kind_in_text(&text), text))
    }

    /// The file that could not be written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the write failed because the disk (or the user's quota) is full.
    pub fn is_disk_full(&self) -> bool {
        is_full(self.source.kind())
    }
}

/// A full disk or an exhausted quota.
pub fn is_full(kind: ErrorKind) -> bool {
    matches!(kind, ErrorKind::StorageFull | ErrorKind::QuotaExceeded)
}

/// The kind of the I/O error a library's message describes: the only kinds
/// anything acts on are the full ones, the rest is `Other`.
fn kind_in_text(text: &str) -> ErrorKind {
    const FULL: [&str; 3] = ["No space left on device", "os error 28", "StorageFull"];
    const QUOTA: [&str; 3] = ["Disk quota exceeded", "os error 122", "QuotaExceeded"];
    if FULL.iter().any(|m| text.contains(m)) {
        ErrorKind::StorageFull
    } else if QUOTA.iter().any(|m| text.contains(m)) {
        ErrorKind::QuotaExceeded
    } else {
        ErrorKind::Other
    }
}

/// `.writing(action, path)` on an `io::Result`: its error as a [`WriteError`].
pub trait Writing<T> {
    fn writing(self, action: &'static str, path: &Path) -> Result<T, WriteError>;
}

impl<T> Writing<T> for std::io::Result<T> {
    fn writing(self, action: &'static str, path: &Path) -> Result<T, WriteError> {
        self.map_err(|e| WriteError::new(action, path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kind_is_read_back_from_a_librarys_text() {
        for (text, full) in [
            // plotters' SVG backend, as `{:?}` prints it.
            (
                "DrawingError(Os { code: 28, kind: StorageFull, message: \"No space left on device\" })",
                true,
            ),
            ("Disk quota exceeded (os error 122)", true),
            (
                "DrawingError(Os { code: 13, kind: PermissionDenied })",
                false,
            ),
        ] {
            let e = WriteError::from_text("draw", Path::new("r/curves.svg"), text.into());
            assert_eq!(e.is_disk_full(), full, "{text}");
            assert_eq!(
                format!("{:#}", anyhow::Error::new(e)),
                format!("cannot draw r/curves.svg: {text}")
            );
        }
    }

    #[test]
    fn an_io_error_keeps_its_kind_and_the_file_is_named_once() {
        let e = Err::<(), _>(std::io::Error::from_raw_os_error(28))
            .writing("write", Path::new("r/metrics.jsonl"))
            .unwrap_err();
        assert!(e.is_disk_full());
        assert_eq!(e.path(), Path::new("r/metrics.jsonl"));
        let text = format!("{:#}", anyhow::Error::new(e));
        assert_eq!(text.matches("os error 28").count(), 1, "{text}");
        assert!(text.starts_with("cannot write r/metrics.jsonl: "), "{text}");
    }
}

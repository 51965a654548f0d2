//! The error of every wire function.

use core::fmt;

/// An error building the wire objects (names, iceoryx2 services or ports).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireError(pub String);

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for WireError {}

pub(crate) fn wire_err(what: impl fmt::Display, err: impl fmt::Debug) -> WireError {
    WireError(format!("{what}: {err:?}"))
}

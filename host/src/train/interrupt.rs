//! The Ctrl-C flag the training loops watch: SIGINT and SIGTERM set it, so
//! a run saves its last update boundary and exits instead of dying
//! mid-write; the tests' injected interrupt sets it without a signal.

use std::sync::atomic::{AtomicBool, Ordering};

/// Set by SIGINT/SIGTERM; checked after every environment step.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Routes Ctrl-C (and SIGTERM) to a flag so the loop can save and exit.
pub fn install_interrupt_handler() {
    // SAFETY: `on_signal` only stores to an atomic, which is async-signal-safe;
    // `signal` is called with valid signal numbers and a valid handler.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
}

/// What a Ctrl-C does, without the signal (the tests' injected interrupt).
pub fn request_interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// True once Ctrl-C (or SIGTERM) arrived.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

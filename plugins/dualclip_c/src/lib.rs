//! Dual-clip PPO, written in C (`dualclip.c`): this crate only makes cargo
//! build it as `libdualclip.so`. The formula, parameters and conventions are
//! documented in `dualclip.c`; the objective's code is all there.

use abi::ffi::ObjectiveDescriptor;

unsafe extern "C" {
    /// `dualclip.c`'s `cliplab_objective_entry`, renamed by build.rs.
    fn cliplab_dualclip_c_entry() -> *const ObjectiveDescriptor;
}

/// The ABI entry symbol, forwarding to the C plugin's.
#[unsafe(no_mangle)]
pub extern "C" fn cliplab_objective_entry() -> *const ObjectiveDescriptor {
    // SAFETY: the C function takes nothing and returns a pointer to its static
    // descriptor; it has no preconditions.
    unsafe { cliplab_dualclip_c_entry() }
}

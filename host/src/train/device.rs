//! The device the trainer computes on: burn's `flex` CPU backend by default;
//! the host crate's `cuda` or `wgpu` feature selects a GPU backend instead,
//! with no change anywhere else (models take a `Device` value, not a type).

use burn::tensor::Device;

/// The plain (inference) device.
pub fn inference_device() -> Device {
    #[cfg(feature = "cuda")]
    {
        Device::cuda(0)
    }
    #[cfg(all(feature = "wgpu", not(feature = "cuda")))]
    {
        Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)
    }
    #[cfg(not(any(feature = "cuda", feature = "wgpu")))]
    {
        Device::flex()
    }
}

/// The device with autodiff, on which the model is trained.
pub fn train_device() -> Device {
    inference_device().autodiff()
}

/// A short name for logs and `config.toml`.
pub fn backend_name() -> &'static str {
    if cfg!(feature = "cuda") {
        "cuda"
    } else if cfg!(feature = "wgpu") {
        "wgpu"
    } else {
        "flex"
    }
}

/// Sizes the rayon global pool that flex's kernels use, through
/// `RAYON_NUM_THREADS` (rayon reads it when its pool first starts; the host
/// crate does not depend on rayon directly). 0 keeps rayon's default, one
/// thread per core. Has an effect only before the first tensor operation.
///
/// # Safety
/// Call while no other thread reads or writes the environment, i.e. at the
/// very start of a command, before any worker, logger thread or pool starts.
pub unsafe fn set_threads(threads: usize) {
    if threads > 0 {
        // SAFETY: the caller guarantees no other thread touches the environment now.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", threads.to_string()) };
    }
}

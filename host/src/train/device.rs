//! The device the trainer computes on, chosen at run time by the config key
//! `device` among the backends compiled into this host:
//! - `flex`, burn's pure-Rust CPU backend (SIMD + rayon), always compiled in
//!   and the default: `host bench backend` measured it faster than ndarray for
//!   both models (README, "Which CPU backend");
//! - `ndarray`, burn's older CPU backend (deprecated in burn 0.22), with the
//!   host's `ndarray` feature, kept to rerun that comparison;
//! - `cuda` or `wgpu`, GPU backends, with the feature of that name; a host
//!   built with one defaults to it.
//!
//! Models take a `Device` value, not a type parameter, so nothing else in the
//! trainer changes with the backend.

use anyhow::bail;
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    Flex,
    Ndarray,
    Cuda,
    Wgpu,
}

impl Backend {
    pub const ALL: [Backend; 4] = [
        Backend::Flex,
        Backend::Ndarray,
        Backend::Cuda,
        Backend::Wgpu,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Backend::Flex => "flex",
            Backend::Ndarray => "ndarray",
            Backend::Cuda => "cuda",
            Backend::Wgpu => "wgpu",
        }
    }

    /// Whether this host binary was built with the backend.
    pub fn is_compiled(self) -> bool {
        match self {
            Backend::Flex => true,
            Backend::Ndarray => cfg!(feature = "ndarray"),
            Backend::Cuda => cfg!(feature = "cuda"),
            Backend::Wgpu => cfg!(feature = "wgpu"),
        }
    }

    /// The backends this host binary was built with.
    pub fn compiled() -> Vec<Backend> {
        Self::ALL.into_iter().filter(|b| b.is_compiled()).collect()
    }

    /// The default of this build: a compiled-in GPU backend, else flex.
    pub fn build_default() -> Backend {
        if cfg!(feature = "cuda") {
            Backend::Cuda
        } else if cfg!(feature = "wgpu") {
            Backend::Wgpu
        } else {
            Backend::Flex
        }
    }

    /// An error naming the feature to build with, unless compiled in.
    pub fn check_compiled(self) -> anyhow::Result<()> {
        if self.is_compiled() {
            return Ok(());
        }
        let have: Vec<&str> = Self::compiled().into_iter().map(Backend::name).collect();
        bail!(
            "invalid value {} for `device`: this host was built without the `{}` backend \
             (built with: {}); rebuild with `cargo build --release -p host --features {}`, \
             or set device={}",
            self.name(),
            self.name(),
            have.join(", "),
            self.name(),
            Self::build_default().name()
        )
    }

    /// The plain (inference) device.
    pub fn inference_device(self) -> anyhow::Result<Device> {
        self.check_compiled()?;
        Ok(match self {
            #[cfg(feature = "ndarray")]
            #[allow(deprecated)] // burn 0.22 deprecates ndarray; kept to compare.
            Backend::Ndarray => Device::ndarray(),
            #[cfg(feature = "cuda")]
            Backend::Cuda => Device::cuda(0),
            #[cfg(feature = "wgpu")]
            Backend::Wgpu => Device::wgpu(burn::tensor::DeviceKind::DefaultDevice),
            // Backends not compiled in were refused above.
            _ => Device::flex(),
        })
    }

    /// The device with autodiff, on which the model is trained.
    pub fn train_device(self) -> anyhow::Result<Device> {
        Ok(self.inference_device()?.autodiff())
    }
}

/// Sizes the rayon global pool that the CPU kernels use, through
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flex_is_always_there_and_missing_backends_name_their_feature() {
        assert!(Backend::compiled().contains(&Backend::Flex));
        assert!(Backend::build_default().is_compiled());
        for b in Backend::ALL.into_iter().filter(|b| !b.is_compiled()) {
            let msg = format!("{:#}", b.inference_device().unwrap_err());
            assert!(msg.contains(&format!("--features {}", b.name())), "{msg}");
        }
    }
}

//! Calling a plugin's `eval`: the per-call checks around the FFI call.

use abi::ffi::{self, EvalArgs, Status};

use super::loader::Objective;
use super::params::{self, ParamError};

/// The NaN the host writes into `loss` and `dloss_dratio` before a call. Its
/// payload differs from the NaN arithmetic produces, so an output the plugin
/// never wrote can be told apart from one it wrote as NaN.
pub const UNWRITTEN_F32_BITS: u32 = 0x7fc0_cafe;
/// What the host writes into `active_clip` before a call (valid values: 0, 1).
pub const UNWRITTEN_FLAG: u8 = 0xff;

/// Why an `eval` call failed. Each message names the plugin.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(
        "plugin {plugin}: array lengths differ (ratio {ratio}, advantage {advantage}, loss {loss}, dloss_dr {dloss_dratio}, active {active:?}); pass arrays of one length"
    )]
    LengthMismatch {
        plugin: String,
        ratio: usize,
        advantage: usize,
        loss: usize,
        dloss_dratio: usize,
        active: Option<usize>,
    },
    #[error(transparent)]
    Params(#[from] ParamError),
    #[error("plugin {plugin} panicked: {message}")]
    Panicked { plugin: String, message: String },
    #[error("plugin {plugin} returned status {status} ({status_name}): {message}")]
    Failed {
        plugin: String,
        status: Status,
        status_name: &'static str,
        message: String,
    },
    #[error(
        "plugin {plugin} returned OK but left {output}[{index}] unwritten (r = {ratio}, A = {advantage}); eval must write every output element"
    )]
    Unwritten {
        plugin: String,
        output: &'static str,
        index: usize,
        ratio: f32,
        advantage: f32,
    },
    #[error(
        "plugin {plugin} wrote a non-finite {output}[{index}] = {value} (r = {ratio}, A = {advantage}); outputs must be finite"
    )]
    NonFinite {
        plugin: String,
        output: &'static str,
        index: usize,
        value: f32,
        ratio: f32,
        advantage: f32,
    },
    #[error("plugin {plugin} wrote active_clip[{index}] = {value}; the flag must be 0 or 1")]
    BadActiveFlag {
        plugin: String,
        index: usize,
        value: u8,
    },
}

/// Every output of an [`Objective::eval_owned`] call, one element per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalOutput {
    pub loss: Vec<f32>,
    pub dloss_dr: Vec<f32>,
    pub active: Vec<u8>,
}

/// What one raw call returned.
#[derive(Debug, Clone, PartialEq)]
pub struct RawOutcome {
    pub status: Status,
    pub message: String,
}

impl Objective {
    /// Validates lengths and params, pre-fills outputs with NaN, calls the
    /// plugin, rejects any non-finite output naming the plugin and the sample
    /// index.
    pub fn eval(
        &self,
        ratio: &[f32],
        adv: &[f32],
        params: &[f64],
        loss: &mut [f32],
        dloss_dr: &mut [f32],
        mut active: Option<&mut [u8]>,
    ) -> Result<(), EvalError> {
        self.check_lengths(ratio, adv, loss, dloss_dr, active.as_deref())?;
        params::check_values(&self.label(), &self.params, params)?;
        let unwritten = f32::from_bits(UNWRITTEN_F32_BITS);
        loss.fill(unwritten);
        dloss_dr.fill(unwritten);
        if let Some(active) = active.as_deref_mut() {
            active.fill(UNWRITTEN_FLAG);
        }
        let outcome = self.call_raw(ratio, adv, params, loss, dloss_dr, active.as_deref_mut())?;
        match outcome.status {
            ffi::STATUS_OK => {}
            ffi::STATUS_PANIC => {
                return Err(EvalError::Panicked {
                    plugin: self.label(),
                    message: outcome.message,
                });
            }
            status => {
                return Err(EvalError::Failed {
                    plugin: self.label(),
                    status,
                    status_name: ffi::status_name(status),
                    message: outcome.message,
                });
            }
        }
        self.check_floats("loss", loss, ratio, adv)?;
        self.check_floats("dloss_dr", dloss_dr, ratio, adv)?;
        if let Some(active) = active.as_deref()
            && let Some(index) = first_index(active, |&v| v > 1)
        {
            if active[index] == UNWRITTEN_FLAG {
                return Err(EvalError::Unwritten {
                    plugin: self.label(),
                    output: "active_clip",
                    index,
                    ratio: ratio[index],
                    advantage: adv[index],
                });
            }
            return Err(EvalError::BadActiveFlag {
                plugin: self.label(),
                index,
                value: active[index],
            });
        }
        Ok(())
    }

    /// [`Objective::eval`] into new arrays, the active-clip flags included.
    pub fn eval_owned(
        &self,
        ratio: &[f32],
        adv: &[f32],
        params: &[f64],
    ) -> Result<EvalOutput, EvalError> {
        let n = ratio.len();
        let mut out = EvalOutput {
            loss: vec![0.0; n],
            dloss_dr: vec![0.0; n],
            active: vec![0; n],
        };
        self.eval(
            ratio,
            adv,
            params,
            &mut out.loss,
            &mut out.dloss_dr,
            Some(&mut out.active),
        )?;
        Ok(out)
    }

    /// Calls the plugin's `eval` as is: no parameter checks, no pre-fill, no
    /// output checks. For the conformance check (which must see what the
    /// plugin itself does with bad parameters) and the benchmark.
    pub fn call_raw(
        &self,
        ratio: &[f32],
        adv: &[f32],
        params: &[f64],
        loss: &mut [f32],
        dloss_dr: &mut [f32],
        active: Option<&mut [u8]>,
    ) -> Result<RawOutcome, EvalError> {
        self.check_lengths(ratio, adv, loss, dloss_dr, active.as_deref())?;
        let mut message = [0u8; 1024];
        let args = EvalArgs {
            struct_size: std::mem::size_of::<EvalArgs>() as u32,
            reserved: 0,
            n: ratio.len(),
            ratio: ratio.as_ptr(),
            advantage: adv.as_ptr(),
            params: params.as_ptr(),
            n_params: params.len(),
            loss: loss.as_mut_ptr(),
            dloss_dratio: dloss_dr.as_mut_ptr(),
            active_clip: active.map_or(std::ptr::null_mut(), |a| a.as_mut_ptr()),
            error_message: message.as_mut_ptr().cast(),
            error_message_capacity: message.len(),
        };
        // SAFETY: every array pointer is valid for n (n_params) elements for
        // the duration of the call (lengths checked above), outputs are
        // exclusive borrows disjoint from the inputs, and the message buffer
        // holds error_message_capacity bytes. The plugin passed load-time
        // validation, and the ABI makes eval reentrant.
        let status = unsafe { (self.eval_fn)(&args) };
        let end = message
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(message.len());
        let message = String::from_utf8_lossy(&message[..end]).into_owned();
        let message = if message.is_empty() {
            "(the plugin gave no message)".to_owned()
        } else {
            message
        };
        Ok(RawOutcome { status, message })
    }

    fn check_lengths(
        &self,
        ratio: &[f32],
        adv: &[f32],
        loss: &[f32],
        dloss_dr: &[f32],
        active: Option<&[u8]>,
    ) -> Result<(), EvalError> {
        let n = ratio.len();
        let same = adv.len() == n
            && loss.len() == n
            && dloss_dr.len() == n
            && active.is_none_or(|a| a.len() == n);
        if same {
            return Ok(());
        }
        Err(EvalError::LengthMismatch {
            plugin: self.label(),
            ratio: n,
            advantage: adv.len(),
            loss: loss.len(),
            dloss_dratio: dloss_dr.len(),
            active: active.map(<[u8]>::len),
        })
    }

    fn check_floats(
        &self,
        output: &'static str,
        values: &[f32],
        ratio: &[f32],
        adv: &[f32],
    ) -> Result<(), EvalError> {
        let Some(index) = first_index(values, |v| !v.is_finite()) else {
            return Ok(());
        };
        let value = values[index];
        let (plugin, ratio, advantage) = (self.label(), ratio[index], adv[index]);
        if value.to_bits() == UNWRITTEN_F32_BITS {
            Err(EvalError::Unwritten {
                plugin,
                output,
                index,
                ratio,
                advantage,
            })
        } else {
            Err(EvalError::NonFinite {
                plugin,
                output,
                index,
                value,
                ratio,
                advantage,
            })
        }
    }
}

/// The first index where `bad` holds. Scans in branch-free chunks (which the
/// compiler vectorises) and only searches inside a chunk that has a hit, so
/// that checking every output costs little next to computing it.
fn first_index<T>(values: &[T], bad: impl Fn(&T) -> bool) -> Option<usize> {
    const CHUNK: usize = 1024;
    for (c, chunk) in values.chunks(CHUNK).enumerate() {
        let any = chunk.iter().fold(false, |acc, v| acc | bad(v));
        if any {
            return chunk.iter().position(&bad).map(|i| c * CHUNK + i);
        }
    }
    None
}

//! The transport benchmark's baseline: the same protocol (headers, payload
//! layout, batch work) over a Unix domain socket, with the copies a socket
//! needs (the reply is built in a private buffer, then written to the kernel,
//! then read by the host into its own buffer).

use std::io::{Read, Write};
use std::os::unix::net::UnixListener;
use std::path::Path;
use std::time::Instant;

use abi::wire::{self, ReplyHeader, ReplyKind, RequestHeader, RequestKind};
use anyhow::{Context, bail};
use tracing::info;

use super::Environment;
use super::stepper::Stepper;

/// Accepts one connection on `path` and serves it until it closes or asks to
/// shut down.
pub(super) fn serve<E: Environment>(
    path: &Path,
    mut stepper: Stepper<E>,
    no_env: bool,
) -> anyhow::Result<()> {
    let listener =
        UnixListener::bind(path).with_context(|| format!("cannot bind {}", path.display()))?;
    let (mut stream, _) = listener
        .accept()
        .context("accepting the host's connection")?;
    let layout = stepper.layout();
    // u64 words so the payload is aligned for the f32 rewards.
    let mut reply_words = vec![0u64; layout.total_len().div_ceil(8)];
    let mut request_words = vec![0u64; wire::request_payload_capacity(layout.n_envs).div_ceil(8)];
    info!(pid = std::process::id(), path = %path.display(), "socket baseline server ready");
    loop {
        let mut req = RequestHeader::default();
        if stream.read_exact(bytemuck::bytes_of_mut(&mut req)).is_err() {
            return Ok(()); // the host closed the connection
        }
        let request: &mut [u8] = bytemuck::cast_slice_mut(&mut request_words);
        let len = req.payload_len as usize;
        if len > request.len() {
            bail!("request payload of {len} bytes exceeds {}", request.len());
        }
        stream
            .read_exact(&mut request[..len])
            .context("reading a request payload")?;
        let mut header = ReplyHeader::default();
        stepper.identity(&mut header, 0, wire::PROTOCOL_VERSION);
        header.kind = ReplyKind::Step as u32;
        header.seq = req.seq;
        header.payload_len = layout.total_len() as u64;
        let reply: &mut [u8] =
            &mut bytemuck::cast_slice_mut(&mut reply_words)[..layout.total_len()];
        let started = Instant::now();
        match RequestKind::from_u32(req.kind) {
            Some(RequestKind::Reset | RequestKind::Step) if no_env => {}
            Some(RequestKind::Reset) => {
                let seeds: Vec<u64> = request[..len]
                    .chunks_exact(8)
                    .map(|c| u64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
                    .collect();
                stepper.reset(&seeds, reply, &mut header)?;
            }
            Some(RequestKind::Step) => {
                let actions: &[f32] = bytemuck::cast_slice(&request[..len]);
                stepper.step(actions, reply, &mut header)?;
            }
            Some(RequestKind::Shutdown) => return Ok(()),
            other => bail!("the socket baseline does not serve {other:?}"),
        }
        header.env_ns = started.elapsed().as_nanos() as u64;
        stream
            .write_all(bytemuck::bytes_of(&header))
            .context("writing a reply header")?;
        stream.write_all(reply).context("writing a reply payload")?;
    }
}

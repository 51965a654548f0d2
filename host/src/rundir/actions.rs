//! `RUN/checkpoints/actions.bin`: every action the environments executed,
//! one record per step of the whole batch (`n_envs * n_agents` actions),
//! append-only. A discrete action is one byte (its index); a continuous one
//! its `dim` floats, little-endian f32 ([`ActionCodec`]).
//!
//! Environments cannot be serialised (rapier state), but they are
//! deterministic: a resumed run rebuilds them from their seeds and replays
//! these actions to the checkpoint's step, which puts them exactly where the
//! original run was.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use super::checkpoint::CHECKPOINTS;
use super::write_error::Writing;

pub const ACTIONS: &str = "actions.bin";

/// How one agent's action is written: its index in a byte, or its floats.
/// Both write exactly what the environment was sent, so replaying a record
/// steps the environments as the run did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActionCodec {
    /// A discrete action's index, 0..=255, sent as a float (`0.0`, `1.0`, ...).
    Index,
    /// A continuous action of `dim` floats, as executed (after the clip).
    Floats { dim: usize },
}

impl ActionCodec {
    /// Floats the environment gets per agent.
    pub fn floats_per_agent(self) -> usize {
        match self {
            ActionCodec::Index => 1,
            ActionCodec::Floats { dim } => dim,
        }
    }

    /// Bytes of a record of `agents` actions (a step of the whole batch).
    pub fn step_bytes(self, agents: usize) -> usize {
        match self {
            ActionCodec::Index => agents,
            ActionCodec::Floats { dim } => agents * dim * 4,
        }
    }

    /// Appends the record of one step's environment actions to `out`.
    pub fn encode(self, actions: &[f32], out: &mut Vec<u8>) {
        match self {
            // The index of a categorical choice: exact in an f32.
            ActionCodec::Index => out.extend(actions.iter().map(|&a| a as u8)),
            ActionCodec::Floats { .. } => out.extend(actions.iter().flat_map(|a| a.to_le_bytes())),
        }
    }

    /// The environment actions of one record, into `out` (cleared first).
    pub fn decode(self, record: &[u8], out: &mut Vec<f32>) {
        out.clear();
        match self {
            ActionCodec::Index => out.extend(record.iter().map(|&b| f32::from(b))),
            ActionCodec::Floats { .. } => out.extend(
                record
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            ),
        }
    }
}

/// The append-only action record.
pub struct ActionLog {
    out: BufWriter<File>,
    step_bytes: usize,
    /// The file, for errors (a full disk must name it).
    path: PathBuf,
}

impl ActionLog {
    /// Creates the file, or reopens it cut to `steps` records (resume).
    pub fn open(
        run_dir: &Path,
        step_bytes: usize,
        keep_steps: Option<u64>,
    ) -> anyhow::Result<ActionLog> {
        let root = run_dir.join(CHECKPOINTS);
        std::fs::create_dir_all(&root).writing("create", &root)?;
        let path = root.join(ACTIONS);
        let file = match keep_steps {
            None => File::create(&path).writing("create", &path)?,
            Some(steps) => {
                let f = OpenOptions::new()
                    .write(true)
                    .open(&path)
                    .writing("reopen", &path)?;
                f.set_len(steps * step_bytes as u64)
                    .writing("cut to the checkpoint's steps", &path)?;
                OpenOptions::new()
                    .append(true)
                    .open(&path)
                    .writing("reopen", &path)?
            }
        };
        Ok(ActionLog {
            out: BufWriter::new(file),
            step_bytes,
            path,
        })
    }

    pub fn push(&mut self, actions: &[u8]) -> anyhow::Result<()> {
        debug_assert_eq!(actions.len(), self.step_bytes);
        Ok(self.out.write_all(actions).writing("write", &self.path)?)
    }

    pub fn flush(&mut self) -> anyhow::Result<()> {
        Ok(self.out.flush().writing("write", &self.path)?)
    }

    /// The first `steps` records.
    pub fn read(run_dir: &Path, step_bytes: usize, steps: u64) -> anyhow::Result<Vec<u8>> {
        let path = run_dir.join(CHECKPOINTS).join(ACTIONS);
        let mut f = File::open(&path).with_context(|| format!("cannot open {}", path.display()))?;
        let want = steps as usize * step_bytes;
        let mut buf = Vec::with_capacity(want);
        Read::by_ref(&mut f)
            .take(want as u64)
            .read_to_end(&mut buf)?;
        if buf.len() != want {
            bail!(
                "{} holds {} bytes, the checkpoint needs {want}; the run directory is damaged",
                path.display(),
                buf.len()
            );
        }
        Ok(buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_decodes_to_the_actions_it_was_encoded_from() {
        let discrete = [0.0f32, 2.0, 1.0];
        let continuous = [-1.0f32, 0.25, 1.0, -0.0, 0.1, 0.7];
        for (codec, actions) in [
            (ActionCodec::Index, &discrete[..]),
            (ActionCodec::Floats { dim: 2 }, &continuous[..]),
        ] {
            let agents = actions.len() / codec.floats_per_agent();
            let mut bytes = Vec::new();
            codec.encode(actions, &mut bytes);
            assert_eq!(bytes.len(), codec.step_bytes(agents), "{codec:?}");
            let mut back = Vec::new();
            codec.decode(&bytes, &mut back);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&back), bits(actions), "{codec:?}");
        }
        // A discrete record is one byte per agent, as run directories have
        // always held, so older runs resume.
        let mut bytes = Vec::new();
        ActionCodec::Index.encode(&discrete, &mut bytes);
        assert_eq!(bytes, [0, 2, 1]);
    }
}

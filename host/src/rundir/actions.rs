//! `RUN/checkpoints/actions.bin`: every action taken, one byte per agent, one
//! record of `n_envs * n_pistons` bytes per step, append-only.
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

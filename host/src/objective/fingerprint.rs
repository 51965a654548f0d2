//! A plugin's behaviour fingerprint: SHA-256 of everything it computes on a
//! fixed probe, so a study can tell "the same objective, rebuilt" from "a
//! different objective".
//!
//! The library file's own SHA-256 is no such test: the same source built in
//! another checkout, or with the workspace's features unified differently,
//! links to different bytes (paths and code layout are compiled in) while
//! every number it returns is the same. A study that refused such a rebuild
//! could never be resumed on a fresh clone.
//!
//! The probe: the plugin's descriptor (name, version, every parameter's
//! name, default and range), then L, dL/dr and the active-clip flag at 7
//! advantages times a dense set of ratios (a 0.01 grid over [0, 3] plus
//! points at and 1e-4 either side of 1 +- p and 1/(1 +- p) for every
//! parameter value p, where clip borders sit), for the default parameters
//! for each parameter at either end of its range, and for all at once
//! (the conformance check's parameter sets). A call the plugin
//! refuses contributes its status and message. Bits are hashed exactly: a
//! different rounding anywhere is a different objective.

use sha2::{Digest, Sha256};

use super::check::parameter_sets;
use super::probe::probe_samples;
use super::{Objective, hex};

/// Hex SHA-256 of the plugin's descriptor and of its outputs on the probe.
pub fn behaviour_sha256(objective: &Objective) -> String {
    let mut hash = Sha256::new();
    hash.update(objective.name().as_bytes());
    hash.update([0]);
    hash.update(objective.version().as_bytes());
    hash.update([0]);
    for p in objective.params() {
        hash.update(p.name.as_bytes());
        hash.update([0, p.min_exclusive as u8, p.max_exclusive as u8]);
        for v in [p.default, p.min, p.max] {
            hash.update(v.to_le_bytes());
        }
    }
    for params in parameter_sets(objective) {
        hash.update(b"params");
        for v in &params {
            hash.update(v.to_le_bytes());
        }
        let (ratio, adv) = probe_samples(&params);
        match objective.eval_owned(&ratio, &adv, &params) {
            Ok(out) => {
                for i in 0..ratio.len() {
                    hash.update(out.loss[i].to_le_bytes());
                    hash.update(out.dloss_dr[i].to_le_bytes());
                    hash.update([out.active[i]]);
                }
            }
            Err(e) => hash.update(format!("refused: {e}").as_bytes()),
        }
    }
    hex(&hash.finalize())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objective::locate::built_plugin;

    fn load(name: &str) -> Option<Objective> {
        let path = built_plugin(name).ok()?;
        Objective::load(&path).ok()
    }

    #[test]
    fn the_fingerprint_is_stable_and_tells_objectives_apart() {
        let (Some(ppo), Some(alr), Some(ppo_again)) = (load("ppo"), load("alr"), load("ppo"))
        else {
            panic!("the plugins are not built: run cargo build --workspace --release first");
        };
        let a = behaviour_sha256(&ppo);
        assert_eq!(a.len(), 64);
        assert_eq!(a, behaviour_sha256(&ppo_again));
        assert_ne!(a, behaviour_sha256(&alr));

        // Other file bytes (here: 16 bytes appended, which the loader
        // ignores), the same objective: the file hash changes, this does not.
        let dir = std::env::temp_dir().join(format!("cliplab-fingerprint-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let copy = dir.join("libppo_copy.so");
        let mut bytes = std::fs::read(ppo.path()).unwrap();
        bytes.extend_from_slice(&[0x5a; 16]);
        std::fs::write(&copy, bytes).unwrap();
        let rebuilt = Objective::load(&copy).unwrap();
        assert_ne!(rebuilt.sha256(), ppo.sha256());
        assert_eq!(behaviour_sha256(&rebuilt), a);
        std::fs::remove_dir_all(&dir).ok();
    }
}

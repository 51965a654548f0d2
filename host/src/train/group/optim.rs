//! A seed group's Adam state, moved between the group's optimiser and the
//! seeds' own. burn's Adam is per element (moments, and a step count per
//! parameter that every seed of a lock-step group shares), so seed s's
//! state is seed s's slice of each group moment: stacking the seeds'
//! records along a leading axis, and slicing them back, is exact. Both
//! sides go through burn's optimiser record
//! ([`crate::train::optim_record`]).

use std::collections::BTreeMap;

use anyhow::{Context, anyhow, bail};
use burn::optim::ModuleOptimizer;

use crate::train::optim_record::{Ids, ParamState, read, write};

/// The group optimiser whose state is the seeds' states stacked: `seeds`
/// (seed order) with their models' ids, `group` the group model's ids in
/// the same parameter order. Seeds that have not stepped yet give a fresh one.
pub fn stack(
    seeds: &[(&ModuleOptimizer, &Ids)],
    group: &Ids,
    fresh: ModuleOptimizer,
) -> anyhow::Result<ModuleOptimizer> {
    let mut read_all = seeds
        .iter()
        .map(|(o, _)| read(o))
        .collect::<anyhow::Result<Vec<_>>>()?;
    if read_all.iter().all(BTreeMap::is_empty) {
        return Ok(fresh);
    }
    let mut states = Vec::with_capacity(group.len());
    for (j, (gid, gshape)) in group.iter().enumerate() {
        let mut merged = ParamState::default();
        for (s, (_, ids)) in seeds.iter().enumerate() {
            let own = ids
                .get(j)
                .ok_or_else(|| anyhow!("internal: parameter count"))?;
            let st = read_all[s].remove(&own.0.val()).with_context(|| {
                format!("seed {s} of the group has no optimiser state for parameter {j}")
            })?;
            if s == 0 {
                merged.scalars = st.scalars;
                merged.path = st.path;
            } else if st.scalars != merged.scalars {
                bail!("internal: the seeds of a group disagree on the optimiser's step count");
            }
            for (field, (dtype, data)) in st.tensors {
                let e = merged
                    .tensors
                    .entry(field)
                    .or_insert_with(|| (dtype, Vec::new()));
                e.1.extend_from_slice(&data);
            }
        }
        states.push((*gid, gshape.clone(), merged));
    }
    write(states, fresh)
}

/// Seed `s`'s optimiser from the group's (see [`stack`]); `fresh` if the
/// group has not stepped.
pub fn unstack(
    group_optim: &ModuleOptimizer,
    group: &Ids,
    s: usize,
    seed_ids: &Ids,
    fresh: ModuleOptimizer,
) -> anyhow::Result<ModuleOptimizer> {
    let mut all = read(group_optim)?;
    if all.is_empty() {
        return Ok(fresh);
    }
    let mut states = Vec::with_capacity(group.len());
    for ((gid, gshape), (id, shape)) in group.iter().zip(seed_ids) {
        let mut st = all
            .remove(&gid.val())
            .ok_or_else(|| anyhow!("internal: the group optimiser lacks a parameter"))?;
        let seeds = gshape.first().copied().unwrap_or(1).max(1);
        for (_, data) in st.tensors.values_mut() {
            let chunk = data.len() / seeds;
            *data = data[s * chunk..(s + 1) * chunk].to_vec();
        }
        states.push((*id, shape.clone(), st));
    }
    write(states, fresh)
}

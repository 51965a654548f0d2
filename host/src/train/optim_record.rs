//! burn's optimiser record as the learners read and write it: per
//! parameter id, tensors `"{id}.<field>"` and scalars such as the step
//! count (burnpack bytes), so nothing here depends on how Adam's state is
//! laid out beyond "tensors of the parameter's shape, plus scalars". The
//! fused learner reads Adam's moments out of it and writes them back; a
//! seed group stacks and slices it (`super::group::optim`).

use std::collections::BTreeMap;

use anyhow::{Context, anyhow, bail};
use burn::module::{Module, Param, ParamId};
use burn::optim::ModuleOptimizer;
use burn::tensor::{Bytes, Tensor};
use burn_pack::{DType, Reader, Scalar, Writer};

/// One parameter's optimiser state.
#[derive(Default)]
pub(crate) struct ParamState {
    /// field -> (dtype, raw bytes).
    pub(crate) tensors: BTreeMap<String, (DType, Vec<u8>)>,
    pub(crate) scalars: BTreeMap<String, Scalar>,
    pub(crate) path: Option<String>,
}

/// burn's per-parameter scalar holding the rank of the state's tensors.
const RANK_KEY: &str = "__rank";

/// Parameter ids (in visiting order) with their shapes.
pub type Ids = [(ParamId, Vec<usize>)];

fn split_key(key: &str) -> Option<(u64, &str)> {
    let (id, rest) = key.split_once('.')?;
    Some((id.parse().ok()?, rest))
}

/// Every parameter's state in `optim`, by parameter id (empty if it has
/// not stepped).
pub(crate) fn read(optim: &ModuleOptimizer) -> anyhow::Result<BTreeMap<u64, ParamState>> {
    let bytes = optim
        .into_bytes()
        .map_err(|e| anyhow!("reading an optimiser's state: {e:?}"))?;
    let reader = Reader::from_bytes(bytes).map_err(|e| anyhow!("optimiser record: {e:?}"))?;
    let mut out: BTreeMap<u64, ParamState> = BTreeMap::new();
    for (key, value) in reader.scalars() {
        if let Some((id, rest)) = split_key(key) {
            out.entry(id)
                .or_default()
                .scalars
                .insert(rest.into(), *value);
        }
    }
    for (key, path) in reader.metadata() {
        if let Ok(id) = key.parse::<u64>() {
            out.entry(id).or_default().path = Some(path.clone());
        }
    }
    let tensors = reader
        .into_tensors()
        .map_err(|e| anyhow!("optimiser record: {e:?}"))?;
    for t in tensors {
        let (name, dtype, _shape, _, bytes) = t
            .into_parts()
            .map_err(|e| anyhow!("optimiser record: {e:?}"))?;
        let (id, rest) =
            split_key(&name).ok_or_else(|| anyhow!("optimiser record: tensor `{name}`"))?;
        let data = bytes.to_vec();
        out.entry(id)
            .or_default()
            .tensors
            .insert(rest.into(), (dtype, data));
    }
    Ok(out)
}

/// `fresh` holding `states` (parameter id, shape, state) as its record.
pub(crate) fn write(
    states: Vec<(ParamId, Vec<usize>, ParamState)>,
    fresh: ModuleOptimizer,
) -> anyhow::Result<ModuleOptimizer> {
    let mut tensors = Vec::new();
    let mut scalars = Vec::new();
    let mut paths = Vec::new();
    for (id, shape, state) in states {
        let id = id.val();
        for (field, (dtype, data)) in state.tensors {
            tensors.push(burn_pack::Tensor::new(
                format!("{id}.{field}"),
                dtype,
                shape.clone(),
                Some(id),
                Bytes::from_bytes_vec(data),
            ));
        }
        for (field, value) in state.scalars {
            // The state's rank is its parameter's: 3 in the group, 1 or 2 for a seed.
            let value = if field == RANK_KEY {
                Scalar::from(shape.len())
            } else {
                value
            };
            scalars.push((format!("{id}.{field}"), value));
        }
        if let Some(path) = state.path {
            paths.push((id.to_string(), path));
        }
    }
    let mut writer = Writer::new(tensors);
    for (key, value) in &scalars {
        writer = writer.with_scalar(key, *value);
    }
    for (key, value) in &paths {
        writer = writer.with_metadata(key, value);
    }
    let bytes = writer
        .into_bytes()
        .map_err(|e| anyhow!("writing an optimiser record: {e:?}"))?;
    fresh
        .from_bytes(bytes)
        .map_err(|e| anyhow!("loading an optimiser record: {e:?}"))
}

/// Adam's moments of a network's parameters, each flattened and all
/// concatenated in the parameters' visiting order, and the step count
/// (the fused learner's view of burn's record).
pub struct Moments {
    pub time: usize,
    pub moment_1: Vec<f32>,
    pub moment_2: Vec<f32>,
    /// Each parameter's module path, as burn records it (kept so that a
    /// record written back is burn's own; None for a fresh optimiser).
    pub paths: Vec<Option<String>>,
}

/// burn's Adam fields in its record (`AdamState { momentum: AdaptiveMomentumState }`).
const MOMENT_1: &str = "momentum.moment_1";
const MOMENT_2: &str = "momentum.moment_2";
const TIME: &str = "momentum.time";

/// The moments `optim` holds for the parameters `ids` (in that order);
/// None if it has not stepped.
pub fn read_moments(optim: &ModuleOptimizer, ids: &Ids) -> anyhow::Result<Option<Moments>> {
    let mut all = read(optim)?;
    if all.is_empty() {
        return Ok(None);
    }
    let mut out = Moments {
        time: 0,
        moment_1: Vec::new(),
        moment_2: Vec::new(),
        paths: Vec::with_capacity(ids.len()),
    };
    for (j, (id, _)) in ids.iter().enumerate() {
        let st = all
            .remove(&id.val())
            .with_context(|| format!("the optimiser has no state for parameter {j}"))?;
        for (field, into) in [(MOMENT_1, &mut out.moment_1), (MOMENT_2, &mut out.moment_2)] {
            let (dtype, bytes) = st
                .tensors
                .get(field)
                .with_context(|| format!("the optimiser's state lacks `{field}` (not Adam?)"))?;
            if *dtype != DType::F32 {
                bail!("the optimiser's `{field}` is {dtype:?}, not f32");
            }
            into.extend(
                bytes
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            );
        }
        let time = st
            .scalars
            .get(TIME)
            .and_then(|s| usize::try_from(*s).ok())
            .with_context(|| format!("the optimiser's state lacks `{TIME}`"))?;
        if j > 0 && time != out.time {
            bail!("internal: the optimiser's parameters disagree on the step count");
        }
        out.time = time;
        out.paths.push(st.path);
    }
    Ok(Some(out))
}

/// `fresh` holding `moments` for the parameters `ids` (with their shapes).
pub fn write_moments(
    ids: &Ids,
    moments: Moments,
    fresh: ModuleOptimizer,
) -> anyhow::Result<ModuleOptimizer> {
    let mut states = Vec::with_capacity(ids.len());
    let mut at = 0;
    for (j, (id, shape)) in ids.iter().enumerate() {
        let len: usize = shape.iter().product();
        let bytes = |m: &[f32]| -> anyhow::Result<Vec<u8>> {
            let part = m
                .get(at..at + len)
                .ok_or_else(|| anyhow!("internal: fewer moments than parameters"))?;
            Ok(part.iter().flat_map(|x| x.to_le_bytes()).collect())
        };
        let mut st = ParamState::default();
        st.tensors
            .insert(MOMENT_1.into(), (DType::F32, bytes(&moments.moment_1)?));
        st.tensors
            .insert(MOMENT_2.into(), (DType::F32, bytes(&moments.moment_2)?));
        st.scalars.insert(TIME.into(), Scalar::from(moments.time));
        st.scalars
            .insert(RANK_KEY.into(), Scalar::from(shape.len()));
        st.path = moments.paths.get(j).cloned().flatten();
        states.push((*id, shape.clone(), st));
        at += len;
    }
    if at != moments.moment_1.len() {
        bail!("internal: more moments than parameters");
    }
    write(states, fresh)
}

/// The float parameter ids of a module in visiting order, with their shapes.
pub fn param_ids<M: Module>(m: &M) -> Vec<(ParamId, Vec<usize>)> {
    struct Ids(Vec<(ParamId, Vec<usize>)>);
    impl burn::module::ModuleVisitor for Ids {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            self.0.push((param.id, param.dims().to_vec()));
        }
    }
    let mut ids = Ids(Vec::new());
    m.visit(&mut ids);
    ids.0
}

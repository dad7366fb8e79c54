//! Checkpoints as safetensors files: parameters under their store names, Adam moments under
//! `{optimiser}/m/{name}` and `{optimiser}/v/{name}`, step counts as JSON in the metadata entry
//! `{optimiser}/steps`. PyTorch users can open them with `safetensors.torch.load_file`.
//!
//! Files are written atomically: to a temporary file in the same folder, synced, then renamed over
//! the target, so a crash never leaves a half-written checkpoint. The same contents give the same
//! bytes: the header is written with its keys sorted.

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use crate::optim::Adam;
use crate::{NnError, ParamStore, Result, Tensor};

fn to_bytes(t: &Tensor) -> Vec<u8> {
    t.data().iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn ck_err(path: &Path, message: impl Into<String>) -> NnError {
    NnError::Checkpoint {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Writes `store` and the optimisers (each under a prefix such as `"wm_opt"`) to `path`.
///
/// # Errors
/// [`NnError::Io`] if writing fails, [`NnError::Checkpoint`] if encoding fails.
pub fn save(path: &Path, store: &ParamStore, optimisers: &[(&str, &Adam)]) -> Result<()> {
    save_filtered(path, store, optimisers, |_| true)
}

/// Writes the parameters of `store` whose names `keep` accepts, and no optimiser state: a
/// policy holding only what acting needs.
///
/// # Errors
/// As [`save`].
pub fn save_params_where(
    path: &Path,
    store: &ParamStore,
    keep: impl Fn(&str) -> bool,
) -> Result<()> {
    save_filtered(path, store, &[], keep)
}

fn save_filtered(
    path: &Path,
    store: &ParamStore,
    optimisers: &[(&str, &Adam)],
    keep: impl Fn(&str) -> bool,
) -> Result<()> {
    let mut blobs: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for id in store.ids().into_iter().filter(|&id| keep(store.name(id))) {
        let t = store.get(id);
        blobs.push((store.name(id).to_string(), t.dims().to_vec(), to_bytes(t)));
    }
    let mut meta = HashMap::new();
    for (prefix, opt) in optimisers {
        let mut steps = BTreeMap::new();
        for (id, st) in &opt.state {
            let name = store.name(*id);
            let dims = store.get(*id).dims().to_vec();
            let m = Tensor::from_vec(st.m.clone(), dims.as_slice());
            let v = Tensor::from_vec(st.v.clone(), dims.as_slice());
            blobs.push((format!("{prefix}/m/{name}"), dims.clone(), to_bytes(&m)));
            blobs.push((format!("{prefix}/v/{name}"), dims, to_bytes(&v)));
            steps.insert(name.to_string(), st.step);
        }
        meta.insert(
            format!("{prefix}/steps"),
            serde_json::to_string(&steps).map_err(|e| ck_err(path, e.to_string()))?,
        );
    }
    let views: Vec<(String, TensorView<'_>)> = blobs
        .iter()
        .map(|(n, s, b)| {
            Ok((
                n.clone(),
                TensorView::new(Dtype::F32, s.clone(), b)
                    .map_err(|e| ck_err(path, e.to_string()))?,
            ))
        })
        .collect::<Result<_>>()?;
    let bytes =
        safetensors::serialize(views, Some(meta)).map_err(|e| ck_err(path, e.to_string()))?;
    let bytes = with_sorted_header(&bytes).map_err(|e| ck_err(path, e))?;
    write_atomic(path, &bytes)
}

/// The same safetensors file with its JSON header's keys in sorted order, so that equal contents
/// give equal bytes: `safetensors::serialize` takes the metadata as a `HashMap`, whose order
/// changes from one map to the next, and with several optimisers the file would too.
///
/// The tensors' data offsets count from the end of the header, so they stay valid when the header
/// is written again; it is padded with spaces to a multiple of 8 bytes, as the format asks.
fn with_sorted_header(bytes: &[u8]) -> std::result::Result<Vec<u8>, String> {
    // The library's own reading of the header length (checked against the file's size).
    let (header_len, _) = SafeTensors::read_metadata(bytes).map_err(|e| e.to_string())?;
    let header_end = 8 + header_len;
    let mut header: BTreeMap<String, serde_json::Value> =
        serde_json::from_slice(&bytes[8..header_end]).map_err(|e| e.to_string())?;
    if let Some(meta) = header.get_mut("__metadata__") {
        let sorted: BTreeMap<String, String> =
            serde_json::from_value(meta.take()).map_err(|e| e.to_string())?;
        *meta = serde_json::to_value(sorted).map_err(|e| e.to_string())?;
    }
    let mut json = serde_json::to_vec(&header).map_err(|e| e.to_string())?;
    json.resize(json.len().next_multiple_of(8), b' ');
    let mut out = Vec::with_capacity(8 + json.len() + bytes.len() - header_end);
    out.extend_from_slice(&(json.len() as u64).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&bytes[header_end..]);
    Ok(out)
}

/// Writes `bytes` to `path` through a temporary file and a rename.
///
/// # Errors
/// [`NnError::Io`] on any file-system failure.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |e| NnError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let file_name = path
        .file_name()
        .ok_or_else(|| ck_err(path, "path has no file name"))?;
    let tmp = path.with_file_name(format!(
        ".{}.tmp-{}",
        file_name.to_string_lossy(),
        std::process::id()
    ));
    let mut f = std::fs::File::create(&tmp).map_err(io)?;
    f.write_all(bytes).map_err(io)?;
    f.sync_all().map_err(io)?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(io)
}

fn read_tensor(
    path: &Path,
    st: &SafeTensors<'_>,
    name: &str,
    expected: &[usize],
) -> Result<Vec<f32>> {
    let view = st
        .tensor(name)
        .map_err(|e| ck_err(path, format!("tensor `{name}`: {e}")))?;
    if view.dtype() != Dtype::F32 {
        return Err(ck_err(
            path,
            format!("tensor `{name}` has dtype {:?}, expected F32", view.dtype()),
        ));
    }
    if view.shape() != expected {
        return Err(NnError::ShapeMismatch {
            name: name.to_string(),
            expected: expected.to_vec(),
            found: view.shape().to_vec(),
        });
    }
    Ok(view
        .data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

/// Reads every parameter of `store` and the state of each optimiser from `path`.
///
/// # Errors
/// [`NnError::Io`] if the file cannot be read, [`NnError::Checkpoint`] if a tensor is missing or
/// malformed, [`NnError::ShapeMismatch`] if a shape differs from the store's.
pub fn load(
    path: &Path,
    store: &mut ParamStore,
    optimisers: &mut [(&str, &mut Adam)],
) -> Result<()> {
    let bytes = std::fs::read(path).map_err(|e| NnError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let st = SafeTensors::deserialize(&bytes).map_err(|e| ck_err(path, e.to_string()))?;
    let (_, header) =
        SafeTensors::read_metadata(&bytes).map_err(|e| ck_err(path, e.to_string()))?;
    read_params(path, &st, store, |_| true)?;
    let meta = header.metadata().clone().unwrap_or_default();
    for (prefix, opt) in optimisers.iter_mut() {
        let key = format!("{prefix}/steps");
        let json = meta
            .get(&key)
            .ok_or_else(|| ck_err(path, format!("missing metadata `{key}`")))?;
        let steps: BTreeMap<String, u64> =
            serde_json::from_str(json).map_err(|e| ck_err(path, e.to_string()))?;
        opt.state.clear();
        for (name, step) in steps {
            let id = store.id(&name).ok_or_else(|| {
                ck_err(
                    path,
                    format!("optimiser state for unknown parameter `{name}`"),
                )
            })?;
            let dims = store.get(id).dims().to_vec();
            let m = read_tensor(path, &st, &format!("{prefix}/m/{name}"), &dims)?;
            let v = read_tensor(path, &st, &format!("{prefix}/v/{name}"), &dims)?;
            opt.state.insert(id, crate::optim::adam_moments(step, m, v));
        }
    }
    Ok(())
}

/// Reads the parameters of `store` whose names `keep` accepts from `path`; the others keep their
/// values. Tensors in the file that `store` lacks or `keep` refuses are ignored.
///
/// # Errors
/// [`NnError::Io`], and [`NnError::Checkpoint`] naming a kept parameter the file lacks or holds
/// with another shape ([`NnError::ShapeMismatch`]).
pub fn load_params_where(
    path: &Path,
    store: &mut ParamStore,
    keep: impl Fn(&str) -> bool,
) -> Result<()> {
    let bytes = std::fs::read(path).map_err(|e| NnError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let st = SafeTensors::deserialize(&bytes).map_err(|e| ck_err(path, e.to_string()))?;
    read_params(path, &st, store, keep)
}

/// Sets the parameters of `store` whose names `keep` accepts from `st` (read from `path`).
fn read_params(
    path: &Path,
    st: &SafeTensors<'_>,
    store: &mut ParamStore,
    keep: impl Fn(&str) -> bool,
) -> Result<()> {
    let kept: Vec<_> = store
        .ids()
        .into_iter()
        .filter(|&id| keep(store.name(id)))
        .collect();
    for id in kept {
        let dims = store.get(id).dims().to_vec();
        let data = read_tensor(path, st, store.name(id), &dims)?;
        store.set(id, Tensor::from_vec(data, dims.as_slice()));
    }
    Ok(())
}

/// Reads every f32 tensor of a safetensors file by name (e.g. weights exported from PyTorch).
///
/// # Errors
/// [`NnError::Io`] if the file cannot be read, [`NnError::Checkpoint`] if it is malformed or holds
/// a tensor that is not f32 or has rank above 4.
pub fn load_tensors(path: &Path) -> Result<BTreeMap<String, Tensor>> {
    let bytes = std::fs::read(path).map_err(|e| NnError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let st = SafeTensors::deserialize(&bytes).map_err(|e| ck_err(path, e.to_string()))?;
    let mut out = BTreeMap::new();
    for name in st.names() {
        let view = st.tensor(name).map_err(|e| ck_err(path, e.to_string()))?;
        if view.shape().len() > crate::MAX_RANK {
            return Err(ck_err(
                path,
                format!("tensor `{name}` has rank {}", view.shape().len()),
            ));
        }
        let shape = view.shape().to_vec();
        let data = read_tensor(path, &st, name, &shape)?;
        out.insert(name.to_string(), Tensor::from_vec(data, shape.as_slice()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::AdamConfig;
    use crate::Tape;

    #[test]
    fn a_parameter_subset_saves_and_loads_alone() {
        let dir = std::env::temp_dir().join(format!("nn-ckpt-subset-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("policy.safetensors");
        let mut store = ParamStore::new();
        let actor = store.add("actor/w", Tensor::from_vec(vec![1.0, -2.0], [2]));
        let decoder = store.add("decoder/w", Tensor::from_vec(vec![0.5, 3.0], [2]));
        let acting = |name: &str| name.starts_with("actor/");
        save_params_where(&path, &store, acting).unwrap();
        let names: Vec<String> = load_tensors(&path).unwrap().into_keys().collect();
        assert_eq!(names, ["actor/w"]);
        // Into a fresh store: the kept parameter is read, the other keeps its value.
        let mut fresh = ParamStore::new();
        let a = fresh.add("actor/w", Tensor::zeros([2]));
        let d = fresh.add("decoder/w", Tensor::from_vec(vec![7.0, 7.0], [2]));
        load_params_where(&path, &mut fresh, acting).unwrap();
        assert_eq!(fresh.get(a).data(), store.get(actor).data());
        assert_eq!(fresh.get(d).data(), &[7.0, 7.0]);
        assert_ne!(fresh.get(d).data(), store.get(decoder).data());
        // Asking for a parameter the file does not hold names it.
        let err = load_params_where(&path, &mut fresh, |_| true).unwrap_err();
        assert!(err.to_string().contains("decoder/w"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn checkpoints_with_several_optimisers_are_byte_identical_from_save_to_save() {
        let dir = std::env::temp_dir().join(format!("nn-ckpt-bytes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("model.safetensors");
        let mut store = ParamStore::new();
        let ids = [
            store.add("actor/w", Tensor::from_vec(vec![1.0, -2.0], [2])),
            store.add("critic/w", Tensor::from_vec(vec![0.5, 3.0], [2])),
            store.add("model/w", Tensor::from_vec(vec![-1.5, 4.0], [2])),
        ];
        let mut opts: Vec<Adam> = ids
            .iter()
            .map(|&id| Adam::new(vec![id], AdamConfig::default()))
            .collect();
        let g = {
            let t = Tape::new(&store);
            let loss = ids.iter().map(|&id| t.param(id).square().sum());
            let loss = loss.reduce(|a, b| a + b).unwrap();
            t.backward(loss).unwrap()
        };
        for opt in &mut opts {
            opt.step(&mut store, &g);
        }
        let named: Vec<(&str, &Adam)> = ["actor_opt", "critic_opt", "model_opt"]
            .into_iter()
            .zip(&opts)
            .collect();
        save(&path, &store, &named).unwrap();
        let first = std::fs::read(&path).unwrap();
        // Each save builds a new metadata map; three keys in a HashMap would come out in one of
        // six orders, so eight saves in a row would differ with near certainty if order leaked.
        for _ in 0..8 {
            save(&path, &store, &named).unwrap();
            assert_eq!(std::fs::read(&path).unwrap(), first);
        }
        assert_eq!(first[8..].iter().position(|&b| b == b'{'), Some(0));
        let header_len = u64::from_le_bytes(first[..8].try_into().unwrap()) as usize;
        assert_eq!(header_len % 8, 0);
        let mut store2 = ParamStore::new();
        for id in ids {
            store2.add(store.name(id), Tensor::zeros([2]));
        }
        let mut opts2: Vec<Adam> = store2
            .ids()
            .into_iter()
            .map(|id| Adam::new(vec![id], AdamConfig::default()))
            .collect();
        let [a, c, m] = &mut opts2[..] else { panic!() };
        load(
            &path,
            &mut store2,
            &mut [("actor_opt", a), ("critic_opt", c), ("model_opt", m)],
        )
        .unwrap();
        for id in store2.ids() {
            let orig = store.id(store2.name(id)).unwrap();
            assert_eq!(store2.get(id).data(), store.get(orig).data());
        }
        assert_eq!(opts2[2].step_count(store2.ids()[2]), 1);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn round_trip_restores_weights_and_adam_state() {
        let dir = std::env::temp_dir().join(format!("nn-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("model.safetensors");
        let mut store = ParamStore::new();
        let a = store.add("net/a", Tensor::from_vec(vec![1.0, 2.0, 3.0, 4.0], [2, 2]));
        let mut opt = Adam::new(store.ids(), AdamConfig::default());
        for _ in 0..3 {
            let g = {
                let t = Tape::new(&store);
                t.backward(t.param(a).square().sum()).unwrap()
            };
            opt.step(&mut store, &g);
        }
        save(&path, &store, &[("opt", &opt)]).unwrap();
        let mut store2 = ParamStore::new();
        let a2 = store2.add("net/a", Tensor::zeros([2, 2]));
        let mut opt2 = Adam::new(store2.ids(), AdamConfig::default());
        load(&path, &mut store2, &mut [("opt", &mut opt2)]).unwrap();
        assert_eq!(store2.get(a2).data(), store.get(a).data());
        assert_eq!(opt2.step_count(a2), 3);
        assert_eq!(opt2.state[&a2].v, opt.state[&a].v);
        let mut wrong = ParamStore::new();
        wrong.add("net/a", Tensor::zeros([4]));
        assert!(matches!(
            load(&path, &mut wrong, &mut []),
            Err(NnError::ShapeMismatch { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

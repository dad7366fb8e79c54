//! Bad safetensors files never panic: [`nn::checkpoint::load`] (into a store and an Adam) and
//! [`nn::checkpoint::load_tensors`] get random bytes and structured mutations of a valid
//! checkpoint (`fuzz_inputs`, fixed seed): its 8-byte header length, its JSON header (shapes,
//! dtypes, offsets, metadata mutated as text) and its data. Each input is loaded or refused
//! with an error naming the file, which is never changed.

use std::path::{Path, PathBuf};

use fuzz_inputs::proptest::prelude::*;
use fuzz_inputs::{binary_file, check, text_file, Field};
use nn::optim::{Adam, AdamConfig};
use nn::{ParamStore, Tape, Tensor};

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nn-fuzz-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn store() -> ParamStore {
    let mut store = ParamStore::new();
    store.add(
        "net/w",
        Tensor::from_vec(vec![0.5, -1.0, 2.0, 0.25, 1.5, -0.75], [2, 3]),
    );
    store.add("net/b", Tensor::from_vec(vec![0.1, 0.2], [2]));
    store
}

/// A valid checkpoint of [`store`] with an Adam that took two steps.
fn valid_file(path: &Path) -> Vec<u8> {
    let mut store = store();
    let mut opt = Adam::new(store.ids(), AdamConfig::default());
    for _ in 0..2 {
        let g = {
            let t = Tape::new(&store);
            let w = t.param(store.ids()[0]);
            t.backward(w.square().sum()).unwrap()
        };
        opt.step(&mut store, &g);
    }
    nn::checkpoint::save(path, &store, &[("opt", &opt)]).unwrap();
    std::fs::read(path).unwrap()
}

/// The valid file with its JSON header mutated as text, the length prefix rewritten to match
/// (or, for half of the cases, left as it was).
fn header_mutations(valid: Vec<u8>) -> impl Strategy<Value = Vec<u8>> {
    let n = u64::from_le_bytes(valid[..8].try_into().unwrap()) as usize;
    let header = String::from_utf8(valid[8..8 + n].to_vec()).unwrap();
    let data = valid[8 + n..].to_vec();
    (text_file(&header), any::<bool>()).prop_map(move |(h, fix_len)| {
        let len = if fix_len { h.len() as u64 } else { n as u64 };
        let mut out = len.to_le_bytes().to_vec();
        out.extend_from_slice(&h);
        out.extend_from_slice(&data);
        out
    })
}

#[test]
fn safetensors_never_panic() {
    let dir = scratch("load");
    let path = dir.join("weights.safetensors");
    let valid = valid_file(&path);
    nn::checkpoint::load(&path, &mut store(), &mut []).expect("the valid file loads");
    // Two parameters, and the moments m and v of the one with a gradient.
    assert_eq!(nn::checkpoint::load_tensors(&path).unwrap().len(), 2 + 2);
    let length_field = Field {
        offset: 0,
        bytes: 8,
        big_endian: false,
    };
    let inputs = prop_oneof![
        binary_file(valid.clone(), vec![length_field]),
        header_mutations(valid),
    ];
    let name = path.display().to_string();
    check("safetensors", inputs, |bytes| {
        std::fs::write(&path, bytes).unwrap();
        let mut store = store();
        let mut opt = Adam::new(store.ids(), AdamConfig::default());
        let loaded = nn::checkpoint::load(&path, &mut store, &mut [("opt", &mut opt)]);
        let tensors = nn::checkpoint::load_tensors(&path);
        if std::fs::read(&path).unwrap() != *bytes {
            return Err("the file changed".into());
        }
        for e in [loaded.err(), tensors.err()].into_iter().flatten() {
            let message = e.to_string();
            // A shape mismatch names the tensor, and the file through the caller's context.
            if !message.contains(&name) && !matches!(e, nn::NnError::ShapeMismatch { .. }) {
                return Err(format!("the error does not name the file: {message}"));
            }
        }
        Ok(nn::checkpoint::load(&path, &mut store, &mut [("opt", &mut opt)]).is_ok())
    });
}

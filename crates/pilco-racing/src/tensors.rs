//! f64 tensors in a safetensors file: the checkpoint keeps the transitions and the policy at
//! full precision, so that a resumed run computes exactly what an uninterrupted one would (an
//! f32 or a decimal round trip would not).

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use crate::error::{PilcoRacingError, Result};

/// Named f64 tensors: shape and row-major values.
pub type Tensors = BTreeMap<String, (Vec<usize>, Vec<f64>)>;

fn bad(path: &Path, why: impl std::fmt::Display) -> PilcoRacingError {
    PilcoRacingError::Checkpoint(format!("{}: {why}", path.display()))
}

/// Writes `tensors` to `path` (atomically).
///
/// # Errors
/// [`PilcoRacingError::Checkpoint`] naming the file.
pub fn write(path: &Path, tensors: &Tensors) -> Result<()> {
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = tensors
        .iter()
        .map(|(name, (shape, values))| {
            let b = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            (name.clone(), shape.clone(), b)
        })
        .collect();
    let views = bytes
        .iter()
        .map(|(n, s, b)| {
            TensorView::new(Dtype::F64, s.clone(), b)
                .map(|v| (n.clone(), v))
                .map_err(|e| bad(path, e))
        })
        .collect::<Result<Vec<_>>>()?;
    let data =
        safetensors::serialize(views, None::<HashMap<String, String>>).map_err(|e| bad(path, e))?;
    nn::checkpoint::write_atomic(path, &data).map_err(|e| bad(path, e))
}

/// Reads every f64 tensor of `path`.
///
/// # Errors
/// [`PilcoRacingError::Checkpoint`] naming the file and the tensor that is not f64.
pub fn read(path: &Path) -> Result<Tensors> {
    let bytes = std::fs::read(path).map_err(|e| bad(path, e))?;
    let st = SafeTensors::deserialize(&bytes).map_err(|e| bad(path, e))?;
    let mut out = Tensors::new();
    for name in st.names() {
        let view = st.tensor(name).map_err(|e| bad(path, e))?;
        if view.dtype() != Dtype::F64 {
            return Err(bad(path, format!("tensor `{name}` is not f64")));
        }
        let values = view
            .data()
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8-byte chunks")))
            .collect();
        out.insert(name.to_string(), (view.shape().to_vec(), values));
    }
    Ok(out)
}

/// The tensor `name` of `tensors` (read from `path`), with `cols` columns when given.
///
/// # Errors
/// [`PilcoRacingError::Checkpoint`] naming the file and the missing or misshapen tensor.
pub fn take(
    tensors: &mut Tensors,
    path: &Path,
    name: &str,
    cols: Option<usize>,
) -> Result<Vec<f64>> {
    let (shape, values) = tensors
        .remove(name)
        .ok_or_else(|| bad(path, format!("no tensor `{name}`")))?;
    if let Some(c) = cols {
        if shape.len() != 2 || shape[1] != c {
            return Err(bad(
                path,
                format!("tensor `{name}` has shape {shape:?}, expected [_, {c}]"),
            ));
        }
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err(bad(path, format!("tensor `{name}` is not finite")));
    }
    Ok(values)
}

//! Rust values → Python objects: infos as dicts, observation buffers as fresh numpy arrays.

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use pyo3::{intern, IntoPyObjectExt};
use racing_sim::Info;

use crate::batch::{start_info, ObsBuffers};
use crate::observation::{ObsEncoder, KEYS};

/// Fresh, uninitialised numpy arrays for `n` observations (`n = None`: one, without the batch
/// axis), to be filled completely by the simulator. An absent part has no array.
pub struct ObsArrays<'py> {
    scan: Option<Bound<'py, PyAny>>,
    chart: Option<Bound<'py, PyAny>>,
    occupancy: Option<Bound<'py, PyAny>>,
}

fn new_array<'py, T: numpy::Element>(
    py: Python<'py>,
    batch: Option<usize>,
    shape: &[usize],
    zeroed: bool,
) -> Bound<'py, PyAny> {
    let mut dims: Vec<usize> = batch.into_iter().collect();
    dims.extend_from_slice(shape);
    if zeroed {
        return numpy::PyArray::<T, numpy::IxDyn>::zeros(py, dims, false).into_any();
    }
    // SAFETY: an uninitialised array is handed to Python only after the simulator has written
    // every element (a step writes every row); on an error it is dropped unread.
    unsafe { numpy::PyArray::<T, numpy::IxDyn>::new(py, dims, false) }.into_any()
}

/// The whole of a fresh array as a mutable slice.
fn slice_of<'a, T: numpy::Element>(array: &'a mut Option<Bound<'_, PyAny>>) -> &'a mut [T] {
    match array {
        // SAFETY: the array was created by `new_array` with element type T, is contiguous, and
        // is not yet shared with Python code, so no other reference to its data exists.
        Some(a) => unsafe {
            let a = a.cast_unchecked::<numpy::PyArray<T, numpy::IxDyn>>();
            std::slice::from_raw_parts_mut(a.data(), a.len())
        },
        None => &mut [],
    }
}

impl<'py> ObsArrays<'py> {
    /// Arrays for the parts `encoder` writes; `zeroed` when some rows may stay unwritten.
    pub fn new(py: Python<'py>, encoder: &ObsEncoder, batch: Option<usize>, zeroed: bool) -> Self {
        let s = encoder.image_size();
        let image = || new_array::<u8>(py, batch, &[s, s, 1], zeroed);
        ObsArrays {
            scan: encoder
                .has_scan()
                .then(|| new_array::<f32>(py, batch, &[encoder.n_rays()], zeroed)),
            chart: encoder.has_chart().then(image),
            occupancy: encoder.has_occupancy().then(image),
        }
    }

    /// The arrays' memory as the simulator's output buffers (the arrays stay private until
    /// [`ObsArrays::into_obs`], so nothing else reads or writes them meanwhile).
    pub fn buffers(&mut self) -> ObsBuffers<'_> {
        ObsBuffers {
            scan: slice_of::<f32>(&mut self.scan),
            chart: slice_of::<u8>(&mut self.chart),
            occupancy: slice_of::<u8>(&mut self.occupancy),
        }
    }

    /// The observation: the one array when a single part was asked for (a `Box` space),
    /// else a dict by key (a `Dict` space).
    pub fn into_obs(self) -> PyResult<Bound<'py, PyAny>> {
        let parts = [self.scan, self.chart, self.occupancy];
        let present = parts.iter().filter(|p| p.is_some()).count();
        if present == 1 {
            return Ok(parts.into_iter().flatten().next().expect("one part"));
        }
        let mut dict = None;
        for (key, part) in KEYS.iter().zip(parts) {
            if let Some(array) = part {
                let d = dict.get_or_insert_with(|| PyDict::new(array.py()));
                d.set_item(*key, array)?;
            }
        }
        Ok(dict.expect("at least one part").into_any())
    }
}

/// One environment's info as a dict.
pub fn info_dict<'py>(py: Python<'py>, info: &Info) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(intern!(py, "progress"), info.progress)?;
    d.set_item(intern!(py, "laps"), info.laps)?;
    d.set_item(intern!(py, "lap_progress"), info.lap_progress)?;
    d.set_item(intern!(py, "best_lap_progress"), info.best_lap_progress)?;
    d.set_item(intern!(py, "lap_times"), PyList::new(py, &info.lap_times)?)?;
    d.set_item(intern!(py, "collision"), info.collision)?;
    d.set_item(intern!(py, "wrong_way"), info.wrong_way)?;
    d.set_item(intern!(py, "speed"), info.speed)?;
    let p = info.pose;
    d.set_item(
        intern!(py, "pose"),
        PyArray1::from_slice(py, &[p.x, p.y, p.yaw]),
    )?;
    d.set_item(intern!(py, "time"), info.time)?;
    d.set_item(intern!(py, "steps"), info.steps)?;
    d.set_item(intern!(py, "clamped_actions"), info.clamped_actions)?;
    Ok(d)
}

/// The info of an environment that has none in a batch call (zeros, masked out).
fn blank_info() -> Info {
    start_info(Default::default(), 0.0, 0.0)
}

/// The infos of a batch in Gymnasium's vector form: one array per key over the environments,
/// beside a boolean mask `_key` of the environments that have an info (`Some`) in this call.
pub fn vector_info<'py>(py: Python<'py>, infos: &[Option<&Info>]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = infos.len();
    let blank = blank_info();
    let mask: Vec<bool> = infos.iter().map(Option::is_some).collect();
    let infos: Vec<&Info> = infos.iter().map(|i| i.unwrap_or(&blank)).collect();
    let put = |key: &Bound<'py, pyo3::types::PyString>, value: Bound<'py, PyAny>| {
        d.set_item(key, value)?;
        let mask_key = format!("_{}", key.to_str()?);
        d.set_item(mask_key, PyArray1::from_slice(py, &mask))
    };
    let floats = |f: fn(&Info) -> f32| PyArray1::from_iter(py, infos.iter().map(|i| f(i)));
    put(intern!(py, "progress"), floats(|i| i.progress).into_any())?;
    put(
        intern!(py, "laps"),
        PyArray1::from_iter(py, infos.iter().map(|i| i.laps)).into_any(),
    )?;
    put(
        intern!(py, "lap_progress"),
        floats(|i| i.lap_progress).into_any(),
    )?;
    put(
        intern!(py, "best_lap_progress"),
        floats(|i| i.best_lap_progress).into_any(),
    )?;
    let lap_times: Vec<Py<PyAny>> = infos
        .iter()
        .map(|i| PyList::new(py, &i.lap_times).and_then(|l| l.into_py_any(py)))
        .collect::<PyResult<_>>()?;
    put(
        intern!(py, "lap_times"),
        PyArray1::from_vec(py, lap_times).into_any(),
    )?;
    put(
        intern!(py, "collision"),
        PyArray1::from_iter(py, infos.iter().map(|i| i.collision)).into_any(),
    )?;
    put(
        intern!(py, "wrong_way"),
        PyArray1::from_iter(py, infos.iter().map(|i| i.wrong_way)).into_any(),
    )?;
    put(intern!(py, "speed"), floats(|i| i.speed).into_any())?;
    let poses: Vec<f32> = infos
        .iter()
        .flat_map(|i| [i.pose.x, i.pose.y, i.pose.yaw])
        .collect();
    put(
        intern!(py, "pose"),
        PyArray1::from_vec(py, poses).reshape([n, 3])?.into_any(),
    )?;
    put(intern!(py, "time"), floats(|i| i.time).into_any())?;
    put(
        intern!(py, "steps"),
        PyArray1::from_iter(py, infos.iter().map(|i| i.steps)).into_any(),
    )?;
    put(
        intern!(py, "clamped_actions"),
        PyArray1::from_iter(py, infos.iter().map(|i| i.clamped_actions)).into_any(),
    )?;
    Ok(d)
}

//! The Python classes of `lidar_racing._native`: `Track` and `Sim` (one or many environments).
//!
//! The Gymnasium classes in `python/lidar_racing/` wrap these; the simulation and the
//! observation encoders run with the interpreter released, a vector step on Rust threads.

use std::sync::Arc;

use numpy::{PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use racing_sim::{Action, EnvParams, EpisodeMode, Pose, Track};

use crate::batch::{Autoreset, Batch};
use crate::config::{parse_mode, parse_params};
use crate::convert::{info_dict, vector_info, ObsArrays};
use crate::error::PyEnvError;
use crate::observation::ObsEncoder;
use crate::render::TopView;
use crate::track_source::load_track;

/// A loaded track, shared by every environment built on it.
#[pyclass(module = "lidar_racing._native", name = "Track", frozen)]
pub struct PyTrack {
    track: Arc<Track>,
}

fn pose_of(p: Option<(f32, f32, f32)>, what: &str) -> Result<Option<Pose>, PyEnvError> {
    match p {
        Some((x, y, yaw)) if !(x.is_finite() && y.is_finite() && yaw.is_finite()) => {
            Err(PyEnvError::Argument(format!(
                "{what}: ({x}, {y}, {yaw}) is not three finite numbers"
            )))
        }
        other => Ok(other.map(|(x, y, yaw)| Pose::new(x, y, yaw))),
    }
}

#[pymethods]
impl PyTrack {
    /// Loads `spec`: a shipped track name or a path (racecar_gym folder, ROS map `.yaml` with
    /// `start=(x, y, yaw)`, centreline `.csv` with an optional `resolution` in m/px).
    #[new]
    #[pyo3(signature = (spec, start=None, resolution=None))]
    fn new(
        py: Python<'_>,
        spec: &str,
        start: Option<(f32, f32, f32)>,
        resolution: Option<f32>,
    ) -> PyResult<Self> {
        let start = pose_of(start, "start")?;
        let track = py.detach(|| load_track(spec, start, resolution))?;
        Ok(PyTrack {
            track: Arc::new(track),
        })
    }

    /// The names of the shipped tracks.
    #[staticmethod]
    fn names() -> Vec<String> {
        Track::names()
    }

    /// The track's name.
    #[getter]
    fn name(&self) -> String {
        self.track.name.clone()
    }

    /// Centreline length (m).
    #[getter]
    fn length(&self) -> f32 {
        self.track.centreline.length
    }

    /// Grid start poses `(x, y, yaw)`, pole position first.
    #[getter]
    fn grid_starts(&self) -> Vec<(f32, f32, f32)> {
        self.track
            .grid_starts
            .iter()
            .map(|p| (p.x, p.y, p.yaw))
            .collect()
    }
}

/// `num_envs` environments on one track; `step` and `reset` cover all of them.
#[pyclass(module = "lidar_racing._native", name = "Sim")]
pub struct PySim {
    batch: Batch,
    params: EnvParams,
    mode: EpisodeMode,
    view: Option<TopView>,
}

fn autoreset_of(name: &str) -> Result<Autoreset, PyEnvError> {
    match name {
        "NextStep" => Ok(Autoreset::NextStep),
        "SameStep" => Ok(Autoreset::SameStep),
        "Disabled" => Ok(Autoreset::Disabled),
        other => Err(PyEnvError::Argument(format!(
            "autoreset_mode: expected NextStep, SameStep or Disabled, got {other:?}"
        ))),
    }
}

fn action_err(e: impl std::fmt::Display) -> PyErr {
    PyEnvError::Action(format!("action: {e}")).into()
}

#[pymethods]
impl PySim {
    /// `params_json`: `EnvParams` as JSON (absent fields keep their defaults); `obs`: the
    /// observation keys; `autoreset`: `NextStep`, `SameStep` or `Disabled`.
    #[new]
    #[pyo3(signature = (track, num_envs=1, params_json=None, mode="train", obs=vec!["scan".to_string()], image_size=64, threads=0, autoreset="Disabled"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        track: &PyTrack,
        num_envs: usize,
        params_json: Option<&str>,
        mode: &str,
        obs: Vec<String>,
        image_size: usize,
        threads: usize,
        autoreset: &str,
    ) -> PyResult<Self> {
        let params = parse_params(params_json)?;
        let mode = parse_mode(mode)?;
        let autoreset = autoreset_of(autoreset)?;
        let encoder = ObsEncoder::new(&obs, image_size, &params)?;
        let track = track.track.clone();
        let p = params.clone();
        let batch =
            py.detach(move || Batch::new(track, p, mode, encoder, num_envs, threads, autoreset))?;
        Ok(PySim {
            batch,
            params,
            mode,
            view: None,
        })
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.len()
    }

    /// Threads a step runs on.
    #[getter]
    fn threads(&self) -> usize {
        self.batch.threads()
    }

    /// Rays per scan.
    #[getter]
    fn n_rays(&self) -> usize {
        self.params.lidar.n_rays
    }

    /// `(range_min, range_max)` of the scan (m).
    #[getter]
    fn range(&self) -> (f32, f32) {
        (self.params.lidar.range_min, self.params.lidar.range_max)
    }

    /// Pixels a side of the images.
    #[getter]
    fn image_size(&self) -> usize {
        self.batch.encoder().image_size()
    }

    /// Agent step period (s).
    #[getter]
    fn control_period(&self) -> f32 {
        self.params.control_period()
    }

    /// Episode time limit of the mode (s).
    #[getter]
    fn time_limit(&self) -> f32 {
        match self.mode {
            EpisodeMode::Train => self.params.train_time_limit,
            EpisodeMode::Eval => self.params.eval_time_limit,
        }
    }

    /// The parameters in effect, as JSON (every field, defaults included).
    #[getter]
    fn params_json(&self) -> String {
        serde_json::to_string(&self.params).expect("EnvParams serialise")
    }

    /// The track's name.
    #[getter]
    fn track_name(&self) -> String {
        self.batch.track().name.clone()
    }

    /// Resets one environment of a single-environment `Sim`: `(obs, info)`.
    #[pyo3(signature = (seed=None, start=None))]
    fn reset_one<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        start: Option<(f32, f32, f32)>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        self.single("reset_one")?;
        let start = pose_of(start, "start_pose")?;
        let mut arrays = ObsArrays::new(py, self.batch.encoder(), None, false);
        let buffers = arrays.buffers();
        let batch = &mut self.batch;
        let infos = py.detach(move || batch.reset(&[seed], None, start, buffers))?;
        let info = infos[0].as_ref().expect("the one environment was reset");
        Ok((arrays.into_obs()?, info_dict(py, info)?))
    }

    /// Steps one environment of a single-environment `Sim`:
    /// `(obs, reward, terminated, truncated, info)`.
    fn step_one<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        self.single("step_one")?;
        let action = one_action(action)?;
        let mut arrays = ObsArrays::new(py, self.batch.encoder(), None, false);
        let buffers = arrays.buffers();
        let batch = &mut self.batch;
        let mut outcomes = py.detach(move || batch.step(&[action], buffers))?;
        let o = outcomes.pop().expect("one outcome");
        let info = info_dict(py, &o.info)?;
        PyTuple::new(
            py,
            [
                arrays.into_obs()?,
                o.reward.into_pyobject(py)?.into_any(),
                pyo3::types::PyBool::new(py, o.terminated)
                    .to_owned()
                    .into_any(),
                pyo3::types::PyBool::new(py, o.truncated)
                    .to_owned()
                    .into_any(),
                info.into_any(),
            ],
        )
    }

    /// Resets the environments where `mask` is true (all without a mask); `seeds[i]` reseeds
    /// environment `i` (`None` continues its stream). Returns `(obs, info)`; rows of
    /// environments not reset are left for the caller to fill.
    #[pyo3(signature = (seeds, mask=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let mut arrays = ObsArrays::new(
            py,
            self.batch.encoder(),
            Some(self.batch.len()),
            mask.is_some(),
        );
        let buffers = arrays.buffers();
        let batch = &mut self.batch;
        let mask_ref = mask.as_deref();
        let infos = py.detach(move || batch.reset(&seeds, mask_ref, None, buffers))?;
        let refs: Vec<_> = infos.iter().map(Option::as_ref).collect();
        Ok((arrays.into_obs()?, vector_info(py, &refs)?))
    }

    /// Steps every environment with its row of `actions` (`num_envs × 2` float32). Returns
    /// `(obs, rewards, terminated, truncated, info, reset, finals)`: `reset[i]` says a
    /// `NextStep` reset replaced the step, `finals` lists `(i, final_obs, final_info)` of the
    /// episodes a `SameStep` step ended.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let n = self.batch.len();
        let shape = actions.shape();
        if shape != [n, 2] {
            return Err(action_err(format!(
                "expected shape ({n}, 2) ([motor, steering] per environment), got {shape:?}"
            )));
        }
        let actions: Vec<Action> = actions
            .as_array()
            .rows()
            .into_iter()
            .map(|r| [r[0], r[1]])
            .collect();
        let mut arrays = ObsArrays::new(py, self.batch.encoder(), Some(n), false);
        let buffers = arrays.buffers();
        let batch = &mut self.batch;
        let outcomes = py.detach(move || batch.step(&actions, buffers))?;
        let infos: Vec<_> = outcomes.iter().map(|o| Some(&o.info)).collect();
        let info = vector_info(py, &infos)?;
        let rewards = numpy::PyArray1::from_iter(py, outcomes.iter().map(|o| f64::from(o.reward)));
        let terminated = numpy::PyArray1::from_iter(py, outcomes.iter().map(|o| o.terminated));
        let truncated = numpy::PyArray1::from_iter(py, outcomes.iter().map(|o| o.truncated));
        let was_reset = numpy::PyArray1::from_iter(py, outcomes.iter().map(|o| o.was_reset));
        let finals = PyList::empty(py);
        for (i, o) in outcomes.iter().enumerate() {
            if let Some((obs, final_info)) = &o.final_obs {
                let mut one = ObsArrays::new(py, self.batch.encoder(), None, false);
                let row = one.buffers();
                let (scan, chart, occupancy) = (row.scan, row.chart, row.occupancy);
                self.batch.encoder().encode(
                    self.batch.track(),
                    obs,
                    crate::observation::ObsRow {
                        scan,
                        chart,
                        occupancy,
                    },
                )?;
                finals.append((i, one.into_obs()?, info_dict(py, final_info)?))?;
            }
        }
        PyTuple::new(
            py,
            [
                arrays.into_obs()?,
                rewards.into_any(),
                terminated.into_any(),
                truncated.into_any(),
                info.into_any(),
                was_reset.into_any(),
                finals.into_any(),
            ],
        )
    }

    /// A top view of environment `index` (car, LiDAR returns, track) as `(H, W, 3)` uint8.
    #[pyo3(signature = (index=0, max_side=600))]
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        index: usize,
        max_side: usize,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let n = self.batch.len();
        if index >= n {
            return Err(PyEnvError::Argument(format!(
                "render: index {index} is out of range for {n} environments"
            ))
            .into());
        }
        let view = self
            .view
            .get_or_insert_with(|| TopView::new(self.batch.track(), max_side));
        let (h, w) = view.shape();
        let mut scan = vec![0.0; self.params.lidar.n_rays];
        let pose = self.batch.snapshot(index, &mut scan);
        let frame = numpy::PyArray1::<u8>::zeros(py, h * w * 3, false);
        {
            let mut rw = frame.readwrite();
            let rgb = rw
                .as_slice_mut()
                .map_err(|e| PyEnvError::Argument(e.to_string()))?;
            let l = &self.params.lidar;
            let v = &self.params.vehicle;
            view.draw(
                rgb,
                pose,
                (v.length, v.width),
                v.lidar_offset,
                &scan,
                l.angle_min(),
                l.angle_increment(),
            );
        }
        frame.reshape([h, w, 3])
    }
}

impl PySim {
    fn single(&self, what: &str) -> Result<(), PyEnvError> {
        if self.batch.len() != 1 {
            return Err(PyEnvError::Argument(format!(
                "{what} needs a Sim of one environment, this one has {}",
                self.batch.len()
            )));
        }
        Ok(())
    }
}

/// One `[motor, steering]` action from a float32 array (the fast path) or any sequence of two
/// numbers.
fn one_action(action: &Bound<'_, PyAny>) -> PyResult<Action> {
    if let Ok(a) = action.extract::<PyReadonlyArray1<'_, f32>>() {
        if let Ok(&[m, s]) = a.as_slice() {
            return Ok([m, s]);
        }
    }
    if let Ok(a) = action.extract::<PyReadonlyArray1<'_, f64>>() {
        if let Ok(&[m, s]) = a.as_slice() {
            return Ok([m as f32, s as f32]);
        }
    }
    match action.extract::<Vec<f64>>() {
        Ok(v) if v.len() == 2 => Ok([v[0] as f32, v[1] as f32]),
        Ok(v) => Err(action_err(format!(
            "expected two numbers [motor, steering], got {}",
            v.len()
        ))),
        Err(_) => Err(action_err(format!(
            "expected two numbers [motor, steering], got {}",
            action.repr().map_or_else(|_| "?".into(), |r| r.to_string())
        ))),
    }
}

//! `lidar_racing._native.Policy`: a trained agent acting on scans, with the same Rust code as
//! `dreamer eval` and `model-free eval`.
//!
//! A Dreamer carries its recurrent state between `act` calls (posterior filtering) and clears it
//! on `reset`; a model-free policy is a function of the scan. Both return the simulator's
//! `[motor, steering]`, so the action can go to `lidar_racing`'s environment, to racecar_gym
//! (after its own mapping) or to a ROS node.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use dreamer_agent::{checkpoint, Agent, EvalAction};
use model_free::algorithm::Algorithm;
use model_free::driver::Driver;
use model_free::train::Loaded;
use numpy::{PyArray1, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use racing_sim::{EnvParams, Policy, Track};

use crate::error::PyEnvError;

/// The learner behind a [`PyPolicy`].
enum Learner {
    Dreamer(Box<Agent>),
    ModelFree(Box<Driver<Box<dyn Algorithm>>>),
}

/// A trained policy loaded from a run directory, a checkpoint or an exported `policy/` folder.
#[pyclass(module = "lidar_racing._native", name = "Policy", unsendable)]
pub struct PyPolicy {
    learner: Learner,
    /// The folder the weights were read from.
    path: PathBuf,
    /// `dreamer` or the model-free algorithm's name.
    kind: String,
    /// How the Dreamer picks its evaluation action; `mean` for model-free policies.
    action: String,
    /// The simulator parameters of the run's evaluation environment.
    env_params: EnvParams,
    /// The LiDAR's range, which an infinite range (no return) is read as.
    max_range: f32,
}

fn load_err(path: &Path, e: impl std::fmt::Display) -> PyErr {
    PyEnvError::Argument(format!("Policy.load({}): {e}", path.display())).into()
}

/// Whether `path` holds a model-free checkpoint or policy (its config names an `algo`).
fn is_model_free(path: &Path) -> bool {
    model_free::checkpoint::is_model_free(path)
}

fn eval_action(name: &str) -> Result<EvalAction, PyEnvError> {
    EvalAction::from_name(name).ok_or_else(|| {
        let names: Vec<String> = EvalAction::ALL
            .iter()
            .map(|a| format!("{:?}", a.name()))
            .collect();
        PyEnvError::Argument(format!(
            "action: expected one of {}, got {name:?}",
            names.join(", ")
        ))
    })
}

impl PyPolicy {
    fn load_dreamer(path: &Path, action: &str) -> PyResult<Self> {
        let mode = eval_action(action)?;
        // The track only sizes the occupancy training target; acting reads the scan alone.
        let track = Track::load("austria").map_err(|e| load_err(path, e))?;
        let (mut agent, ckpt) =
            checkpoint::load_for_acting(path, Arc::new(track)).map_err(|e| load_err(path, e))?;
        agent.set_eval_action(mode);
        let config = &agent.config;
        let env_params = dreamer_agent::train::eval_protocol(config).env_params(&config.env);
        Ok(Self {
            max_range: env_params.lidar.range_max,
            env_params,
            learner: Learner::Dreamer(Box::new(agent)),
            path: ckpt,
            kind: "dreamer".to_string(),
            action: action.to_string(),
        })
    }

    fn load_model_free(path: &Path, action: &str) -> PyResult<Self> {
        if action != "mean" {
            return Err(PyEnvError::Argument(format!(
                "action: a model-free policy acts with its mean (\"mean\"), got {action:?}"
            ))
            .into());
        }
        let loaded = Loaded::read(path).map_err(|e| load_err(path, e))?;
        let env_params = eval::EvalProtocol::default().env_params(&loaded.config.env);
        let kind = loaded.config.algo.name().to_string();
        let ckpt = loaded.path.clone();
        let driver = loaded.into_driver().map_err(|e| load_err(path, e))?;
        Ok(Self {
            max_range: env_params.lidar.range_max,
            env_params,
            learner: Learner::ModelFree(Box::new(driver)),
            path: ckpt,
            kind,
            action: action.to_string(),
        })
    }

    /// The scan as the learner reads it: `+inf` (no return, as a ROS driver reports it) is
    /// the LiDAR's range; NaN and negative ranges are refused with their index.
    fn checked_scan(&self, scan: &[f32]) -> Result<Vec<f32>, PyEnvError> {
        let n = self.env_params.lidar.n_rays;
        if scan.len() != n {
            return Err(PyEnvError::Argument(format!(
                "scan: {} ranges, the policy's LiDAR has {n} (lidar.n_rays)",
                scan.len()
            )));
        }
        scan.iter()
            .enumerate()
            .map(|(i, &r)| match r {
                r if r == f32::INFINITY => Ok(self.max_range),
                r if r.is_nan() || r < 0.0 => Err(PyEnvError::Argument(format!(
                    "scan[{i}] = {r}: a range is a non-negative number of metres (or inf)"
                ))),
                r => Ok(r),
            })
            .collect()
    }
}

#[pymethods]
impl PyPolicy {
    /// Loads the policy at `path`: an exported `policy/` folder, a checkpoint, or a run
    /// directory (its newest checkpoint, else its `policy/`), of `dreamer` or `model-free`.
    /// `action`: `"mean"` (the mode of the action distribution) or, for a Dreamer,
    /// `"best_of_100"` (DreamerV1's evaluation action).
    #[staticmethod]
    #[pyo3(signature = (path, action="mean"))]
    fn load(path: PathBuf, action: &str) -> PyResult<Self> {
        if !path.exists() {
            return Err(load_err(&path, "no such file or directory"));
        }
        if is_model_free(&path) {
            Self::load_model_free(&path, action)
        } else {
            Self::load_dreamer(&path, action)
        }
    }

    /// Clears the recurrent state (call it at the start of every episode).
    fn reset(&mut self) {
        match &mut self.learner {
            Learner::Dreamer(agent) => Policy::reset(agent.as_mut()),
            Learner::ModelFree(driver) => Policy::reset(driver.as_mut()),
        }
    }

    /// The action `[motor, steering]` (float32) for `scan`, a 1-D float32 array of ranges in
    /// metres in the policy's LiDAR layout, and advances the recurrent state.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        scan: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let scan = if scan.is_contiguous() {
            self.checked_scan(scan.as_slice()?)?
        } else {
            self.checked_scan(&scan.as_array().to_vec())?
        };
        let action = match &mut self.learner {
            Learner::Dreamer(agent) => agent.try_act(&scan).map_err(|e| e.to_string()),
            Learner::ModelFree(driver) => driver.try_act(&scan).map_err(|e| e.to_string()),
        };
        let action = action.map_err(|e| PyEnvError::Argument(format!("scan: {e}")))?;
        Ok(PyArray1::from_slice(py, &action))
    }

    /// `"dreamer"`, or the model-free algorithm (`"ppo"`, `"sac"`, `"d4pg"`, `"mpo"`).
    #[getter]
    fn kind(&self) -> String {
        self.kind.clone()
    }

    /// How the action is chosen: `"mean"` or `"best_of_100"`.
    #[getter]
    fn action(&self) -> String {
        self.action.clone()
    }

    /// The folder the weights were read from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// The simulator parameters of the run's evaluation environment, as JSON: pass them as
    /// `params=` to the environment to drive the policy in the simulator it was trained in.
    #[getter]
    fn env_params_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.env_params)
            .map_err(|e| PyEnvError::Argument(format!("env_params: {e}")).into())
    }
}

//! Scan → the learners' input vector: the Dreamer baselines' normalised scan
//! (`range / range_max − 0.5`, [`lidar_encode::ScanVector`]), min-pooled to fewer rays if asked,
//! and optionally standardised by running statistics (CleanRL's `NormalizeObservation`).

use lidar_encode::{ScanGeometry, ScanVector};
use racing_sim::EnvParams;
use serde::{Deserialize, Serialize};

use crate::MfError;

/// What the learners see.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObsParams {
    /// Rays of the input vector. The scan's rays are split into this many equal sectors and each
    /// sector gives its nearest range (min-pooling keeps the closest wall, which averaging would
    /// blur). Must divide the scan's ray count. Default 1080 (the whole scan, as the Dreamer
    /// baselines see it).
    pub rays: usize,
    /// Standardise each input by its running mean and variance over every observation seen in
    /// training (frozen in evaluation), then clip to `±clip`. Default false.
    pub normalize: bool,
    /// Clip of the standardised inputs. Default 10 (CleanRL).
    pub clip: f32,
}

impl Default for ObsParams {
    fn default() -> Self {
        Self {
            rays: 1080,
            normalize: false,
            clip: 10.0,
        }
    }
}

/// The scan encoder of a run.
#[derive(Clone, Debug)]
pub struct ObsEncoder {
    vector: ScanVector,
    rays: usize,
    scratch: Vec<f32>,
}

impl ObsEncoder {
    /// The encoder for `env`'s LiDAR.
    ///
    /// # Errors
    /// [`MfError::Config`] when `params.rays` is 0 or does not divide the scan's rays,
    /// [`MfError::Obs`] for an unusable LiDAR geometry.
    pub fn new(env: &EnvParams, params: &ObsParams) -> Result<Self, MfError> {
        let l = &env.lidar;
        if params.rays == 0 || !l.n_rays.is_multiple_of(params.rays) {
            return Err(MfError::Config(format!(
                "obs.rays = {} must divide the scan's {} rays",
                params.rays, l.n_rays
            )));
        }
        let geometry = ScanGeometry::from_fov(l.n_rays, l.fov, l.range_min, l.range_max);
        Ok(Self {
            vector: ScanVector::new(geometry)?,
            rays: params.rays,
            scratch: vec![0.0; l.n_rays],
        })
    }

    /// Length of the input vector.
    pub fn dim(&self) -> usize {
        self.rays
    }

    /// Writes the input vector of `scan` into `out` (`dim()` values).
    ///
    /// # Errors
    /// [`MfError::Obs`] for a scan of the wrong length or with a negative range.
    pub fn encode(&mut self, scan: &[f32], out: &mut [f32]) -> Result<(), MfError> {
        self.vector.encode(scan, &mut self.scratch)?;
        let sector = self.scratch.len() / self.rays;
        for (o, s) in out.iter_mut().zip(self.scratch.chunks_exact(sector)) {
            *o = s.iter().copied().fold(f32::INFINITY, f32::min);
        }
        Ok(())
    }
}

/// Running mean and variance of each input (Chan et al.'s parallel update, in f64), as CleanRL's
/// `NormalizeObservation` keeps them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunningNorm {
    count: f64,
    mean: Vec<f64>,
    var: Vec<f64>,
    clip: f32,
}

impl RunningNorm {
    /// Statistics of `dim` inputs, starting from mean 0, variance 1 and a count of 1e-4 (so the
    /// first batch dominates at once).
    pub fn new(dim: usize, clip: f32) -> Self {
        Self {
            count: 1e-4,
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            clip,
        }
    }

    /// Adds a batch of rows (`rows.len()` a multiple of the dimension).
    pub fn update(&mut self, rows: &[f32]) {
        let d = self.mean.len();
        let n = (rows.len() / d) as f64;
        if n == 0.0 {
            return;
        }
        for j in 0..d {
            let column = rows.iter().skip(j).step_by(d).map(|&v| f64::from(v));
            let batch_mean = column.clone().sum::<f64>() / n;
            let batch_var = column.map(|v| (v - batch_mean).powi(2)).sum::<f64>() / n;
            let delta = batch_mean - self.mean[j];
            let total = self.count + n;
            self.mean[j] += delta * n / total;
            let m2 =
                self.var[j] * self.count + batch_var * n + delta * delta * self.count * n / total;
            self.var[j] = m2 / total;
        }
        self.count += n;
    }

    /// The running variances.
    pub fn var(&self) -> &[f64] {
        &self.var
    }

    /// Standardises `rows` in place and clips them.
    pub fn apply(&self, rows: &mut [f32]) {
        let d = self.mean.len();
        for row in rows.chunks_exact_mut(d) {
            for ((v, m), var) in row.iter_mut().zip(&self.mean).zip(&self.var) {
                let z = (f64::from(*v) - m) / (var + 1e-8).sqrt();
                *v = (z as f32).clamp(-self.clip, self.clip);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pooling_keeps_the_nearest_range_of_each_sector() {
        let env = EnvParams::default();
        let n = env.lidar.n_rays;
        let max = env.lidar.range_max;
        let mut enc = ObsEncoder::new(
            &env,
            &ObsParams {
                rays: n / 10,
                ..Default::default()
            },
        )
        .unwrap();
        let mut scan = vec![max; n];
        scan[15] = 0.25 * max;
        let mut out = vec![0.0; n / 10];
        enc.encode(&scan, &mut out).unwrap();
        assert!((out[1] - (0.25 - 0.5)).abs() < 1e-3, "{}", out[1]);
        assert!((out[0] - 0.5).abs() < 1e-3 && (out[2] - 0.5).abs() < 1e-3);
    }

    #[test]
    fn a_ray_count_that_does_not_divide_the_scan_is_refused() {
        let e = ObsEncoder::new(
            &EnvParams::default(),
            &ObsParams {
                rays: 7,
                ..Default::default()
            },
        );
        assert!(e.unwrap_err().to_string().contains("obs.rays = 7"));
    }

    #[test]
    fn running_statistics_match_the_batch_statistics() {
        let mut norm = RunningNorm::new(2, 10.0);
        let rows: Vec<f32> = (0..200)
            .map(|i| if i % 2 == 0 { i as f32 } else { 3.0 })
            .collect();
        norm.update(&rows[..100]);
        norm.update(&rows[100..]);
        let xs: Vec<f64> = rows.iter().step_by(2).map(|&v| f64::from(v)).collect();
        let mean = xs.iter().sum::<f64>() / 100.0;
        let var = xs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 100.0;
        assert!((norm.mean[0] - mean).abs() < 1e-3 && (norm.var[0] - var).abs() / var < 1e-3);
        let mut probe = vec![mean as f32, 3.0];
        norm.apply(&mut probe);
        assert!(probe[0].abs() < 1e-3 && probe[1].abs() < 1e-2);
    }
}

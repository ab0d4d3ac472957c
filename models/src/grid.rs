//! The LILA3D family on a grid of flight times and roll rates, built in parallel.

use crate::error::ModelError;
use crate::lila3d::{lila3d_of, nolila3d_for, Kind, Lila3d};
use crate::trajectory::Trajectory;
use crate::vehicle::Vehicle;

/// The paper's grid of flight times: T = 5, 15, ..., 95 s.
pub fn default_times_s() -> Vec<f64> {
    (0..10).map(|i| 5.0 + 10.0 * i as f64).collect()
}

/// The default roll rates: 0, ±0.1, ±0.5, ±1, ±10, ±20, ±30, ±50 deg/s.
pub fn default_roll_rates_deg_s() -> Vec<f64> {
    let mut v = vec![0.0];
    for p in [0.1, 0.5, 1.0, 10.0, 20.0, 30.0, 50.0] {
        v.push(-p);
        v.push(p);
    }
    v.sort_by(f64::total_cmp);
    v
}

/// LILA3D models at every (T, P0) of a grid, T-major.
#[derive(Debug, Clone)]
pub struct ModelGrid {
    pub t_s: Vec<f64>,
    pub p0_deg_s: Vec<f64>,
    pub kind: Kind,
    pub models: Vec<Lila3d>,
}

impl ModelGrid {
    /// Build the grid on all available cores: one task per flight time (the
    /// bending modes and the frozen model are shared by its roll rates).
    pub fn build(
        vehicle: &Vehicle,
        trajectory: &Trajectory,
        t_s: &[f64],
        p0_deg_s: &[f64],
        kind: Kind,
    ) -> Result<Self, ModelError> {
        Self::build_with_progress(vehicle, trajectory, t_s, p0_deg_s, kind, &|| {})
    }

    /// [`build`](Self::build), calling `flight_time_done` (from the worker threads) as the models of
    /// each flight time are ready: the hook of a progress bar.
    pub fn build_with_progress(
        vehicle: &Vehicle,
        trajectory: &Trajectory,
        t_s: &[f64],
        p0_deg_s: &[f64],
        kind: Kind,
        flight_time_done: &(dyn Fn() + Sync),
    ) -> Result<Self, ModelError> {
        for &t in t_s {
            vehicle.check_time(t)?;
        }
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(t_s.len().max(1));
        let per_t = |t: f64| -> Result<Vec<Lila3d>, ModelError> {
            let model = nolila3d_for(vehicle, t, kind)?;
            p0_deg_s.iter().map(|&p| lila3d_of(&model, trajectory, p, kind)).collect()
        };
        let mut slots: Vec<Option<Result<Vec<Lila3d>, ModelError>>> = (0..t_s.len()).map(|_| None).collect();
        std::thread::scope(|scope| {
            let chunks: Vec<_> = slots.chunks_mut(t_s.len().div_ceil(threads).max(1)).collect();
            let mut start = 0;
            for chunk in chunks {
                let first = start;
                start += chunk.len();
                let per_t = &per_t;
                scope.spawn(move || {
                    for (k, slot) in chunk.iter_mut().enumerate() {
                        *slot = Some(per_t(t_s[first + k]));
                        flight_time_done();
                    }
                });
            }
        });
        let mut models = Vec::with_capacity(t_s.len() * p0_deg_s.len());
        for slot in slots {
            models.extend(slot.expect("every slot filled")?);
        }
        Ok(Self { t_s: t_s.to_vec(), p0_deg_s: p0_deg_s.to_vec(), kind, models })
    }

    /// The model at grid indices (i_t, i_p).
    pub fn get(&self, i_t: usize, i_p: usize) -> &Lila3d {
        &self.models[i_t * self.p0_deg_s.len() + i_p]
    }
}

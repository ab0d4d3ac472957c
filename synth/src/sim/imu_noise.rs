//! Measurement noise of the inertial unit as the flight software reads it:
//! white noise on the body rates (the gyros' angular random walk), a
//! constant gyro bias per axis drawn once per run, white noise on the
//! navigation's attitude angles and lateral velocities. The paper gives no
//! sensor model; the defaults are those of a tactical-grade IMU, a source of
//! scatter every validation campaign has. Only the autopilot sees the noise:
//! the recorded history and the figures of merit are of the true state.
//!
//! Gaussian draws by the Box–Muller transform of two SplitMix64 uniforms.

use serde::{Deserialize, Serialize};

use super::splitmix64::SplitMix64;
use crate::autopilot::Measurements;

/// Noise levels (1σ) and the seed of one run's noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeasurementNoise {
    pub seed: u64,
    /// Gyro angular random walk, deg/√h: a sample at rate f has
    /// σ = ARW · √f of rate noise.
    pub gyro_arw_deg_rt_h: f64,
    /// Constant gyro bias per axis, deg/h.
    pub gyro_bias_deg_h: f64,
    /// White noise on each of φ, θ, ψ, deg.
    pub attitude_deg: f64,
    /// White noise on each lateral velocity v, w, m/s.
    pub velocity_m_s: f64,
}

impl MeasurementNoise {
    /// Tactical grade: ARW 0.3 deg/√h, bias 10 deg/h, attitude 0.02 deg,
    /// velocity 0.1 m/s.
    pub fn tactical(seed: u64) -> Self {
        Self { seed, gyro_arw_deg_rt_h: 0.3, gyro_bias_deg_h: 10.0, attitude_deg: 0.02, velocity_m_s: 0.1 }
    }
}

/// The noise of one run, sample after sample.
#[derive(Debug, Clone)]
pub struct NoiseSource {
    rng: SplitMix64,
    /// Second normal deviate of the last Box–Muller pair.
    spare: Option<f64>,
    bias_rad_s: [f64; 3],
    rate_sigma_rad_s: f64,
    attitude_sigma_rad: f64,
    velocity_sigma_m_s: f64,
}

impl NoiseSource {
    /// The noise of a flight software sampled at `rate_hz`.
    pub fn new(spec: &MeasurementNoise, rate_hz: f64) -> Self {
        let arw_rad_rt_s = spec.gyro_arw_deg_rt_h.to_radians() / 60.0;
        let mut s = Self {
            rng: SplitMix64::new(spec.seed),
            spare: None,
            bias_rad_s: [0.0; 3],
            rate_sigma_rad_s: arw_rad_rt_s * rate_hz.sqrt(),
            attitude_sigma_rad: spec.attitude_deg.to_radians(),
            velocity_sigma_m_s: spec.velocity_m_s,
        };
        let bias_sigma = spec.gyro_bias_deg_h.to_radians() / 3600.0;
        for i in 0..3 {
            s.bias_rad_s[i] = bias_sigma * s.normal();
        }
        s
    }

    /// A standard normal deviate (Box–Muller: for u₁ in (0, 1], u₂ in
    /// [0, 1), √(−2 ln u₁) (cos 2πu₂, sin 2πu₂) are two independent N(0, 1)).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = 1.0 - self.rng.next_f64();
        let u2 = self.rng.next_f64();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    /// Add one sample's noise to what the flight software reads.
    pub fn corrupt(&mut self, m: &mut Measurements) {
        for (i, x) in [&mut m.p_rad_s, &mut m.q_rad_s, &mut m.r_rad_s].into_iter().enumerate() {
            *x += self.bias_rad_s[i] + self.rate_sigma_rad_s * self.normal();
        }
        for x in [&mut m.phi_rad, &mut m.theta_rad, &mut m.psi_rad] {
            *x += self.attitude_sigma_rad * self.normal();
        }
        for x in [&mut m.v_m_s, &mut m.w_m_s] {
            *x += self.velocity_sigma_m_s * self.normal();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sample moments of the deviates are those of N(0, 1), and of the
    /// rate noise those of the spec (σ = ARW √f, the bias as the mean).
    #[test]
    fn sim_noise_has_the_specified_moments() {
        let spec = MeasurementNoise::tactical(11);
        let mut n = NoiseSource::new(&spec, 50.0);
        let count = 200_000;
        let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
        for _ in 0..count {
            let z = n.normal();
            s1 += z;
            s2 += z * z;
            s4 += z * z * z * z;
        }
        let c = count as f64;
        assert!((s1 / c).abs() < 0.01, "mean {}", s1 / c);
        assert!((s2 / c - 1.0).abs() < 0.015, "variance {}", s2 / c);
        assert!((s4 / c - 3.0).abs() < 0.1, "fourth moment {}", s4 / c);

        let mut n = NoiseSource::new(&spec, 50.0);
        let bias = n.bias_rad_s[1];
        assert!(bias != 0.0 && bias.abs() < 5.0 * 10f64.to_radians() / 3600.0);
        let mut q = Vec::new();
        for _ in 0..count {
            let mut m = Measurements::default();
            n.corrupt(&mut m);
            q.push(m.q_rad_s);
        }
        let mean = q.iter().sum::<f64>() / c;
        let sd = (q.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / c).sqrt();
        let want = 0.3f64.to_radians() / 60.0 * 50f64.sqrt();
        assert!((sd / want - 1.0).abs() < 0.01, "{sd} vs {want}");
        assert!((mean - bias).abs() < 5.0 * want / c.sqrt(), "{mean} vs {bias}");
    }

    #[test]
    fn sim_noise_is_the_same_for_the_same_seed_only() {
        let draw = |seed| {
            let mut n = NoiseSource::new(&MeasurementNoise::tactical(seed), 50.0);
            let mut m = Measurements::default();
            n.corrupt(&mut m);
            m
        };
        assert_eq!(draw(3), draw(3));
        assert_ne!(draw(3), draw(4));
    }
}

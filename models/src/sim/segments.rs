//! Structural discretisation of the launcher for the high-fidelity simulator
//! (paper Sec. 3.2, Figure 3-7): the data file's beam cut into `n` rigid
//! segments of equal length joined by 2-dof spring joints (a Hencky chain).
//!
//! * Segment `i` spans stations `[a_i, a_{i+1}]`, `a_i = η₀ + i ℓ`, η from the
//!   nose. Its mass, centre of mass and pitch inertia are the exact moments of
//!   the beam's piecewise-linear line mass over the span, plus the point masses
//!   inside it (their own pitch inertia included). The nozzle point mass is
//!   taken out of the beam: the simulator carries it as its own body.
//! * The joint between segments `i` and `i+1` sits at `a_{i+1}`; its bending
//!   stiffness is the inverse of the beam's compliance between the two
//!   segment centres, `k = 1 / ∫ dη / EI(η)` over `[c_i, c_{i+1}]` (`EI/ℓ`
//!   for a uniform beam).
//! * Rotary inertia of the cross-section: the segment's roll inertia is the
//!   data file's `ixx(T)` shared in proportion to mass; a rigid body needs its
//!   pitch inertia about the centre of mass to be at least half the roll
//!   inertia, so `J ≥ ixx_seg / 2` is enforced by adding the missing part
//!   (the data file's own `iyy` carries a section term `m r²/4` of the same
//!   size). [`RotaryInertia::EulerBernoulli`] keeps the roll inertia tiny
//!   instead, so the chain has exactly the beam's (Euler–Bernoulli) inertia.

use crate::beam::Beam;
use crate::vehicle::piecewise_linear_moments;

/// How the segments' cross-section rotary inertia is modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RotaryInertia {
    /// Roll inertia from the data file (`ixx` shared by mass), pitch inertia
    /// raised where needed to `ixx_seg / 2` (a physical rigid segment). On the modal body, the
    /// same shared roll inertia spins with the sections' turns (their gyroscopic moments,
    /// [`super::modal::ModalTable::polar_kg`]).
    FromRollInertia,
    /// Beam inertia only (1e-6 of the pitch inertia in roll): the beam's
    /// Euler–Bernoulli model, for the modal check. On the modal body, no section roll inertia.
    EulerBernoulli,
}

/// One rigid segment, stations from the nose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub start_m: f64,
    pub end_m: f64,
    pub mass_kg: f64,
    pub cg_station_m: f64,
    /// Pitch (= yaw) inertia about the segment's centre of mass.
    pub pitch_inertia_kg_m2: f64,
    pub roll_inertia_kg_m2: f64,
}

/// The chain: segments nose to tail, and the stiffness of the joint aft of
/// each segment but the last (`joint_stiffness_n_m_rad.len() == n − 1`).
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentChain {
    pub segments: Vec<Segment>,
    pub joint_stiffness_n_m_rad: Vec<f64>,
}

/// Linear interpolation in a table (held constant outside).
pub fn lerp_table(x: &[f64], y: &[f64], at: f64) -> f64 {
    if at <= x[0] {
        return y[0];
    }
    let k = x.partition_point(|s| *s <= at);
    if k >= x.len() {
        return *y.last().expect("non-empty table");
    }
    let f = (at - x[k - 1]) / (x[k] - x[k - 1]);
    y[k - 1] + f * (y[k] - y[k - 1])
}

/// Exact ∫ f, ∫ f η, ∫ f η² of the piecewise-linear table (x, f) over [a, b].
fn moments_over(x: &[f64], f: &[f64], a: f64, b: f64) -> [f64; 3] {
    let mut xs = vec![a];
    xs.extend(x.iter().copied().filter(|s| *s > a && *s < b));
    xs.push(b);
    let fs: Vec<f64> = xs.iter().map(|s| lerp_table(x, f, *s)).collect();
    piecewise_linear_moments(&xs, &fs)
}

/// ∫ dη / EI over [a, b] (composite Simpson on each linear piece of EI,
/// 64 sub-intervals per piece: 1/EI is smooth there).
fn compliance_over(x: &[f64], ei: &[f64], a: f64, b: f64) -> f64 {
    let mut xs = vec![a];
    xs.extend(x.iter().copied().filter(|s| *s > a && *s < b));
    xs.push(b);
    let mut sum = 0.0;
    for w in xs.windows(2) {
        let n = 64;
        let h = (w[1] - w[0]) / n as f64;
        for j in 0..=n {
            let c = if j == 0 || j == n {
                1.0
            } else if j % 2 == 1 {
                4.0
            } else {
                2.0
            };
            sum += c * h / 3.0 / lerp_table(x, ei, w[0] + j as f64 * h);
        }
    }
    sum
}

/// Cut `beam` (without the point masses named in `exclude`, by index) into
/// `n` segments. `roll_inertia_total_kg_m2` is shared by mass.
pub fn discretise(
    beam: &Beam,
    n: usize,
    exclude: &[usize],
    roll_inertia_total_kg_m2: f64,
    rotary: RotaryInertia,
) -> SegmentChain {
    let segments = segment_masses(beam, n, exclude, roll_inertia_total_kg_m2, rotary);
    let joint_stiffness_n_m_rad = segments
        .windows(2)
        .map(|w| {
            1.0 / compliance_over(
                &beam.eta_m,
                &beam.ei_n_m2,
                0.5 * (w[0].start_m + w[0].end_m),
                0.5 * (w[1].start_m + w[1].end_m),
            )
        })
        .collect();
    SegmentChain { segments, joint_stiffness_n_m_rad }
}

/// The segments of [`discretise`] without the joint stiffnesses.
pub fn segment_masses(
    beam: &Beam,
    n: usize,
    exclude: &[usize],
    roll_inertia_total_kg_m2: f64,
    rotary: RotaryInertia,
) -> Vec<Segment> {
    segments_from_moments(&segment_moments(beam, n, exclude), roll_inertia_total_kg_m2, rotary)
}

/// The raw mass moments of one segment about the nose: ∫ m, ∫ m η, ∫ m η² of its line mass and
/// point masses, and the point masses' own pitch inertia. They are linear in the line mass, so
/// the moments of a beam whose propellant is a fraction `f` of full are `dry + f (full − dry)`
/// exactly: what the simulator refreshes every step as the propellant burns
/// ([`SegmentMoments::blend`]), instead of cutting the beam again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentMoments {
    pub start_m: f64,
    pub end_m: f64,
    /// [∫ m, ∫ m η, ∫ m η²], kg, kg m, kg m².
    pub m: [f64; 3],
    /// Sum of the point masses' own pitch inertias, kg m².
    pub j_own_kg_m2: f64,
}

impl SegmentMoments {
    /// `self + f (other − self)`, segment by segment (the same cuts).
    pub fn blend(&self, other: &Self, f: f64) -> Self {
        Self {
            start_m: self.start_m,
            end_m: self.end_m,
            m: std::array::from_fn(|k| self.m[k] + f * (other.m[k] - self.m[k])),
            j_own_kg_m2: self.j_own_kg_m2 + f * (other.j_own_kg_m2 - self.j_own_kg_m2),
        }
    }
}

/// The moments of the `n` equal segments of `beam` (without the point masses in `exclude`).
pub fn segment_moments(beam: &Beam, n: usize, exclude: &[usize]) -> Vec<SegmentMoments> {
    assert!(n >= 1, "at least one segment");
    let (eta0, eta1) = (beam.eta_m[0], *beam.eta_m.last().expect("beam stations"));
    let len = (eta1 - eta0) / n as f64;
    (0..n)
        .map(|i| {
            let a = eta0 + i as f64 * len;
            let b = if i + 1 == n { eta1 } else { a + len };
            let mut m = moments_over(&beam.eta_m, &beam.line_mass_kg_m, a, b);
            let mut j_own = 0.0;
            for (k, p) in beam.point_masses.iter().enumerate() {
                let inside = p.eta_m >= a && (p.eta_m < b || (i + 1 == n && p.eta_m <= b));
                if inside && !exclude.contains(&k) {
                    m[0] += p.mass_kg;
                    m[1] += p.mass_kg * p.eta_m;
                    m[2] += p.mass_kg * p.eta_m * p.eta_m;
                    j_own += p.pitch_inertia_kg_m2;
                }
            }
            SegmentMoments { start_m: a, end_m: b, m, j_own_kg_m2: j_own }
        })
        .collect()
}

/// The segments (mass, centre of mass, pitch and roll inertia) from their moments;
/// `roll_inertia_total_kg_m2` is shared by mass.
pub fn segments_from_moments(
    moments: &[SegmentMoments],
    roll_inertia_total_kg_m2: f64,
    rotary: RotaryInertia,
) -> Vec<Segment> {
    let mut segments: Vec<Segment> = moments
        .iter()
        .map(|s| {
            let [m0, m1, m2] = s.m;
            let cg = m1 / m0;
            Segment {
                start_m: s.start_m,
                end_m: s.end_m,
                mass_kg: m0,
                cg_station_m: cg,
                pitch_inertia_kg_m2: (m2 - m0 * cg * cg).max(0.0) + s.j_own_kg_m2,
                roll_inertia_kg_m2: 0.0,
            }
        })
        .collect();
    let total: f64 = segments.iter().map(|s| s.mass_kg).sum();
    for s in &mut segments {
        match rotary {
            RotaryInertia::FromRollInertia => {
                s.roll_inertia_kg_m2 = roll_inertia_total_kg_m2 * s.mass_kg / total;
                s.pitch_inertia_kg_m2 = s.pitch_inertia_kg_m2.max(0.5 * s.roll_inertia_kg_m2);
            }
            RotaryInertia::EulerBernoulli => s.roll_inertia_kg_m2 = 1e-6 * s.pitch_inertia_kg_m2,
        }
    }
    segments
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::beam::PointMass;

    /// Mass, first and second moments of the chain equal those of the beam
    /// (computed here by an independent fine midpoint sum).
    #[test]
    fn sim_segments_conserve_mass_and_moments() {
        let beam = Beam {
            eta_m: vec![0.0, 3.3, 11.7, 26.1, 40.0],
            line_mass_kg_m: vec![150.0, 400.0, 1200.0, 1500.0, 2000.0],
            ei_n_m2: vec![1.0e9, 3.0e9, 6.0e9, 7.0e9, 8.0e9],
            point_masses: vec![PointMass { eta_m: 7.77, mass_kg: 2000.0, pitch_inertia_kg_m2: 3000.0 }],
        };
        let chain = discretise(&beam, 7, &[], 0.0, RotaryInertia::EulerBernoulli);
        let (mut m, mut s1, mut s2) = (2000.0, 2000.0 * 7.77, 2000.0 * 7.77 * 7.77 + 3000.0);
        let steps = 400_000;
        let dx = 40.0 / steps as f64;
        for k in 0..steps {
            let x = (k as f64 + 0.5) * dx;
            let f = lerp_table(&beam.eta_m, &beam.line_mass_kg_m, x) * dx;
            m += f;
            s1 += f * x;
            s2 += f * x * x;
        }
        let cm: f64 = chain.segments.iter().map(|s| s.mass_kg).sum();
        let c1: f64 = chain.segments.iter().map(|s| s.mass_kg * s.cg_station_m).sum();
        let c2: f64 =
            chain.segments.iter().map(|s| s.pitch_inertia_kg_m2 + s.mass_kg * s.cg_station_m * s.cg_station_m).sum();
        assert!((cm - m).abs() < 1e-8 * m, "{cm} {m}");
        assert!((c1 - s1).abs() < 1e-8 * s1, "{c1} {s1}");
        assert!((c2 - s2).abs() < 1e-6 * s2, "{c2} {s2}");
        // uniform EI: k = EI / ℓ between segment centres; here EI varies, so
        // check one joint against a direct trapezoid sum of 1/EI.
        let (a, b) = (0.5 * (0.0 + 40.0 / 7.0), 0.5 * (40.0 / 7.0 + 80.0 / 7.0));
        let n = 100_000;
        let h = (b - a) / n as f64;
        let c: f64 = (0..n).map(|k| h / lerp_table(&beam.eta_m, &beam.ei_n_m2, a + (k as f64 + 0.5) * h)).sum();
        let rel = chain.joint_stiffness_n_m_rad[0] * c - 1.0;
        println!("joint compliance rel {rel:e}");
        assert!(rel.abs() < 1e-6, "{rel:e}");
    }
}

//! The launcher's flexible body as modes (the simulator issue's second
//! option): the free-free bending modes of the data file's beam with the
//! nozzle taken out (the simulator carries the nozzle as its own body, on
//! its gimbal), computed on a grid of flight times and interpolated
//! linearly between them.
//!
//! * The reference body is the rigid launcher (one segment of
//!   [`super::segments`]: the beam's mass, centre of mass and inertia less
//!   the nozzle's). Free-free modes are orthogonal to its rigid motions
//!   (`∫ m φ = 0`, `∫ m η φ + Σ J_p φ'_p = 0`): in these mean axes the modes
//!   and the rigid motion share no inertia to first order, which is what
//!   [`crate::multibody::JointKind::Modal`] assumes.
//! * The same modes serve the pitch plane (deflection along Z_B, section turn
//!   `θy = dw/dη` about Y_B) and the yaw plane (deflection along Y_B, turn
//!   `θz = −dw/dη` about Z_B), η from the nose, aft: the dofs are
//!   `[pitch 1..n, yaw 1..n]`.
//! * Normalisation as [`crate::beam::BendingMode`] (max |φ| = 1, so a modal
//!   coordinate is a deflection in metres), generalised mass `m_k`,
//!   stiffness `m_k ω_k²`, damping `2 ζ_k m_k ω_k` with ζ of the data file.
//! * Each mode's sign is kept continuous over the grid (a mode whose nodal
//!   shape turns against the previous time's is flipped) so that the
//!   interpolation between two times does not cancel it.

use super::SimError;
use crate::beam::BendingMode;
use crate::flex::beam_at;
use crate::multibody::ModalShapes;
use crate::vehicle::{FlexSource, Vehicle};
use nalgebra::Vector3;

/// The most modes per plane a modal body carries (a modal joint has at most six dofs).
pub const MAX_MODES_PER_PLANE: usize = 3;

/// Flight time between two modal analyses of the beam, s.
pub const GRID_STEP_S: f64 = 5.0;

/// The modes of the beam without the nozzle on a grid of flight times.
#[derive(Debug, Clone)]
pub struct ModalTable {
    pub modes_per_plane: usize,
    pub times_s: Vec<f64>,
    /// Per grid time and mode: ω (rad/s) and the generalised mass (kg).
    pub omega_rad_s: Vec<[f64; MAX_MODES_PER_PLANE]>,
    pub mass_kg: Vec<[f64; MAX_MODES_PER_PLANE]>,
    /// The data file's damping ratio of each mode.
    pub damping_ratio: [f64; MAX_MODES_PER_PLANE],
    /// Per grid time: the sections' roll inertia weighted by the modes' slopes,
    /// `G_kl = ∫ j_x φ'_k φ'_l dη + Σ_p j_x,p φ'_k(η_p) φ'_l(η_p)` (kg, φ' in 1/m; the signs of
    /// continuity applied), `j_x` the data file's roll inertia less the nozzle's shared by mass as
    /// on the segment chain ([`super::segments`]). The spinning sections' gyroscopic moments on
    /// the bending ([`Self::polar_at`], `Flight::add_rotating_frame_forces`).
    pub polar_kg: Vec<[[f64; MAX_MODES_PER_PLANE]; MAX_MODES_PER_PLANE]>,
    modes: Vec<Vec<BendingMode>>,
    /// +1 or −1 per grid time and mode (sign continuity).
    signs: Vec<[f64; MAX_MODES_PER_PLANE]>,
    /// The beam's point mass left out (the nozzle's).
    nozzle_k: usize,
}

/// A mode's shape and slope at one station on every grid time.
#[derive(Debug, Clone, Default)]
pub struct StationShapes {
    /// Per grid time, per mode: φ and dφ/dη (1/m).
    phi: Vec<[f64; MAX_MODES_PER_PLANE]>,
    dphi: Vec<[f64; MAX_MODES_PER_PLANE]>,
}

/// Where a flight time falls in the grid: the interval and the weight of its end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPoint {
    pub i: usize,
    pub w: f64,
}

impl StationShapes {
    /// φ and dφ/dη of every mode at `at`.
    pub fn at(&self, at: GridPoint) -> ([f64; MAX_MODES_PER_PLANE], [f64; MAX_MODES_PER_PLANE]) {
        (lerp(&self.phi, at), lerp(&self.dphi, at))
    }
}

/// How a station's section moves with the modes (module doc's planes and signs), in the
/// reference body's axes: its deflection rate `ẇ`, its turn `(0, θy, θz)` and the turn's rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionMotion {
    pub deflection_rate: Vector3<f64>,
    pub turn: Vector3<f64>,
    pub turn_rate: Vector3<f64>,
}

impl StationShapes {
    /// The section's motion at grid point `at` for the modal coordinates `q` and rates `qd`
    /// (`[pitch 1..n, yaw 1..n]`).
    pub fn section_motion(&self, at: GridPoint, n: usize, q: &[f64], qd: &[f64]) -> SectionMotion {
        let (phi, dphi) = self.at(at);
        let mut m =
            SectionMotion { deflection_rate: Vector3::zeros(), turn: Vector3::zeros(), turn_rate: Vector3::zeros() };
        for k in 0..n {
            m.deflection_rate += Vector3::new(0.0, phi[k] * qd[n + k], phi[k] * qd[k]);
            m.turn += Vector3::new(0.0, dphi[k] * q[k], -dphi[k] * q[n + k]);
            m.turn_rate += Vector3::new(0.0, dphi[k] * qd[k], -dphi[k] * qd[n + k]);
        }
        m
    }
}

/// `∫ m φ'_k φ'_l dη + Σ_p m_p φ'_k(η_p) φ'_l(η_p)` over the beam's line mass and point masses
/// (kg/m², the modes as solved), and the beam's whole mass (kg). Gauss points (the beam's four)
/// on each interval between the line mass's stations and the modes' mesh nodes: exact, the line
/// mass being linear there and each slope a quadratic (degree 5).
fn slope_weighted_mass(
    beam: &crate::beam::Beam,
    modes: &[BendingMode],
) -> ([[f64; MAX_MODES_PER_PLANE]; MAX_MODES_PER_PLANE], f64) {
    let (a, b) = (beam.eta_m[0], *beam.eta_m.last().expect("a validated beam has stations"));
    let mut breaks: Vec<f64> = beam.eta_m.clone();
    for m in modes {
        let mesh = m.mesh();
        breaks.extend((0..mesh.n_nodes()).map(|i| mesh.node_eta_m(i)).filter(|x| (a..=b).contains(x)));
    }
    breaks.sort_by(f64::total_cmp);
    breaks.dedup_by(|x, y| (*x - *y).abs() < 1e-12);
    let mut s = [[0.0; MAX_MODES_PER_PLANE]; MAX_MODES_PER_PLANE];
    let mut mass = 0.0;
    let mut add = |eta: f64, w: f64| {
        mass += w;
        let d: [f64; MAX_MODES_PER_PLANE] = std::array::from_fn(|k| modes.get(k).map_or(0.0, |m| m.dphi_deta(eta)));
        for k in 0..MAX_MODES_PER_PLANE {
            for l in 0..MAX_MODES_PER_PLANE {
                s[k][l] += w * (d[k] * d[l]);
            }
        }
    };
    for pair in breaks.windows(2) {
        let (mid, half) = (0.5 * (pair[0] + pair[1]), 0.5 * (pair[1] - pair[0]));
        for (x, w) in crate::beam::GAUSS4 {
            let eta = mid + half * x;
            add(eta, w * half * super::segments::lerp_table(&beam.eta_m, &beam.line_mass_kg_m, eta));
        }
    }
    for p in &beam.point_masses {
        add(p.eta_m, p.mass_kg);
    }
    (s, mass)
}

fn lerp(v: &[[f64; MAX_MODES_PER_PLANE]], at: GridPoint) -> [f64; MAX_MODES_PER_PLANE] {
    let (a, b) = (v[at.i], v[(at.i + 1).min(v.len() - 1)]);
    std::array::from_fn(|k| a[k] + at.w * (b[k] - a[k]))
}

impl ModalTable {
    /// The first `modes_per_plane` modes of the beam less its point mass `nozzle_k`, every
    /// [`GRID_STEP_S`] over the vehicle's time range (its ends included).
    pub fn build(vehicle: &Vehicle, modes_per_plane: usize, nozzle_k: usize) -> Result<Self, SimError> {
        if !(1..=MAX_MODES_PER_PLANE).contains(&modes_per_plane) {
            return Err(SimError::Config(format!(
                "modal launcher: {modes_per_plane} modes per plane (1 to {MAX_MODES_PER_PLANE})"
            )));
        }
        let flex = &vehicle.flexibility;
        let FlexSource::Beam { elements, .. } = &flex.source else {
            return Err(SimError::Config("the modal launcher needs the vehicle's beam data".into()));
        };
        if flex.damping_ratio.len() < modes_per_plane {
            return Err(SimError::Config(format!(
                "modal launcher: {modes_per_plane} modes per plane, the data file gives damping for {}",
                flex.damping_ratio.len()
            )));
        }
        let (t0, t1) = vehicle.time_range_s();
        let n_steps = ((t1 - t0) / GRID_STEP_S).ceil().max(1.0) as usize;
        let times_s: Vec<f64> = (0..=n_steps).map(|i| (t0 + i as f64 * GRID_STEP_S).min(t1)).collect();
        let mut table = Self {
            modes_per_plane,
            times_s: Vec::new(),
            omega_rad_s: Vec::new(),
            mass_kg: Vec::new(),
            damping_ratio: std::array::from_fn(|k| flex.damping_ratio.get(k).copied().unwrap_or(0.0)),
            polar_kg: Vec::new(),
            modes: Vec::new(),
            signs: Vec::new(),
            nozzle_k,
        };
        for &t in &times_s {
            let mut beam =
                beam_at(vehicle, t).ok_or_else(|| SimError::Config("the vehicle has no beam data".into()))?;
            // the roll inertia the sections share, as the segment chain's (`Launcher::build`)
            let mut roll_total = vehicle.roll_inertia_kg_m2(t);
            if nozzle_k < beam.point_masses.len() {
                roll_total -= beam.point_masses.remove(nozzle_k).pitch_inertia_kg_m2;
            }
            let roll_total = roll_total.max(0.0);
            let modes = beam.bending_modes(modes_per_plane, *elements).map_err(|e| {
                SimError::Config(format!("modal launcher: the beam's modes at {t} s without the nozzle: {e}"))
            })?;
            let mut signs = [1.0; MAX_MODES_PER_PLANE];
            if let Some(prev) = table.modes.last() {
                for k in 0..modes_per_plane {
                    let (a, b): (&[f64], &[f64]) = (prev[k].node_phi(), modes[k].node_phi());
                    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
                    let prev_sign = table.signs.last().map_or(1.0, |s| s[k]);
                    signs[k] = if dot < 0.0 { -prev_sign } else { prev_sign };
                }
            }
            let (slope_mass, mass) = slope_weighted_mass(&beam, &modes);
            table.polar_kg.push(std::array::from_fn(|k| {
                std::array::from_fn(|l| signs[k] * signs[l] * roll_total / mass * slope_mass[k][l])
            }));
            table.omega_rad_s.push(std::array::from_fn(|k| modes.get(k).map_or(0.0, |m| m.omega_rad_s)));
            table.mass_kg.push(std::array::from_fn(|k| modes.get(k).map_or(1.0, |m| m.generalized_mass_kg)));
            table.signs.push(signs);
            table.modes.push(modes);
            table.times_s.push(t);
        }
        Ok(table)
    }

    /// Whether this table can be the one [`Self::build`] makes for `vehicle`, `modes_per_plane`
    /// and `nozzle_k`: the same modes, point mass and time grid (a table handed to a build that
    /// did not compute it; the beam's content itself is not compared).
    pub fn check_matches(&self, vehicle: &Vehicle, modes_per_plane: usize, nozzle_k: usize) -> Result<(), SimError> {
        let (t0, t1) = vehicle.time_range_s();
        let (first, last) = (self.times_s.first().copied(), self.times_s.last().copied());
        if self.modes_per_plane != modes_per_plane || self.nozzle_k != nozzle_k || first != Some(t0) || last != Some(t1)
        {
            return Err(SimError::Config(format!(
                "the modal table given ({} modes per plane, point mass {} left out, {:?} to {:?} s) is not this \
                 launcher's ({modes_per_plane} modes per plane, point mass {nozzle_k}, {t0} to {t1} s)",
                self.modes_per_plane, self.nozzle_k, first, last
            )));
        }
        Ok(())
    }

    /// The sections' slope-weighted roll inertia [`Self::polar_kg`] at grid point `at`.
    pub fn polar_at(&self, at: GridPoint) -> [[f64; MAX_MODES_PER_PLANE]; MAX_MODES_PER_PLANE] {
        let (a, b) = (&self.polar_kg[at.i], &self.polar_kg[(at.i + 1).min(self.polar_kg.len() - 1)]);
        std::array::from_fn(|k| std::array::from_fn(|l| a[k][l] + at.w * (b[k][l] - a[k][l])))
    }

    /// Where flight time `t_s` falls (held at the ends).
    pub fn locate(&self, t_s: f64) -> GridPoint {
        let t = &self.times_s;
        if t.len() < 2 || t_s <= t[0] {
            return GridPoint { i: 0, w: 0.0 };
        }
        let i = t.partition_point(|&x| x <= t_s).saturating_sub(1).min(t.len() - 2);
        let w = ((t_s - t[i]) / (t[i + 1] - t[i])).clamp(0.0, 1.0);
        GridPoint { i, w }
    }

    /// The stations between which every mode shape of the table is one cubic: the nodes of the
    /// beam meshes of all grid times, ascending (the load quadrature's breakpoints).
    pub fn mesh_nodes_m(&self) -> Vec<f64> {
        let mut nodes: Vec<f64> = self
            .modes
            .iter()
            .flat_map(|modes| modes.iter().map(|m| m.mesh()))
            .flat_map(|mesh| (0..mesh.n_nodes()).map(|i| mesh.node_eta_m(i)))
            .collect();
        nodes.sort_by(f64::total_cmp);
        nodes.dedup();
        nodes
    }

    /// The beam's modes at grid time `i` as solved (less the nozzle's point mass), and the signs
    /// of continuity that [`Self::station`] applies to them; `None` past the grid.
    pub fn modes_at(&self, i: usize) -> Option<(&[BendingMode], [f64; MAX_MODES_PER_PLANE])> {
        Some((self.modes.get(i)?, *self.signs.get(i)?))
    }

    /// The shapes at station `eta_m` on every grid time.
    pub fn station(&self, eta_m: f64) -> StationShapes {
        let mut s = StationShapes::default();
        for (modes, signs) in self.modes.iter().zip(&self.signs) {
            s.phi.push(std::array::from_fn(|k| modes.get(k).map_or(0.0, |m| signs[k] * m.phi(eta_m))));
            s.dphi.push(std::array::from_fn(|k| modes.get(k).map_or(0.0, |m| signs[k] * m.dphi_deta(eta_m))));
        }
        s
    }

    /// The modal joint at a node with shapes `node` at grid point `at`: frequencies scaled by
    /// `frequency_scale`, damping ratios by `damping_scale`.
    pub fn joint_shapes(
        &self,
        node: &StationShapes,
        at: GridPoint,
        frequency_scale: f64,
        damping_scale: f64,
    ) -> ModalShapes {
        let n = self.modes_per_plane;
        let (phi, dphi) = node.at(at);
        let (omega, mass) = (lerp(&self.omega_rad_s, at), lerp(&self.mass_kg, at));
        let mut m = ModalShapes { n: 2 * n, ..Default::default() };
        for k in 0..n {
            let w = omega[k] * frequency_scale;
            let zeta = self.damping_ratio[k] * damping_scale;
            for (dof, pitch) in [(k, true), (n + k, false)] {
                m.mass[dof] = mass[k];
                m.stiffness[dof] = mass[k] * w * w;
                m.damping[dof] = 2.0 * zeta * mass[k] * w;
                if pitch {
                    m.turn_y[dof] = dphi[k];
                    m.translation[dof] = Vector3::new(0.0, 0.0, phi[k]);
                } else {
                    m.turn_z[dof] = -dphi[k];
                    m.translation[dof] = Vector3::new(0.0, phi[k], 0.0);
                }
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_modal_table_interpolates_between_its_analyses() {
        let v = Vehicle::embedded().unwrap();
        let nozzle_k = super::super::launcher::nozzle_point_mass(&v, &beam_at(&v, 0.0).unwrap()).unwrap();
        let table = ModalTable::build(&v, 3, nozzle_k).unwrap();
        assert!(table.times_s.len() > 10, "{:?}", table.times_s);
        // at a grid time the table is the analysis of that time; between two it is their blend
        let at = table.locate(table.times_s[4]);
        assert_eq!((at.i, at.w), (4, 0.0));
        let mid = table.locate(0.5 * (table.times_s[4] + table.times_s[5]));
        assert!((mid.w - 0.5).abs() < 1e-12 && mid.i == 4);
        let pivot = table.station(v.geometry.pivot_station_m);
        let (p4, _) = pivot.at(GridPoint { i: 4, w: 0.0 });
        let (p5, _) = pivot.at(GridPoint { i: 5, w: 0.0 });
        let (pm, _) = pivot.at(mid);
        for k in 0..3 {
            assert!((pm[k] - 0.5 * (p4[k] + p5[k])).abs() < 1e-12);
            // sign continuity: neighbouring analyses agree in sign at the pivot
            assert!(p4[k] * p5[k] > 0.0, "mode {}: {} then {}", k + 1, p4[k], p5[k]);
        }
        assert!(ModalTable::build(&v, 4, nozzle_k).unwrap_err().to_string().contains("1 to 3"));
    }

    /// The slope-weighted mass by Gauss points on the merged breakpoints equals a fine midpoint
    /// sum of the same integrand (an independent quadrature, 400,000 points, error O(h²)), and
    /// the table's G is that times the roll inertia per unit mass: symmetric, positive definite.
    #[test]
    fn sim_modal_slope_weighted_mass_matches_a_fine_midpoint_sum() {
        let v = Vehicle::embedded().unwrap();
        let FlexSource::Beam { elements, .. } = &v.flexibility.source else { panic!("beam data") };
        let t = 55.0;
        let mut beam = beam_at(&v, t).unwrap();
        let nozzle_k = super::super::launcher::nozzle_point_mass(&v, &beam).unwrap();
        let j_n = beam.point_masses.remove(nozzle_k).pitch_inertia_kg_m2;
        let modes = beam.bending_modes(3, *elements).unwrap();
        let (s, mass) = slope_weighted_mass(&beam, &modes);
        let (a, b) = (beam.eta_m[0], *beam.eta_m.last().unwrap());
        let n = 400_000;
        let h = (b - a) / n as f64;
        let mut fine = [[0.0; 3]; 3];
        let mut fine_mass: f64 = beam.point_masses.iter().map(|p| p.mass_kg).sum();
        for i in 0..n {
            let eta = a + (i as f64 + 0.5) * h;
            let m = super::super::segments::lerp_table(&beam.eta_m, &beam.line_mass_kg_m, eta) * h;
            fine_mass += m;
            for k in 0..3 {
                for l in 0..3 {
                    fine[k][l] += m * modes[k].dphi_deta(eta) * modes[l].dphi_deta(eta);
                }
            }
        }
        for p in &beam.point_masses {
            for k in 0..3 {
                for l in 0..3 {
                    fine[k][l] += p.mass_kg * modes[k].dphi_deta(p.eta_m) * modes[l].dphi_deta(p.eta_m);
                }
            }
        }
        assert!((mass - fine_mass).abs() < 1e-6 * fine_mass, "{mass} against {fine_mass}");
        let scale = s[2][2];
        for k in 0..3 {
            for l in 0..3 {
                assert!((s[k][l] - fine[k][l]).abs() < 1e-6 * scale, "S[{k}][{l}] {} against {}", s[k][l], fine[k][l]);
            }
        }
        // the table at that grid time: G = (ixx − J_nozzle) / M · S, with the signs of continuity
        let table = ModalTable::build(&v, 3, nozzle_k).unwrap();
        let i = table.times_s.iter().position(|&x| x == t).expect("55 s is a grid time");
        let (_, signs) = table.modes_at(i).unwrap();
        let g = table.polar_at(GridPoint { i, w: 0.0 });
        let per_kg = (v.roll_inertia_kg_m2(t) - j_n) / mass;
        for k in 0..3 {
            assert!(g[k][k] > 0.0);
            for l in 0..3 {
                assert_eq!(g[k][l], g[l][k]);
                let want = signs[k] * signs[l] * per_kg * s[k][l];
                assert!((g[k][l] - want).abs() <= 1e-12 * want.abs().max(g[0][0]), "G[{k}][{l}] {}", g[k][l]);
            }
        }
        println!("G(55 s) / m_k: {:?}", (0..3).map(|k| g[k][k] / table.mass_kg[i][k]).collect::<Vec<_>>());
    }
}

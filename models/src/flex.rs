//! Bending modes at one flight time, from the beam or from an imported table.
//!
//! The LILA3D and NOLILA3D models need, per mode, ω_i, ζ_i, the generalised
//! mass M_Gi and the shape and slope at the nozzle pivot and the IMU
//! (Eq. 3-6, 3-7, 3-12, 3-13). The beam source recomputes them at every T
//! from the distributed mass at T (structure plus the propellant left) and the
//! bending stiffness; the imported source interpolates them linearly in time.

use crate::beam::{Beam, BendingMode, PointMass};
use crate::error::ModelError;
use crate::table::Table1;
use crate::vehicle::{FlexSource, Vehicle};

/// One bending mode, as the rigid-elastic equations use it. The same modes
/// serve both planes (axisymmetric vehicle). Slopes are dφ/dη, η from the nose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalData {
    pub omega_rad_s: f64,
    pub damping_ratio: f64,
    pub generalized_mass_kg: f64,
    pub phi_pivot: f64,
    pub dphi_pivot_per_m: f64,
    pub phi_imu: f64,
    pub dphi_imu_per_m: f64,
}

/// The beam of the vehicle at flight time T (propellant scaled by the mass left).
pub fn beam_at(vehicle: &Vehicle, t_s: f64) -> Option<Beam> {
    beam_with_fill(vehicle, propellant_fill(vehicle, t_s)?)
}

/// The fraction of the beam's propellant line mass left at flight time T, in [0, 1]: the mass
/// left above the inert mass over the propellant mass. `None` without beam data.
pub fn propellant_fill(vehicle: &Vehicle, t_s: f64) -> Option<f64> {
    let FlexSource::Beam { inert_mass_kg, propellant_mass_kg, .. } = &vehicle.flexibility.source else {
        return None;
    };
    let mass = vehicle.mass_kg(t_s);
    Some(if *propellant_mass_kg > 0.0 { ((mass - inert_mass_kg) / propellant_mass_kg).clamp(0.0, 1.0) } else { 0.0 })
}

/// The beam with the fraction `fill` of its propellant line mass: the structural line mass plus
/// `fill` times the propellant's, the same stiffness and point masses. Every mass moment of the
/// beam is therefore affine in `fill`.
pub fn beam_with_fill(vehicle: &Vehicle, fill: f64) -> Option<Beam> {
    let FlexSource::Beam { eta_m, structural_line_mass_kg_m, propellant_line_mass_kg_m, ei_n_m2, point_masses, .. } =
        &vehicle.flexibility.source
    else {
        return None;
    };
    Some(Beam {
        eta_m: eta_m.clone(),
        line_mass_kg_m: structural_line_mass_kg_m
            .iter()
            .zip(propellant_line_mass_kg_m)
            .map(|(s, p)| s + fill * p)
            .collect(),
        ei_n_m2: ei_n_m2.clone(),
        point_masses: point_masses
            .iter()
            .map(|p| PointMass { eta_m: p.eta_m, mass_kg: p.mass_kg, pitch_inertia_kg_m2: p.pitch_inertia_kg_m2 })
            .collect(),
    })
}

/// The first `vehicle.flexibility.modes` bending modes of the beam at flight time T, with their
/// shapes along the body: what [`bending_modes`] reads at the pivot and the IMU. Only the beam
/// source has shapes; an imported modal table gives the two stations alone and is refused.
pub fn bending_mode_shapes(vehicle: &Vehicle, t_s: f64) -> Result<Vec<BendingMode>, ModelError> {
    vehicle.check_time(t_s)?;
    let flex = &vehicle.flexibility;
    match &flex.source {
        FlexSource::Beam { elements, .. } => {
            let beam = beam_at(vehicle, t_s).expect("beam source");
            beam.bending_modes(flex.modes, *elements).map_err(|source| ModelError::Beam { t_s, source })
        }
        FlexSource::ModalTable { .. } => Err(ModelError::Aeroelastic {
            t_s,
            reason: "[flexibility.modal_table] gives the modes at the pivot and the IMU only; \
                     their shapes along the body need [flexibility.beam]"
                .into(),
        }),
    }
}

/// The beam's modes as the rigid-elastic equations use them: read at the pivot and the IMU,
/// with the data file's damping ratios.
pub fn modal_data_of(vehicle: &Vehicle, shapes: &[BendingMode]) -> Vec<ModalData> {
    let g = &vehicle.geometry;
    shapes
        .iter()
        .zip(&vehicle.flexibility.damping_ratio)
        .map(|(m, &zeta)| ModalData {
            omega_rad_s: m.omega_rad_s,
            damping_ratio: zeta,
            generalized_mass_kg: m.generalized_mass_kg,
            phi_pivot: m.phi(g.pivot_station_m),
            dphi_pivot_per_m: m.dphi_deta(g.pivot_station_m),
            phi_imu: m.phi(g.imu_station_m),
            dphi_imu_per_m: m.dphi_deta(g.imu_station_m),
        })
        .collect()
}

/// The first `vehicle.flexibility.modes` bending modes at flight time T.
pub fn bending_modes(vehicle: &Vehicle, t_s: f64) -> Result<Vec<ModalData>, ModelError> {
    vehicle.check_time(t_s)?;
    let flex = &vehicle.flexibility;
    match &flex.source {
        FlexSource::Beam { .. } => Ok(modal_data_of(vehicle, &bending_mode_shapes(vehicle, t_s)?)),
        FlexSource::ModalTable { t, modes } => {
            let (i, w) = Table1::locate(t, t_s);
            let l = |c: &[f64]| c[i] + w * (c[i + 1] - c[i]);
            Ok(modes
                .iter()
                .zip(&flex.damping_ratio)
                .map(|(m, &zeta)| ModalData {
                    omega_rad_s: l(&m.omega_rad_s),
                    damping_ratio: zeta,
                    generalized_mass_kg: l(&m.generalized_mass_kg),
                    phi_pivot: l(&m.phi_pivot),
                    dphi_pivot_per_m: l(&m.dphi_pivot_per_m),
                    phi_imu: l(&m.phi_imu),
                    dphi_imu_per_m: l(&m.dphi_imu_per_m),
                })
                .collect())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::piecewise_linear_moments;

    /// The beam's mass, centre of mass and pitch inertia at T must agree with
    /// the data file's time tables: two descriptions of one vehicle. The mass agrees by
    /// construction between lift-off and burn-out (the beam's propellant fill is read off the
    /// mass table), so what is independent there is that the fill runs from 1 at lift-off to 0
    /// at burn-out (the beam's full and dry masses are the table's first and last masses), and
    /// the centre of mass and the pitch inertia, which the fill does not fit.
    #[test]
    fn beam_mass_properties_match_the_tables() {
        let v = Vehicle::embedded().unwrap();
        let (t0, t1) = v.time_range_s();
        let FlexSource::Beam { inert_mass_kg, propellant_mass_kg, .. } = &v.flexibility.source else {
            panic!("the embedded vehicle has a beam")
        };
        let unclamped = |t: f64| (v.mass_kg(t) - inert_mass_kg) / propellant_mass_kg;
        println!("fill at {t0} s {:.6}, at {t1} s {:.6}", unclamped(t0), unclamped(t1));
        assert!((unclamped(t0) - 1.0).abs() < 1e-4, "fill at lift-off {}", unclamped(t0));
        assert!(unclamped(t1).abs() < 1e-4, "fill at burn-out {}", unclamped(t1));
        for &t in &[0.0, 55.0, 107.0] {
            let b = beam_at(&v, t).unwrap();
            let [m0, m1, m2] = piecewise_linear_moments(&b.eta_m, &b.line_mass_kg_m);
            let (mut m, mut s1, mut s2, mut j) = (m0, m1, m2, 0.0);
            for p in &b.point_masses {
                m += p.mass_kg;
                s1 += p.mass_kg * p.eta_m;
                s2 += p.mass_kg * p.eta_m * p.eta_m;
                j += p.pitch_inertia_kg_m2;
            }
            let cg = s1 / m;
            let r = v.geometry.diameter_m / 2.0;
            let iyy = s2 - m * cg * cg + m * r * r / 4.0 + j;
            let mp = v.mass_properties(t);
            assert!((m - mp.mass_kg).abs() < 0.005 * mp.mass_kg, "t={t} mass {m} vs {}", mp.mass_kg);
            assert!((cg - mp.cg_station_m).abs() < 0.05, "t={t} cg {cg} vs {}", mp.cg_station_m);
            assert!((iyy - mp.iyy_kg_m2).abs() < 0.02 * mp.iyy_kg_m2, "t={t} iyy {iyy} vs {}", mp.iyy_kg_m2);
        }
    }

    #[test]
    fn modes_are_ordered_and_plausible() {
        let v = Vehicle::embedded().unwrap();
        for &t in &[5.0, 55.0, 95.0] {
            let m = bending_modes(&v, t).unwrap();
            assert_eq!(m.len(), 3);
            assert!(m[0].omega_rad_s > 2.0 * std::f64::consts::PI * 1.0, "{:?}", m[0]);
            assert!(m.windows(2).all(|w| w[1].omega_rad_s > w[0].omega_rad_s));
        }
        assert!(bending_modes(&v, 200.0).is_err());
    }
}

#[cfg(test)]
mod modal_table_tests {
    use super::*;
    use crate::vehicle::EMBEDDED_VEHICLE;
    use std::fmt::Write as _;
    use std::path::Path;

    /// A vehicle whose modes come from an imported modal table, made here
    /// from the beam's own modes at a few times: the two sources must agree
    /// at the table times, and the table must interpolate linearly between.
    #[test]
    fn imported_modal_table_reproduces_the_beam_at_its_times() {
        let beam_vehicle = Vehicle::embedded().unwrap();
        let times = [0.0, 55.0, 110.0];
        let modes: Vec<Vec<ModalData>> = times.iter().map(|&t| bending_modes(&beam_vehicle, t).unwrap()).collect();
        let start = EMBEDDED_VEHICLE.find("[flexibility.beam]").unwrap();
        let mut text = EMBEDDED_VEHICLE[..start].to_string();
        text.push_str("[flexibility.modal_table]\nt_s = [0.0, 55.0, 110.0]\n");
        for j in 0..3 {
            text.push_str("\n[[flexibility.modal_table.mode]]\n");
            let col = |f: &dyn Fn(&ModalData) -> f64| {
                modes.iter().map(|m| format!("{:e}", f(&m[j]))).collect::<Vec<_>>().join(", ")
            };
            let _ = writeln!(text, "omega_rad_s = [{}]", col(&|m| m.omega_rad_s));
            let _ = writeln!(text, "generalized_mass_kg = [{}]", col(&|m| m.generalized_mass_kg));
            let _ = writeln!(text, "phi_pivot = [{}]", col(&|m| m.phi_pivot));
            let _ = writeln!(text, "dphi_pivot_per_m = [{}]", col(&|m| m.dphi_pivot_per_m));
            let _ = writeln!(text, "phi_imu = [{}]", col(&|m| m.phi_imu));
            let _ = writeln!(text, "dphi_imu_per_m = [{}]", col(&|m| m.dphi_imu_per_m));
        }
        let table_vehicle = Vehicle::from_toml_str(&text, Path::new("modal.toml")).unwrap();
        let at55 = bending_modes(&table_vehicle, 55.0).unwrap();
        for (a, b) in at55.iter().zip(&modes[1]) {
            assert!((a.omega_rad_s - b.omega_rad_s).abs() < 1e-12 * b.omega_rad_s);
            assert!((a.phi_pivot - b.phi_pivot).abs() < 1e-12);
        }
        // the aeroelastic coupling needs the shapes along the body, which the table lacks
        let e = crate::nolila3d::Nolila3d::frozen(&table_vehicle, 55.0, at55.clone(), crate::nolila3d::RollMode::Fixed)
            .unwrap()
            .with_aeroelastic_coupling()
            .unwrap_err()
            .to_string();
        assert!(e.contains("T = 55 s") && e.contains("[flexibility.beam]"), "{e}");
        let mid = bending_modes(&table_vehicle, 27.5).unwrap();
        let expect = 0.5 * (modes[0][0].omega_rad_s + modes[1][0].omega_rad_s);
        assert!((mid[0].omega_rad_s - expect).abs() < 1e-9 * expect);
        // and a table that does not cover the flight is refused, naming the key
        let short = text.replace("t_s = [0.0, 55.0, 110.0]", "t_s = [0.0, 55.0, 100.0]");
        let e = Vehicle::from_toml_str(&short, Path::new("modal.toml")).unwrap_err().to_string();
        assert!(e.contains("flexibility.modal_table.t_s"), "{e}");
    }
}

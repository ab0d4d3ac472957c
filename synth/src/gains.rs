//! The gain table: what `synth rmc` writes and every analysis command reads.
//!
//! Convention: u = K(δ) · y, closed loop A + B K(δ) C, with
//! K(δ) = K0 + Σ_i δ_i K_i (Eq. 4-35, 4-41, 4-43) and each scheduling
//! variable δ_i = clamp((x_i − offset) / scale, lo, hi), x_i the roll rate
//! P0 (deg/s, optionally its absolute value) or the flight time T (s).
//! A table with a `mirror` evaluates K at |P0| and gives the gains that join
//! the two planes the sign of P0, passing linearly through 0 within the
//! mirror's blend ([`Mirror`]).
//! Matrices are row-major, inputs × measurements. The same content is
//! written as TOML and as a JSON twin.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// Version of the gain-table schema.
pub const SCHEMA_VERSION: u32 = 1;

/// What a scheduling variable is computed from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScheduleSource {
    P0DegS,
    TS,
}

/// δ = clamp((x − offset) / scale, lo, hi), x = |source| when `abs`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduleVariable {
    pub name: String,
    pub source: ScheduleSource,
    #[serde(default)]
    pub abs: bool,
    pub offset: f64,
    pub scale: f64,
    /// Clamp bounds; ±∞ leaves a side open (written `"-inf"`/`"inf"`, see [`bound`]).
    #[serde(with = "bound")]
    pub lo: f64,
    #[serde(with = "bound")]
    pub hi: f64,
}

/// A clamp bound that may be infinite. JSON has no infinity (serde_json writes it as `null`,
/// which then does not read back as a number), so ±∞ is written as the strings `"inf"` and
/// `"-inf"` in both formats; a number, TOML's own `inf`, or those strings are read.
mod bound {
    use serde::de::{self, Visitor};
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        match *x {
            f64::INFINITY => s.serialize_str("inf"),
            f64::NEG_INFINITY => s.serialize_str("-inf"),
            x => s.serialize_f64(x),
        }
    }

    struct Bound;

    impl Visitor<'_> for Bound {
        type Value = f64;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a number, \"inf\" or \"-inf\"")
        }
        fn visit_f64<E: de::Error>(self, x: f64) -> Result<f64, E> {
            Ok(x)
        }
        fn visit_i64<E: de::Error>(self, x: i64) -> Result<f64, E> {
            Ok(x as f64)
        }
        fn visit_u64<E: de::Error>(self, x: u64) -> Result<f64, E> {
            Ok(x as f64)
        }
        fn visit_str<E: de::Error>(self, x: &str) -> Result<f64, E> {
            match x {
                "inf" | "+inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                _ => Err(E::invalid_value(de::Unexpected::Str(x), &self)),
            }
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        d.deserialize_any(Bound)
    }
}

impl ScheduleVariable {
    /// δ at roll rate P0 (deg/s) and flight time T (s).
    pub fn delta(&self, p0_deg_s: f64, t_s: f64) -> f64 {
        let x = match self.source {
            ScheduleSource::P0DegS => p0_deg_s,
            ScheduleSource::TS => t_s,
        };
        let x = if self.abs { x.abs() } else { x };
        ((x - self.offset) / self.scale).clamp(self.lo, self.hi)
    }
}

/// One model the design treated, with the eigenvalues wanted and obtained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreatedModel {
    pub t_s: f64,
    pub p0_deg_s: f64,
    /// [re, im] pairs, rad/s
    pub assigned: Vec<[f64; 2]>,
    pub achieved: Vec<[f64; 2]>,
}

/// Where a gain table comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    pub tool: String,
    pub tool_version: String,
    pub created_utc: String,
    pub vehicle: String,
    pub vehicle_hash: String,
    pub design_file: String,
    pub design_hash: String,
}

/// A second-order roll-off filter on each commanded deflection (Figure 4-3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RollOff {
    pub omega_rad_s: f64,
    pub damping_ratio: f64,
}

/// The launcher's mirror symmetry in roll rate.
///
/// The vehicle is axisymmetric and flies in its pitch plane: seen in the mirror y → −y, the
/// plant at roll rate −P0 is the plant at +P0 with v, r, ψ, ∫ψ and the yaw deflection of
/// opposite sign (p and r are pseudovector components). So K(−P0) = S_u K(P0) S_y with S = −1
/// on those channels and +1 elsewhere: the gains within a plane are even in P0, those across
/// the planes odd. A schedule in |P0| alone makes every gain even, and the cross-plane gains
/// meant for +P0 then add coupling at −P0 (docs/rmc-results.md). With a mirror, K is evaluated
/// at |P0| and each entry (i, j) where exactly one of input i and measurement j is named here
/// is multiplied by s = clamp(P0 / blend_p0_deg_s, −1, 1): the mirror's sign beyond the blend,
/// and a linear passage through 0 at P0 = 0, so that K stays continuous where the roll rate
/// changes sign (a cross-plane gain left at P0 = 0 would jump by twice its value; at P0 = 0
/// the planes are decoupled and need none).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mirror {
    pub flip_inputs: Vec<String>,
    pub flip_measurements: Vec<String>,
    pub blend_p0_deg_s: f64,
}

/// A self-scheduled static output-feedback gain table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainSchedule {
    pub schema_version: u32,
    pub name: String,
    /// "u = K y"
    pub convention: String,
    pub inputs: Vec<String>,
    pub measurements: Vec<String>,
    #[serde(default)]
    pub schedule: Vec<ScheduleVariable>,
    pub k0: Vec<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k1: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k2: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolloff: Option<RollOff>,
    /// K(−P0) = S_u K(|P0|) S_y when present (see [`Mirror`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mirror: Option<Mirror>,
    #[serde(default)]
    pub treated: Vec<TreatedModel>,
    pub provenance: Provenance,
}

/// A gain file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum GainError {
    // Not a #[source]: the binary prints error chains, and the cause is in the message already.
    #[error("{file}: cannot read: {cause}")]
    Io { file: PathBuf, cause: std::io::Error },
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    #[error("{file}: key `{key}`: {problem}")]
    Invalid { file: PathBuf, key: String, problem: String },
}

impl GainSchedule {
    /// The scheduled matrices K1, K2, … in the order of `schedule`.
    pub fn terms(&self) -> Vec<&Vec<Vec<f64>>> {
        [&self.k1, &self.k2].into_iter().flatten().collect()
    }

    /// K(δ(P0, T)), inputs × measurements; with a [`Mirror`], S_u K(|P0|) S_y for
    /// P0 ≤ −blend, its cross-plane entries scaled by P0 / blend in between.
    pub fn eval(&self, p0_deg_s: f64, t_s: f64) -> Vec<Vec<f64>> {
        let p0 = if self.mirror.is_some() { p0_deg_s.abs() } else { p0_deg_s };
        let mut k = self.k0.clone();
        for (var, term) in self.schedule.iter().zip(self.terms()) {
            let d = var.delta(p0, t_s);
            for (row, trow) in k.iter_mut().zip(term) {
                for (x, t) in row.iter_mut().zip(trow) {
                    *x += d * t;
                }
            }
        }
        if let (Some(m), Some(signs)) = (&self.mirror, self.mirror_signs()) {
            let s = (p0_deg_s / m.blend_p0_deg_s).clamp(-1.0, 1.0);
            for (row, srow) in k.iter_mut().zip(&signs) {
                for (x, cross) in row.iter_mut().zip(srow) {
                    if *cross < 0.0 {
                        *x *= s;
                    }
                }
            }
        }
        k
    }

    /// The signs of S_u K S_y entry by entry (−1 where exactly one of the input and the
    /// measurement is mirrored), when the table has a mirror.
    pub fn mirror_signs(&self) -> Option<Vec<Vec<f64>>> {
        let m = self.mirror.as_ref()?;
        let flips =
            |names: &[String], which: &[String]| -> Vec<bool> { names.iter().map(|n| which.contains(n)).collect() };
        let (fu, fy) = (flips(&self.inputs, &m.flip_inputs), flips(&self.measurements, &m.flip_measurements));
        Some(fu.iter().map(|&a| fy.iter().map(|&b| if a != b { -1.0 } else { 1.0 }).collect()).collect())
    }

    /// Check dimensions, finiteness and the schedule against the matrices.
    pub fn validate(&self, file: &Path) -> Result<(), GainError> {
        let bad =
            |key: &str, problem: String| GainError::Invalid { file: file.to_path_buf(), key: key.to_string(), problem };
        if self.schema_version != SCHEMA_VERSION {
            return Err(bad("schema_version", format!("is {}, this tool reads {SCHEMA_VERSION}", self.schema_version)));
        }
        if self.k2.is_some() && self.k1.is_none() {
            // `terms` pairs the matrices with `schedule` in order: a lone k2 would be read as K1
            return Err(bad("k2", "is given without k1: the second scheduled matrix needs the first".into()));
        }
        let (m, p) = (self.inputs.len(), self.measurements.len());
        let mats: Vec<(&str, &Vec<Vec<f64>>)> =
            [("k0", Some(&self.k0)), ("k1", self.k1.as_ref()), ("k2", self.k2.as_ref())]
                .into_iter()
                .filter_map(|(n, k)| k.map(|k| (n, k)))
                .collect();
        for (name, k) in &mats {
            if k.len() != m || k.iter().any(|r| r.len() != p) {
                return Err(bad(name, format!("must be {m} x {p} (inputs x measurements)")));
            }
            for (i, r) in k.iter().enumerate() {
                for (j, x) in r.iter().enumerate() {
                    if !x.is_finite() {
                        return Err(bad(&format!("{name}[{i}][{j}]"), format!("{x} is not finite")));
                    }
                }
            }
        }
        if self.schedule.len() != mats.len() - 1 {
            return Err(bad(
                "schedule",
                format!(
                    "has {} variables but the table has {} scheduled matrices",
                    self.schedule.len(),
                    mats.len() - 1
                ),
            ));
        }
        for (i, s) in self.schedule.iter().enumerate() {
            if !(s.scale.is_finite() && s.scale != 0.0 && s.offset.is_finite() && s.lo <= s.hi) {
                return Err(bad(&format!("schedule[{i}]"), "needs a finite non-zero scale and lo <= hi".into()));
            }
        }
        if let Some(r) = &self.rolloff {
            crate::rolloff::check(r).map_err(|e| bad("rolloff", crate::rolloff::problem(e)))?;
        }
        if let Some(mirror) = &self.mirror {
            for (key, names, known) in [
                ("mirror.flip_inputs", &mirror.flip_inputs, &self.inputs),
                ("mirror.flip_measurements", &mirror.flip_measurements, &self.measurements),
            ] {
                if let Some(n) = names.iter().find(|n| !known.contains(n)) {
                    return Err(bad(key, format!("`{n}` is not one of {known:?}")));
                }
            }
            if !(mirror.blend_p0_deg_s.is_finite() && mirror.blend_p0_deg_s > 0.0) {
                return Err(bad(
                    "mirror.blend_p0_deg_s",
                    format!("{} must be finite and above 0", mirror.blend_p0_deg_s),
                ));
            }
        }
        Ok(())
    }

    /// Read a gain table (`.toml` or `.json`) and validate it.
    pub fn from_file(path: &Path) -> Result<Self, GainError> {
        let text = std::fs::read_to_string(path).map_err(|cause| GainError::Io { file: path.to_path_buf(), cause })?;
        let parsed: Result<Self, String> = if path.extension().is_some_and(|e| e == "json") {
            serde_json::from_str(&text).map_err(|e| e.to_string())
        } else {
            toml::from_str(&text).map_err(|e| e.to_string().trim_end().to_string())
        };
        let g = parsed.map_err(|message| GainError::Parse { file: path.to_path_buf(), message })?;
        g.validate(path)?;
        Ok(g)
    }

    pub fn to_toml(&self) -> String {
        let mut s = String::from("# Gain table written by synth: u = K(delta) y, K = k0 + sum_i delta_i k_i.\n");
        s.push_str(&toml::to_string_pretty(self).expect("a gain table serialises"));
        s
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a gain table serialises") + "\n"
    }
}

/// The current UTC time as an ISO 8601 string (no date crate needed).
pub fn utc_now() -> String {
    utc_from_unix_s(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()))
}

/// ISO 8601 UTC of a Unix time in seconds.
fn utc_from_unix_s(secs: u64) -> String {
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // civil-from-days (Howard Hinnant's algorithm)
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> GainSchedule {
        GainSchedule {
            schema_version: SCHEMA_VERSION,
            name: "test".into(),
            convention: "u = K y".into(),
            inputs: vec!["delta".into(), "eps".into()],
            measurements: vec!["a".into(), "b".into(), "c".into()],
            schedule: vec![
                ScheduleVariable {
                    name: "dp0".into(),
                    source: ScheduleSource::P0DegS,
                    abs: true,
                    offset: 15.0,
                    scale: 15.0,
                    lo: -1.0,
                    hi: 1.0,
                },
                ScheduleVariable {
                    name: "dt".into(),
                    source: ScheduleSource::TS,
                    abs: false,
                    offset: 55.0,
                    scale: 40.0,
                    lo: 0.0,
                    hi: 1.0,
                },
            ],
            k0: vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]],
            k1: Some(vec![vec![0.5; 3], vec![-0.5; 3]]),
            k2: Some(vec![vec![1.0; 3], vec![2.0; 3]]),
            rolloff: None,
            mirror: None,
            treated: vec![],
            provenance: Provenance {
                tool: "synth".into(),
                tool_version: "0".into(),
                created_utc: utc_now(),
                vehicle: "v".into(),
                vehicle_hash: "0".into(),
                design_file: "d".into(),
                design_hash: "0".into(),
            },
        }
    }

    #[test]
    fn evaluation_follows_the_normalisations_and_clamps() {
        let g = sample();
        // P0 = -20: |P0| = 20, δP0 = 1/3; T = 75: δt = 0.5
        let k = g.eval(-20.0, 75.0);
        assert!((k[0][0] - (1.0 + 0.5 / 3.0 + 0.5)).abs() < 1e-15);
        assert!((k[1][2] - (6.0 - 0.5 / 3.0 + 1.0)).abs() < 1e-15);
        // clamping: P0 = 100 gives δP0 = 1, T = 5 gives δt = 0
        let k = g.eval(100.0, 5.0);
        assert!((k[0][1] - 2.5).abs() < 1e-15);
    }

    /// K(−P0) = S_u K(|P0|) S_y beyond the blend: the entries joining a mirrored and an
    /// unmirrored channel change sign, the others keep it, P0 ≥ blend is untouched, and within
    /// the blend the cross-plane entries pass linearly through 0.
    #[test]
    fn a_mirror_flips_the_cross_plane_gains_at_negative_roll_rate() {
        let plain = sample();
        let mut g = sample();
        g.mirror =
            Some(Mirror { flip_inputs: vec!["eps".into()], flip_measurements: vec!["a".into()], blend_p0_deg_s: 1.0 });
        assert_eq!(g.eval(20.0, 75.0), plain.eval(20.0, 75.0));
        // within the blend the cross-plane entries pass linearly through 0, the others are those of |P0|
        let (half, at_half) = (g.eval(-0.5, 75.0), plain.eval(0.5, 75.0));
        assert_eq!(half[0][0], -0.5 * at_half[0][0]);
        assert_eq!(half[0][1], at_half[0][1]);
        assert_eq!(g.eval(0.0, 75.0)[1][1], 0.0);
        // continuous through P0 = 0: ±1e-9 deg/s differ by 2e-9 max|K| at most (a bare sign
        // would make the cross-plane entries, 6.5 and 7.5 here, jump by twice that)
        let k_max = plain.eval(0.0, 75.0).iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        let (below, above) = (g.eval(-1e-9, 75.0), g.eval(1e-9, 75.0));
        for (rb, ra) in below.iter().zip(&above) {
            for (b, a) in rb.iter().zip(ra) {
                assert!((a - b).abs() <= 2.0e-9 * k_max * (1.0 + 1e-12), "{b} against {a}");
            }
        }
        let (k, at_plus) = (g.eval(-20.0, 75.0), plain.eval(20.0, 75.0));
        // row "delta" (not mirrored): column a (mirrored) flips, b and c keep their sign;
        // row "eps" (mirrored): a keeps its sign, b and c flip
        let want = [[-1.0, 1.0, 1.0], [1.0, -1.0, -1.0]];
        for i in 0..2 {
            for j in 0..3 {
                assert_eq!(k[i][j], want[i][j] * at_plus[i][j], "({i}, {j})");
            }
        }
        // a table that is not symmetric in P0 without the mirror (δP0 not from |P0|) becomes so
        g.schedule[0].abs = false;
        assert_eq!(g.eval(-20.0, 75.0), k);
        let mut bad = g.clone();
        bad.mirror.as_mut().unwrap().blend_p0_deg_s = f64::NAN;
        let e = bad.validate(Path::new("g.toml")).unwrap_err().to_string();
        assert!(e.contains("mirror.blend_p0_deg_s") && e.contains("NaN"), "{e}");
        let mut bad = g.clone();
        bad.mirror.as_mut().unwrap().flip_measurements = vec!["psi".into()];
        let e = bad.validate(Path::new("g.toml")).unwrap_err().to_string();
        assert!(e.contains("mirror.flip_measurements") && e.contains("psi"), "{e}");
        let back: GainSchedule = toml::from_str(&g.to_toml()).unwrap();
        assert_eq!(back, g);
    }

    #[test]
    fn toml_and_json_round_trip_and_bad_tables_are_refused() {
        let g = sample();
        let back: GainSchedule = toml::from_str(&g.to_toml()).unwrap();
        assert_eq!(back, g);
        let back: GainSchedule = serde_json::from_str(&g.to_json()).unwrap();
        assert_eq!(back, g);
        let mut bad = g.clone();
        bad.k1 = Some(vec![vec![0.0; 2]; 2]);
        let e = bad.validate(Path::new("g.toml")).unwrap_err().to_string();
        assert!(e.contains("g.toml") && e.contains("k1"), "{e}");
        let mut bad = g.clone();
        bad.k1 = None;
        bad.schedule.truncate(1);
        let e = bad.validate(Path::new("g.toml")).unwrap_err().to_string();
        assert!(e.contains("g.toml") && e.contains("`k2`") && e.contains("without k1"), "{e}");
        let mut bad = g;
        bad.k0[1][1] = f64::NAN;
        let e = bad.validate(Path::new("g.toml")).unwrap_err().to_string();
        assert!(e.contains("g.toml") && e.contains("k0[1][1]") && e.contains("NaN"), "{e}");
        assert!(utc_now().ends_with('Z') && utc_now().len() == 20);
    }

    /// An open clamp side survives both formats (JSON has no infinity: serde_json's `null` did
    /// not read back), the native TOML `inf` and plain numbers are read, and a bound that is
    /// neither a number nor ±inf is refused naming what was found.
    #[test]
    fn open_clamp_bounds_round_trip_through_toml_and_json() {
        let mut g = sample();
        g.schedule[0].lo = f64::NEG_INFINITY;
        g.schedule[1].hi = f64::INFINITY;
        let json = g.to_json();
        assert!(json.contains("\"lo\": \"-inf\"") && json.contains("\"hi\": \"inf\""), "{json}");
        assert_eq!(serde_json::from_str::<GainSchedule>(&json).unwrap(), g);
        assert_eq!(toml::from_str::<GainSchedule>(&g.to_toml()).unwrap(), g);
        // TOML's own infinity and an integer bound
        let native = g.to_toml().replace("lo = \"-inf\"", "lo = -inf").replace("hi = \"inf\"", "hi = +inf");
        assert!(native.contains("lo = -inf"), "{native}");
        assert_eq!(toml::from_str::<GainSchedule>(&native).unwrap(), g);
        assert_eq!(g.schedule[0].hi, 1.0);
        let int = json.replacen("\"hi\": 1.0", "\"hi\": 1", 1);
        assert_ne!(int, json);
        assert_eq!(serde_json::from_str::<GainSchedule>(&int).unwrap().schedule[0].hi, 1.0);
        let e = serde_json::from_str::<GainSchedule>(&json.replace("\"-inf\"", "\"minus\"")).unwrap_err().to_string();
        assert!(e.contains("minus") && e.contains("\"-inf\""), "{e}");
        g.validate(Path::new("g.json")).unwrap();
    }

    /// The provenance time stamp against dates known independently: the epoch, a leap day of a
    /// year divisible by 400, the last second of a year, and the day after a century's missing
    /// leap day (2100 is not a leap year).
    #[test]
    fn utc_time_stamps_are_the_civil_dates() {
        for (secs, want) in [
            (0, "1970-01-01T00:00:00Z"),
            (951_782_400, "2000-02-29T00:00:00Z"),
            (1_704_067_199, "2023-12-31T23:59:59Z"),
            (4_107_542_400, "2100-03-01T00:00:00Z"),
        ] {
            assert_eq!(utc_from_unix_s(secs), want, "{secs} s");
        }
    }
}

//! `synth export`: a gain table turned into flight code and tool files.
//!
//! Each language module renders the same content — the schedule of
//! `GainSchedule::eval`, the discrete roll-off filter when the table has
//! one ([`rolloff`]), the provenance — into files held in memory; the
//! command writes them atomically. Every number is printed with Rust's
//! shortest round-trip formatting (`{:e}` or `{:?}`), so a C or Rust
//! compiler reads back the very bits of the table.

pub mod c;
pub mod csv;
pub mod json;
pub mod rolloff;
pub mod rust;

use std::path::{Path, PathBuf};

use crate::gains::{GainSchedule, ScheduleSource};
use rolloff::{DiscreteRollOff, RollOffError};

/// Export format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lang {
    C,
    Rust,
    Csv,
    Json,
}

impl Lang {
    pub fn name(self) -> &'static str {
        match self {
            Lang::C => "c",
            Lang::Rust => "rust",
            Lang::Csv => "csv",
            Lang::Json => "json",
        }
    }
}

/// A gain table that cannot be exported as asked.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{file}: {problem}")]
    RollOff { file: PathBuf, problem: RollOffError },
    #[error("{key} = {value}: {problem}")]
    Grid { key: &'static str, value: String, problem: &'static str },
    #[error("{file}: key `{key}` = {value:?}: {problem}")]
    Name { file: PathBuf, key: String, value: String, problem: String },
}

/// The (T, P0) grid of the CSV table.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub t_s: Vec<f64>,
    pub p0_deg_s: Vec<f64>,
}

impl Grid {
    pub fn new(t_s: Vec<f64>, p0_deg_s: Vec<f64>) -> Result<Self, ExportError> {
        for (key, v) in [("--t", &t_s), ("--p0", &p0_deg_s)] {
            if v.is_empty() {
                return Err(ExportError::Grid { key, value: String::new(), problem: "give at least one value" });
            }
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(ExportError::Grid { key, value: x.to_string(), problem: "values must be finite" });
            }
        }
        Ok(Self { t_s, p0_deg_s })
    }
}

/// Everything an export is made from.
#[derive(Debug, Clone)]
pub struct Export<'a> {
    pub gains: &'a GainSchedule,
    /// The gain file, as given.
    pub source: PathBuf,
    pub rate_hz: f64,
    /// The discrete roll-off, when the table has one.
    pub filter: Option<DiscreteRollOff>,
    pub tool_version: String,
    pub exported_utc: String,
}

impl<'a> Export<'a> {
    /// Check the rate and discretise the roll-off; names must make identifiers.
    pub fn new(gains: &'a GainSchedule, source: &Path, rate_hz: f64) -> Result<Self, ExportError> {
        let err = |problem| ExportError::RollOff { file: source.to_path_buf(), problem };
        rolloff::check_rate(rate_hz).map_err(err)?;
        let filter = gains.rolloff.as_ref().map(|r| rolloff::discretise(r, rate_hz)).transpose().map_err(err)?;
        for (key, names) in [("inputs", &gains.inputs), ("measurements", &gains.measurements)] {
            if names.is_empty() {
                return Err(ExportError::Name {
                    file: source.to_path_buf(),
                    key: key.into(),
                    value: String::new(),
                    problem: "is empty: there is no gain to export".into(),
                });
            }
            let idents: Vec<String> = names.iter().map(|n| ident(n)).collect();
            for (i, n) in names.iter().enumerate() {
                let problem = if n.trim().is_empty() {
                    Some("is empty".to_string())
                } else {
                    idents[..i]
                        .iter()
                        .position(|p| *p == idents[i])
                        .map(|j| format!("makes the same identifier, {}, as {key}[{j}] = {:?}", idents[i], names[j]))
                };
                if let Some(problem) = problem {
                    return Err(ExportError::Name {
                        file: source.to_path_buf(),
                        key: format!("{key}[{i}]"),
                        value: n.clone(),
                        problem,
                    });
                }
            }
        }
        Ok(Self {
            gains,
            source: source.to_path_buf(),
            rate_hz,
            filter,
            tool_version: env!("CARGO_PKG_VERSION").to_string(),
            exported_utc: crate::gains::utc_now(),
        })
    }

    /// The scheduled terms: (variable, matrix) pairs in the order of `eval`.
    pub fn terms(&self) -> Vec<(&crate::gains::ScheduleVariable, Vec<f64>)> {
        self.gains.schedule.iter().zip(self.gains.terms()).map(|(v, k)| (v, flat(k))).collect()
    }

    pub fn nu(&self) -> usize {
        self.gains.inputs.len()
    }

    pub fn ny(&self) -> usize {
        self.gains.measurements.len()
    }

    /// The description every export opens with (plain ASCII lines).
    pub fn preamble(&self) -> Vec<String> {
        let g = self.gains;
        let p = &g.provenance;
        let mut l = vec![
            format!("Generated by synth {} (synth export) on {}. Do not edit.", self.tool_version, self.exported_utc),
            format!("Gain table: {}", g.name),
            format!("Read from: {}", self.source.display()),
            format!("schema_version = {}; convention: {},", g.schema_version, g.convention),
            format!("K row-major, {} inputs x {} measurements (k[i * NY + j]).", self.nu(), self.ny()),
            format!("Inputs: {}", g.inputs.join(", ")),
            format!("Measurements: {}", g.measurements.join(", ")),
            "K(d) = K0 + d0 K1 + d1 K2 + ..., summed in that order; d_i = clamp((x_i - offset) / scale, lo, hi):"
                .into(),
        ];
        for (i, s) in g.schedule.iter().enumerate() {
            let x = match (s.source, s.abs) {
                (ScheduleSource::P0DegS, false) => "P0 (deg/s)",
                (ScheduleSource::P0DegS, true) => "|P0| (deg/s)",
                (ScheduleSource::TS, false) => "T (s)",
                (ScheduleSource::TS, true) => "|T| (s)",
            };
            l.push(format!(
                "  d{i} = {}: x = {x}, offset {:?}, scale {:?}, clamped to [{:?}, {:?}]",
                s.name, s.offset, s.scale, s.lo, s.hi
            ));
        }
        if let Some(m) = &g.mirror {
            l.extend([
                "Mirror in roll rate: every P0 variable above is computed from |P0|, and for P0 < 0".into(),
                format!(
                    "  K = S_u K(|P0|) S_y with S = -1 on inputs [{}] and measurements [{}]: the gains",
                    m.flip_inputs.join(", "),
                    m.flip_measurements.join(", ")
                ),
                format!(
                    "  between the planes (table synth_mirror / MIRROR) are multiplied by clamp(P0 / {:?}, -1, 1),",
                    m.blend_p0_deg_s
                ),
                "  continuous through P0 = 0; the others are those of |P0|.".into(),
            ]);
        }
        l.extend([
            "Non-finite P0 or T: NaN propagates into K as in GainSchedule::eval (an infinite one clamps);".into(),
            "synth_gains_valid tells a usable point: call it first and hold the last good gains otherwise.".into(),
            format!("Provenance: tool {} {}, table created {}", p.tool, p.tool_version, p.created_utc),
            format!("  vehicle {} (hash {})", p.vehicle, p.vehicle_hash),
            format!("  design {} (hash {})", p.design_file, p.design_hash),
        ]);
        match &self.filter {
            Some(f) => l.extend([
                format!(
                    "Roll-off on each commanded deflection: H(s) = w^2 / (s^2 + 2 z w s + w^2), w = {:?} rad/s, z = {:?},",
                    f.omega_rad_s, f.damping_ratio
                ),
                format!(
                    "  Tustin (bilinear) with prewarping at w, at {:?} Hz (h = {:?} s): b = [{:e}, {:e}, {:e}],",
                    f.rate_hz, f.sample_time_s, f.b[0], f.b[1], f.b[2]
                ),
                format!(
                    "  a = [1, {:e}, {:e}], direct form II transposed; DC gain 1, |H| = 1/(2z) at w.",
                    f.a[1], f.a[2]
                ),
            ]),
            None => l.push("No roll-off filter: the gain table has no `rolloff`, so no filter code is generated.".into()),
        }
        l.into_iter().map(|s| ascii(&s)).collect()
    }
}

/// A matrix flattened row-major.
pub fn flat(k: &[Vec<f64>]) -> Vec<f64> {
    k.iter().flatten().copied().collect()
}

/// An upper-case identifier fragment: letters, digits and underscores.
pub fn ident(name: &str) -> String {
    name.trim().chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_uppercase() } else { '_' }).collect()
}

/// Printable ASCII only (comments of generated code).
pub fn ascii(s: &str) -> String {
    s.chars().map(|c| if c == ' ' || c.is_ascii_graphic() { c } else { '?' }).collect()
}

/// Render the files of one export: (file name, contents).
pub fn render(e: &Export, lang: Lang, grid: &Grid) -> Vec<(String, String)> {
    match lang {
        Lang::C => vec![("synth_gains.h".into(), c::header(e)), ("synth_gains.c".into(), c::source(e))],
        Lang::Rust => vec![("synth_gains.rs".into(), rust::module(e))],
        Lang::Csv => vec![("synth_gains.csv".into(), csv::table(e, grid))],
        Lang::Json => vec![("synth_gains.json".into(), json::document(e))],
    }
}

#[cfg(test)]
pub(crate) mod sample {
    use crate::gains::*;

    /// A table with both scheduled terms non-zero and a roll-off.
    pub fn table() -> GainSchedule {
        let row = |a: f64, n: usize| (0..n).map(|j| a * (j as f64 + 1.0) / 7.0 - 0.3).collect::<Vec<f64>>();
        GainSchedule {
            schema_version: SCHEMA_VERSION,
            name: "sample".into(),
            convention: "u = K y".into(),
            inputs: vec!["delta_cmd".into(), "eps_cmd".into()],
            measurements: ["v", "r", "psi", "int_psi", "w", "q", "theta", "int_theta"].map(String::from).to_vec(),
            schedule: vec![
                ScheduleVariable {
                    name: "dP0".into(),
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
            k0: vec![row(1.1, 8), row(-0.9, 8)],
            k1: Some(vec![row(0.31, 8), row(0.17, 8)]),
            k2: Some(vec![row(-0.23, 8), row(0.41, 8)]),
            rolloff: Some(RollOff { omega_rad_s: 60.0, damping_ratio: 0.5 }),
            mirror: None,
            treated: vec![],
            provenance: Provenance {
                tool: "synth".into(),
                tool_version: "0.1.0".into(),
                created_utc: "2026-01-01T00:00:00Z".into(),
                vehicle: "vega-like".into(),
                vehicle_hash: "abc".into(),
                design_file: "final.toml".into(),
                design_hash: "def".into(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn export_refuses_names_that_collide_and_a_bad_rate() {
        let mut g = sample::table();
        g.measurements[1] = "V".into();
        let e = Export::new(&g, Path::new("g.toml"), 100.0).unwrap_err().to_string();
        assert!(e.contains("g.toml") && e.contains("measurements[1]") && e.contains("\"V\""), "{e}");
        let g = sample::table();
        let e = Export::new(&g, Path::new("g.toml"), 5.0).unwrap_err().to_string();
        assert!(e.contains("g.toml") && e.contains("--rate-hz = 5") && e.contains("omega_rad_s = 60"), "{e}");
        let e = Grid::new(vec![1.0, f64::NAN], vec![0.0]).unwrap_err().to_string();
        assert!(e.contains("--t = NaN"), "{e}");
        // without a roll-off any positive rate will do, and no filter is made
        let mut g = sample::table();
        g.rolloff = None;
        let e = Export::new(&g, Path::new("g.toml"), 5.0).unwrap();
        assert!(e.filter.is_none() && e.preamble().iter().any(|l| l.contains("No roll-off filter")));
    }
}

//! Results of other commands that a report can include: the `margins.json` of
//! `synth mu` (`--mu`) and the `metrics.json` of `synth validate`
//! (`--validation`). Both are read key by key so that a malformed file is
//! refused with the file, the key (as a path such as `runs[2].status`) and
//! the value named.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::sim::{FiguresOfMerit, Indexes, RunStatus};

/// A `--mu` or `--validation` file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    // Not a #[source]: the binary prints error chains, and the cause is in the message already.
    #[error("{file}: cannot read: {cause}")]
    Io { file: PathBuf, cause: std::io::Error },
    #[error("{file}: not valid JSON: {message}")]
    Syntax { file: PathBuf, message: String },
    #[error("{file}: key `{key}`: {problem}")]
    Invalid { file: PathBuf, key: String, problem: String },
}

/// One model of `synth mu`'s `margins.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct MuModel {
    pub t_s: f64,
    pub p0_deg_s: f64,
    pub parameters: Vec<String>,
    /// Sizes of the repeated real blocks of Δ.
    pub block_sizes: Vec<i64>,
    pub fit_error: Option<f64>,
    /// None where the file holds null (a bound that is not finite).
    pub k_max_lower: Option<f64>,
    pub k_max_upper: Option<f64>,
    pub k_max_brute: Option<f64>,
    pub critical_frequency_rad_s: Option<f64>,
    pub worst_case: Vec<(String, f64)>,
    pub status: String,
    /// [ω (rad/s), µ lower, µ upper]; empty when the file predates the curves.
    pub mu_curve: Vec<[f64; 3]>,
}

/// `synth mu`'s `margins.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct MuResults {
    pub gains: String,
    pub kind: String,
    pub models: Vec<MuModel>,
}

/// One run of `synth validate`'s `metrics.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidationRun {
    pub scenario: u64,
    pub name: String,
    pub status: RunStatus,
    pub figures_of_merit: Option<FiguresOfMerit>,
    pub indexes: Option<Indexes>,
}

/// `synth validate`'s `metrics.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidationResults {
    pub autopilot: String,
    pub rigid: bool,
    /// The flexible body as modes (`segments` then 1, its one reference body; a file written
    /// before 2026-12-25 counts the load quadrature's intervals there); absent, as in
    /// the files written before the modal body, means the segment chain.
    pub modal: bool,
    /// The modal body's bending modes per plane (None for the segment chain and the rigid
    /// body). A modal file without the key was written before it, when `--modal` always flew
    /// three ([`models::sim::modal::MAX_MODES_PER_PLANE`]).
    pub modes_per_plane: Option<u64>,
    pub segments: u64,
    pub rate_hz: f64,
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub runs: Vec<ValidationRun>,
}

/// A JSON value and where it is in its file, for error messages.
struct At<'a> {
    file: &'a Path,
    key: String,
    value: &'a Value,
}

impl<'a> At<'a> {
    fn invalid(&self, problem: impl Into<String>) -> InputError {
        InputError::Invalid { file: self.file.to_path_buf(), key: self.key.clone(), problem: problem.into() }
    }

    fn child(&self, key: String, value: &'a Value) -> At<'a> {
        At { file: self.file, key, value }
    }

    fn join(&self, name: &str) -> String {
        if self.key.is_empty() {
            name.to_string()
        } else {
            format!("{}.{name}", self.key)
        }
    }

    /// A key that must be present (it may hold null where the caller allows it).
    fn field(&self, name: &str) -> Result<At<'a>, InputError> {
        let obj =
            self.value.as_object().ok_or_else(|| self.invalid(format!("expected an object, found {}", self.value)))?;
        match obj.get(name) {
            Some(v) => Ok(self.child(self.join(name), v)),
            None => Err(InputError::Invalid {
                file: self.file.to_path_buf(),
                key: self.join(name),
                problem: "missing".into(),
            }),
        }
    }

    /// A key that may be absent or null.
    fn optional(&self, name: &str) -> Result<Option<At<'a>>, InputError> {
        let obj =
            self.value.as_object().ok_or_else(|| self.invalid(format!("expected an object, found {}", self.value)))?;
        Ok(obj.get(name).filter(|v| !v.is_null()).map(|v| self.child(self.join(name), v)))
    }

    fn number(&self) -> Result<f64, InputError> {
        self.value.as_f64().ok_or_else(|| self.invalid(format!("expected a number, found {}", self.value)))
    }

    /// A number, or None for null (serde_json writes a non-finite number as null).
    fn number_or_null(&self) -> Result<Option<f64>, InputError> {
        if self.value.is_null() {
            Ok(None)
        } else {
            self.number().map(Some)
        }
    }

    fn text(&self) -> Result<String, InputError> {
        self.value
            .as_str()
            .map(str::to_string)
            .ok_or_else(|| self.invalid(format!("expected a string, found {}", self.value)))
    }

    fn boolean(&self) -> Result<bool, InputError> {
        self.value.as_bool().ok_or_else(|| self.invalid(format!("expected true or false, found {}", self.value)))
    }

    fn unsigned(&self) -> Result<u64, InputError> {
        self.value
            .as_u64()
            .ok_or_else(|| self.invalid(format!("expected a non-negative integer, found {}", self.value)))
    }

    fn items(&self) -> Result<Vec<At<'a>>, InputError> {
        let a =
            self.value.as_array().ok_or_else(|| self.invalid(format!("expected an array, found {}", self.value)))?;
        Ok(a.iter().enumerate().map(|(i, v)| self.child(format!("{}[{i}]", self.key), v)).collect())
    }
}

fn parse(file: &Path) -> Result<Value, InputError> {
    let text = std::fs::read_to_string(file).map_err(|cause| InputError::Io { file: file.to_path_buf(), cause })?;
    serde_json::from_str(&text).map_err(|e| InputError::Syntax { file: file.to_path_buf(), message: e.to_string() })
}

/// Read the `margins.json` that `synth mu --out DIR` writes.
pub fn read_mu(file: &Path) -> Result<MuResults, InputError> {
    let root_value = parse(file)?;
    mu_from_value(file, &root_value)
}

pub fn mu_from_value(file: &Path, root_value: &Value) -> Result<MuResults, InputError> {
    let root = At { file, key: String::new(), value: root_value };
    let models = root.field("models")?;
    let items = models.items()?;
    if items.is_empty() {
        return Err(models.invalid("holds no model"));
    }
    let mut out = Vec::new();
    for m in items {
        let parameters = m.field("parameters")?.items()?.iter().map(At::text).collect::<Result<_, _>>()?;
        let mut block_sizes = Vec::new();
        for b in m.field("blocks")?.items()? {
            let pair = b.items()?;
            let first = pair.first().ok_or_else(|| b.invalid("expected [size, 0]"))?;
            let n = first
                .value
                .as_i64()
                .ok_or_else(|| first.invalid(format!("expected an integer, found {}", first.value)))?;
            block_sizes.push(n.abs());
        }
        let mut worst_case = Vec::new();
        for w in m.field("worst_case")?.items()? {
            let pair = w.items()?;
            if pair.len() != 2 {
                return Err(w.invalid("expected [name, value]"));
            }
            worst_case.push((pair[0].text()?, pair[1].number()?));
        }
        let mut mu_curve = Vec::new();
        if let Some(c) = m.optional("mu_curve")? {
            for p in c.items()? {
                let xs = p.items()?;
                if xs.len() != 3 {
                    return Err(p.invalid("expected [omega_rad_s, mu_lower, mu_upper]"));
                }
                mu_curve.push([xs[0].number()?, xs[1].number()?, xs[2].number()?]);
            }
        }
        out.push(MuModel {
            t_s: m.field("t_s")?.number()?,
            p0_deg_s: m.field("p0_deg_s")?.number()?,
            parameters,
            block_sizes,
            fit_error: m.field("fit_error")?.number_or_null()?,
            k_max_lower: m.field("k_max_lower")?.number_or_null()?,
            k_max_upper: m.field("k_max_upper")?.number_or_null()?,
            k_max_brute: m.optional("k_max_brute")?.map(|x| x.number()).transpose()?,
            critical_frequency_rad_s: m.field("critical_frequency_rad_s")?.number_or_null()?,
            worst_case,
            status: m.field("status")?.text()?,
            mu_curve,
        });
    }
    Ok(MuResults { gains: root.field("gains")?.text()?, kind: root.field("kind")?.text()?, models: out })
}

/// Read the `metrics.json` that `synth validate --out DIR` writes.
pub fn read_validation(file: &Path) -> Result<ValidationResults, InputError> {
    let root_value = parse(file)?;
    validation_from_value(file, &root_value)
}

pub fn validation_from_value(file: &Path, root_value: &Value) -> Result<ValidationResults, InputError> {
    let root = At { file, key: String::new(), value: root_value };
    let runs_at = root.field("runs")?;
    let items = runs_at.items()?;
    if items.is_empty() {
        return Err(runs_at.invalid("holds no run"));
    }
    let mut runs = Vec::new();
    for r in items {
        let status_at = r.field("status")?;
        let status = match status_at.text()?.as_str() {
            "ok" => RunStatus::Ok,
            "failed" => RunStatus::Failed { t_s: r.field("t_s")?.number()?, reason: r.field("reason")?.text()? },
            other => return Err(status_at.invalid(format!("`{other}` is neither \"ok\" nor \"failed\""))),
        };
        let figures_of_merit = match r.optional("figures_of_merit")? {
            Some(f) => Some(FiguresOfMerit {
                max_deflection_deg: f.field("max_deflection_deg")?.number()?,
                consumption_deg_s: f.field("consumption_deg_s")?.number()?,
                max_angular_error_deg: f.field("max_angular_error_deg")?.number()?,
                final_angular_error_deg: f.field("final_angular_error_deg")?.number()?,
                final_trajectory_error_m: f.field("final_trajectory_error_m")?.number()?,
                max_qalpha_kpa_deg: f.field("max_qalpha_kpa_deg")?.number()?,
            }),
            None => None,
        };
        let indexes = match r.optional("indexes")? {
            Some(i) => Some(Indexes {
                consumption: i.field("consumption")?.number()?,
                inaccuracy: i.field("inaccuracy")?.number()?,
            }),
            None => None,
        };
        runs.push(ValidationRun {
            scenario: r.field("scenario")?.unsigned()?,
            name: r.field("name")?.text()?,
            status,
            figures_of_merit,
            indexes,
        });
    }
    let rigid = root.field("rigid")?.boolean()?;
    let modal = root.optional("modal")?.map(|m| m.boolean()).transpose()?.unwrap_or(false);
    let modes_per_plane = match (root.optional("modes_per_plane")?, modal && !rigid) {
        (Some(m), true) => {
            let n = m.unsigned()?;
            let max = models::sim::modal::MAX_MODES_PER_PLANE as u64;
            if !(1..=max).contains(&n) {
                return Err(m.invalid(format!("{n} bending modes per plane: the modal body flies 1 to {max}")));
            }
            Some(n)
        }
        (None, true) => Some(models::sim::modal::MAX_MODES_PER_PLANE as u64),
        (Some(m), false) => {
            return Err(m.invalid(format!(
                "{}: modes per plane given for a launcher that is not modal (rigid {rigid}, modal {modal})",
                m.value
            )))
        }
        (None, false) => None,
    };
    Ok(ValidationResults {
        autopilot: root.field("autopilot")?.text()?,
        rigid,
        modal,
        modes_per_plane,
        segments: root.field("segments")?.unsigned()?,
        rate_hz: root.field("rate_hz")?.number()?,
        t_start_s: root.field("t_start_s")?.number()?,
        t_end_s: root.field("t_end_s")?.number()?,
        runs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn mu_sample() -> Value {
        json!({"gains": "g.toml", "kind": "rigid", "models": [{
            "t_s": 55.0, "p0_deg_s": 20.0, "parameters": ["cna"], "blocks": [[-2, 0]], "fit_error": 1e-6,
            "k_max_lower": 1.5, "k_max_upper": null, "k_max_brute": null, "critical_frequency_rad_s": 2.0,
            "worst_case": [["cna", 0.3]], "status": "ok", "mu_curve": [[0.1, 0.2, 0.3]]}]})
    }

    #[test]
    fn mu_file_is_read_and_bad_keys_are_named() {
        let f = Path::new("mu.json");
        let m = mu_from_value(f, &mu_sample()).unwrap();
        assert_eq!(m.models[0].block_sizes, vec![2]);
        assert_eq!(m.models[0].k_max_upper, None, "null: not finite");
        assert_eq!(m.models[0].mu_curve, vec![[0.1, 0.2, 0.3]]);
        let mut bad = mu_sample();
        bad["models"][0]["k_max_lower"] = json!("big");
        let e = mu_from_value(f, &bad).unwrap_err().to_string();
        assert!(e.contains("mu.json") && e.contains("models[0].k_max_lower") && e.contains("\"big\""), "{e}");
        let mut bad = mu_sample();
        bad["models"][0].as_object_mut().unwrap().remove("status");
        let e = mu_from_value(f, &bad).unwrap_err().to_string();
        assert!(e.contains("models[0].status") && e.contains("missing"), "{e}");
    }

    #[test]
    fn validation_file_reads_ok_and_failed_runs() {
        let f = Path::new("metrics.json");
        let fom = json!({"max_deflection_deg": 1.0, "consumption_deg_s": 2.0, "max_angular_error_deg": 0.3,
            "final_angular_error_deg": 0.01, "final_trajectory_error_m": 5.0, "max_qalpha_kpa_deg": 40.0});
        let v = json!({"autopilot": "rmc", "rigid": true, "segments": 1, "rate_hz": 50.0, "t_start_s": 1.0,
            "t_end_s": 12.0, "runs": [
                {"scenario": 0, "name": "nominal", "status": "ok", "figures_of_merit": fom,
                 "indexes": {"consumption": 0.5, "inaccuracy": 0.7}},
                {"scenario": 1, "name": "wind", "status": "failed", "t_s": 3.5, "reason": "diverged",
                 "figures_of_merit": null, "indexes": null}]});
        let r = validation_from_value(f, &v).unwrap();
        assert!(!r.modal, "a file without the key (written before the modal body) is the segment chain");
        let mut modal = v.clone();
        modal["modal"] = json!(true);
        assert!(validation_from_value(f, &modal).unwrap().modal);
        modal["modal"] = json!("yes");
        let e = validation_from_value(f, &modal).unwrap_err().to_string();
        assert!(e.contains("modal") && e.contains("\"yes\""), "{e}");
        // The modes per plane: read where the launcher is modal, three where a modal file
        // predates the key, refused out of range or on a launcher that is not modal.
        let mut flex = v.clone();
        flex["rigid"] = json!(false);
        assert_eq!(validation_from_value(f, &flex).unwrap().modes_per_plane, None);
        flex["modal"] = json!(true);
        assert_eq!(validation_from_value(f, &flex).unwrap().modes_per_plane, Some(3));
        flex["modes_per_plane"] = json!(2);
        assert_eq!(validation_from_value(f, &flex).unwrap().modes_per_plane, Some(2));
        for bad in [json!(0), json!(7), json!(2.5)] {
            flex["modes_per_plane"] = bad.clone();
            let e = validation_from_value(f, &flex).unwrap_err().to_string();
            assert!(
                e.contains("metrics.json") && e.contains("`modes_per_plane`") && e.contains(&bad.to_string()),
                "{bad}: {e}"
            );
        }
        flex["modes_per_plane"] = json!(3);
        flex["modal"] = json!(false);
        let e = validation_from_value(f, &flex).unwrap_err().to_string();
        assert!(e.contains("`modes_per_plane`") && e.contains("not modal"), "{e}");
        assert_eq!(r.modes_per_plane, None, "rigid");
        assert_eq!(r.runs[1].status, RunStatus::Failed { t_s: 3.5, reason: "diverged".into() });
        assert_eq!(r.runs[0].indexes.unwrap().inaccuracy, 0.7);
        let mut bad = v.clone();
        bad["runs"][1]["status"] = json!("crashed");
        let e = validation_from_value(f, &bad).unwrap_err().to_string();
        assert!(e.contains("runs[1].status") && e.contains("crashed"), "{e}");
        let mut bad = v;
        bad["runs"][0]["figures_of_merit"]["consumption_deg_s"] = json!([1]);
        let e = validation_from_value(f, &bad).unwrap_err().to_string();
        assert!(e.contains("runs[0].figures_of_merit.consumption_deg_s"), "{e}");
    }
}

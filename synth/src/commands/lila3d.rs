//! `synth lila3d`: one LILA3D model as JSON, CSV or NPZ.

use std::fmt::Write as _;

use analysis::StateSpace;
use anyhow::{Context, Result};
use models::{design_model, lila3d, Kind, Lila3d};
use serde::Serialize;

use crate::args::{Cli, Lila3dArgs, ModelFormat};
use crate::commands::{vehicle_and_trajectory, UsageError};
use crate::output::write_atomic;

/// The JSON schema of one model (docs/cli.md).
#[derive(Serialize)]
pub struct ModelJson<'a> {
    pub t_s: f64,
    pub p0_deg_s: f64,
    pub kind: Kind,
    pub states: &'a [String],
    pub inputs: &'a [String],
    pub outputs: &'a [String],
    pub a: Vec<Vec<f64>>,
    pub b: Vec<Vec<f64>>,
    pub c: Vec<Vec<f64>>,
    pub d: Vec<Vec<f64>>,
}

impl<'a> ModelJson<'a> {
    pub fn new(m: &'a Lila3d) -> Self {
        let ss = &m.ss;
        Self {
            t_s: m.t_s,
            p0_deg_s: m.p0_deg_s,
            kind: m.kind,
            states: &ss.states,
            inputs: &ss.inputs,
            outputs: &ss.outputs,
            a: StateSpace::rows(&ss.a),
            b: StateSpace::rows(&ss.b),
            c: StateSpace::rows(&ss.c),
            d: StateSpace::rows(&ss.d),
        }
    }
}

pub fn run(cli: &Cli, args: &Lila3dArgs) -> Result<()> {
    if args.format == ModelFormat::Npz && args.out.is_none() {
        return Err(UsageError {
            message: "--format npz writes a binary file and needs --out FILE".into(),
            hint: Some("for example: synth lila3d --t 55 --p0 20 --format npz --out t55_p20.npz".into()),
        }
        .into());
    }
    let kind = crate::commands::model_kind(args.flex, args.aeroelastic);
    let (vehicle, tr) = vehicle_and_trajectory(cli)?;
    let mut model = lila3d(&vehicle, &tr, args.t_s, args.p0_deg_s, kind)?;
    if args.design {
        model.ss = design_model(&model);
    }
    let bytes = match args.format {
        ModelFormat::Json => {
            let mut s = serde_json::to_string_pretty(&ModelJson::new(&model))?;
            s.push('\n');
            s.into_bytes()
        }
        ModelFormat::Csv => to_csv(&model).into_bytes(),
        ModelFormat::Npz => to_npz(&model)?,
    };
    match &args.out {
        Some(p) => write_atomic(p, &bytes).with_context(|| format!("writing {}", p.display()))?,
        None => {
            use std::io::Write;
            std::io::stdout().write_all(&bytes)?;
        }
    }
    Ok(())
}

/// CSV: one block per matrix, headed `# A`, with a header row of column
/// names and the row name first on every line.
pub fn to_csv(m: &Lila3d) -> String {
    let ss = &m.ss;
    let mut s = format!("# LILA3D t_s={} p0_deg_s={} kind={:?} states={}\n", m.t_s, m.p0_deg_s, m.kind, ss.n_states())
        .to_lowercase();
    for (name, mat, rows, cols) in [
        ("A", &ss.a, &ss.states, &ss.states),
        ("B", &ss.b, &ss.states, &ss.inputs),
        ("C", &ss.c, &ss.outputs, &ss.states),
        ("D", &ss.d, &ss.outputs, &ss.inputs),
    ] {
        let _ = writeln!(s, "# {name}");
        let _ = writeln!(s, "row,{}", cols.join(","));
        for (i, r) in rows.iter().enumerate() {
            let vals: Vec<String> = (0..mat.ncols()).map(|j| format!("{:e}", mat[(i, j)])).collect();
            let _ = writeln!(s, "{r},{}", vals.join(","));
        }
    }
    s
}

/// NPZ with arrays a, b, c, d (float64, row-major) and t_s, p0_deg_s.
pub fn to_npz(m: &Lila3d) -> Result<Vec<u8>> {
    use ndarray::{arr0, Array2};
    let ss = &m.ss;
    let arr = |mat: &faer::Mat<f64>| Array2::from_shape_fn((mat.nrows(), mat.ncols()), |(i, j)| mat[(i, j)]);
    let mut cursor = std::io::Cursor::new(Vec::new());
    {
        let mut w = ndarray_npy::NpzWriter::new(&mut cursor);
        w.add_array("a", &arr(&ss.a))?;
        w.add_array("b", &arr(&ss.b))?;
        w.add_array("c", &arr(&ss.c))?;
        w.add_array("d", &arr(&ss.d))?;
        w.add_array("t_s", &arr0(m.t_s))?;
        w.add_array("p0_deg_s", &arr0(m.p0_deg_s))?;
        w.finish()?;
    }
    Ok(cursor.into_inner())
}

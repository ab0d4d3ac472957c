//! `synth mussv`, `synth mu-margin` and `synth mu`: µ of a matrix, the robust stability margin of
//! an LFT, and the launcher's robust stability margins for a gain table.

use std::fmt::Write as _;
use std::path::Path;

use analysis::branch_bound::{branch_and_bound, BranchBound, BranchBoundSettings};
use analysis::crossing::{lower_bound_of_system, CrossingError, CrossingSettings};
use analysis::mu::{mu_bounds, BlockStructure, MuSettings, MuStatus};
use analysis::plot::{panels, Format, LineSeries, Panel};
use analysis::robust_margin::{robust_stability_margin, robust_stability_margin_given_lower, RobustMargin};
use analysis::StateSpace;
use anyhow::{Context, Result};
use faer::{c64, Mat};
use models::Kind;
use serde::{Deserialize, Serialize};
use serde_json::json;
use synth::gains::GainSchedule;
use synth::robust::{brute_force_k_max_lft, CornerCheck, RobustModel, Uncertainty, WorstCaseCheck};

use crate::args::{Cli, MuArgs, MuMarginArgs, MussvArgs};
use crate::commands::{vehicle_and_trajectory, UsageError};
use crate::output::{announce, write_atomic, Staging};

fn usage(message: String, hint: &str) -> anyhow::Error {
    UsageError { message, hint: Some(hint.into()) }.into()
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| usage(format!("{}: cannot read: {e}", path.display()), "check the path"))?;
    serde_json::from_str(&text)
        .map_err(|e| usage(format!("{}: {e}", path.display()), "docs/cli.md gives the JSON schema of this command"))
}

/// A real matrix from JSON rows, checked rectangular and finite; `key` names it in errors.
fn matrix(rows: &[Vec<f64>], file: &Path, key: &str) -> Result<Mat<f64>> {
    let cols = rows.first().map_or(0, Vec::len);
    for (i, r) in rows.iter().enumerate() {
        if r.len() != cols {
            return Err(usage(
                format!("{}: key `{key}`: row {i} has {} entries, row 0 has {cols}", file.display(), r.len()),
                "every row of a matrix needs the same length",
            ));
        }
        if let Some((j, x)) = r.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(usage(
                format!("{}: key `{key}[{i}][{j}]`: {x} is not finite", file.display()),
                "give finite numbers",
            ));
        }
    }
    Ok(Mat::from_fn(rows.len(), cols, |i, j| rows[i][j]))
}

fn structure(blocks: &[[i64; 2]], file: &Path) -> Result<BlockStructure> {
    BlockStructure::from_mussv(blocks).map_err(|e| {
        usage(
            format!("{}: key `blocks`: {e}", file.display()),
            "blocks as MATLAB's mussv: [-n, 0] repeated real, [n, 0] repeated complex, [r, c] full complex",
        )
    })
}

fn status_name(s: &MuStatus) -> String {
    match s {
        MuStatus::Converged => "converged".into(),
        MuStatus::GapAboveTolerance { relative_gap } => format!("gap_above_tolerance ({relative_gap:.3e})"),
        MuStatus::SolverFailed { step, beta, status } => format!("solver_failed (step {step}, beta {beta}, {status})"),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MussvInput {
    m_re: Vec<Vec<f64>>,
    #[serde(default)]
    m_im: Option<Vec<Vec<f64>>>,
    blocks: Vec<[i64; 2]>,
}

pub fn run_mussv(_cli: &Cli, args: &MussvArgs) -> Result<()> {
    let input: MussvInput = read_json(&args.input)?;
    let re = matrix(&input.m_re, &args.input, "m_re")?;
    let im = match &input.m_im {
        Some(rows) => matrix(rows, &args.input, "m_im")?,
        None => Mat::zeros(re.nrows(), re.ncols()),
    };
    if (im.nrows(), im.ncols()) != (re.nrows(), re.ncols()) {
        return Err(usage(
            format!(
                "{}: key `m_im` is {}x{}, `m_re` {}x{}",
                args.input.display(),
                im.nrows(),
                im.ncols(),
                re.nrows(),
                re.ncols()
            ),
            "m_re and m_im are the real and imaginary parts of one matrix",
        ));
    }
    let blocks = structure(&input.blocks, &args.input)?;
    let m = Mat::from_fn(re.nrows(), re.ncols(), |i, j| c64::new(re[(i, j)], im[(i, j)]));
    let b = mu_bounds(m.as_ref(), &blocks, &MuSettings::default())
        .map_err(|e| usage(format!("{}: {e}", args.input.display()), "M must be Σ columns × Σ rows of the blocks"))?;
    let part = |m: &Mat<c64>, f: fn(&c64) -> f64| -> Vec<Vec<f64>> {
        (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| f(&m[(i, j)])).collect()).collect()
    };
    let out = json!({
        "upper": b.upper,
        "lower": b.lower,
        "delta_re": part(&b.delta, |z| z.re),
        "delta_im": part(&b.delta, |z| z.im),
        "d": part(&b.d, |z| z.re),
        "d_im": part(&b.d, |z| z.im),
        "g": part(&b.g, |z| z.re),
        "g_im": part(&b.g, |z| z.im),
        "status": status_name(&b.status),
    });
    emit(&serde_json::to_string_pretty(&out)?, args.out.as_deref())
}

fn emit(text: &str, out: Option<&Path>) -> Result<()> {
    match out {
        Some(p) => write_atomic(p, text.as_bytes()),
        None => {
            println!("{text}");
            Ok(())
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LftInput {
    a: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    c: Vec<Vec<f64>>,
    d: Vec<Vec<f64>>,
    blocks: Vec<[i64; 2]>,
}

fn margin_json(m: &RobustMargin, bb: Option<&BranchBound>) -> serde_json::Value {
    json!({
        "branch_and_bound": bb,
        "k_max_lower": m.k_max_lower,
        "k_max_upper": m.k_max_upper,
        "lower_bound_method": m.lower_bound_method,
        "k_max_lower_certified": m.k_max_lower_certified,
        "critical_frequency": m.critical_frequency_rad_s,
        "worst_delta": m.worst_delta,
        "grid_only": m.grid_only,
        "mu_curve": m.curve.iter().map(|p| [p.omega_rad_s, p.lower, p.upper]).collect::<Vec<_>>(),
    })
}

pub fn run_mu_margin(_cli: &Cli, args: &MuMarginArgs) -> Result<()> {
    let input: LftInput = read_json(&args.lft)?;
    let f = &args.lft;
    let (a, b, c, d) =
        (matrix(&input.a, f, "a")?, matrix(&input.b, f, "b")?, matrix(&input.c, f, "c")?, matrix(&input.d, f, "d")?);
    let sys = StateSpace::unnamed(a, b, c, d)
        .map_err(|e| usage(format!("{}: {e}", f.display()), "a is n×n, b n×m, c p×n, d p×m"))?;
    let blocks = structure(&input.blocks, f)?;
    let (outputs, inputs) = (sys.outputs.len(), sys.inputs.len());
    if !blocks.fits(outputs, inputs) {
        return Err(usage(
            format!(
                "{}: key `blocks`: Δ is {}×{}, so the system must have {} outputs and {} inputs; it has {outputs} and {inputs}",
                f.display(),
                blocks.delta_rows(),
                blocks.delta_cols(),
                blocks.delta_cols(),
                blocks.delta_rows()
            ),
            "M(s) = C (sI − A)⁻¹ B + D closes the loop with Δ: c and d have a row per column of Δ, b and d a column per row",
        ));
    }
    check_points(args.points)?;
    let mut margin = margin_of(&sys, &blocks, args.points).with_context(|| format!("{}", f.display()))?;
    let bb = refine_by_boxes(&sys, &blocks, &mut margin, args.boxes).with_context(|| format!("{}", f.display()))?;
    emit(&serde_json::to_string_pretty(&margin_json(&margin, bb.as_ref()))?, args.out.as_deref())
}

/// Most points of a `--brute` sweep (each an eigenvalue computation of the closed loop; 10⁸ of
/// them take minutes to hours): beyond it a typo, not a study.
const MAX_BRUTE_POINTS: f64 = 1e8;

/// `--brute N`: refused, rather than skipped, where the sweep cannot run as asked (more than
/// three uncertain parameters in these models, fewer than two points an axis, or a grid
/// beyond [`MAX_BRUTE_POINTS`]).
fn check_brute(brute: usize, unc: &Uncertainty, kind: Kind) -> Result<()> {
    if brute == 0 {
        return Ok(());
    }
    let count = unc.parameter_count(kind);
    if count > 3 {
        return Err(usage(
            format!("--brute {brute}: the sweep covers at most 3 parameters, these models have {count}"),
            "leave some out with --uncertain, e.g. --uncertain p0=10,t=5,cna=0.2",
        ));
    }
    if brute < 2 {
        return Err(usage(
            format!("--brute {brute}: a sweep needs at least 2 points per parameter"),
            "e.g. --brute 41",
        ));
    }
    let points = (brute as f64).powi(count as i32);
    if points > MAX_BRUTE_POINTS {
        return Err(usage(
            format!("--brute {brute}: {points:.3e} points over {count} parameters, more than {MAX_BRUTE_POINTS:.0e}"),
            "e.g. --brute 61 (61³ = 226,981 points)",
        ));
    }
    Ok(())
}

/// `--points`: the frequency grid needs two points at least (the margin would otherwise take
/// two where fewer were asked for).
fn check_points(points: usize) -> Result<()> {
    if points < 2 {
        return Err(usage(format!("--points {points}: the frequency grid needs at least 2"), "e.g. --points 30"));
    }
    Ok(())
}

/// k_max of an LFT. With a purely real Δ (every launcher model), µ's lower bound comes from the
/// parameter-space crossing (`analysis::crossing`), certified on M: far cheaper than the
/// Δ-space iteration and at least as tight (docs/mu.md); otherwise from the Δ-space iteration.
/// The result says which (`lower_bound_method`).
fn margin_of(sys: &StateSpace, blocks: &BlockStructure, points: usize) -> Result<RobustMargin> {
    let settings = MuSettings::default();
    match lower_bound_of_system(sys, blocks, &CrossingSettings::default()) {
        Ok(Some((known, _))) => Ok(robust_stability_margin_given_lower(sys, blocks, &settings, points, known)?),
        // no certified crossing within the search box, or a nominally unstable loop (which the
        // margin reports in its own terms)
        Ok(None) | Err(CrossingError::NominallyUnstable { .. }) => {
            Ok(robust_stability_margin(sys, blocks, &settings, points)?)
        }
        Err(e) => Err(e.into()),
    }
}

/// The branch and bound of `analysis::branch_bound` on a purely real Δ with a finite upper
/// bound, at most `boxes` boxes (0: not run). Its certified lower bound replaces the margin's
/// where it is higher, and a nearer destabilising point it finds replaces the upper bound (with
/// its worst case, Δ's diagonal).
fn refine_by_boxes(
    sys: &StateSpace,
    blocks: &BlockStructure,
    m: &mut RobustMargin,
    boxes: usize,
) -> Result<Option<BranchBound>> {
    if boxes == 0 {
        return Ok(None);
    }
    if !blocks.all_real() {
        return Err(usage(
            "--boxes: the branch and bound works in real parameter space, and Δ has a complex block".into(),
            "run without --boxes, or with repeated real blocks only ([-n, 0])",
        ));
    }
    if !m.k_max_upper.is_finite() {
        anyhow::bail!(
            "--boxes: no destabilising perturbation was found (k_max upper bound ∞), and the branch and bound \
             searches below one"
        );
    }
    let settings = BranchBoundSettings {
        max_boxes: boxes,
        known_stable: m.k_max_lower_certified.filter(|k| k.is_finite()).unwrap_or(0.0),
        ..BranchBoundSettings::default()
    };
    let bb = branch_and_bound(sys, blocks, m.k_max_upper, &settings)?;
    if bb.k_max_lower > m.k_max_lower_certified.unwrap_or(0.0) {
        m.k_max_lower_certified = Some(bb.k_max_lower);
    }
    if bb.k_max_lower >= m.k_max_lower {
        m.k_max_lower = bb.k_max_lower;
        m.grid_only = false;
    }
    if let (Some(worst), Some(w)) = (&bb.worst_delta, bb.worst_omega_rad_s) {
        m.k_max_upper = bb.k_max_upper;
        m.critical_frequency_rad_s = w;
        m.worst_delta =
            blocks.blocks().iter().zip(worst).flat_map(|(b, &v)| std::iter::repeat_n(v, b.rows())).collect();
    }
    Ok(Some(bb))
}

/// `--uncertain p0=10,t=5,cna=0.2,omega=-0.15,zeta=-0.2`: a size per parameter (± for p0, t and
/// cna; one-sided, as signed, for omega and zeta); a name left out is not uncertain.
pub fn parse_uncertainty(spec: &str) -> Result<Uncertainty> {
    let mut u = Uncertainty { p0_deg_s: None, t_s: None, cna: None, omega: None, zeta: None };
    for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (name, value) = item.split_once('=').ok_or_else(|| {
            usage(format!("--uncertain: `{item}` is not name=value"), "e.g. --uncertain cna=0.2,omega=-0.15")
        })?;
        let x: f64 = value.parse().ok().filter(|x: &f64| x.is_finite() && *x != 0.0).ok_or_else(|| {
            usage(format!("--uncertain: {name} = {value} is not a finite non-zero number"), "e.g. cna=0.2")
        })?;
        let one_sided = |x: f64| if x < 0.0 { (x, 0.0) } else { (0.0, x) };
        match name {
            "p0" => u.p0_deg_s = Some(x.abs()),
            "t" => u.t_s = Some(x.abs()),
            "cna" => u.cna = Some((-x.abs(), x.abs())),
            "omega" => u.omega = Some(one_sided(x)),
            "zeta" => u.zeta = Some(one_sided(x)),
            other => {
                return Err(usage(
                    format!("--uncertain: unknown parameter `{other}`"),
                    "the parameters are p0, t, cna, omega, zeta",
                ))
            }
        }
    }
    Ok(u)
}

#[derive(Serialize)]
struct ModelMargin {
    t_s: f64,
    p0_deg_s: f64,
    parameters: Vec<String>,
    blocks: Vec<[i64; 2]>,
    fit_error: f64,
    k_max_lower: f64,
    /// 1 / the balanced µ bound certified between grid points (Hamiltonian test); None if not.
    k_max_lower_certified: Option<f64>,
    k_max_upper: f64,
    /// Brute-force k_max of the fitted model over the grid of `--brute` points per axis.
    k_max_brute: Option<f64>,
    /// The same of the truncated LFT, the model the bounds are about (∞: no unstable point).
    k_max_brute_lft: Option<f64>,
    critical_frequency_rad_s: f64,
    /// Physical values of the worst-case parameters.
    worst_case: Vec<(String, f64)>,
    /// The largest real part of the poles at the worst case, of the LFT and of the fitted model
    /// (`RobustModel::check_worst_case`); None without a destabilising perturbation.
    worst_case_check: Option<WorstCaseCheck>,
    /// The true closed loop (re-trimmed, re-linearised, the gain law exact) at the 2^q corners
    /// of the box of size `k_max_lower`, which the bounds, being the fitted LFT's, say is stable:
    /// an unstable corner says the fit does not hold there (status). None without a margin.
    true_corners: Option<CornerCheck>,
    /// Where the k_max upper bound comes from (see `margin_of`).
    lower_bound_method: String,
    /// The branch and bound in parameter space (`--boxes`), when it ran: its own bounds and
    /// cost. Its lower bound holds at every frequency; where it is above the others it is the
    /// reported `k_max_lower` (and `k_max_lower_certified`), and its upper bound replaces
    /// `k_max_upper` when it found a nearer destabilising point.
    branch_and_bound: Option<BranchBound>,
    status: String,
    /// [ω (rad/s), µ lower, µ upper] on the frequency grid, for the figures of `synth report --mu`.
    mu_curve: Vec<[f64; 3]>,
}

/// One panel per model: the µ bounds against frequency (ω = 0 drawn at 1e-3 rad/s).
pub fn mu_panels(curves: &[(f64, f64, Vec<[f64; 3]>)]) -> Vec<Panel> {
    curves
        .iter()
        .map(|(t, p0, curve)| {
            let x: Vec<f64> = curve.iter().map(|p| p[0].max(1e-3).log10()).collect();
            Panel {
                title: format!("T = {t} s, P0 = {p0} deg/s"),
                x_label: "log10 ω (rad/s)".into(),
                y_label: "µ".into(),
                series: {
                    let mut s = vec![LineSeries {
                        label: "upper".into(),
                        x: x.clone(),
                        y: curve.iter().map(|p| p[2]).collect(),
                    }];
                    // The lower bound where one was computed (0 marks "not computed"): with the
                    // parameter-space crossing only at the crossing frequency, drawn as a short
                    // horizontal tick there.
                    let (mut lx, mut ly): (Vec<f64>, Vec<f64>) =
                        x.iter().zip(curve).filter(|(_, p)| p[1] > 0.0).map(|(x, p)| (*x, p[1])).unzip();
                    if lx.len() == 1 {
                        (lx, ly) = (vec![lx[0] - 0.03, lx[0] + 0.03], vec![ly[0]; 2]);
                    }
                    if !lx.is_empty() {
                        s.push(LineSeries { label: "lower".into(), x: lx, y: ly });
                    }
                    // Below the best lower bound the upper bound's descent stops at its first
                    // certified value under it (robust_margin): there the curve is a bound, not
                    // a minimum, and the line says where that starts.
                    let best = curve.iter().map(|p| p[1]).fold(0.0, f64::max);
                    if best > 0.0 && x.len() > 1 {
                        let ends = vec![x[0], x[x.len() - 1]];
                        s.push(LineSeries {
                            label: "best lower (upper not minimised below)".into(),
                            x: ends,
                            y: vec![best; 2],
                        });
                    }
                    s
                },
            }
        })
        .collect()
}

/// The content of `margins.json` (read back by `synth report --mu`).
fn margins_file(gains: &Path, kind: Kind, table: &[ModelMargin]) -> serde_json::Value {
    json!({ "gains": gains, "kind": kind, "models": table })
}

pub fn run_mu(cli: &Cli, args: &MuArgs) -> Result<()> {
    // Refused here, by the flag's name: further on a NaN P0 or T surfaces as an uncertain
    // parameter's empty range, a numerical failure (exit 1) that names neither the flag nor
    // the input.
    for (flag, values) in [("--t", &args.t_s), ("--p0", &args.p0_deg_s)] {
        if let Some(x) = values.iter().find(|x| !x.is_finite()) {
            return Err(usage(format!("{flag} {x}: every value must be a finite number"), "e.g. --t 15,55,95 --p0 20"));
        }
    }
    check_points(args.points)?;
    let unc = parse_uncertainty(&args.uncertain)?;
    if !(args.rank_tol.is_finite() && (0.0..1.0).contains(&args.rank_tol)) {
        return Err(usage(
            format!("--rank-tol {} is not a number in [0, 1)", args.rank_tol),
            "e.g. --rank-tol 1e-8 (the default is 1e-6)",
        ));
    }
    let gains = GainSchedule::from_file(&args.gains)?;
    let (vehicle, trajectory) = vehicle_and_trajectory(cli)?;
    let (t_min, t_max) = vehicle.time_range_s();
    if let Some(t) = args.t_s.iter().find(|t| !(t_min..=t_max).contains(*t)) {
        return Err(usage(
            format!("--t {t}: outside the vehicle data [{t_min}, {t_max}] s"),
            "give flight times within the vehicle data",
        ));
    }
    let kind = crate::commands::model_kind(args.flex, args.aeroelastic);
    check_brute(args.brute, &unc, kind)?;
    let mut stage = Staging::new(&args.out)?;
    let mut table = Vec::new();
    let mut curves = Vec::new();
    let mut progress = synth::progress::Progress::new("mu", args.t_s.len() * args.p0_deg_s.len());
    for &t in &args.t_s {
        for &p0 in &args.p0_deg_s {
            let rm = RobustModel::build(&vehicle, &trajectory, &gains, kind, t, p0, &unc)?;
            let fit_error = rm.fit_error(&vehicle, &trajectory, &gains, 4)?;
            let lft = rm.lft(args.rank_tol)?;
            let sys = lft.stability_system()?;
            let blocks = BlockStructure::from_mussv(&lft.mussv_blocks())?;
            let names: Vec<String> = rm.model.parameters.iter().map(|p| p.name.clone()).collect();
            let (k_max_brute, k_max_brute_lft) = if args.brute > 0 {
                let k = |r: Option<(f64, Vec<f64>)>| Some(r.map_or(f64::INFINITY, |(k, _)| k));
                (k(rm.brute_force_k_max(3.0, args.brute)), k(brute_force_k_max_lft(&lft, 3.0, args.brute)))
            } else {
                (None, None)
            };
            let entry = match margin_of(&sys, &blocks, args.points) {
                Ok(mut m) => {
                    // A failure of the branch and bound leaves the margin as it was and says so.
                    let (bb, status) = match refine_by_boxes(&sys, &blocks, &mut m, args.boxes) {
                        Ok(bb) => (bb, "ok".to_string()),
                        Err(e) => (None, format!("branch and bound: {e:#}")),
                    };
                    // Δ's diagonal → one δ per parameter (the first entry of its block).
                    let mut delta = vec![0.0; names.len()];
                    let mut at = 0;
                    for &(pi, size) in &lft.blocks {
                        delta[pi] = m.worst_delta.get(at).copied().unwrap_or(0.0);
                        at += size;
                    }
                    let worst_case =
                        rm.model.parameters.iter().zip(&delta).map(|(p, &d)| (p.name.clone(), p.value(d))).collect();
                    // The worst case on the fitted model: a crossing that the LFT's truncation
                    // made is said so (status), not passed off as the model's.
                    let (worst_case_check, status) = if !m.k_max_upper.is_finite() {
                        (None, status)
                    } else {
                        let checked = rm.check_worst_case(&lft, &delta).map(|mut c| {
                            match rm.true_abscissa(&vehicle, &trajectory, &gains, &delta) {
                                Ok(a) => c.abscissa_true_rad_s = Some(a),
                                Err(e) => c.true_unavailable = Some(e.to_string()),
                            }
                            c
                        });
                        match checked {
                            Ok(c) if !c.confirmed => (Some(c.clone()), format!(
                                "{status}; k_max upper not confirmed on the fitted model: its nearest pole at the worst case is {:.2e} rad/s from the axis (the LFT's {:.2e}), the crossing is the truncation's: rerun with a --rank-tol below {:e}",
                                -c.abscissa_fit_rad_s, -c.abscissa_lft_rad_s, args.rank_tol
                            )),
                            Ok(c) => (Some(c), status),
                            Err(e) => (None, format!("{status}; worst-case check on the fitted model failed: {e}")),
                        }
                    };
                    // The box the bounds call stable, at its corners on the true closed loop.
                    let (true_corners, status) = if m.k_max_lower.is_finite() && m.k_max_lower > 0.0 {
                        let c = rm.true_corners(&vehicle, &trajectory, &gains, m.k_max_lower);
                        // a crossing within the bounds' own resolution of the box's size is the
                        // boundary the bounds bracket, not a failure of the fit
                        let status = match (c.k_true, &c.worst_corner) {
                            (Some(k), corner) if k < (1.0 - 1e-3) * m.k_max_lower => format!(
                                "{status}; k_max lower not confirmed on the true closed loop: at the corner ({}) of the box of size {:.4} its largest real part is {:.2e} rad/s, a pole on the axis at {k:.4} times the box (the fitted model does not hold there)",
                                corner.iter().map(|d| format!("{d:+.4}")).collect::<Vec<_>>().join(", "),
                                m.k_max_lower,
                                c.abscissa_rad_s.unwrap_or(f64::NAN)
                            ),
                            _ => status,
                        };
                        (Some(c), status)
                    } else {
                        (None, status)
                    };
                    let mu_curve: Vec<[f64; 3]> = m.curve.iter().map(|p| [p.omega_rad_s, p.lower, p.upper]).collect();
                    curves.push((t, p0, mu_curve.clone()));
                    ModelMargin {
                        t_s: t,
                        p0_deg_s: p0,
                        parameters: names,
                        blocks: lft.mussv_blocks(),
                        fit_error,
                        k_max_lower: m.k_max_lower,
                        k_max_lower_certified: m.k_max_lower_certified,
                        k_max_upper: m.k_max_upper,
                        k_max_brute,
                        k_max_brute_lft,
                        critical_frequency_rad_s: m.critical_frequency_rad_s,
                        worst_case,
                        worst_case_check,
                        true_corners,
                        lower_bound_method: m.lower_bound_method.into(),
                        branch_and_bound: bb,
                        status,
                        mu_curve,
                    }
                }
                Err(e) => ModelMargin {
                    t_s: t,
                    p0_deg_s: p0,
                    parameters: names,
                    blocks: lft.mussv_blocks(),
                    fit_error,
                    k_max_lower: 0.0,
                    k_max_lower_certified: None,
                    k_max_upper: 0.0,
                    k_max_brute,
                    k_max_brute_lft,
                    critical_frequency_rad_s: f64::NAN,
                    worst_case: Vec::new(),
                    worst_case_check: None,
                    true_corners: None,
                    lower_bound_method: "none".into(),
                    branch_and_bound: None,
                    status: format!("{e:#}"),
                    mu_curve: Vec::new(),
                },
            };
            table.push(entry);
            progress.tick();
        }
    }
    table.sort_by(|a, b| a.k_max_lower.total_cmp(&b.k_max_lower));
    let mut md = format!(
        "# Robust stability margins of `{}` ({kind:?} models), worst first\n\nk_max: the factor by which the \
         parameter box can grow about its centre before a pole reaches the imaginary axis (≥ 1: the whole box \
         is stable). Lower bound from the µ upper bound on the frequency grid (or the certified one where it is \
         higher), upper bound from a destabilising perturbation. Certified: the lower bound from the \
         better of the balanced (D only) and the D-G µ bounds, shown by a Hamiltonian test to hold \
         between the grid's frequencies too, or from the branch and bound in parameter space (`--boxes`) where it \
         is higher.\n\n| T (s) | P0 (deg/s) | parameters | Δ blocks | fit error | k_max lower | k_max lower (certified) | k_max upper | brute force (fit, LFT) | branch and bound | ω crit (rad/s) | worst case | status |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        args.gains.display()
    );
    for m in &table {
        let mut worst: Vec<String> = m.worst_case.iter().map(|(n, v)| format!("{n} = {v:.4}")).collect();
        if let Some(c) = &m.worst_case_check {
            // the true closed loop there: on the axis when the fit and truncation hold
            worst.push(
                c.abscissa_true_rad_s
                    .map_or("true loop not computed".to_string(), |a| format!("true loop's largest Re {a:.1e} rad/s")),
            );
        }
        if let Some(c) = &m.true_corners {
            let top = c.abscissa_rad_s.map_or("not computed".to_string(), |a| format!("largest Re {a:.1e} rad/s"));
            worst.push(format!("true loop at the {}/{} corners of the lower bound's box: {top}", c.computed, c.of));
        }
        let blocks: Vec<String> = m.blocks.iter().map(|b| (-b[0]).to_string()).collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.1e} | {:.4} | {} | {:.4} | {} | {} | {:.4} | {} | {} |",
            m.t_s,
            m.p0_deg_s,
            m.parameters.join(", "),
            blocks.join("+"),
            m.fit_error,
            m.k_max_lower,
            m.k_max_lower_certified.map_or("not certified".to_string(), |k| format!("{k:.4}")),
            m.k_max_upper,
            match (m.k_max_brute, m.k_max_brute_lft) {
                (Some(a), Some(b)) => format!("{a:.4}, {b:.4}"),
                _ => "—".to_string(),
            },
            m.branch_and_bound.as_ref().map_or("—".to_string(), |b| format!(
                "[{:.4}, {:.4}], {} boxes, {:?}",
                b.k_max_lower, b.k_max_upper, b.boxes_examined, b.status
            )),
            m.critical_frequency_rad_s,
            worst.join(", "),
            m.status
        );
    }
    stage.write("margins.md", md.as_bytes())?;
    stage.write("margins.json", serde_json::to_string_pretty(&margins_file(&args.gains, kind, &table))?.as_bytes())?;
    let figure = mu_panels(&curves);
    if !figure.is_empty() {
        let cols = figure.len().min(3);
        let rows = figure.len().div_ceil(cols);
        for format in [Format::Png, Format::Svg] {
            let ext = if format == Format::Png { "png" } else { "svg" };
            let path = stage.path(&format!("mu.{ext}"));
            panels(&path, format, "µ of the uncertain closed loop", rows, cols, &figure)?;
        }
    }
    print!("{md}");
    announce(&stage.commit()?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What `synth mu` writes is what `synth report --mu` reads, non-finite values included.
    #[test]
    fn margins_file_reads_back_in_the_report() {
        let m = ModelMargin {
            t_s: 55.0,
            p0_deg_s: 20.0,
            parameters: vec!["cna".into(), "p0".into()],
            blocks: vec![[-2, 0], [-1, 0]],
            fit_error: 1e-7,
            k_max_lower: 1.25,
            k_max_lower_certified: Some(0.5),
            k_max_upper: f64::INFINITY,
            k_max_brute: None,
            k_max_brute_lft: None,
            critical_frequency_rad_s: f64::NAN,
            worst_case: vec![("cna".into(), 0.3)],
            worst_case_check: Some(WorstCaseCheck {
                abscissa_lft_rad_s: 0.0,
                abscissa_fit_rad_s: -0.5,
                confirmed: false,
                abscissa_true_rad_s: None,
                true_unavailable: Some("T outside the data".into()),
            }),
            true_corners: None,
            lower_bound_method: "parameter-space crossing".into(),
            branch_and_bound: None,
            status: "ok".into(),
            mu_curve: vec![[0.0, 0.1, 0.2], [1.0, 0.5, 0.8]],
        };
        let text = serde_json::to_string_pretty(&margins_file(Path::new("g.gains.toml"), Kind::Rigid, &[m])).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let r = synth::report::inputs::mu_from_value(Path::new("margins.json"), &v).unwrap();
        assert_eq!((r.gains.as_str(), r.kind.as_str()), ("g.gains.toml", "rigid"));
        assert_eq!(r.models.len(), 1);
        let back = &r.models[0];
        // every field the report reads, against what was written above
        let expected = synth::report::inputs::MuModel {
            t_s: 55.0,
            p0_deg_s: 20.0,
            parameters: vec!["cna".into(), "p0".into()],
            block_sizes: vec![2, 1],
            fit_error: Some(1e-7),
            k_max_lower: Some(1.25),
            k_max_upper: None, // infinite: written as null
            k_max_brute: None,
            critical_frequency_rad_s: None, // NaN: written as null
            worst_case: vec![("cna".to_string(), 0.3)],
            status: "ok".into(),
            mu_curve: vec![[0.0, 0.1, 0.2], [1.0, 0.5, 0.8]],
        };
        assert_eq!(back, &expected);
    }
}

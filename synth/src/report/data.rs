//! What a report says, gathered by `synth report` ([`ReportData`]), and the
//! document built from it ([`ReportData::document`]). Nothing here computes
//! anything about the system beyond picking extremes of the results given;
//! nothing here knows HTML or Markdown.

use analysis::disk_margin::{disk_gain_range, disk_phase_deg};
use analysis::margins::BendingMargin;

use super::document::{Block, Cell, Column, Document, Figure, Section, Table, Worst};
use super::inputs::{MuResults, ValidationResults};
use crate::closed_loop::ClosedLoopMetrics;
use crate::gains::{GainSchedule, ScheduleSource};
use crate::sim::campaign::{plant_name, structure_detail};
use crate::sim::RunStatus;

/// Loop-at-a-time margins at one actuator input, the other loop closed.
#[derive(Debug, Clone)]
pub struct LoopMargins {
    pub input: String,
    pub nominally_stable: bool,
    pub gm_lower_db: Option<f64>,
    pub gm_upper_db: Option<f64>,
    pub pm_deg: Option<f64>,
    pub delay_margin_s: Option<f64>,
    pub disk_alpha: f64,
    /// Flexible models only.
    pub bending: Vec<BendingMargin>,
}

/// The margins of one grid model.
#[derive(Debug, Clone)]
pub struct ModelMargins {
    pub t_s: f64,
    pub p0_deg_s: f64,
    pub loops: Vec<LoopMargins>,
    /// Symmetric multi-loop disk margin at the plant input (all loops at once).
    pub disk_alpha_input: f64,
    /// … and at the plant output.
    pub disk_alpha_output: f64,
}

/// Closed-loop poles of one grid model, [re, im] rad/s.
#[derive(Debug, Clone)]
pub struct ModelPoles {
    pub t_s: f64,
    pub p0_deg_s: f64,
    pub poles: Vec<[f64; 2]>,
}

/// The analysis of the gain table on the grid of one model kind.
#[derive(Debug, Clone)]
pub struct GridAnalysis {
    /// "rigid" or "flexible".
    pub kind: String,
    pub poles: Vec<ModelPoles>,
    pub pole_map: Figure,
    pub margins: Vec<ModelMargins>,
}

/// A `--mu` file and the figure drawn from its µ curves.
#[derive(Debug, Clone)]
pub struct MuSupplied {
    pub file: String,
    pub results: MuResults,
    /// None when the file holds no µ curve.
    pub figure: Option<Figure>,
}

/// A `--validation` file.
#[derive(Debug, Clone)]
pub struct ValidationSupplied {
    pub file: String,
    pub results: ValidationResults,
}

/// Everything a report shows.
#[derive(Debug, Clone)]
pub struct ReportData {
    pub gains_file: String,
    pub gains: GainSchedule,
    pub generated_utc: String,
    pub tool_version: String,
    /// The command that made the report, to reproduce it.
    pub command_line: String,
    pub grid_t_s: Vec<f64>,
    pub grid_p0_deg_s: Vec<f64>,
    pub rigid: GridAnalysis,
    pub flexible: Option<GridAnalysis>,
    pub steps: Vec<ClosedLoopMetrics>,
    pub step_figure: Figure,
    pub mu: Option<MuSupplied>,
    pub validation: Option<ValidationSupplied>,
}

fn list(xs: &[f64]) -> String {
    xs.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(", ")
}

fn complex(z: [f64; 2]) -> String {
    if z[1] == 0.0 {
        format!("{:.4}", z[0])
    } else {
        format!("{:.4}{:+.4}j", z[0], z[1])
    }
}

/// A clamp bound: an open side is shown as ∞, not as a missing value.
fn bound_cell(x: f64) -> Cell {
    match x {
        f64::INFINITY => Cell::text("+∞"),
        f64::NEG_INFINITY => Cell::text("−∞"),
        x => Cell::number(Some(x), 3),
    }
}

fn yes_alarm(ok: bool, yes: &str, no: &str) -> Cell {
    if ok {
        Cell::text(yes)
    } else {
        Cell::alarm(no)
    }
}

/// Largest distance from an assigned eigenvalue to the nearest achieved one,
/// relative to the assigned eigenvalue's modulus.
fn assignment_error(assigned: &[[f64; 2]], achieved: &[[f64; 2]]) -> Option<f64> {
    if achieved.is_empty() {
        return None;
    }
    assigned
        .iter()
        .map(|a| {
            let d = achieved.iter().map(|b| (a[0] - b[0]).hypot(a[1] - b[1])).fold(f64::INFINITY, f64::min);
            d / a[0].hypot(a[1]).max(f64::MIN_POSITIVE)
        })
        .reduce(f64::max)
}

impl ReportData {
    /// The report's document: seven sections, none empty.
    pub fn document(&self) -> Document {
        let g = &self.gains;
        let n_models = self.grid_t_s.len() * self.grid_p0_deg_s.len();
        Document {
            title: format!("Margin analysis report: gain table {}", g.name),
            byline: vec![
                format!("Gain table: {}", self.gains_file),
                format!(
                    "Grid: {n_models} models, T = {} s × P0 = {} deg/s ({})",
                    list(&self.grid_t_s),
                    list(&self.grid_p0_deg_s),
                    if self.flexible.is_some() { "rigid and flexible" } else { "rigid" }
                ),
                format!("Made {} by synth {}", self.generated_utc, self.tool_version),
            ],
            sections: vec![
                self.summary(),
                self.pole_section(),
                self.step_section(),
                self.margin_section(),
                self.bending_section(),
                self.mu_section(),
                self.validation_section(),
            ],
        }
    }

    fn summary(&self) -> Section {
        let g = &self.gains;
        let mut b = vec![Block::Paragraph(format!(
            "Gain table “{}”: u = K(δ) y with K(δ) = K0 + Σ δi Ki (Eq. 4-35, 4-41, 4-43 of AIAA 2008-6701), \
             {} inputs [{}] and {} measurements [{}]. Every analysis below puts the table's roll-off filter \
             (if any) ahead of the plant, as the flight software does.",
            g.name,
            g.inputs.len(),
            g.inputs.join(", "),
            g.measurements.len(),
            g.measurements.join(", ")
        ))];
        let p = &g.provenance;
        b.push(Block::Table(Table {
            caption: "Provenance of the gain table".into(),
            columns: vec![Column::plain("item"), Column::plain("value")],
            rows: [
                ("tool", format!("{} {}", p.tool, p.tool_version)),
                ("designed (UTC)", p.created_utc.clone()),
                ("design file", p.design_file.clone()),
                ("design file hash", p.design_hash.clone()),
                ("vehicle", p.vehicle.clone()),
                ("vehicle hash", p.vehicle_hash.clone()),
                ("schema version", g.schema_version.to_string()),
                ("convention", g.convention.clone()),
            ]
            .into_iter()
            .map(|(k, v)| vec![Cell::text(k), Cell::text(v)])
            .collect(),
        }));
        b.push(Block::Subheading("Treated models and assigned eigenvalues".into()));
        if g.treated.is_empty() {
            b.push(Block::Paragraph("The gain table lists no treated models (no assignment record).".into()));
        } else {
            b.push(Block::Table(Table {
                caption: "Models the design treated: eigenvalues wanted and achieved (rad/s)".into(),
                columns: vec![
                    Column::plain("T (s)"),
                    Column::plain("P0 (deg/s)"),
                    Column::plain("assigned"),
                    Column::plain("achieved"),
                    Column::worst("max relative error", Worst::Largest),
                ],
                rows: g
                    .treated
                    .iter()
                    .map(|t| {
                        let fmt = |zs: &[[f64; 2]]| zs.iter().map(|z| complex(*z)).collect::<Vec<_>>().join(", ");
                        vec![
                            Cell::number(Some(t.t_s), 1),
                            Cell::number(Some(t.p0_deg_s), 1),
                            Cell::text(fmt(&t.assigned)),
                            Cell::text(fmt(&t.achieved)),
                            assignment_error(&t.assigned, &t.achieved)
                                .map_or(Cell::text("—"), |e| Cell::scientific(e, 1)),
                        ]
                    })
                    .collect(),
            }));
        }
        b.push(Block::Subheading("Gain matrices".into()));
        let names: Vec<String> = std::iter::once("K0 (constant term)".to_string())
            .chain(g.schedule.iter().enumerate().map(|(i, v)| format!("K{} (multiplies δ = {})", i + 1, v.name)))
            .collect();
        for (name, k) in names.iter().zip(std::iter::once(&g.k0).chain(g.terms())) {
            let mut columns = vec![Column::plain("input \\ measurement")];
            columns.extend(g.measurements.iter().map(|m| Column::plain(m)));
            b.push(Block::Table(Table {
                caption: name.clone(),
                columns,
                rows: k
                    .iter()
                    .zip(&g.inputs)
                    .map(|(row, input)| {
                        std::iter::once(Cell::text(input)).chain(row.iter().map(|x| Cell::scientific(*x, 4))).collect()
                    })
                    .collect(),
            }));
        }
        b.push(Block::Subheading("Scheduling normalisations".into()));
        if g.schedule.is_empty() {
            b.push(Block::Paragraph("None: K = K0 at every flight time and roll rate.".into()));
        } else {
            b.push(Block::Paragraph("δ = clamp((x − offset) / scale, lo, hi), x the roll rate P0 (deg/s, or its absolute value) or the flight time T (s).".into()));
            b.push(Block::Table(Table {
                caption: "Scheduling variables".into(),
                columns: ["δ", "x", "offset", "scale", "lo", "hi"].iter().map(|h| Column::plain(h)).collect(),
                rows: g
                    .schedule
                    .iter()
                    .map(|v| {
                        let x = match (v.source, v.abs) {
                            (ScheduleSource::P0DegS, true) => "|P0| (deg/s)",
                            (ScheduleSource::P0DegS, false) => "P0 (deg/s)",
                            (ScheduleSource::TS, true) => "|T| (s)",
                            (ScheduleSource::TS, false) => "T (s)",
                        };
                        vec![
                            Cell::text(&v.name),
                            Cell::text(x),
                            Cell::number(Some(v.offset), 3),
                            Cell::number(Some(v.scale), 3),
                            bound_cell(v.lo),
                            bound_cell(v.hi),
                        ]
                    })
                    .collect(),
            }));
        }
        b.push(Block::Subheading("Roll-off filter".into()));
        b.push(Block::Paragraph(match &g.rolloff {
            Some(r) => format!(
                "ω²/(s² + 2ζωs + ω²) on each commanded deflection (Figure 4-3), ω = {} rad/s, ζ = {}.",
                r.omega_rad_s, r.damping_ratio
            ),
            None => "None: the commanded deflections go to the actuators unfiltered.".into(),
        }));
        b.push(Block::Subheading("How this report was made".into()));
        b.push(Block::Command(self.command_line.clone()));
        Section { id: "summary".into(), heading: "Design summary".into(), blocks: b }
    }

    fn pole_section(&self) -> Section {
        let mut b = vec![Block::Paragraph(
            "Closed-loop poles A + B K(δ) C of every grid model, one colour per roll rate, all flight times overlaid."
                .into(),
        )];
        for grid in std::iter::once(&self.rigid).chain(&self.flexible) {
            b.push(Block::Subheading(format!("{} models", capitalised(&grid.kind))));
            b.push(pole_summary(&grid.poles));
            b.push(Block::Figure(grid.pole_map.clone()));
        }
        if self.flexible.is_none() {
            b.push(Block::Paragraph(
                "Rigid models only: the report was made without --flex (add it for the flexible models).".into(),
            ));
        }
        Section { id: "poles".into(), heading: "Closed-loop pole maps".into(), blocks: b }
    }

    fn step_section(&self) -> Section {
        let spec = crate::design_file::Spec::default();
        let failing = self.steps.iter().filter(|m| !m.meets_spec).count();
        let b = vec![
            Block::Paragraph(format!(
                "θ and ψ for unit θ and ψ commands on the rigid models (the paper's Figures 4-7 to 4-18), judged \
                 against the default specification: settling within {} s to ±{} %, overshoot ≤ {} %, \
                 cross-coupling ≤ {}, damping ≥ {}. {} of {} models meet it.",
                spec.settling_s,
                spec.settling_band * 100.0,
                spec.overshoot_pct,
                spec.coupling,
                spec.min_damping,
                self.steps.len() - failing,
                self.steps.len()
            )),
            Block::Figure(self.step_figure.clone()),
            Block::Table(Table {
                caption: "Step-response metrics of every grid model".into(),
                columns: vec![
                    Column::plain("T (s)"),
                    Column::plain("P0 (deg/s)"),
                    Column::plain("stable"),
                    Column::worst("max Re (rad/s)", Worst::Largest),
                    Column::worst("min ζ", Worst::Smallest),
                    Column::worst("θ settling (s)", Worst::Largest),
                    Column::worst("θ overshoot (%)", Worst::Largest),
                    Column::worst("ψ settling (s)", Worst::Largest),
                    Column::worst("ψ overshoot (%)", Worst::Largest),
                    Column::worst("θ→ψ", Worst::Largest),
                    Column::worst("ψ→θ", Worst::Largest),
                    Column::plain("specification"),
                ],
                rows: self
                    .steps
                    .iter()
                    .map(|m| {
                        let settling =
                            |s: Option<f64>| s.map_or(Cell::alarm("not settled"), |v| Cell::number(Some(v), 2));
                        vec![
                            Cell::number(Some(m.t_s), 1),
                            Cell::number(Some(m.p0_deg_s), 1),
                            yes_alarm(m.stable, "yes", "no"),
                            Cell::number(Some(m.max_real), 4),
                            Cell::number(Some(m.min_damping), 3),
                            settling(m.theta.settling_time_s),
                            Cell::number(Some(m.theta.overshoot_pct), 1),
                            settling(m.psi.settling_time_s),
                            Cell::number(Some(m.psi.overshoot_pct), 1),
                            Cell::number(Some(m.coupling_theta_to_psi), 3),
                            Cell::number(Some(m.coupling_psi_to_theta), 3),
                            yes_alarm(m.meets_spec, "met", "not met"),
                        ]
                    })
                    .collect(),
            }),
        ];
        Section { id: "steps".into(), heading: "Step responses".into(), blocks: b }
    }

    fn margin_section(&self) -> Section {
        let mut b = vec![Block::Paragraph(
            "Loop at a time at each actuator input with the other loop closed: the lower gain margin (the \
             aerodynamically unstable vehicle is conditionally stable: the largest gain reduction, dB, ≤ 0), the \
             upper gain margin, the phase margin of smallest magnitude over the crossovers, the delay margin and \
             the loop's symmetric disk margin α; then the multi-loop symmetric disk margins at the plant input and \
             output (all loops varying at once; Seiler, Packard and Gahinet 2020). 2,000 frequencies from 1e-3 to \
             1e3 rad/s. Worst case: the largest lower margin (nearest 0 dB), the phase margin nearest 0, the \
             smallest of every other column; — marks a margin that does not exist."
                .into(),
        )];
        for grid in std::iter::once(&self.rigid).chain(&self.flexible) {
            b.push(Block::Subheading(format!("{} models", capitalised(&grid.kind))));
            let unstable: Vec<String> = grid
                .margins
                .iter()
                .filter(|m| m.loops.iter().any(|l| !l.nominally_stable))
                .map(|m| format!("({} s, {} deg/s)", m.t_s, m.p0_deg_s))
                .collect();
            if !unstable.is_empty() {
                b.push(Block::Notice(format!(
                    "{} of {} models are unstable in closed loop and have no margins: {}.",
                    unstable.len(),
                    grid.margins.len(),
                    unstable.join(", ")
                )));
            }
            if let Some(w) = grid
                .margins
                .iter()
                .filter(|m| m.disk_alpha_input > 0.0)
                .min_by(|a, c| a.disk_alpha_input.total_cmp(&c.disk_alpha_input))
            {
                let (lo, hi) = disk_gain_range(w.disk_alpha_input);
                b.push(Block::Paragraph(format!(
                    "Smallest multi-loop input disk margin: α = {:.3} at T = {} s, P0 = {} deg/s: both loops tolerate \
                     simultaneous independent gain changes within [{:.2}, {:.2}] dB or phase changes within ±{:.1} deg.",
                    w.disk_alpha_input,
                    w.t_s,
                    w.p0_deg_s,
                    20.0 * lo.log10(),
                    20.0 * hi.log10(),
                    disk_phase_deg(w.disk_alpha_input)
                )));
            }
            b.push(Block::Table(margin_table(grid)));
        }
        Section { id: "margins".into(), heading: "Stability margins".into(), blocks: b }
    }

    fn bending_section(&self) -> Section {
        let b = match &self.flexible {
            None => vec![
                Block::Notice(
                    "No bending-mode margins: the report was made on the rigid models only. Add --flex to analyse \
                     the flexible models (actuators and bending modes):"
                        .into(),
                ),
                Block::Command(format!("synth report --gains {} --flex", self.gains_file)),
            ],
            Some(grid) => {
                let rows: Vec<Vec<Cell>> = grid
                    .margins
                    .iter()
                    .flat_map(|m| m.loops.iter().map(move |l| (m, l)))
                    .flat_map(|(m, l)| {
                        l.bending.iter().map(move |bm| {
                            vec![
                                Cell::number(Some(m.t_s), 1),
                                Cell::number(Some(m.p0_deg_s), 1),
                                Cell::text(&l.input),
                                Cell::number(Some(bm.mode_omega_rad_s), 1),
                                Cell::number(Some(bm.peak_db), 1),
                                Cell::text(bm.stabilisation()),
                                Cell::number(bm.attenuation_db, 1),
                                Cell::number(bm.phase_margin_deg, 1),
                            ]
                        })
                    })
                    .collect();
                if rows.is_empty() {
                    vec![Block::Notice(
                        "The flexible models returned no bending-mode margin (the vehicle has no bending mode).".into(),
                    )]
                } else {
                    vec![
                        Block::Paragraph(
                            "For each bending mode, in each loop: the peak of |L| over ±20 % of the mode's frequency; \
                             a mode whose peak is below 0 dB is gain-stabilised (its attenuation margin is −peak), \
                             otherwise it is phase-stabilised (its phase margin at the crossovers inside the band); \
                             with |L| above 0 dB across the whole band it is neither there (\"above 0 dB across \
                             ±20 %\": no in-band margin; the margin table says whether the loop is stable)."
                                .into(),
                        ),
                        Block::Table(Table {
                            caption: "Bending-mode stabilisation margins (flexible models)".into(),
                            columns: vec![
                                Column::plain("T (s)"),
                                Column::plain("P0 (deg/s)"),
                                Column::plain("loop"),
                                Column::plain("mode (rad/s)"),
                                // no worst case: a large peak is what phase stabilisation is made of
                                Column::plain("peak |L| (dB)"),
                                Column::plain("stabilised by"),
                                Column::worst("attenuation (dB)", Worst::Smallest),
                                Column::worst("phase margin (deg)", Worst::SmallestMagnitude),
                            ],
                            rows,
                        }),
                    ]
                }
            }
        };
        Section { id: "bending".into(), heading: "Bending-mode stabilisation margins".into(), blocks: b }
    }

    fn mu_section(&self) -> Section {
        let b = match &self.mu {
            None => vec![
                Block::Notice(
                    "No µ analysis was supplied. µ takes about 2 minutes per model, too slow to run inside the \
                     report by default: run it, then give its margins.json to the report with --mu:"
                        .into(),
                ),
                Block::Command(format!(
                    "synth mu --gains {g} --out out/mu\nsynth report --gains {g} --mu out/mu/margins.json",
                    g = self.gains_file
                )),
            ],
            Some(mu) => {
                let r = &mu.results;
                let mut b = vec![Block::Paragraph(format!(
                    "From {} (synth mu on gain table {}, {} models). k_max: the factor by which the parameter box can \
                     grow about its centre before a pole reaches the imaginary axis (≥ 1: the whole box is robustly \
                     stable); its lower bound comes from the µ upper bound on the frequency grid, its upper bound from \
                     a destabilising perturbation.",
                    mu.file, r.gains, r.kind
                ))];
                if !same_file_name(&r.gains, &self.gains_file) {
                    b.push(Block::Notice(format!(
                        "The µ file was computed for the gain table {}, not {}.",
                        r.gains, self.gains_file
                    )));
                }
                match &mu.figure {
                    Some(f) => b.push(Block::Figure(f.clone())),
                    None => b.push(Block::Paragraph(
                        "The file holds no µ curve (written by an older synth): the table only.".into(),
                    )),
                }
                b.push(Block::Table(Table {
                    caption: "Robust stability margins".into(),
                    columns: vec![
                        Column::plain("T (s)"),
                        Column::plain("P0 (deg/s)"),
                        Column::plain("parameters"),
                        Column::plain("Δ blocks"),
                        Column::worst("fit error", Worst::Largest),
                        Column::worst("k_max lower", Worst::Smallest),
                        Column::worst("k_max upper", Worst::Smallest),
                        Column::worst("brute force", Worst::Smallest),
                        Column::plain("ω crit (rad/s)"),
                        Column::plain("worst case"),
                        Column::plain("status"),
                    ],
                    rows: r
                        .models
                        .iter()
                        .map(|m| {
                            let worst: Vec<String> =
                                m.worst_case.iter().map(|(n, v)| format!("{n} = {v:.4}")).collect();
                            vec![
                                Cell::number(Some(m.t_s), 1),
                                Cell::number(Some(m.p0_deg_s), 1),
                                Cell::text(m.parameters.join(", ")),
                                Cell::text(m.block_sizes.iter().map(i64::to_string).collect::<Vec<_>>().join("+")),
                                m.fit_error.map_or(Cell::text("—"), |e| Cell::scientific(e, 1)),
                                Cell::number(m.k_max_lower, 4),
                                Cell::number(m.k_max_upper, 4),
                                Cell::number(m.k_max_brute, 4),
                                Cell::number(m.critical_frequency_rad_s, 4),
                                Cell::text(worst.join(", ")),
                                if m.status == "ok" { Cell::text("ok") } else { Cell::alarm(&m.status) },
                            ]
                        })
                        .collect(),
                }));
                b
            }
        };
        Section { id: "mu".into(), heading: "Robust stability (µ)".into(), blocks: b }
    }

    fn validation_section(&self) -> Section {
        let b = match &self.validation {
            None => vec![
                Block::Notice(
                    "No validation run was supplied. Fly the runs of Table 5-1 in the multibody simulator, then give \
                     their metrics.json to the report with --validation:"
                        .into(),
                ),
                Block::Command(format!(
                    "synth validate --gains {g} --all --out out/validate\nsynth report --gains {g} --validation out/validate/metrics.json",
                    g = self.gains_file
                )),
            ],
            Some(v) => {
                let r = &v.results;
                let failed = r.runs.iter().filter(|x| x.status != RunStatus::Ok).count();
                let mut b = vec![Block::Paragraph(format!(
                    "From {}: {} autopilot in the {} launcher ({}), flight software at {} Hz, from {} s to {} s \
                     of flight; the indexes are those of Eq. 5-1 (1: the reference).",
                    v.file,
                    r.autopilot,
                    plant_name(r.rigid, r.modal),
                    structure_detail(r.modes_per_plane.map(|n| n as usize), r.segments as usize),
                    r.rate_hz,
                    r.t_start_s,
                    r.t_end_s
                ))];
                if failed > 0 {
                    b.push(Block::Notice(format!("{failed} of {} runs failed.", r.runs.len())));
                }
                b.push(Block::Table(Table {
                    caption: "Validation metrics".into(),
                    columns: vec![
                        Column::plain("run"),
                        Column::plain("scenario"),
                        Column::plain("status"),
                        Column::worst("max TVC (deg)", Worst::Largest),
                        Column::worst("consumption (deg s)", Worst::Largest),
                        Column::worst("max angular error (deg)", Worst::Largest),
                        Column::worst("final angular error (deg)", Worst::Largest),
                        Column::worst("final trajectory error (m)", Worst::Largest),
                        Column::worst("max q·α (kPa deg)", Worst::Largest),
                        Column::worst("consumption index", Worst::Largest),
                        Column::worst("inaccuracy index", Worst::Largest),
                    ],
                    rows: r
                        .runs
                        .iter()
                        .map(|x| {
                            let mut row = vec![Cell::text(x.scenario.to_string()), Cell::text(&x.name)];
                            row.push(match &x.status {
                                RunStatus::Ok if x.figures_of_merit.is_some() => Cell::text("ok"),
                                RunStatus::Ok => Cell::alarm("no samples"),
                                RunStatus::Failed { t_s, reason } => Cell::alarm(format!("failed at {t_s:.2} s: {reason}")),
                            });
                            let f = x.figures_of_merit.as_ref();
                            row.push(Cell::number(f.map(|f| f.max_deflection_deg), 3));
                            row.push(Cell::number(f.map(|f| f.consumption_deg_s), 2));
                            row.push(Cell::number(f.map(|f| f.max_angular_error_deg), 3));
                            row.push(Cell::number(f.map(|f| f.final_angular_error_deg), 4));
                            row.push(Cell::number(f.map(|f| f.final_trajectory_error_m), 1));
                            row.push(Cell::number(f.map(|f| f.max_qalpha_kpa_deg), 2));
                            row.push(Cell::number(x.indexes.map(|i| i.consumption), 3));
                            row.push(Cell::number(x.indexes.map(|i| i.inaccuracy), 3));
                            row
                        })
                        .collect(),
                }));
                b
            }
        };
        Section { id: "validation".into(), heading: "Validation runs".into(), blocks: b }
    }
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next().map_or(String::new(), |f| f.to_uppercase().chain(c).collect())
}

/// Whether two paths name the same file name (the µ file records the path as given then).
fn same_file_name(a: &str, b: &str) -> bool {
    let name = |p: &str| std::path::Path::new(p).file_name().map(|n| n.to_os_string());
    name(a) == name(b)
}

/// The margin table of one grid, in grid order.
fn margin_table(grid: &GridAnalysis) -> Table {
    Table {
        caption: format!("Stability margins of every {} grid model", grid.kind),
        columns: vec![
            Column::plain("T (s)"),
            Column::plain("P0 (deg/s)"),
            Column::plain("loop"),
            Column::plain("closed loop"),
            Column::worst("GM lower (dB)", Worst::Largest),
            Column::worst("GM upper (dB)", Worst::Smallest),
            Column::worst("PM (deg)", Worst::SmallestMagnitude),
            Column::worst("delay margin (s)", Worst::Smallest),
            Column::worst("disk α", Worst::Smallest),
            Column::worst("multi-loop disk α, input", Worst::Smallest),
            Column::worst("multi-loop disk α, output", Worst::Smallest),
        ],
        rows: grid
            .margins
            .iter()
            .flat_map(|m| {
                m.loops.iter().map(move |l| {
                    vec![
                        Cell::number(Some(m.t_s), 1),
                        Cell::number(Some(m.p0_deg_s), 1),
                        Cell::text(&l.input),
                        yes_alarm(l.nominally_stable, "stable", "unstable"),
                        Cell::number(l.gm_lower_db, 2),
                        Cell::number(l.gm_upper_db, 2),
                        Cell::number(l.pm_deg, 1),
                        Cell::number(l.delay_margin_s, 3),
                        Cell::number(Some(l.disk_alpha), 3),
                        Cell::number(Some(m.disk_alpha_input), 3),
                        Cell::number(Some(m.disk_alpha_output), 3),
                    ]
                })
            })
            .collect(),
    }
}

/// A sentence on the poles of a grid: how many models are stable, the largest real part and where.
fn pole_summary(models: &[ModelPoles]) -> Block {
    let worst = models
        .iter()
        .filter_map(|m| m.poles.iter().map(|z| z[0]).reduce(f64::max).map(|re| (re, m)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let unstable = models.iter().filter(|m| m.poles.iter().any(|z| z[0] >= 0.0)).count();
    match worst {
        Some((re, m)) => {
            let text = format!(
                "{} of {} models stable; the largest real part is {:.4} rad/s, at T = {} s, P0 = {} deg/s.",
                models.len() - unstable,
                models.len(),
                re,
                m.t_s,
                m.p0_deg_s
            );
            if unstable > 0 {
                Block::Notice(text)
            } else {
                Block::Paragraph(text)
            }
        }
        None => Block::Notice("No closed-loop pole was computed.".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignment_error_is_relative_to_the_nearest_achieved_eigenvalue() {
        let assigned = [[-1.0, 1.0], [-1.0, -1.0], [-6.0, 0.0]];
        // the second achieved pair is off by 1e-3 in its real part; order does not matter
        let achieved = [[-6.0, 0.0], [-1.001, -1.0], [-1.0, 1.0]];
        let e = assignment_error(&assigned, &achieved).unwrap();
        assert!((e - 1e-3 / 2f64.sqrt()).abs() < 1e-12, "{e}");
        assert_eq!(assignment_error(&assigned, &[]), None);
    }

    #[test]
    fn an_open_clamp_side_reads_as_infinity() {
        assert_eq!(bound_cell(f64::NEG_INFINITY).text, "−∞");
        assert_eq!(bound_cell(f64::INFINITY).text, "+∞");
        assert_eq!(bound_cell(-1.0).text, "-1.000");
    }

    #[test]
    fn pole_summary_names_the_rightmost_pole_and_flags_instability() {
        let m = |t_s: f64, re: f64| ModelPoles { t_s, p0_deg_s: 20.0, poles: vec![[re, 0.0], [-3.0, 1.0]] };
        match pole_summary(&[m(15.0, -0.5), m(55.0, -0.1), m(95.0, -0.7)]) {
            Block::Paragraph(t) => {
                assert!(t.starts_with("3 of 3 models stable") && t.contains("-0.1000 rad/s, at T = 55 s"))
            }
            b => panic!("{b:?}"),
        }
        match pole_summary(&[m(15.0, -0.5), m(55.0, 0.2)]) {
            Block::Notice(t) => assert!(t.starts_with("1 of 2 models stable") && t.contains("T = 55 s"), "{t}"),
            b => panic!("{b:?}"),
        }
    }
}

//! The data of the Inaccuracy-versus-Consumption map (paper Figure 5-2):
//! per autopilot one series, per flown run one point (Consumption,
//! Inaccuracy) of Eq. 5-1 labelled with the run number. A failed run has no
//! indexes and so no point; the series lists it apart.

use analysis::plot::{LabelledPoint, ScatterSeries};
use serde::Serialize;

use super::campaign::RunRecord;

/// One autopilot's points.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IvcSeries {
    pub autopilot: String,
    /// (run, Consumption, Inaccuracy) of every run that flew to the end.
    pub points: Vec<IvcPoint>,
    /// Runs without a point (failed).
    pub failed_runs: Vec<u32>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IvcPoint {
    pub run: u32,
    pub consumption: f64,
    pub inaccuracy: f64,
}

pub fn ivc_series(autopilot: &str, records: &[RunRecord]) -> IvcSeries {
    let mut s = IvcSeries { autopilot: autopilot.into(), points: Vec::new(), failed_runs: Vec::new() };
    for r in records {
        match &r.indexes {
            Some(i) => {
                s.points.push(IvcPoint { run: r.scenario, consumption: i.consumption, inaccuracy: i.inaccuracy })
            }
            None => s.failed_runs.push(r.scenario),
        }
    }
    s
}

impl IvcSeries {
    /// The series as the scatter plot draws it (legend: the autopilot in
    /// capitals, and the failed runs if any).
    pub fn scatter(&self) -> ScatterSeries {
        let name = self.autopilot.to_uppercase();
        let label = if self.failed_runs.is_empty() {
            name
        } else {
            let runs: Vec<String> = self.failed_runs.iter().map(u32::to_string).collect();
            format!("{name} (failed: {})", runs.join(","))
        };
        ScatterSeries {
            label,
            points: self
                .points
                .iter()
                .map(|p| LabelledPoint { x: p.consumption, y: p.inaccuracy, label: p.run.to_string() })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{figures_of_merit, indexes, IndexReferences, RunStatus, Sample};

    fn record(id: u32, status: RunStatus, history: Vec<Sample>) -> RunRecord {
        let f = figures_of_merit(&history).filter(|_| status == RunStatus::Ok);
        RunRecord {
            scenario: id,
            name: format!("run {id}"),
            status,
            figures_of_merit: f,
            indexes: f.map(|f| indexes(&f, &IndexReferences::default())),
            history,
        }
    }

    /// Each point is the record's indexes (Eq. 5-1 of its figures of
    /// merit), labelled with its run; a failed run has no point.
    #[test]
    fn sim_ivc_points_are_the_indexes_of_the_records() {
        let h = |e: f64, d: f64| {
            vec![
                Sample { theta_err_deg: e, delta_deg: d, ..Sample::default() },
                Sample { t_s: 1.0, psi_err_deg: e / 2.0, consumption_deg_s: 3.0 * d, ..Sample::default() },
            ]
        };
        let records = vec![
            record(0, RunStatus::Ok, h(0.4, 2.0)),
            record(4, RunStatus::Ok, h(1.2, 1.5)),
            record(7, RunStatus::Failed { t_s: 42.0, reason: "attitude error".into() }, h(30.0, 5.7)),
        ];
        let s = ivc_series("nflc", &records);
        assert_eq!(s.failed_runs, vec![7]);
        assert_eq!(s.points.len(), 2);
        for (p, r) in s.points.iter().zip(&records) {
            let i = r.indexes.unwrap();
            assert_eq!((p.run, p.consumption, p.inaccuracy), (r.scenario, i.consumption, i.inaccuracy));
        }
        // by hand, Eq. 5-1 with the default references, run 4:
        // Consumption = 0.7·4.5/114 + 0.3·1.5/5.7; Inaccuracy = 0.3·1.2/5 + 0.3·0.6/1 + 0.1·0
        assert!((s.points[1].consumption - (0.7 * 4.5 / 114.0 + 0.3 * 1.5 / 5.7)).abs() < 1e-12);
        assert!((s.points[1].inaccuracy - (0.3 * 1.2 / 5.0 + 0.3 * 0.6)).abs() < 1e-12);
        let plot = s.scatter();
        assert_eq!(plot.label, "NFLC (failed: 7)");
        assert_eq!(
            plot.points.iter().map(|p| (p.x, p.y, p.label.as_str())).collect::<Vec<_>>(),
            s.points
                .iter()
                .map(|p| (p.consumption, p.inaccuracy, if p.run == 0 { "0" } else { "4" }))
                .collect::<Vec<_>>()
        );
    }
}

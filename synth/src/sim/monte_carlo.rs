//! Monte Carlo validation: dispersed runs drawn reproducibly from a seed,
//! their statistics, and the shards of a campaign split over machines.
//!
//! Run i of a campaign with seed S has its own seed sᵢ = derive(S, i); every
//! draw of the run (its dispersed parameters, then its IMU noise) comes from
//! sᵢ alone. So a run is reproduced from its seed (`synth validate
//! --replay sᵢ`), whatever campaign, shard or thread flew it, and a campaign
//! split into shards gives, once merged, exactly the file of the unsplit
//! campaign (tested).
//!
//! Dispersions: each scalar is Gaussian with the 3σ given in
//! [`Dispersions`], whose defaults make the single-parameter runs of Table
//! 5-1 the 3σ cases (run 1: aerodynamic coefficients +20 %; run 2: bending
//! frequencies −15 %; run 3: damping −20 %; run 5: roll torque 400 N m;
//! run 6: misalignment 0.1 deg, offset 1 cm). The wind is run 4's profile
//! scaled by a uniform draw in [0, 1] along one of the three directions of
//! the scenario files, and the 1−cos gust a Gaussian amplitude (3σ = run
//! 4's 15 m/s) starting uniformly in the max-Q region.

use serde::{Deserialize, Serialize};

use super::campaign::RunRecord;
use super::imu_noise::MeasurementNoise;
use super::metrics::{figure_values, FiguresOfMerit, IndexReferences, Indexes, FIGURES};
use super::run::RunStatus;
use super::scenario::{Direction, GustSpec, Scenario, WindSpec};
use super::splitmix64::{derive_seed, SplitMix64};

/// Version of the `montecarlo.json` layout.
pub const SCHEMA_VERSION: u32 = 1;

/// 3σ of each dispersed parameter (see the module comment).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dispersions {
    /// Relative, on CNα and CA0 together.
    pub aero_scale_3sigma: f64,
    pub bending_frequency_scale_3sigma: f64,
    pub bending_damping_scale_3sigma: f64,
    pub roll_torque_3sigma_n_m: f64,
    /// Per axis.
    pub thrust_misalignment_3sigma_deg: f64,
    /// Per axis.
    pub thrust_offset_3sigma_m: f64,
    /// Gust amplitude.
    pub gust_3sigma_m_s: f64,
    /// The gust starts uniformly in [start, end] s.
    pub gust_start_window_s: [f64; 2],
}

impl Default for Dispersions {
    fn default() -> Self {
        Self {
            aero_scale_3sigma: 0.2,
            bending_frequency_scale_3sigma: 0.15,
            bending_damping_scale_3sigma: 0.2,
            roll_torque_3sigma_n_m: 400.0,
            thrust_misalignment_3sigma_deg: 0.1,
            thrust_offset_3sigma_m: 0.01,
            gust_3sigma_m_s: 15.0,
            gust_start_window_s: [35.0, 65.0],
        }
    }
}

/// A standard normal draw (Box–Muller; one of the pair is used, so that
/// each draw consumes a fixed two numbers of the stream).
fn normal(rng: &mut SplitMix64) -> f64 {
    // 1 − u ∈ (0, 1]: the logarithm stays finite.
    let u1 = 1.0 - rng.next_f64();
    let u2 = rng.next_f64();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The seed of run `index` of the campaign `seed`.
pub fn run_seed(seed: u64, index: usize) -> u64 {
    derive_seed(seed, &[index as u64])
}

/// Word mixed into a run's seed for its IMU noise, so that the noise stream
/// is not the stream of its dispersions.
const NOISE_WORD: u64 = 0x006e_6f69_7365; // "noise" in ASCII

/// The dispersed scenario of the run with seed `run_seed` (id `index`):
/// every scalar drawn in a fixed order, then clamped into the ranges a
/// scenario file accepts (a 3σ draw never reaches them with the defaults).
pub fn dispersed_scenario(d: &Dispersions, index: usize, run_seed: u64) -> Scenario {
    let mut rng = SplitMix64::new(run_seed);
    let mut gauss = |three_sigma: f64| three_sigma / 3.0 * normal(&mut rng);
    let aero = (1.0 + gauss(d.aero_scale_3sigma)).clamp(0.05, 3.0);
    let frequency = (1.0 + gauss(d.bending_frequency_scale_3sigma)).clamp(0.2, 3.0);
    let damping = (1.0 + gauss(d.bending_damping_scale_3sigma)).clamp(0.05, 100.0);
    let roll = gauss(d.roll_torque_3sigma_n_m);
    let misalignment = [gauss(d.thrust_misalignment_3sigma_deg), gauss(d.thrust_misalignment_3sigma_deg)];
    let offset = [gauss(d.thrust_offset_3sigma_m), gauss(d.thrust_offset_3sigma_m)];
    let gust_amplitude = gauss(d.gust_3sigma_m_s).clamp(-200.0, 200.0);
    let directions = [Direction::Along, Direction::Against, Direction::Across];
    let pick = |u: f64| directions[((u * 3.0) as usize).min(2)];
    let wind_scale = rng.next_f64();
    let wind_direction = pick(rng.next_f64());
    let [w0, w1] = d.gust_start_window_s;
    let gust_start = w0 + (w1 - w0) * rng.next_f64();
    let gust_direction = pick(rng.next_f64());
    Scenario {
        id: index as u32,
        name: format!("dispersed run {index}"),
        aero_scale: aero,
        bending_frequency_scale: frequency,
        bending_damping_scale: damping,
        roll_torque_n_m: roll,
        roll_torque_start_s: 0.0,
        thrust_misalignment_deg: misalignment,
        thrust_offset_m: offset,
        // Run 4's profile (scenarios/run4.toml), scaled.
        wind: Some(WindSpec {
            altitude_m: vec![0.0, 11_000.0, 25_000.0],
            speed_m_s: vec![5.0 * wind_scale, 30.0 * wind_scale, 5.0 * wind_scale],
            direction: wind_direction,
        }),
        gust: Some(GustSpec {
            start_s: gust_start,
            duration_s: 4.0,
            amplitude_m_s: gust_amplitude,
            direction: gust_direction,
        }),
        noise_seed: Some(derive_seed(run_seed, &[NOISE_WORD])),
    }
}

/// A slice of a campaign: shard `k` of `m` (1-based) flies the runs i with
/// i mod m = k − 1, which spreads the cost of every part of the index
/// range over the shards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub k: usize,
    pub m: usize,
}

impl Shard {
    /// `K/M` with 1 ≤ K ≤ M.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || format!("--shard {text}: expected K/M with 1 <= K <= M (e.g. 3/8)");
        let (k, m) = text.split_once('/').ok_or_else(bad)?;
        let (k, m): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, m.trim().parse().map_err(|_| bad())?);
        if k == 0 || k > m {
            return Err(bad());
        }
        Ok(Self { k, m })
    }

    pub fn indices(&self, runs: usize) -> Vec<usize> {
        (self.k - 1..runs).step_by(self.m).collect()
    }
}

/// One dispersed run, as recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonteCarloRun {
    pub index: usize,
    pub seed: u64,
    pub scenario: Scenario,
    #[serde(flatten)]
    pub status: RunStatus,
    pub figures_of_merit: Option<FiguresOfMerit>,
    pub indexes: Option<Indexes>,
}

impl MonteCarloRun {
    pub fn from_record(index: usize, seed: u64, scenario: Scenario, record: RunRecord) -> Self {
        Self {
            index,
            seed,
            scenario,
            status: record.status,
            figures_of_merit: record.figures_of_merit,
            indexes: record.indexes,
        }
    }
}

/// Mean, 3σ (three sample standard deviations) and worst (largest) value of
/// one figure over the runs that flew, with the worst run's index and seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FigureStatistics {
    pub figure: String,
    pub mean: f64,
    pub three_sigma: f64,
    pub worst: f64,
    pub worst_index: usize,
    pub worst_seed: u64,
}

/// A failed run: which, its seed, when and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    pub index: usize,
    pub seed: u64,
    pub t_s: f64,
    pub reason: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Statistics {
    pub runs: usize,
    pub flown: usize,
    pub failures: Vec<Failure>,
    pub figures: Vec<FigureStatistics>,
}

/// Statistics of the runs (in index order, so that the sums, and the
/// statistics to the last bit, do not depend on how the runs were split).
pub fn statistics(runs: &[MonteCarloRun]) -> Statistics {
    let mut failures = Vec::new();
    let mut values: Vec<(usize, u64, [f64; 8])> = Vec::new();
    for r in runs {
        match (&r.status, &r.figures_of_merit, &r.indexes) {
            (RunStatus::Ok, Some(f), Some(i)) => values.push((r.index, r.seed, figure_values(f, i))),
            (RunStatus::Failed { t_s, reason }, ..) => {
                failures.push(Failure { index: r.index, seed: r.seed, t_s: *t_s, reason: reason.clone() })
            }
            _ => failures.push(Failure { index: r.index, seed: r.seed, t_s: 0.0, reason: "no samples".into() }),
        }
    }
    let n = values.len();
    let figures = if n == 0 {
        Vec::new()
    } else {
        FIGURES
            .iter()
            .enumerate()
            .map(|(k, name)| {
                let mean = values.iter().map(|v| v.2[k]).sum::<f64>() / n as f64;
                let var = if n > 1 {
                    values.iter().map(|v| (v.2[k] - mean).powi(2)).sum::<f64>() / (n - 1) as f64
                } else {
                    0.0
                };
                // The first of equal worst values: the order of the runs, not of the threads.
                let worst = values.iter().fold(&values[0], |w, v| if v.2[k] > w.2[k] { v } else { w });
                FigureStatistics {
                    figure: (*name).into(),
                    mean,
                    three_sigma: 3.0 * var.sqrt(),
                    worst: worst.2[k],
                    worst_index: worst.0,
                    worst_seed: worst.1,
                }
            })
            .collect()
    };
    Statistics { runs: runs.len(), flown: n, failures, figures }
}

/// Markdown summary: the statistics table and the failures.
pub fn markdown(stats: &Statistics) -> String {
    use std::fmt::Write as _;
    let mut s = format!(
        "{} runs, {} flown, {} failed\n\n| figure | mean | 3σ | worst | worst run | its seed |\n|---|---|---|---|---|---|\n",
        stats.runs,
        stats.flown,
        stats.failures.len()
    );
    for f in &stats.figures {
        let _ = writeln!(
            s,
            "| {} | {:.4} | {:.4} | {:.4} | {} | {} |",
            f.figure, f.mean, f.three_sigma, f.worst, f.worst_index, f.worst_seed
        );
    }
    if !stats.failures.is_empty() {
        s.push_str("\n| failed run | seed | at s | cause |\n|---|---|---|---|\n");
        for f in &stats.failures {
            let _ = writeln!(s, "| {} | {} | {:.2} | {} |", f.index, f.seed, f.t_s, f.reason);
        }
    }
    s
}

/// What makes two shards parts of the same campaign: everything that decides
/// a run's outcome but its index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignId {
    pub runs: usize,
    pub seed: u64,
    /// `rmc` or `nflc`.
    pub autopilot: String,
    /// The gain table's name and the hashes of its design file and vehicle, for `rmc`.
    pub gains: Option<String>,
    pub rigid: bool,
    /// The flexible body as modes (files written before it was recorded flew the segment chain).
    #[serde(default)]
    pub modal: bool,
    pub segments: usize,
    pub rate_hz: f64,
    /// Integration step, s (files written before it was recorded were flown at 0.5 ms).
    #[serde(default = "legacy_step_s")]
    pub step_s: f64,
    /// Gain of the drift-reduction loop (files written before it was recorded flew without one).
    #[serde(default)]
    pub drift_gain_rad_per_m_s: f64,
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub references: IndexReferences,
    pub dispersions: Dispersions,
    /// Noise levels (each run's noise seed is its own).
    pub noise: MeasurementNoise,
}

/// The integration step of the files that do not record theirs.
fn legacy_step_s() -> f64 {
    5e-4
}

/// `montecarlo.json`: a campaign, or one shard of it (then without statistics).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonteCarloFile {
    pub schema_version: u32,
    pub campaign: CampaignId,
    pub shard: Option<Shard>,
    pub runs: Vec<MonteCarloRun>,
    pub statistics: Option<Statistics>,
}

impl MonteCarloFile {
    /// The file of a whole campaign or of a shard (`runs` in index order).
    pub fn new(campaign: CampaignId, shard: Option<Shard>, runs: Vec<MonteCarloRun>) -> Self {
        let statistics = if shard.is_none() { Some(statistics(&runs)) } else { None };
        Self { schema_version: SCHEMA_VERSION, campaign, shard, runs, statistics }
    }
}

/// Why shards do not merge.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MergeError {
    #[error("no shard files given")]
    Empty,
    #[error("{file}: schema_version {found}, expected {expected}")]
    Schema { file: String, found: u32, expected: u32 },
    #[error("{file}: campaign differs from {first}'s (key campaign.{key})")]
    OtherCampaign { file: String, first: String, key: String },
    #[error("run {index} appears twice ({first} and {second})")]
    Duplicate { index: usize, first: String, second: String },
    #[error("{file}: run index {index} outside the campaign's {runs} runs")]
    OutOfRange { file: String, index: usize, runs: usize },
    #[error("{missing} of {runs} runs missing, the first is run {first} (shard {shard} of the campaign)")]
    Missing { missing: usize, runs: usize, first: usize, shard: String },
}

/// Combines the files of a campaign's shards (named for the messages) into
/// the file of the whole campaign: the same bytes as flying it unsplit.
pub fn merge(files: Vec<(String, MonteCarloFile)>) -> Result<MonteCarloFile, MergeError> {
    let Some((first_name, first)) = files.first().cloned() else {
        return Err(MergeError::Empty);
    };
    let runs = first.campaign.runs;
    let mut slots: Vec<Option<(String, MonteCarloRun)>> = vec![None; runs];
    for (name, file) in files {
        if file.schema_version != SCHEMA_VERSION {
            return Err(MergeError::Schema { file: name, found: file.schema_version, expected: SCHEMA_VERSION });
        }
        if file.campaign != first.campaign {
            let (a, b) = (serde_json::to_value(&first.campaign), serde_json::to_value(&file.campaign));
            let key = match (a, b) {
                (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) => {
                    a.iter().find(|(k, v)| b.get(*k) != Some(*v)).map(|(k, _)| k.clone()).unwrap_or_default()
                }
                _ => String::new(),
            };
            return Err(MergeError::OtherCampaign { file: name, first: first_name, key });
        }
        for r in file.runs {
            let index = r.index;
            let slot = slots.get_mut(index).ok_or(MergeError::OutOfRange { file: name.clone(), index, runs })?;
            if let Some((earlier, _)) = slot {
                return Err(MergeError::Duplicate { index, first: earlier.clone(), second: name });
            }
            *slot = Some((name.clone(), r));
        }
    }
    let missing: Vec<usize> = (0..runs).filter(|&i| slots[i].is_none()).collect();
    if let Some(&first_missing) = missing.first() {
        let shard = match first.shard {
            Some(s) => format!("{}/{}", first_missing % s.m + 1, s.m),
            None => "?".into(),
        };
        return Err(MergeError::Missing { missing: missing.len(), runs, first: first_missing, shard });
    }
    let all = slots.into_iter().map(|s| s.expect("checked").1).collect();
    Ok(MonteCarloFile::new(first.campaign, None, all))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// The draws are those of the seed alone, every drawn scenario is one a
    /// scenario file could hold, and over many runs the sample 3σ of each
    /// Gaussian parameter comes back to its setting.
    #[test]
    fn sim_dispersions_are_reproducible_valid_and_have_the_set_spread() {
        let d = Dispersions::default();
        let a = dispersed_scenario(&d, 7, run_seed(42, 7));
        assert_eq!(a, dispersed_scenario(&d, 7, run_seed(42, 7)));
        assert_ne!(a, dispersed_scenario(&d, 7, run_seed(43, 7)));
        let n = 4000;
        let draws: Vec<Scenario> = (0..n).map(|i| dispersed_scenario(&d, i, run_seed(1, i))).collect();
        for s in &draws {
            let text = toml::to_string(s).unwrap();
            Scenario::from_toml_str(&text, Path::new("drawn.toml")).unwrap();
        }
        let spread = |f: &dyn Fn(&Scenario) -> f64, centre: f64, three_sigma: f64| {
            let mean = draws.iter().map(f).sum::<f64>() / n as f64;
            let sd = (draws.iter().map(|s| (f(s) - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
            // Standard errors at n = 4000: 1.6 % of σ for the mean, 1.1 % for σ.
            assert!((mean - centre).abs() <= 0.06 * three_sigma / 3.0, "mean {mean} vs {centre}");
            assert!((3.0 * sd / three_sigma - 1.0).abs() <= 0.05, "3σ {} vs {three_sigma}", 3.0 * sd);
        };
        spread(&|s| s.aero_scale, 1.0, d.aero_scale_3sigma);
        spread(&|s| s.bending_frequency_scale, 1.0, d.bending_frequency_scale_3sigma);
        spread(&|s| s.roll_torque_n_m, 0.0, d.roll_torque_3sigma_n_m);
        spread(&|s| s.thrust_offset_m[1], 0.0, d.thrust_offset_3sigma_m);
        spread(&|s| s.gust.as_ref().unwrap().amplitude_m_s, 0.0, d.gust_3sigma_m_s);
        for dir in [Direction::Along, Direction::Against, Direction::Across] {
            let count = draws.iter().filter(|s| s.wind.as_ref().unwrap().direction == dir).count();
            assert!((count as f64 / n as f64 - 1.0 / 3.0).abs() < 0.03, "{dir:?}: {count}");
        }
    }

    #[test]
    fn sim_shards_partition_the_runs() {
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { k: 2, m: 3 });
        for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let mut all: Vec<usize> = (1..=4).flat_map(|k| Shard { k, m: 4 }.indices(10)).collect();
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
    }

    /// Statistics against values computed by hand, failures listed apart.
    #[test]
    fn sim_statistics_of_three_runs() {
        let d = Dispersions::default();
        let fom = |x: f64| FiguresOfMerit {
            max_deflection_deg: x,
            consumption_deg_s: 2.0 * x,
            max_angular_error_deg: 0.1,
            final_angular_error_deg: 0.0,
            final_trajectory_error_m: x * x,
            max_qalpha_kpa_deg: 30.0,
        };
        let run = |index: usize, x: Option<f64>| MonteCarloRun {
            index,
            seed: 100 + index as u64,
            scenario: dispersed_scenario(&d, index, 100 + index as u64),
            status: if x.is_some() {
                RunStatus::Ok
            } else {
                RunStatus::Failed { t_s: 12.5, reason: "attitude error".into() }
            },
            figures_of_merit: x.map(fom),
            indexes: x.map(|x| Indexes { consumption: x / 10.0, inaccuracy: 0.5 }),
        };
        let s = statistics(&[run(0, Some(1.0)), run(1, None), run(2, Some(3.0)), run(3, Some(2.0))]);
        assert_eq!((s.runs, s.flown), (4, 3));
        assert_eq!(s.failures, vec![Failure { index: 1, seed: 101, t_s: 12.5, reason: "attitude error".into() }]);
        let tvc = &s.figures[0];
        // 1, 3, 2: mean 2, sample σ 1.
        assert_eq!((tvc.mean, tvc.three_sigma, tvc.worst, tvc.worst_index, tvc.worst_seed), (2.0, 3.0, 3.0, 2, 102));
        let traj = &s.figures[4];
        // 1, 9, 4: mean 14/3, and the sample variance by its definition.
        let var: f64 =
            ((1.0 - 14.0 / 3.0_f64).powi(2) + (9.0 - 14.0 / 3.0_f64).powi(2) + (4.0 - 14.0 / 3.0_f64).powi(2)) / 2.0;
        assert!((traj.mean - 14.0 / 3.0).abs() < 1e-15 && (traj.three_sigma - 3.0 * var.sqrt()).abs() < 1e-14);
        // Equal values everywhere: the first run is the worst.
        assert_eq!(s.figures[2].worst_index, 0);
        assert!(markdown(&s).contains("| 1 | 101 | 12.50 | attitude error |"));
    }
}

use models::sim::{LauncherConfig, Structure};
use models::{Trajectory, Vehicle};
use synth::design_file::Design;
use synth::sim::{run, ModalAutopilot, RunSettings, Scenario};

fn main() {
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let path = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../gains/final.toml"));
    let d = Design::from_file(&path, v.time_range_s()).unwrap();
    let gains = synth::rmc::run(&d, &v, &tr).unwrap().gains;
    let autopilot = ModalAutopilot::new(gains, tr.clone(), 50.0).unwrap();
    let nominal = Scenario::bundled(0).unwrap();
    let settings = RunSettings {
        t_end_s: 100.0,
        step_s: 1e-3,
        launcher: LauncherConfig {
            segments: 1,
            structure: Structure::Modal { modes_per_plane: 3 },
            ..LauncherConfig::default()
        },
        ..RunSettings::default()
    };
    let reps: usize = std::env::args().nth(1).map(|a| a.parse().unwrap()).unwrap_or(3);
    let t0 = std::time::Instant::now();
    let mut n = 0;
    for _ in 0..reps {
        let mut ap = autopilot.clone();
        let r = run(&v, &tr, nominal.environment(), &mut ap, &settings).unwrap();
        n = r.history.len();
    }
    eprintln!("{n} samples, {:.1} ms a flight", t0.elapsed().as_secs_f64() * 1e3 / reps as f64);
}

//! The simulator's speed (issue targets: one 100 s flight with three bending modes per plane at
//! 1 kHz under 100 ms; a 1,000-run Monte Carlo under 2 minutes on 2 cores): one 100 s rigid flight
//! at the default 1 ms step and at 2 ms (the step of the rigid Monte Carlo figure of
//! docs/performance.md), and 10 s of the flexible launcher (20 segments, bending on; each 1 ms
//! step cut in two by `Flight::step`), and one 100 s flight of the modal launcher (three bending
//! modes per plane, the load quadrature on 10 intervals) at 1 ms and at 2 ms, with the final gain
//! table in the loop.
//! `cargo bench -p synth --bench flight`.

use criterion::{criterion_group, criterion_main, Criterion};
use models::sim::{LauncherConfig, Structure};
use models::{Trajectory, Vehicle};
use synth::design_file::Design;
use synth::sim::{run, ModalAutopilot, RunSettings, Scenario};

fn benches(c: &mut Criterion) {
    let v = Vehicle::embedded().unwrap();
    let tr = Trajectory::integrate(&v).unwrap();
    let path = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../gains/final.toml"));
    let d = Design::from_file(&path, v.time_range_s()).unwrap();
    let gains = synth::rmc::run(&d, &v, &tr).unwrap().gains;
    let autopilot = ModalAutopilot::new(gains, tr.clone(), 50.0).unwrap();
    let nominal = Scenario::bundled(0).unwrap();
    let mut g = c.benchmark_group("flight");
    g.sample_size(10);
    let (chain, modal) = (Structure::SegmentChain, Structure::Modal { modes_per_plane: 3 });
    for (name, segments, structure, t_end_s, step_s) in [
        ("rigid_100s", 1, chain, 100.0, 1e-3),
        ("rigid_100s_2ms", 1, chain, 100.0, 2e-3),
        ("flex20_10s", 20, chain, 11.0, 1e-3),
        ("modal_100s", 1, modal, 100.0, 1e-3),
        ("modal_100s_2ms", 1, modal, 100.0, 2e-3),
    ] {
        let settings = RunSettings {
            t_end_s,
            step_s,
            launcher: LauncherConfig { segments, structure, ..LauncherConfig::default() },
            ..RunSettings::default()
        };
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut ap = autopilot.clone();
                let r = run(&v, &tr, nominal.environment(), &mut ap, &settings).unwrap();
                assert!(matches!(r.status, synth::sim::RunStatus::Ok));
                r.history.len()
            })
        });
    }
    g.finish();
}

criterion_group!(group, benches);
criterion_main!(group);

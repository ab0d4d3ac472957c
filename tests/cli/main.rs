//! Command-line tests of `synth`: real processes, real files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `synth report` (its own file: it is long).
mod report;

/// NaN-propagating extrema, shared with the cross-crate tests of `tests/tests`.
#[path = "../src/lib.rs"]
mod shared;
use shared::{nan_max, nan_min};

fn synth(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_synth")).args(args).output().expect("run synth")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("synth-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn trajectory_writes_csv_and_plots() {
    let out = tmp("traj");
    let o = synth(&["trajectory", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for col in ["t_s", "altitude_m", "velocity_m_s", "mach", "qbar_pa", "theta0_deg", "mass_kg"] {
        assert!(header.contains(&col), "missing column {col}");
    }
    assert!(csv.lines().count() > 1000);
    for f in ["trajectory.png", "trajectory.svg"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("max-Q"), "{stdout}");
}

#[test]
fn lila3d_json_has_the_documented_schema() {
    let o = synth(&["lila3d", "--t", "55", "--p0", "20", "--flex", "--format", "json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in ["t_s", "p0_deg_s", "kind", "states", "inputs", "outputs", "a", "b", "c", "d"] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    assert_eq!(v["kind"], "flexible");
    let n = v["states"].as_array().unwrap().len();
    assert_eq!(n, 22, "Eq. 3-16 with three modes per plane");
    assert_eq!(v["a"].as_array().unwrap().len(), n);
    assert_eq!(v["a"][0].as_array().unwrap().len(), n);
    assert_eq!(v["inputs"], serde_json::json!(["delta_c", "w_wind", "eps_c", "v_wind"]));
}

/// `--aeroelastic`: the flexible model's states with the coupling the paper neglects (the
/// distributed load on the deformed body); without it the modes see no incidence at all.
#[test]
fn lila3d_aeroelastic_is_the_flexible_model_with_the_coupling() {
    let model = |flag: &str| {
        let o = synth(&["lila3d", "--t", "55", "--p0", "20", flag, "--format", "json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let (flex, aero) = (model("--flex"), model("--aeroelastic"));
    assert_eq!(aero["kind"], "aeroelastic");
    assert_eq!(aero["states"], flex["states"]);
    let states: Vec<&str> = flex["states"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
    let at = |m: &serde_json::Value, r: &str, c: &str| {
        let (i, j) = (states.iter().position(|s| *s == r).unwrap(), states.iter().position(|s| *s == c).unwrap());
        m["a"][i][j].as_f64().unwrap()
    };
    // the first mode's generalised force from the incidence, and its aerodynamic stiffness
    assert_eq!(at(&flex, "xi1_dot", "w"), 0.0);
    assert!(at(&aero, "xi1_dot", "w") > 0.1, "{}", at(&aero, "xi1_dot", "w"));
    let (k_flex, k_aero) = (at(&flex, "xi1_dot", "xi1"), at(&aero, "xi1_dot", "xi1"));
    assert!((0.95..0.99).contains(&(k_aero / k_flex)), "{k_flex} against {k_aero}");
    // the rigid-body entries the paper's model already has are the same (another quadrature:
    // to rounding)
    let (m_flex, m_aero) = (at(&flex, "q", "w"), at(&aero, "q", "w"));
    assert!((m_aero - m_flex).abs() < 1e-9 * m_flex.abs(), "{m_flex} against {m_aero}");
    let o = synth(&["lila3d", "--t", "55", "--p0", "20", "--rigid", "--aeroelastic"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("cannot be used with"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

/// A vehicle whose modes come from an imported table (pivot and IMU only) cannot give the
/// aeroelastic model: refused, naming the section it needs, with a hint, and nothing on stdout.
#[test]
fn lila3d_aeroelastic_refuses_a_modal_table_vehicle() {
    let mut text = String::new();
    let mut in_beam = false;
    for line in models::vehicle::EMBEDDED_VEHICLE.lines() {
        if line.starts_with('[') {
            in_beam = line.starts_with("[flexibility.beam") || line.starts_with("[[flexibility.beam");
        }
        if !in_beam {
            text.push_str(line);
            text.push('\n');
        }
    }
    text.push_str("\n[flexibility.modal_table]\nt_s = [0.0, 110.0]\n");
    for w in [25.0, 60.0, 110.0] {
        text.push_str(&format!(
            "\n[[flexibility.modal_table.mode]]\nomega_rad_s = [{w}, {w}]\ngeneralized_mass_kg = [1000.0, 800.0]\n\
             phi_pivot = [1.0, 1.0]\ndphi_pivot_per_m = [0.1, 0.1]\nphi_imu = [-0.5, -0.5]\ndphi_imu_per_m = [0.05, 0.05]\n"
        ));
    }
    let dir = tmp("modal_vehicle");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("modal.toml");
    std::fs::write(&file, text).unwrap();
    let vehicle = file.to_str().unwrap();
    let o = synth(&["--vehicle", vehicle, "lila3d", "--t", "55", "--p0", "20", "--flex"]);
    assert!(o.status.success(), "the table vehicle is valid: {}", stderr(&o));
    let o = synth(&["--vehicle", vehicle, "lila3d", "--t", "55", "--p0", "20", "--aeroelastic"]);
    assert_eq!(o.status.code(), Some(2), "bad input: {}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("error: aeroelastic coupling at T = 55 s") && e.contains("[flexibility.beam]"), "{e}");
    assert!(e.contains("hint: --aeroelastic takes"), "{e}");
    assert!(o.stdout.is_empty());
}

#[test]
fn lila3d_csv_and_npz_agree_with_json() {
    let o = synth(&["lila3d", "--t", "35", "--p0", "-10", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let a01 = v["a"][0][1].as_f64().unwrap();

    let o = synth(&["lila3d", "--t", "35", "--p0", "-10", "--format", "csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = String::from_utf8(o.stdout).unwrap();
    let row_v = csv.lines().find(|l| l.starts_with("v,")).unwrap();
    let x: f64 = row_v.split(',').nth(2).unwrap().parse().unwrap();
    assert!((x - a01).abs() <= 1e-12 * a01.abs());

    let dir = tmp("npz");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("m.npz");
    let o = synth(&["lila3d", "--t", "35", "--p0", "-10", "--format", "npz", "--out", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut npz = ndarray_npy::NpzReader::new(std::fs::File::open(&file).unwrap()).unwrap();
    let a: ndarray::Array2<f64> = npz.by_name("a").unwrap();
    assert_eq!(a[[0, 1]], a01);
    // numpy itself, where the machine has it
    let py = Command::new("python3")
        .args([
            "-c",
            &format!(
                "import numpy as np; d = np.load('{}'); print(d['a'].shape, repr(float(d['a'][0, 1])))",
                file.display()
            ),
        ])
        .output();
    if let Ok(py) = py {
        if py.status.success() {
            let s = String::from_utf8_lossy(&py.stdout);
            assert!(s.contains("(6, 6)"), "{s}");
            let val: f64 = s.split_whitespace().last().unwrap().parse().unwrap();
            assert_eq!(val, a01);
        } else {
            eprintln!("numpy not available: npz checked with ndarray-npy only");
        }
    }
}

#[test]
fn npz_needs_an_output_file() {
    let o = synth(&["lila3d", "--t", "35", "--p0", "0", "--format", "npz"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--out") && stderr(&o).contains("hint:"), "{}", stderr(&o));
}

#[test]
fn poles_writes_the_map_and_json() {
    let out = tmp("poles");
    let o = synth(&["poles", "--t", "15,55", "--p0", "0,20", "--flex", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("poles.json")).unwrap()).unwrap();
    let models = v["models"].as_array().unwrap();
    assert_eq!(models.len(), 4);
    assert_eq!(models[0]["poles"].as_array().unwrap().len(), 22);
    for f in ["poles.png", "poles.svg"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
}

fn bad_vehicle(name: &str, from: &str, to: &str) -> PathBuf {
    let text = models::vehicle::EMBEDDED_VEHICLE;
    assert!(text.contains(from));
    let dir = tmp(name);
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("vehicle.toml");
    std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
    p
}

fn assert_refused(vehicle: &Path, must_contain: &[&str]) {
    let out = vehicle.parent().unwrap().join("out");
    let o = synth(&["--vehicle", vehicle.to_str().unwrap(), "trajectory", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.starts_with("error: "), "{e}");
    assert!(e.contains("vehicle.toml"), "file not named: {e}");
    for s in must_contain {
        assert!(e.contains(s), "`{s}` not in: {e}");
    }
    assert!(!out.exists(), "nothing may be written on bad input");
}

#[test]
fn bad_vehicle_files_are_refused_with_file_key_and_value() {
    assert_refused(
        &bad_vehicle("unknown", "imu_station_m = 7.5", "imu_station_m = 7.5\nimu_statoin = 1"),
        &["imu_statoin"],
    );
    assert_refused(
        &bad_vehicle("nan", "max_rate_deg_s = 15.0", "max_rate_deg_s = nan"),
        &["actuator.max_rate_deg_s", "NaN"],
    );
    assert_refused(&bad_vehicle("neg", "mass_kg = [1", "mass_kg = [-1"), &["mass_properties.mass_kg[0]", "positive"]);
    assert_refused(&bad_vehicle("order", "t_s = [0.0, 2.0, 5.0", "t_s = [0.0, 5.0, 5.0"), &["mass_properties.t_s[2]"]);
    assert_refused(&bad_vehicle("misspelt-table", "[actuator]", "[actuators]"), &["unknown field `actuators`"]);
    let actuator = "[actuator]\nnatural_frequency_rad_s = 40.0\ndamping_ratio = 0.7\nmax_deflection_deg = 5.7\nmax_rate_deg_s = 15.0\n";
    assert_refused(&bad_vehicle("missing-table", actuator, ""), &["missing field `actuator`"]);
}

#[test]
fn flight_time_outside_the_data_is_bad_input() {
    let o = synth(&["lila3d", "--t", "130", "--p0", "0"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("T = 130 s") && e.contains("hint:"), "{e}");
    assert!(o.stdout.is_empty());
}

#[test]
fn missing_vehicle_file_is_bad_input() {
    let o = synth(&["--vehicle", "/nonexistent/v.toml", "lila3d", "--t", "55", "--p0", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/v.toml"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

/// docs/cli.md cannot drift from the program: every command and every flag
/// that `synth --help` lists must appear there.
#[test]
fn docs_cover_every_command_and_flag() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/cli.md")).unwrap();
    let top = String::from_utf8(synth(&["--help"]).stdout).unwrap();
    let commands: Vec<String> = top
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect();
    assert!(commands.len() >= 3, "{top}");
    for c in &commands {
        assert!(doc.contains(&format!("## `synth {c}")), "docs/cli.md has no section for `{c}`");
        let help = String::from_utf8(synth(&[c, "--help"]).stdout).unwrap();
        for flag in help.split_whitespace().filter(|w| w.starts_with("--")) {
            let flag = flag.trim_end_matches(',');
            if flag == "--help" {
                continue;
            }
            // the flag itself, not a longer one it begins (`--t` in `--t-end`)
            let whole = doc.match_indices(flag).any(|(i, _)| {
                doc[i + flag.len()..].chars().next().is_none_or(|ch| !(ch.is_alphanumeric() || ch == '-' || ch == '_'))
            });
            assert!(whole, "docs/cli.md does not mention `{flag}` of `synth {c}`");
        }
    }
}

fn gains_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../gains"))
}

#[test]
fn rmc_writes_the_gain_table_and_its_json_twin() {
    let out = tmp("rmc");
    let design = gains_dir().join("t55_p20.toml");
    let o = synth(&["rmc", "--models", design.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("wanted") && stdout.contains("achieved") && stdout.contains("worst"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("t55_p20.gains.json")).unwrap()).unwrap();
    for k in ["k0", "measurements", "inputs", "schedule", "treated", "provenance"] {
        assert!(json.get(k).is_some(), "missing {k}");
    }
    assert_eq!(json["k0"].as_array().unwrap().len(), 2);
    assert_eq!(json["k0"][0].as_array().unwrap().len(), 8);
    assert_eq!(json["treated"][0]["assigned"].as_array().unwrap().len(), 8);
    let toml = std::fs::read_to_string(out.join("t55_p20.gains.toml")).unwrap();
    assert!(toml.contains("k0") && toml.contains("vehicle_hash"));
}

fn bad_design(name: &str, from: &str, to: &str) -> (PathBuf, PathBuf) {
    let text = std::fs::read_to_string(gains_dir().join("t55_p20.toml")).unwrap();
    assert!(text.contains(from), "{from}");
    let dir = tmp(name);
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("design.toml");
    std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
    (p, dir.join("out"))
}

#[test]
fn bad_and_infeasible_designs_write_nothing() {
    // a model outside the trajectory: bad input, status 2, the key named
    let (p, out) = bad_design("rmc-bad", "t_s = 55.0", "t_s = 140.0");
    let o = synth(&["rmc", "--models", p.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("model[0].t_s") && stderr(&o).contains("design.toml"), "{}", stderr(&o));
    assert!(!out.exists());
    // the same model treated twice with different fast poles and no
    // scheduling term to tell them apart: the equations are incompatible, a
    // numerical failure, status 1, naming the model and the eigenvalue
    let text = std::fs::read_to_string(gains_dir().join("t55_p20.toml")).unwrap();
    let model = &text[text.find("[[model]]").unwrap()..text.find("[spec]").unwrap()];
    let twin = model.replace("re = -6.0", "re = -9.0");
    let dir = tmp("rmc-infeasible");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("design.toml");
    std::fs::write(&p, text.replacen("[spec]", &format!("{twin}[spec]"), 1)).unwrap();
    let out = dir.join("out");
    let o = synth(&["rmc", "--models", p.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("incompatible") && e.contains("T = 55 s, P0 = 20 deg/s") && e.contains("eigen["), "{e}");
    assert!(!out.exists());
}

#[test]
fn lqr_prints_the_seed() {
    let o = synth(&["lqr", "--t", "55", "--p0", "20"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in ["k", "x", "poles_re", "poles_im"] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["k"].as_array().unwrap().len(), 2);
    assert_eq!(v["k"][0].as_array().unwrap().len(), 8);
    assert!(v["poles_re"].as_array().unwrap().iter().all(|x| x.as_f64().unwrap() < 0.0));
    assert!(v["riccati_residual_rel"].as_f64().unwrap() < 1e-10);
    let o = synth(&["lqr", "--q", "1,2,3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--q has 3 weights"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    // A zero input weight is bad input (R must be positive definite), not a numerical failure.
    let o = synth(&["lqr", "--r", "0,0.001"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--r: weight 0 must be finite and positive"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    assert!(stderr(&o).contains("hint: R weighs the inputs"), "{}", stderr(&o));
}

#[test]
fn steps_and_margins_read_what_rmc_writes() {
    let out = tmp("steps-margins");
    let design = gains_dir().join("t55_p20.toml");
    let o = synth(&["rmc", "--models", design.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for table in ["t55_p20.gains.toml", "t55_p20.gains.json"] {
        let g = out.join(table);
        let steps = out.join(format!("steps-{table}"));
        let o = synth(&[
            "steps",
            "--gains",
            g.to_str().unwrap(),
            "--t",
            "55",
            "--p0",
            "0,20",
            "--out",
            steps.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        for f in ["steps.png", "steps.svg", "poles.png", "steps.md", "steps.json"] {
            assert!(steps.join(f).exists(), "{f}");
        }
        let o = synth(&["margins", "--gains", g.to_str().unwrap(), "--t", "55", "--p0", "20", "--format", "json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let m = &v["models"][0];
        assert_eq!(m["t_s"], 55.0);
        let l = &m["loops"][0];
        for k in ["input", "gm_lower_db", "gm_upper_db", "pm_deg", "delay_margin_s", "disk_alpha", "crossings"] {
            assert!(l.get(k).is_some(), "missing {k}");
        }
        // the aerodynamically unstable rigid vehicle is conditionally stable:
        // a lower gain margin exists
        assert!(l["gm_lower_db"].as_f64().unwrap() < 0.0);
        assert!(m["disk_alpha_multiloop"].as_f64().unwrap() > 0.0);
    }
    let plots = out.join("bode");
    let g = out.join("t55_p20.gains.toml");
    let o = synth(&[
        "margins",
        "--gains",
        g.to_str().unwrap(),
        "--t",
        "55",
        "--p0",
        "20",
        "--plots",
        plots.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // one model, so it is the worst and its rows are set in bold; both loops stable
    let table = String::from_utf8_lossy(&o.stdout);
    for row in ["| **55** | **20** | delta | stable |", "| **55** | **20** | eps | stable |"] {
        assert!(table.contains(row), "no row {row:?} in\n{table}");
    }
    for f in ["bode_t55_p20.png", "bode_t55_p20.svg"] {
        assert!(std::fs::metadata(plots.join(f)).unwrap().len() > 1000, "{f}");
    }
    let o = synth(&["margins", "--gains", "/nonexistent.gains.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent.gains.toml: cannot read"), "{}", stderr(&o));
}

// ---- synth export ------------------------------------------------------------

/// The paper's Step 3 gain table (K0, K1, K2 all non-zero) as `synth rmc`
/// writes it, made once for every test of this binary.
fn final_table() -> &'static Path {
    static TABLE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let out = tmp("export-rmc");
        let design = gains_dir().join("final.toml");
        let o = synth(&["rmc", "--models", design.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        out.join("final.gains.toml")
    })
}

/// The same table with a roll-off (ω = 60 rad/s, ζ = 0.5) added.
fn final_table_with_rolloff() -> &'static Path {
    static TABLE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut g = synth::gains::GainSchedule::from_file(final_table()).unwrap();
        // the exports are checked against eval at negative roll rates with the mirror in force
        assert!(g.mirror.is_some(), "final.toml's table carries the mirror (mirror_p0)");
        for k in [&g.k1, &g.k2] {
            assert!(k.as_ref().is_some_and(|k| k.iter().flatten().any(|x| *x != 0.0)), "K1 and K2 must be non-zero");
        }
        g.rolloff = Some(ROLLOFF);
        let p = final_table().with_file_name("final-rolloff.gains.toml");
        std::fs::write(&p, g.to_toml()).unwrap();
        p
    })
}

/// The same table without its roll-off (`gains/final.toml` designs one).
fn final_table_without_rolloff() -> &'static Path {
    static TABLE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut g = synth::gains::GainSchedule::from_file(final_table()).unwrap();
        assert!(g.rolloff.is_some(), "gains/final.toml designs a roll-off");
        g.rolloff = None;
        let p = final_table().with_file_name("final-plain.gains.toml");
        std::fs::write(&p, g.to_toml()).unwrap();
        p
    })
}

const ROLLOFF: synth::gains::RollOff = synth::gains::RollOff { omega_rad_s: 60.0, damping_ratio: 0.5 };

/// 1,000 pseudo-random (P0, T) points well outside the scheduling ranges
/// (|P0| up to 80 deg/s either sign, T from −10 to 130 s), the range edges,
/// signed zeros, and the non-finite values.
fn export_points() -> Vec<(f64, f64)> {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut uniform = |lo: f64, hi: f64| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        lo + (hi - lo) * (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut pts: Vec<(f64, f64)> = (0..1000).map(|_| (uniform(-80.0, 80.0), uniform(-10.0, 130.0))).collect();
    for p0 in [0.0, -0.0, 15.0, -15.0, 30.0, -30.0, 1e300, -1e-300] {
        for t in [55.0, 95.0, -0.0, 1e9] {
            pts.push((p0, t));
        }
    }
    pts.extend([(f64::INFINITY, 60.0), (f64::NEG_INFINITY, 200.0), (f64::NAN, 60.0), (20.0, f64::NAN)]);
    pts
}

fn write_points(dir: &Path) -> PathBuf {
    let p = dir.join("points.txt");
    let text: String = export_points().iter().map(|(p0, t)| format!("{p0:e} {t:e}\n")).collect();
    std::fs::write(&p, text).unwrap();
    p
}

/// Inputs of the filter test, sample n, channel i: a unit step on channel 0,
/// a sawtooth on the others.
fn filter_input(n: usize, i: usize) -> f64 {
    if i == 0 {
        1.0
    } else {
        ((n * (i + 3)) % 17) as f64 / 8.0 - 1.0
    }
}

const FILTER_SAMPLES: usize = 300;

fn parse_num(s: &str) -> f64 {
    match s.trim_start_matches('-') {
        "nan" | "NaN" => f64::NAN,
        _ => s.parse().unwrap_or_else(|_| panic!("not a number: {s}")),
    }
}

/// What a driver printed: for each point its valid flag and K, then the filter outputs.
struct DriverRun {
    points: Vec<(bool, Vec<f64>)>,
    filter: Vec<Vec<f64>>,
}

fn parse_driver(stdout: &[u8]) -> DriverRun {
    let text = String::from_utf8_lossy(stdout);
    let (mut points, mut filter) = (vec![], vec![]);
    for l in text.lines() {
        let mut w = l.split_whitespace();
        match w.next() {
            Some("F") => filter.push(w.map(parse_num).collect()),
            Some(flag) => points.push((flag == "1", w.map(parse_num).collect())),
            None => {}
        }
    }
    DriverRun { points, filter }
}

/// Largest relative difference of the driver's K from `GainSchedule::eval`,
/// and how many entries are the same bits; the filter against the library's
/// biquad, which must be bit for bit the same.
fn compare_with_eval(table: &Path, run: &DriverRun, rate_hz: f64) -> (f64, usize, usize) {
    let g = synth::gains::GainSchedule::from_file(table).unwrap();
    let pts = export_points();
    assert_eq!(run.points.len(), pts.len(), "the driver printed {} points", run.points.len());
    let (mut max_rel, mut same, mut total) = (0.0f64, 0, 0);
    for ((p0, t), (valid, k)) in pts.iter().zip(&run.points) {
        assert_eq!(*valid, p0.is_finite() && t.is_finite(), "valid({p0}, {t})");
        let want: Vec<f64> = g.eval(*p0, *t).into_iter().flatten().collect();
        assert_eq!(k.len(), want.len());
        for (x, w) in k.iter().zip(&want) {
            total += 1;
            if w.is_nan() {
                assert!(x.is_nan(), "P0 {p0} T {t}: {x} where eval gives NaN");
                same += 1;
                continue;
            }
            if x.to_bits() == w.to_bits() {
                same += 1;
            }
            max_rel = max_rel.max((x - w).abs() / w.abs().max(f64::MIN_POSITIVE));
        }
    }
    assert!(max_rel <= 1e-12, "largest relative difference {max_rel:e}");
    // what docs/export.md promises: the same operations in the same order,
    // so the same bits (summing the terms in another order already gives
    // differences of 1e-13, within the bound above)
    assert_eq!(same, total, "{} of {total} entries differ from eval in their bits", total - same);
    if let Some(r) = &g.rolloff {
        let d = synth::export::rolloff::discretise(r, rate_hz).unwrap();
        let mut ch: Vec<_> = (0..g.inputs.len()).map(|_| synth::export::rolloff::Biquad::new(d)).collect();
        assert_eq!(run.filter.len(), FILTER_SAMPLES);
        for (n, row) in run.filter.iter().enumerate() {
            assert_eq!(row.len(), g.inputs.len(), "filter sample {n}: one value per channel");
            for (i, (y, f)) in row.iter().zip(ch.iter_mut()).enumerate() {
                let want = f.step(filter_input(n, i));
                assert_eq!(y.to_bits(), want.to_bits(), "filter sample {n} channel {i}: {y:e} against {want:e}");
            }
        }
        // the step on channel 0 overshoots (ζ = 0.5: 16 %) and settles to 1
        let y0: Vec<f64> = run.filter.iter().map(|r| r[0]).collect();
        let peak = nan_max(y0.iter().copied());
        assert!((peak - 1.163).abs() < 0.01 && (y0[FILTER_SAMPLES - 1] - 1.0).abs() < 1e-6, "{peak}");
    } else {
        assert!(run.filter.is_empty());
    }
    (max_rel, same, total)
}

fn c_compiler() -> String {
    let candidates = std::env::var("CC").into_iter().chain(["cc", "gcc", "clang"].map(String::from));
    for cc in candidates {
        if Command::new(&cc).arg("--version").output().is_ok_and(|o| o.status.success()) {
            return cc;
        }
    }
    panic!(
        "no C compiler found ($CC, cc, gcc, clang): the C export cannot be checked; install one (apt-get install gcc)"
    )
}

const C_DRIVER: &str = r#"#include <stdio.h>
#include "synth_gains.h"

int main(int argc, char **argv)
{
    double p0, t, k[SYNTH_GAINS_NU * SYNTH_GAINS_NY];
    int i;
    FILE *f;
    if (argc != 2 || (f = fopen(argv[1], "r")) == NULL) {
        return 3;
    }
    while (fscanf(f, "%lf %lf", &p0, &t) == 2) {
        printf("%d", synth_gains_valid(p0, t));
        synth_gains_eval(p0, t, k);
        for (i = 0; i < SYNTH_GAINS_NU * SYNTH_GAINS_NY; ++i) {
            printf(" %.17g", k[i]);
        }
        printf("\n");
    }
    fclose(f);
#if SYNTH_GAINS_HAS_ROLLOFF
    {
        synth_rolloff_state s;
        double in[SYNTH_GAINS_NU], out[SYNTH_GAINS_NU];
        int n;
        synth_rolloff_init(&s);
        for (n = 0; n < FILTER_SAMPLES; ++n) {
            in[0] = 1.0;
            for (i = 1; i < SYNTH_GAINS_NU; ++i) {
                in[i] = (double)((n * (i + 3)) % 17) / 8.0 - 1.0;
            }
            synth_rolloff_step(&s, in, out);
            printf("F");
            for (i = 0; i < SYNTH_GAINS_NU; ++i) {
                printf(" %.17g", out[i]);
            }
            printf("\n");
        }
    }
#endif
    return 0;
}
"#;

/// Export `table` as C, compile it with the driver, run it on the points.
fn run_c_export(table: &Path, name: &str) -> (PathBuf, DriverRun) {
    let dir = tmp(name);
    let out = dir.join("c");
    let o = synth(&["export", "--gains", table.to_str().unwrap(), "--lang", "c", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(dir.join("driver.c"), C_DRIVER.replace("FILTER_SAMPLES", &FILTER_SAMPLES.to_string())).unwrap();
    let exe = dir.join("driver");
    let flags = [
        "-std=c99",
        "-O2",
        "-Wall",
        "-Wextra",
        "-Wpedantic",
        "-Werror",
        "-Wconversion",
        "-Wshadow",
        "-Wdeclaration-after-statement",
    ];
    let cc = c_compiler();
    let o = Command::new(&cc)
        .args(flags)
        .arg("-I")
        .arg(&out)
        .arg(out.join("synth_gains.c"))
        .arg(dir.join("driver.c"))
        .arg("-o")
        .arg(&exe)
        .arg("-lm")
        .output()
        .unwrap();
    assert!(o.status.success(), "{cc} {}: {}", flags.join(" "), stderr(&o));
    let o = Command::new(&exe).arg(write_points(&dir)).output().unwrap();
    assert!(o.status.success(), "driver: {}", stderr(&o));
    (out, parse_driver(&o.stdout))
}

#[test]
fn export_c_compiles_warning_free_and_matches_eval() {
    let table = final_table_with_rolloff();
    let (out, run) = run_c_export(table, "export-c");
    let (max_rel, same, total) = compare_with_eval(table, &run, 100.0);
    eprintln!("C export against GainSchedule::eval: largest relative difference {max_rel:e}, {same} of {total} entries the same bits");
    let h = std::fs::read_to_string(out.join("synth_gains.h")).unwrap();
    let c = std::fs::read_to_string(out.join("synth_gains.c")).unwrap();
    let g = synth::gains::GainSchedule::from_file(table).unwrap();
    let p = &g.provenance;
    for s in [p.design_hash.as_str(), &p.vehicle_hash, "SYNTH_GAINS_SCHEMA_VERSION 1", "SYNTH_ROLLOFF_RATE_HZ 1e2"] {
        assert!(h.contains(s), "the header lacks {s}");
    }
    assert!(h.contains("Tustin") && c.contains("static const double synth_k2["));
    for banned in ["malloc", "calloc", "free(", "realloc"] {
        assert!(!c.contains(banned), "{banned}");
    }
}

#[test]
fn export_c_without_rolloff_has_no_filter_and_matches_eval() {
    let table = final_table_without_rolloff();
    let (out, run) = run_c_export(table, "export-c-plain");
    let (max_rel, same, total) = compare_with_eval(table, &run, 100.0);
    eprintln!("C export (no roll-off): largest relative difference {max_rel:e}, {same} of {total} the same bits");
    let h = std::fs::read_to_string(out.join("synth_gains.h")).unwrap();
    assert!(h.contains("#define SYNTH_GAINS_HAS_ROLLOFF 0") && h.contains("No roll-off filter"));
    assert!(!std::fs::read_to_string(out.join("synth_gains.c")).unwrap().contains("synth_rolloff"));
}

const RUST_DRIVER: &str = r#"use synth_gains_flight as g;

fn main() {
    let path = std::env::args().nth(1).expect("points file");
    let text = std::fs::read_to_string(path).expect("read points");
    let mut k = [0.0; g::NU * g::NY];
    for l in text.lines() {
        let mut w = l.split_whitespace().map(|x| x.parse::<f64>().expect("number"));
        let (p0, t) = (w.next().unwrap(), w.next().unwrap());
        g::synth_gains_eval(p0, t, &mut k);
        let ks: Vec<String> = k.iter().map(|x| format!("{x:e}")).collect();
        println!("{} {}", u8::from(g::synth_gains_valid(p0, t)), ks.join(" "));
    }
    FILTER
}
"#;

const RUST_FILTER: &str = r#"let mut f = g::RollOff::new();
    let (mut input, mut out) = ([0.0; g::NU], [0.0; g::NU]);
    for n in 0..SAMPLES {
        input[0] = 1.0;
        for i in 1..g::NU {
            input[i] = ((n * (i + 3)) % 17) as f64 / 8.0 - 1.0;
        }
        f.step(&input, &mut out);
        let ys: Vec<String> = out.iter().map(|x| format!("{x:e}")).collect();
        println!("F {}", ys.join(" "));
    }"#;

/// Export `table` as Rust, build it as a no_std rlib, link a std driver to
/// it, run the driver on the points.
fn run_rust_export(table: &Path, name: &str) -> DriverRun {
    let dir = tmp(name);
    let out = dir.join("rust");
    let o = synth(&["export", "--gains", table.to_str().unwrap(), "--lang", "rust", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    // the module alone, in a #![no_std] library: nothing but core resolves
    std::fs::write(
        dir.join("lib.rs"),
        format!("#![no_std]\n#[path = {:?}]\nmod synth_gains;\npub use synth_gains::*;\n", out.join("synth_gains.rs")),
    )
    .unwrap();
    let o = Command::new(&rustc)
        .args([
            "--edition",
            "2021",
            "--crate-type",
            "rlib",
            "--crate-name",
            "synth_gains_flight",
            "-O",
            "-D",
            "warnings",
        ])
        .arg("--out-dir")
        .arg(&dir)
        .arg(dir.join("lib.rs"))
        .output()
        .unwrap_or_else(|e| panic!("cannot run {rustc}: {e}"));
    assert!(o.status.success(), "{rustc} (no_std): {}", stderr(&o));
    // and clippy's default lints, where the toolchain has clippy
    match Command::new("clippy-driver")
        .args(["--edition", "2021", "--crate-type", "rlib", "--crate-name", "synth_gains_lint", "-D", "warnings"])
        .arg("-o")
        .arg(dir.join("lint.rlib"))
        .arg(dir.join("lib.rs"))
        .output()
    {
        Ok(o) => assert!(o.status.success(), "clippy-driver: {}", stderr(&o)),
        Err(_) => eprintln!("clippy-driver not found: the module was not linted"),
    }
    let has_rolloff = synth::gains::GainSchedule::from_file(table).unwrap().rolloff.is_some();
    let filter = if has_rolloff { RUST_FILTER.replace("SAMPLES", &FILTER_SAMPLES.to_string()) } else { String::new() };
    let driver = RUST_DRIVER.replace("FILTER", &filter);
    std::fs::write(dir.join("main.rs"), driver).unwrap();
    let exe = dir.join("driver");
    let o = Command::new(&rustc)
        .args(["--edition", "2021", "-O", "-D", "warnings", "--extern"])
        .arg(format!("synth_gains_flight={}", dir.join("libsynth_gains_flight.rlib").display()))
        .arg(dir.join("main.rs"))
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(o.status.success(), "{rustc} (driver): {}", stderr(&o));
    let o = Command::new(&exe).arg(write_points(&dir)).output().unwrap();
    assert!(o.status.success(), "driver: {}", stderr(&o));
    parse_driver(&o.stdout)
}

#[test]
fn export_rust_builds_as_no_std_and_matches_eval() {
    let table = final_table_with_rolloff();
    let run = run_rust_export(table, "export-rust");
    let (max_rel, same, total) = compare_with_eval(table, &run, 100.0);
    eprintln!("Rust no_std export against GainSchedule::eval: largest relative difference {max_rel:e}, {same} of {total} the same bits");
}

/// Tables with fewer scheduled terms: Step 1 (K0 only) and Step 2 (K0 and
/// K1 on |P0|), in C and Rust.
#[test]
fn export_of_tables_with_fewer_terms_matches_eval() {
    for stem in ["t55_p20", "sched_p0"] {
        let out = tmp(&format!("export-rmc-{stem}"));
        let design = gains_dir().join(format!("{stem}.toml"));
        let o = synth(&["rmc", "--models", design.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        let table = out.join(format!("{stem}.gains.toml"));
        let g = synth::gains::GainSchedule::from_file(&table).unwrap();
        assert_eq!(g.schedule.len(), if stem == "t55_p20" { 0 } else { 1 });
        let (_, run) = run_c_export(&table, &format!("export-c-{stem}"));
        let (max_rel, same, total) = compare_with_eval(&table, &run, 100.0);
        eprintln!("{stem}, C: largest relative difference {max_rel:e}, {same} of {total} the same bits");
        let run = run_rust_export(&table, &format!("export-rust-{stem}"));
        let (max_rel, same, total) = compare_with_eval(&table, &run, 100.0);
        eprintln!("{stem}, Rust: largest relative difference {max_rel:e}, {same} of {total} the same bits");
    }
}

#[test]
fn export_csv_is_the_evaluation_on_the_grid() {
    let table = final_table_with_rolloff();
    let out = tmp("export-csv");
    let o = synth(&[
        "export",
        "--gains",
        table.to_str().unwrap(),
        "--lang",
        "csv",
        "--t",
        "5,55,75,120",
        "--p0",
        "-40,-20,0,7.5,30",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let g = synth::gains::GainSchedule::from_file(table).unwrap();
    let text = std::fs::read_to_string(out.join("synth_gains.csv")).unwrap();
    assert!(text.contains(&g.provenance.design_hash) && text.contains("Tustin"));
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut want = vec!["t_s".to_string(), "p0_deg_s".to_string()];
    for i in &g.inputs {
        for m in &g.measurements {
            want.push(format!("k_{}_{}", i.to_lowercase(), m.to_lowercase()));
        }
    }
    assert_eq!(header, want);
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 20);
    for (n, r) in rows.iter().enumerate() {
        let (t, p0) = ([5.0, 55.0, 75.0, 120.0][n / 5], [-40.0, -20.0, 0.0, 7.5, 30.0][n % 5]);
        assert_eq!((r[0], r[1]), (t, p0));
        let k: Vec<f64> = g.eval(p0, t).into_iter().flatten().collect();
        assert_eq!(r[2..], k[..], "T {t} P0 {p0}");
    }
    // the defaults: T 5..95 by 5, P0 −50..50 by 10
    let o = synth(&["export", "--gains", table.to_str().unwrap(), "--lang", "csv", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("synth_gains.csv")).unwrap();
    assert_eq!(text.lines().filter(|l| !l.starts_with('#')).count(), 1 + 19 * 11);
}

#[test]
fn export_json_has_the_schedule_and_the_filter() {
    let table = final_table_with_rolloff();
    let out = tmp("export-json");
    let o = synth(&[
        "export",
        "--gains",
        table.to_str().unwrap(),
        "--lang",
        "json",
        "--rate-hz",
        "400",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("synth_gains.json")).unwrap()).unwrap();
    let g = synth::gains::GainSchedule::from_file(table).unwrap();
    let back: synth::gains::GainSchedule = serde_json::from_value(v["gains"].clone()).unwrap();
    assert_eq!(back, g);
    let f = &v["rolloff_discrete"];
    assert_eq!(f["rate_hz"], 400.0);
    // an independent check of the coefficients: the DC gain Σb / Σa is 1
    let sum = |k: &str| f[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).sum::<f64>();
    assert!((sum("b") / sum("a") - 1.0).abs() < 1e-14);
    assert_eq!(v["export"]["tool_version"], env!("CARGO_PKG_VERSION"));
}

#[test]
fn export_bad_input_exits_2_and_writes_nothing() {
    let dir = tmp("export-bad");
    let out = dir.join("out");
    // a missing gain table, named
    let o = synth(&["export", "--gains", "/nonexistent/x.gains.toml", "--lang", "c", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("/nonexistent/x.gains.toml") && stderr(&o).contains("hint:"), "{}", stderr(&o));
    assert!(!out.exists());
    // a rate whose Nyquist frequency (5π rad/s) is below ω = 60 rad/s: the key and the value named
    let table = final_table_with_rolloff();
    for lang in ["c", "rust", "csv", "json"] {
        let o = synth(
            &["export", "--gains", table.to_str().unwrap(), "--lang", lang, "--rate-hz", "5", "--out"]
                .into_iter()
                .chain([out.to_str().unwrap()])
                .collect::<Vec<_>>(),
        );
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("--rate-hz = 5") && e.contains("rolloff.omega_rad_s = 60"), "{e}");
        assert!(e.contains(table.to_str().unwrap()) && e.contains("hint:"), "{e}");
        assert!(!out.exists(), "{lang}: {out:?} written");
    }
    // an existing output directory is left as it was
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "x").unwrap();
    for (rate, shown) in [("nan", "NaN"), ("0", "0"), ("-100", "-100")] {
        let o = synth(
            &["export", "--gains", table.to_str().unwrap(), "--lang", "c", "--rate-hz", rate, "--out"]
                .into_iter()
                .chain([out.to_str().unwrap()])
                .collect::<Vec<_>>(),
        );
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(&format!("--rate-hz = {shown}:")), "{}", stderr(&o));
    }
    let o = synth(
        &["export", "--gains", table.to_str().unwrap(), "--lang", "csv", "--t", "5,nan", "--out"]
            .into_iter()
            .chain([out.to_str().unwrap()])
            .collect::<Vec<_>>(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--t = NaN"), "{}", stderr(&o));
    let left: Vec<_> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, ["keep.txt"]);
    // a bad value in the table's roll-off: file, key and value named
    let text = std::fs::read_to_string(table).unwrap();
    assert!(text.contains("omega_rad_s = 60.0"), "{text}");
    let bad = dir.join("bad.gains.toml");
    std::fs::write(&bad, text.replace("omega_rad_s = 60.0", "omega_rad_s = -60.0")).unwrap();
    let o = synth(&["export", "--gains", bad.to_str().unwrap(), "--lang", "c", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("bad.gains.toml") && e.contains("rolloff.omega_rad_s = -60"), "{e}");
    let left: Vec<_> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, ["keep.txt"], "the refused roll-off wrote into {out:?}");
}

#[test]
fn nflc_writes_runs_figures_and_metrics() {
    let out = tmp("nflc");
    let o = synth(&[
        "nflc",
        "--out",
        out.to_str().unwrap(),
        "--t",
        "50",
        "--duration",
        "5",
        "--p0",
        "10",
        "--sim-t-end",
        "3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for stem in ["nominal", "roll_torque"] {
        let csv = std::fs::read_to_string(out.join(format!("{stem}.csv"))).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        for col in ["t_s", "theta_err_deg", "psi_err_deg", "p_deg_s", "alpha_deg", "delta_deg", "eps_deg"] {
            assert!(header.contains(&col), "{stem}: missing column {col}");
        }
        assert_eq!(csv.lines().count(), 1 + 251, "{stem}: 5 s every 0.02 s");
        for ext in ["png", "svg"] {
            assert!(std::fs::metadata(out.join(format!("{stem}.{ext}"))).unwrap().len() > 1000, "{stem}.{ext}");
        }
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    for run in ["nominal", "roll_torque"] {
        for k in ["max_deflection_deg", "max_attitude_error_deg", "final_attitude_error_deg"] {
            let v = m[run][k].as_f64().unwrap_or_else(|| panic!("{run}.{k}"));
            assert!(v.is_finite() && v >= 0.0, "{run}.{k} = {v}");
        }
    }
    // the nominal run holds P0; the torque spins the vehicle up from it
    assert!((m["nominal"]["final_roll_rate_deg_s"].as_f64().unwrap() - 10.0).abs() < 1e-9);
    assert!(m["roll_torque"]["final_roll_rate_deg_s"].as_f64().unwrap() > 10.0);
    // Figure 4-4: the nominal run in the multibody simulator, 1 to 3 s, every 0.02 s
    assert_eq!(m["validation"]["status"], "ok", "{}", m["validation"]);
    // before the pitch kick (5 s) the law holds the vertical: small errors, a deflection within the stroke
    let fom = &m["validation"]["figures_of_merit"];
    assert!(fom["max_angular_error_deg"].as_f64().unwrap() < 1.0, "{fom}");
    assert!((0.0..=5.73).contains(&fom["max_deflection_deg"].as_f64().unwrap()), "{fom}");
    let csv = std::fs::read_to_string(out.join("validation_run0.csv")).unwrap();
    assert!(csv.starts_with("t_s,theta_err_deg"), "{}", &csv[..60.min(csv.len())]);
    assert!((100..=102).contains(&(csv.lines().count() - 1)), "{} samples", csv.lines().count() - 1);
    for ext in ["png", "svg"] {
        assert!(std::fs::metadata(out.join(format!("validation_run0.{ext}"))).unwrap().len() > 1000, "{ext}");
    }
}

#[test]
fn nflc_bad_arguments_exit_2_and_write_nothing() {
    for (flag, value) in [("--duration", "-1"), ("--rate-hz", "300"), ("--t", "1000"), ("--sim-t-end", "0.5")] {
        let out = tmp(&format!("nflc-bad{flag}"));
        let o = synth(&["nflc", "--out", out.to_str().unwrap(), flag, value]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.starts_with("error:") && err.contains(flag), "{err}");
        assert!(err.contains("hint:"), "{err}");
        assert!(!out.exists(), "{flag} {value}: wrote {}", out.display());
    }
}

// ---- synth mussv, mu-margin, mu ---------------------------------------------------

/// µ of a real M = a bᵀ for three real scalars is Σ|a_i b_i|: det(I − MΔ) = 1 − Σ δ_i a_i b_i, zero
/// first at δ_i = sign(a_i b_i)/Σ|a_j b_j| (rank one, real: Chen, Fan & Nett 1994; Young 1994);
/// here a = (1, 2, −1), b = (0.5, 1, 2): µ = 0.5 + 2 + 2 = 4.5.
#[test]
fn mussv_rank_one_real_is_the_closed_form() {
    let dir = tmp("mussv");
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b) = ([1.0, 2.0, -1.0], [0.5, 1.0, 2.0]);
    let m: Vec<Vec<f64>> = a.iter().map(|ai| b.iter().map(|bj| ai * bj).collect()).collect();
    let input = dir.join("m.json");
    std::fs::write(&input, serde_json::json!({"m_re": m, "blocks": [[-1, 0], [-1, 0], [-1, 0]]}).to_string()).unwrap();
    let o = synth(&["mussv", "--input", input.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (up, low) = (v["upper"].as_f64().unwrap(), v["lower"].as_f64().unwrap());
    assert!(low <= 4.5 * (1.0 + 1e-9) && up >= 4.5 * (1.0 - 1e-9), "[{low}, {up}]");
    assert!((up - 4.5).abs() < 4.5e-4 && (low - 4.5).abs() < 4.5e-6, "[{low}, {up}]");
    assert!(v["delta_re"].as_array().unwrap().len() == 3 && v["status"].is_string());
    // a wrong block structure is bad input, named
    std::fs::write(&input, serde_json::json!({"m_re": m, "blocks": [[-1, 0], [-1, 0]]}).to_string()).unwrap();
    let o = synth(&["mussv", "--input", input.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("m.json") && stderr(&o).contains("blocks"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

/// With a stiffness uncertainty beside the damping one (ω²(1 + 0.3 δ₁), which cannot
/// destabilise), k_max is still 2ζω / c = 2. `--boxes` runs the branch and bound: it converges
/// with its own bounds between 2 / 1.05 and 2, and the reported bounds keep the better of its
/// and the margin's (here the D-G interval certificate's 1.9924 is the higher).
#[test]
fn mu_margin_branch_and_bound_closes_the_gap_on_two_parameters() {
    let dir = tmp("mu-margin-boxes");
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("lft.json");
    let lft = serde_json::json!({
        "a": [[0.0, 1.0], [-4.0, -0.4]], "b": [[0.0, 0.0], [1.0, 1.0]], "c": [[-1.2, 0.0], [0.0, 0.2]],
        "d": [[0.0, 0.0], [0.0, 0.0]], "blocks": [[-1, 0], [-1, 0]]
    });
    std::fs::write(&input, lft.to_string()).unwrap();
    let o = synth(&["mu-margin", "--lft", input.to_str().unwrap(), "--boxes", "2000"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let bb = &v["branch_and_bound"];
    assert_eq!(bb["status"], "Converged", "{v}");
    let (bb_lo, bb_hi) = (bb["k_max_lower"].as_f64().unwrap(), bb["k_max_upper"].as_f64().unwrap());
    assert!((2.0 / 1.05..=2.0).contains(&bb_lo) && (bb_hi - 2.0).abs() < 1e-6, "[{bb_lo}, {bb_hi}]");
    let (lo, hi) = (v["k_max_lower"].as_f64().unwrap(), v["k_max_upper"].as_f64().unwrap());
    let certified = v["k_max_lower_certified"].as_f64().unwrap();
    assert!(lo >= bb_lo && certified >= bb_lo && certified <= 2.0 + 1e-9 && (hi - 2.0).abs() < 1e-6, "{v}");
    // without boxes: no branch and bound in the output
    let o = synth(&["mu-margin", "--lft", input.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["branch_and_bound"].is_null(), "{v}");
    // a complex block: refused, not skipped
    let mut complex = lft.clone();
    complex["blocks"] = serde_json::json!([[1, 0], [1, 0]]);
    std::fs::write(&input, complex.to_string()).unwrap();
    let o = synth(&["mu-margin", "--lft", input.to_str().unwrap(), "--boxes", "10"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--boxes") && stderr(&o).contains("hint:"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

/// The damping margin of ẍ + 2ζω ẋ + ω² x = c δ ẋ is exact: stable while c δ < 2ζω, so
/// k_max = 2ζω / c = 2 for ω = 2, ζ = 0.1, c = 0.2: both bounds at 2 to 1e-9.
#[test]
fn mu_margin_of_an_oscillator_is_exact() {
    let dir = tmp("mu-margin");
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("lft.json");
    let lft = serde_json::json!({
        "a": [[0.0, 1.0], [-4.0, -0.4]], "b": [[0.0], [1.0]], "c": [[0.0, 0.2]], "d": [[0.0]], "blocks": [[-1, 0]]
    });
    std::fs::write(&input, lft.to_string()).unwrap();
    let o = synth(&["mu-margin", "--lft", input.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (lo, hi) = (v["k_max_lower"].as_f64().unwrap(), v["k_max_upper"].as_f64().unwrap());
    // measured [1.9999999999999987, 2] (2026-12-25)
    assert!(lo <= 2.0 * (1.0 + 1e-12) && hi >= 2.0 * (1.0 - 1e-12), "[{lo}, {hi}]");
    assert!((lo - 2.0).abs() < 1e-9 && (hi - 2.0).abs() < 1e-9, "[{lo}, {hi}]");
    assert!((v["critical_frequency"].as_f64().unwrap() - 2.0).abs() < 0.05, "{v}");
    assert!(!v["mu_curve"].as_array().unwrap().is_empty());
    // Δ of two rows on a one-input, one-output system: refused by the key, not a panic
    let wrong = dir.join("wrong.json");
    let mut bad = lft.clone();
    bad["blocks"] = serde_json::json!([[-2, 0]]);
    std::fs::write(&wrong, bad.to_string()).unwrap();
    let o = synth(&["mu-margin", "--lft", wrong.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("`blocks`") && stderr(&o).contains("hint:"), "{}", stderr(&o));
    let o = synth(&["mu-margin", "--lft", input.to_str().unwrap(), "--points", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--points 1"), "{}", stderr(&o));
}

#[test]
fn mu_bad_uncertainty_is_bad_input_and_writes_nothing() {
    let out = tmp("mu-bad").join("out");
    let table = final_table();
    let o = synth(&[
        "mu",
        "--gains",
        table.to_str().unwrap(),
        "--uncertain",
        "cna=0.2,mach=0.1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("mach") && stderr(&o).contains("hint:"), "{}", stderr(&o));
    let o =
        synth(&["mu", "--gains", table.to_str().unwrap(), "--uncertain", "cna=nan", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("cna") && stderr(&o).to_lowercase().contains("nan"), "{}", stderr(&o));
    assert!(!out.exists());
    for tol in ["nan", "2"] {
        let o = synth(&["mu", "--gains", table.to_str().unwrap(), "--rank-tol", tol, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("--rank-tol") && stderr(&o).contains("hint:"), "{}", stderr(&o));
        assert!(!out.exists());
    }
    // a flight time or roll rate that is not a number or out of the data, or too short a
    // grid: refused by its flag, before any model
    for (flag, value) in
        [("--p0", "nan"), ("--t", "55,inf"), ("--t", "500"), ("--points", "0"), ("--brute", "1"), ("--brute", "100000")]
    {
        let o = synth(&["mu", "--gains", table.to_str().unwrap(), flag, value, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {}", stderr(&o));
        assert!(stderr(&o).contains(flag) && stderr(&o).contains("hint:"), "{}", stderr(&o));
        assert!(!out.exists());
    }
    // a sweep of the five flexible parameters cannot run: refused, not skipped
    let o =
        synth(&["mu", "--gains", table.to_str().unwrap(), "--flex", "--brute", "11", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("at most 3 parameters, these models have 5"), "{}", stderr(&o));
    assert!(!out.exists());
}

// ---- synth validate ----------------------------------------------------------

/// Rigid launcher, scenario 0, 1 to 12 s, the paper's final gain table: a
/// stable run, every output written, the figures of merit consistent with
/// the history (independent recomputation from the CSV).
#[test]
fn validate_rigid_nominal_run_writes_metrics_history_and_figures() {
    let out = tmp("validate-rigid");
    let table = final_table();
    let o = synth(&[
        "validate",
        "--gains",
        table.to_str().unwrap(),
        "--scenario",
        "0",
        "--rigid",
        "--t-start",
        "1",
        "--t-end",
        "12",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(stdout.contains("| 0 | nominal | ok |"), "{stdout}");
    for f in ["run0.csv", "run0.png", "run0.svg", "metrics.json", "metrics.md"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("run0.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(csv.lines().count(), 1 + 551, "11 s every 0.02 s");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<f64>> = csv.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let max_err = nan_max(rows.iter().map(|r| r[col("theta_err_deg")].hypot(r[col("psi_err_deg")])));
    let max_defl = nan_max(rows.iter().map(|r| r[col("delta_deg")].hypot(r[col("eps_deg")])));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let run = &m["runs"][0];
    assert_eq!(run["status"], "ok", "{run}");
    let f = &run["figures_of_merit"];
    assert!((f["max_angular_error_deg"].as_f64().unwrap() - max_err).abs() < 1e-4, "{f} vs {max_err}");
    assert!((f["max_deflection_deg"].as_f64().unwrap() - max_defl).abs() < 1e-4, "{f} vs {max_defl}");
    // the rigid design tracks the pitch programme: measured 0.413 deg (2026-12-24 and, with the
    // exact load quadrature, 2026-12-25; over 1 to 12 s the aerodynamic load is small)
    assert!(max_err < 0.5, "{max_err}");
    assert!(max_defl <= 5.7 + 1e-9);
    assert!(run["indexes"]["consumption"].as_f64().unwrap() > 0.0);
}

/// The modal launcher (`--modal`: three bending modes per plane, its load quadrature exact on
/// the vehicle's tables) against the 12-segment chain on the gust run (scenario 4) over 1 to 60 s, through
/// the gust at 48 to 52 s: both fly, and the maximum deflection, the maximum angular error and the
/// maximum q·α agree within 5 % (measured 2026-12-25: 1.456 against 1.445 deg, 0.522 against
/// 0.523 deg, 108.9 against 109.5 kPa deg; with the ten-interval load quadrature the modal body
/// had before, its angular error was 0.507 deg);
/// metrics.json records the structure (one segment: the reference body); `--modal` with
/// `--segments` or with `--rigid` exits 2 and writes nothing.
#[test]
fn validate_modal_launcher_flies_like_the_segment_chain() {
    let table = final_table();
    let fly = |name: &str, extra: &[&str]| {
        let out = tmp(name);
        let mut args = vec!["validate", "--gains", table.to_str().unwrap(), "--scenario", "4", "--t-start", "1"];
        args.extend_from_slice(&["--t-end", "60", "--out", out.to_str().unwrap()]);
        args.extend_from_slice(extra);
        let o = synth(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
        m
    };
    let modal = fly("validate-modal", &["--modal"]);
    let chain = fly("validate-chain12", &["--segments", "12"]);
    assert_eq!((modal["modal"].as_bool(), chain["modal"].as_bool()), (Some(true), Some(false)));
    assert_eq!((modal["modes_per_plane"].as_u64(), chain["modes_per_plane"].is_null()), (Some(3), true));
    assert_eq!((modal["segments"].as_u64(), chain["segments"].as_u64()), (Some(1), Some(12)));
    for key in ["max_deflection_deg", "max_angular_error_deg", "max_qalpha_kpa_deg"] {
        let get = |m: &serde_json::Value| m["runs"][0]["figures_of_merit"][key].as_f64().unwrap();
        let (a, b) = (get(&modal), get(&chain));
        println!("{key}: modal {a}, chain {b}");
        assert!((a - b).abs() < 0.05 * b, "{key}: modal {a}, chain {b}");
    }
    for (extra, needle) in [
        (&["--modal", "--segments", "10"][..], "cannot be used with"),
        (&["--modal", "--rigid"][..], "cannot be used with"),
    ] {
        let out = tmp("validate-modal-bad");
        let mut args = vec!["validate", "--gains", table.to_str().unwrap(), "--scenario", "0"];
        args.extend_from_slice(&["--out", out.to_str().unwrap()]);
        args.extend_from_slice(extra);
        let o = synth(&args);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{}", stderr(&o));
        assert!(!out.exists());
    }
}

/// A gain table with its sign reversed destabilises the rigid vehicle: the
/// run is reported as failed, with the time and the cause, and no numbers.
#[test]
fn validate_diverging_run_is_reported_failed() {
    let out = tmp("validate-diverge");
    let mut g = synth::gains::GainSchedule::from_file(final_table()).unwrap();
    for m in [Some(&mut g.k0), g.k1.as_mut(), g.k2.as_mut()].into_iter().flatten() {
        m.iter_mut().flatten().for_each(|x| *x = -*x);
    }
    let bad = tmp("validate-diverge-table").join("reversed.gains.toml");
    std::fs::create_dir_all(bad.parent().unwrap()).unwrap();
    std::fs::write(&bad, g.to_toml()).unwrap();
    let o = synth(&[
        "validate",
        "--gains",
        bad.to_str().unwrap(),
        "--scenario",
        "0",
        "--rigid",
        "--t-start",
        "5",
        "--t-end",
        "30",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let run = &m["runs"][0];
    assert_eq!(run["status"], "failed", "{run}");
    assert!(run["reason"].as_str().unwrap().contains("attitude error"), "{run}");
    assert!(run["t_s"].as_f64().unwrap() < 30.0);
    assert!(run["figures_of_merit"].is_null() && run["indexes"].is_null(), "{run}");
}

/// The drift-reduction loop (`--drift-gain`, shared by both autopilots): turned against the drift
/// (k < 0) it lowers the trajectory error of the wind run, at the price of a larger angular error
/// (measured over 1 to 60 s, rigid, RMC, 2026-12-25: 381.6 → 289.6 m and 0.47 → 0.88 deg with
/// k = −5e-4, the ψ column fed as designed; 0.52 → 1.02 deg before it, 417.5 → 313.5 m and
/// 0.70 → 1.33 deg before the exact load quadrature); the
/// gain is recorded in metrics.json; a gain out of range exits 2 and writes nothing.
#[test]
fn validate_drift_loop_trades_angular_error_for_trajectory_error() {
    let table = final_table();
    let fly = |k: &str| {
        let out = tmp(&format!("validate-drift{k}"));
        let gain = format!("--drift-gain={k}");
        let o = synth(&[
            "validate",
            "--gains",
            table.to_str().unwrap(),
            "--scenario",
            "4",
            "--rigid",
            "--t-end",
            "60",
            &gain,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
        assert_eq!(m["drift_gain_rad_per_m_s"].as_f64().unwrap(), k.parse::<f64>().unwrap());
        let f = m["runs"][0]["figures_of_merit"].clone();
        (f["final_trajectory_error_m"].as_f64().unwrap(), f["max_angular_error_deg"].as_f64().unwrap())
    };
    let (traj_off, ang_off) = fly("0");
    let (traj_on, ang_on) = fly("-0.0005");
    assert!(traj_on < 0.85 * traj_off, "trajectory error {traj_on} m with the loop, {traj_off} m without");
    assert!(ang_on > ang_off, "angular error {ang_on} deg with the loop, {ang_off} deg without");
    let out = tmp("validate-drift-bad");
    for bad in ["0.5", "NaN"] {
        let gain = format!("--drift-gain={bad}");
        let o = synth(&[
            "validate",
            "--gains",
            table.to_str().unwrap(),
            "--scenario",
            "4",
            "--rigid",
            &gain,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(&format!("--drift-gain {bad}")) && e.contains("hint:"), "{e}");
        assert!(!out.exists());
    }
}

/// A scenario file with a misspelt key, or an impossible value, exits 2
/// naming file, key and value, before any simulation, and writes nothing; so do an
/// integration step out of range and a segment count outside 1 and 4 to 400.
#[test]
fn validate_bad_scenario_exits_2_and_writes_nothing() {
    let dir = tmp("validate-bad");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out");
    for (name, text, needle) in [
        ("typo.toml", "id = 1\nname = \"x\"\naero_scal = 1.2\n", "aero_scal"),
        ("value.toml", "id = 1\nname = \"x\"\nbending_frequency_scale = -0.85\n", "bending_frequency_scale = -0.85"),
    ] {
        let f = dir.join(name);
        std::fs::write(&f, text).unwrap();
        let o = synth(&[
            "validate",
            "--gains",
            final_table().to_str().unwrap(),
            "--scenario-file",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(name) && e.contains(needle) && e.contains("hint:"), "{e}");
        assert!(!out.exists());
    }
    let o = synth(&[
        "validate",
        "--gains",
        final_table().to_str().unwrap(),
        "--scenario",
        "9",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no bundled scenario 9 (0 to 8)"), "{}", stderr(&o));
    assert!(!out.exists());
    // an integration step out of range, or one that does not divide the flight-software period
    for (step, rate, needle) in [
        ("0", "50", "--step-ms 0: must be 0.05 to 10 ms"),
        ("NaN", "50", "--step-ms NaN"),
        ("3", "50", "--rate-hz 50 with --step-ms 3"),
    ] {
        let table = final_table();
        let o = synth(&[
            "validate",
            "--gains",
            table.to_str().unwrap(),
            "--scenario",
            "0",
            "--rigid",
            "--step-ms",
            step,
            "--rate-hz",
            rate,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(needle) && e.contains("hint:"), "{e}");
        assert!(!out.exists());
    }
    // a chain too short to carry three bending modes per plane
    for segments in ["2", "3", "0", "401"] {
        let table = final_table();
        let o = synth(&[
            "validate",
            "--gains",
            table.to_str().unwrap(),
            "--scenario",
            "0",
            "--segments",
            segments,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains(&format!("--segments {segments}: must be 1 (rigid) or 4 to 400")) && e.contains("hint:"),
            "{e}"
        );
        assert!(!out.exists());
    }
}

// ---- synth compare -----------------------------------------------------------

/// `synth compare` over 1 to 6 s (the full 100 s is a release-build run,
/// docs/results.md; this takes ~10 s in a debug build) into `out`.
fn compare(out: &Path, extra: &[&str]) -> Output {
    let table = final_table();
    let mut args = vec!["compare", "--gains", table.to_str().unwrap(), "--t-end", "6", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    synth(&args)
}

/// Every file written; the table has the 9 runs × 2 autopilots; the JSON
/// has the same runs and the IvC map equals the records' indexes; the SVGs
/// are well-formed XML; the same seed gives byte-identical compare.json,
/// another seed other numbers, and without noise the records are those of
/// `synth validate` (the campaign code is shared).
#[test]
fn compare_writes_table_map_and_figures_reproducibly() {
    let out = tmp("compare-a");
    let o = compare(&out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "compare.md",
        "compare.json",
        "ivc_map.png",
        "ivc_map.svg",
        "run8_rmc.png",
        "run8_rmc.svg",
        "run8_nflc.png",
        "run8_nflc.svg",
    ] {
        assert!(std::fs::metadata(out.join(f)).map(|m| m.len() > 0).unwrap_or(false), "{f}");
    }
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    let rows: Vec<Vec<String>> = md
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| run"))
        .map(|l| l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect())
        .collect();
    assert_eq!(rows.len(), 18, "{md}");
    for run in 0..9 {
        for ap in ["RMC", "NFLC"] {
            let n = rows.iter().filter(|r| r[0] == run.to_string() && r[2] == ap).count();
            assert_eq!(n, 1, "run {run} {ap}: {md}");
        }
    }
    assert!(rows.iter().all(|r| r.len() == 12), "{md}");

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    assert_eq!(json["plant"], "rigid");
    assert_eq!(
        (json["rigid"].as_bool(), json["modal"].as_bool(), json["modes_per_plane"].is_null()),
        (Some(true), Some(false), true)
    );
    assert_eq!(json["measurement_noise"]["seed"], 1);
    let aps = json["autopilots"].as_array().unwrap();
    assert_eq!(aps.iter().map(|a| a["autopilot"].as_str().unwrap()).collect::<Vec<_>>(), ["rmc", "nflc"]);
    let maps = json["ivc_map"].as_array().unwrap();
    assert_eq!(maps.len(), aps.len(), "one map series per autopilot");
    for (a, map) in aps.iter().zip(maps) {
        let runs = a["runs"].as_array().unwrap();
        assert_eq!(runs.len(), 9);
        let points = map["points"].as_array().unwrap();
        let flown: Vec<_> = runs.iter().filter(|r| r["status"] == "ok").collect();
        assert!(!flown.is_empty(), "{}: no run flew", a["autopilot"]);
        assert_eq!(points.len(), flown.len());
        for (p, r) in points.iter().zip(flown) {
            assert_eq!(p["run"], r["scenario"]);
            assert_eq!(p["consumption"], r["indexes"]["consumption"]);
            assert_eq!(p["inaccuracy"], r["indexes"]["inaccuracy"]);
        }
    }
    for f in ["ivc_map.svg", "run8_rmc.svg", "run8_nflc.svg"] {
        assert_well_formed_svg(&std::fs::read_to_string(out.join(f)).unwrap(), f);
    }
    let svg = std::fs::read_to_string(out.join("ivc_map.svg")).unwrap();
    for t in ["RMC", "NFLC", "Consumption", "Inaccuracy"] {
        assert!(svg.lines().any(|l| l.trim() == t), "ivc_map.svg lacks the text {t}");
    }

    // the same seed: the same bytes; another seed: other numbers
    let again = tmp("compare-b");
    assert!(compare(&again, &[]).status.success());
    assert_eq!(std::fs::read(out.join("compare.json")).unwrap(), std::fs::read(again.join("compare.json")).unwrap());
    let other = tmp("compare-c");
    assert!(compare(&other, &["--seed", "2"]).status.success());
    let o2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(other.join("compare.json")).unwrap()).unwrap();
    let consumption = |v: &serde_json::Value, a: usize, r: usize| {
        v["autopilots"][a]["runs"][r]["figures_of_merit"]["consumption_deg_s"].as_f64().unwrap()
    };
    for a in 0..2 {
        for r in 0..9 {
            assert_ne!(consumption(&json, a, r), consumption(&o2, a, r), "autopilot {a} run {r}");
        }
    }

    // without noise: what `synth validate` measures, run for run
    let quiet = tmp("compare-quiet");
    assert!(compare(&quiet, &["--no-noise"]).status.success());
    let q: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(quiet.join("compare.json")).unwrap()).unwrap();
    assert!(q["measurement_noise"].is_null());
    let v = tmp("compare-validate");
    let o = synth(&[
        "validate",
        "--gains",
        final_table().to_str().unwrap(),
        "--all",
        "--rigid",
        "--t-end",
        "6",
        "--out",
        v.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(v.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(q["autopilots"][0]["runs"], m["runs"]);
    assert_ne!(json["autopilots"][0]["runs"], m["runs"], "the noise changes the numbers");
}

/// Well-formed XML (roxmltree's parser, as `report.rs` uses) with an `<svg>` root that draws
/// something.
fn assert_well_formed_svg(svg: &str, name: &str) {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("{name}: not well-formed: {e}"));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg", "{name}: root element");
    assert!(root.descendants().filter(|n| n.is_element()).count() > 10, "{name}: nearly empty");
}

/// A bad --t-end or a missing gain table exits 2, names the value or the
/// file, and writes nothing.
#[test]
fn compare_bad_input_exits_2_and_writes_nothing() {
    let out = tmp("compare-bad");
    let table = final_table().to_str().unwrap();
    let o = synth(&["compare", "--gains", table, "--t-end", "500", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--t-end 500"), "{}", stderr(&o));
    assert!(!out.exists());
    let o = synth(&["compare", "--gains", "/nonexistent/x.gains.toml", "--t-end", "6", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("/nonexistent/x.gains.toml"), "{}", stderr(&o));
    assert!(!out.exists());
    // two plants at once: refused by the parser, before the table is read
    let o = synth(&["compare", "--gains", table, "--rigid", "--flex", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("cannot be used with"), "{}", stderr(&o));
    assert!(!out.exists());
}

// ---- synth validate --monte-carlo, synth merge --------------------------------

fn monte_carlo(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "validate",
        "--gains",
        final_table().to_str().unwrap(),
        "--rigid",
        "--t-start",
        "1",
        "--t-end",
        "4",
        "--monte-carlo",
        "5",
        "--seed",
        "11",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    synth(&args)
}

/// A campaign split into shards and merged gives the bytes of the campaign flown whole; a run
/// replayed from its seed gives its figures again; the statistics are those of the runs.
#[test]
fn monte_carlo_shards_merge_to_the_whole_campaign_and_runs_replay() {
    let whole = tmp("mc-whole");
    let o = monte_carlo(&whole, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let whole_json = std::fs::read_to_string(whole.join("montecarlo.json")).unwrap();
    let md = std::fs::read_to_string(whole.join("montecarlo.md")).unwrap();
    assert!(md.starts_with("5 runs, 5 flown, 0 failed"), "{md}");
    let (s1, s2) = (tmp("mc-shard1"), tmp("mc-shard2"));
    for (dir, shard) in [(&s1, "1/2"), (&s2, "2/2")] {
        let o = monte_carlo(dir, &["--shard", shard]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(!dir.join("montecarlo.md").exists(), "a shard has no statistics");
    }
    let merged = tmp("mc-merged");
    let o = synth(&[
        "merge",
        s2.to_str().unwrap(),
        s1.join("montecarlo.json").to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(merged.join("montecarlo.json")).unwrap(), whole_json);
    assert_eq!(std::fs::read_to_string(merged.join("montecarlo.md")).unwrap(), md);

    let v: serde_json::Value = serde_json::from_str(&whole_json).unwrap();
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 5);
    // Mean of the maximum deflection, recomputed from the runs.
    let tvc: Vec<f64> = runs.iter().map(|r| r["figures_of_merit"]["max_deflection_deg"].as_f64().unwrap()).collect();
    let stat = &v["statistics"]["figures"][0];
    assert_eq!(stat["figure"], "max TVC deg");
    let mean = tvc.iter().sum::<f64>() / 5.0;
    assert!((stat["mean"].as_f64().unwrap() - mean).abs() <= 1e-12 * mean);
    let worst = nan_max(tvc.iter().copied());
    assert_eq!(stat["worst"].as_f64().unwrap(), worst);
    // the worst run's index and seed are those of the run that has the worst value
    let index = stat["worst_index"].as_u64().unwrap() as usize;
    assert_eq!(tvc[index], worst, "run {index} is not the worst");
    assert_eq!(runs[index]["index"].as_u64(), Some(index as u64));
    assert_eq!(runs[index]["seed"], stat["worst_seed"]);
    // The dispersions differ between runs.
    let aero: Vec<f64> = runs.iter().map(|r| r["scenario"]["aero_scale"].as_f64().unwrap()).collect();
    assert!(aero.windows(2).all(|w| w[0] != w[1]), "{aero:?}");

    // The worst run again, from its seed alone.
    let seed = stat["worst_seed"].as_u64().unwrap().to_string();
    let replay = tmp("mc-replay");
    let o = synth(&[
        "validate",
        "--gains",
        final_table().to_str().unwrap(),
        "--rigid",
        "--t-start",
        "1",
        "--t-end",
        "4",
        "--replay",
        &seed,
        "--out",
        replay.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(replay.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["runs"][0]["figures_of_merit"], runs[index]["figures_of_merit"]);
    assert!(replay.join("run0.csv").exists());
}

#[test]
fn monte_carlo_bad_input_exits_2_and_writes_nothing() {
    let out = tmp("mc-bad");
    for (extra, says) in
        [(vec!["--shard", "3/2"], "--shard 3/2"), (vec!["--shard", "1/9"], "more shards than the 5 runs")]
    {
        let o = monte_carlo(&out, &extra);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(says), "{}", stderr(&o));
        assert!(!out.exists());
    }
    let o =
        synth(&["validate", "--rigid", "--monte-carlo", "0", "--autopilot", "nflc", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--monte-carlo 0"), "{}", stderr(&o));
    // One shard of two: the merge names the missing run and its shard.
    let shard = tmp("mc-bad-shard");
    let o = monte_carlo(&shard, &["--shard", "1/2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = synth(&["merge", shard.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("2 of 5 runs missing, the first is run 1 (shard 2/2"), "{}", stderr(&o));
    // The same shard twice.
    let o = synth(&["merge", shard.to_str().unwrap(), shard.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("appears twice"), "{}", stderr(&o));
    assert!(!out.exists());
}

/// `synth … | head`: a reader that closes the pipe early ends the program quietly (SIGPIPE),
/// without the panic and backtrace println! gives on a broken pipe.
#[cfg(unix)]
#[test]
fn closed_stdout_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_synth"))
        .args(["lqr", "--t", "55", "--p0", "20"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run synth");
    drop(child.stdout.take()); // the reader goes away before anything is written
    let out = child.wait_with_output().expect("wait");
    let err = stderr(&out);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "status {:?}, stderr {err}", out.status);
}

//! The Rust export: one `no_std` module file, `synth_gains.rs`.
//!
//! It uses `core` only (no `f64::abs`, which `core` has only since Rust 1.84: the sign
//! bit is cleared by hand, as `fabs` does; no `clamp`: the two comparisons
//! of `f64::clamp` are written out), so that a flight crate includes it with
//! `#[path = "synth_gains.rs"] mod synth_gains;` under `#![no_std]`. The
//! operations are those of `GainSchedule::eval`, in the same order: Rust
//! never fuses a multiply and an add by itself, so the results are the same
//! bits.

use std::fmt::Write;

use super::{ident, Export};
use crate::gains::ScheduleSource;

fn lit(x: f64) -> String {
    format!("{x:e}")
}

fn table(o: &mut String, name: &str, k: &[f64], e: &Export) {
    let _ = writeln!(o, "static {name}: [f64; NU * NY] = [");
    for (i, row) in k.chunks(e.ny()).enumerate() {
        let _ = writeln!(o, "    // {}", super::ascii(&e.gains.inputs[i]));
        for chunk in row.chunks(4) {
            let _ = writeln!(o, "    {},", chunk.iter().map(|x| lit(*x)).collect::<Vec<_>>().join(", "));
        }
    }
    o.push_str("];\n\n");
}

fn strs(v: &[String]) -> String {
    v.iter().map(|s| format!("{s:?}")).collect::<Vec<_>>().join(", ")
}

/// `synth_gains.rs`.
pub fn module(e: &Export) -> String {
    let g = e.gains;
    let p = &g.provenance;
    let mut o =
        String::from("//! synth_gains.rs: gain schedule of the attitude autopilot (`no_std`, `core` only).\n//!\n");
    for l in e.preamble() {
        let _ = writeln!(o, "//! {}", l.trim_end());
    }
    o.push_str(
        "\n#![allow(clippy::excessive_precision, clippy::unreadable_literal)]\n\
         #![allow(clippy::needless_range_loop, clippy::manual_clamp)]\n\n",
    );
    let _ = writeln!(o, "/// Version of the gain-table schema the table was written in.");
    let _ = writeln!(o, "pub const SCHEMA_VERSION: u32 = {};", g.schema_version);
    let _ = writeln!(o, "/// Number of inputs u (rows of K).\npub const NU: usize = {};", e.nu());
    let _ = writeln!(o, "/// Number of measurements y (columns of K).\npub const NY: usize = {};", e.ny());
    let _ = writeln!(o, "pub const INPUTS: [&str; NU] = [{}];", strs(&g.inputs));
    let _ = writeln!(o, "pub const MEASUREMENTS: [&str; NY] = [{}];", strs(&g.measurements));
    for (i, n) in g.inputs.iter().enumerate() {
        let _ = writeln!(o, "pub const U_{}: usize = {i};", ident(n));
    }
    for (j, n) in g.measurements.iter().enumerate() {
        let _ = writeln!(o, "pub const Y_{}: usize = {j};", ident(n));
    }
    for (m, v) in [
        ("TOOL_VERSION", &e.tool_version),
        ("EXPORTED_UTC", &e.exported_utc),
        ("CREATED_UTC", &p.created_utc),
        ("VEHICLE_HASH", &p.vehicle_hash),
        ("DESIGN_HASH", &p.design_hash),
    ] {
        let _ = writeln!(o, "pub const {m}: &str = {v:?};");
    }
    o.push('\n');
    let terms = e.terms();
    table(&mut o, "K0", &super::flat(&g.k0), e);
    for (i, (_, k)) in terms.iter().enumerate() {
        table(&mut o, &format!("K{}", i + 1), k, e);
    }
    let signs = g.mirror_signs();
    if let Some(signs) = &signs {
        o.push_str(
            "/// The mirror y -> -y: K = S_u K(|P0|) S_y for P0 < 0: the gains between the planes (-1\n\
             /// here) take the sign of P0, passing linearly through 0 near P0 = 0; the others keep it.\n",
        );
        table(&mut o, "MIRROR", &super::flat(signs), e);
    }
    if terms.iter().any(|(v, _)| v.abs) || signs.is_some() {
        o.push_str(
            "/// |x|: the sign bit cleared (as C's `fabs`).\n#[inline]\nfn fabs(x: f64) -> f64 {\n    \
             f64::from_bits(x.to_bits() & 0x7fff_ffff_ffff_ffff)\n}\n\n",
        );
    }
    o.push_str(
        "/// True when P0 (deg/s) and T (s) are both finite. `synth_gains_eval` gives NaN gains\n\
         /// for a NaN argument: check first, hold the last good gains.\n\
         pub fn synth_gains_valid(p0_deg_s: f64, t_s: f64) -> bool {\n    p0_deg_s.is_finite() && t_s.is_finite()\n}\n\n\
         /// K at roll rate P0 (deg/s) and flight time T (s), row-major NU x NY:\n\
         /// `u[i] = sum_j k[i * NY + j] * y[j]`. Outside the scheduling range the variables are clamped.\n",
    );
    let used = |s| terms.iter().any(|(v, _)| v.source == s) || (signs.is_some() && s == ScheduleSource::P0DegS);
    let arg = |s, name: &str| if used(s) { name.to_string() } else { format!("_{name}") };
    let _ = writeln!(
        o,
        "pub fn synth_gains_eval({}: f64, {}: f64, k: &mut [f64; NU * NY]) {{",
        arg(ScheduleSource::P0DegS, "p0_deg_s"),
        arg(ScheduleSource::TS, "t_s")
    );
    for (i, (v, _)) in terms.iter().enumerate() {
        let x = match v.source {
            ScheduleSource::P0DegS => "p0_deg_s",
            ScheduleSource::TS => "t_s",
        };
        // with the mirror every P0 variable sees |P0| (GainSchedule::eval)
        let x = if v.abs || (signs.is_some() && v.source == ScheduleSource::P0DegS) {
            format!("fabs({x})")
        } else {
            x.to_string()
        };
        let _ = writeln!(o, "    // {}", super::ascii(&v.name));
        let mutable = if v.lo.is_finite() || v.hi.is_finite() { "mut " } else { "" };
        let _ = writeln!(o, "    let {mutable}d{i} = ({x} - {}) / {};", lit(v.offset), lit(v.scale));
        if v.lo.is_finite() {
            let _ = writeln!(o, "    if d{i} < {} {{\n        d{i} = {};\n    }}", lit(v.lo), lit(v.lo));
        }
        if v.hi.is_finite() {
            let _ = writeln!(o, "    if d{i} > {} {{\n        d{i} = {};\n    }}", lit(v.hi), lit(v.hi));
        }
    }
    let mutable = if terms.is_empty() { "" } else { "mut " };
    let _ = writeln!(o, "    for i in 0..NU * NY {{\n        let {mutable}x = K0[i];");
    for i in 0..terms.len() {
        let _ = writeln!(o, "        x += d{i} * K{}[i];", i + 1);
    }
    o.push_str("        k[i] = x;\n    }\n");
    if let Some(m) = &g.mirror {
        let _ = write!(
            o,
            "    // the mirror's sign, passing linearly through 0 within |P0| < {} deg/s\n    \
             let mut s = p0_deg_s / {};\n    if s < -1.0 {{\n        s = -1.0;\n    }}\n    if s > 1.0 {{\n        s = 1.0;\n    }}\n    \
             for i in 0..NU * NY {{\n        if MIRROR[i] < 0.0 {{\n            k[i] *= s;\n        }}\n    }}\n",
            lit(m.blend_p0_deg_s),
            lit(m.blend_p0_deg_s)
        );
    }
    o.push_str("}\n");
    match &e.filter {
        Some(f) => {
            let _ = write!(
                o,
                "\npub const HAS_ROLLOFF: bool = true;\n\
                 /// The filter coefficients hold at this rate only: step it exactly this many times a second.\n\
                 pub const ROLLOFF_RATE_HZ: f64 = {};\n\
                 pub const ROLLOFF_SAMPLE_TIME_S: f64 = {};\n\
                 pub const ROLLOFF_OMEGA_RAD_S: f64 = {};\n\
                 pub const ROLLOFF_DAMPING_RATIO: f64 = {};\n\
                 /// Tustin prewarped at omega: H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2).\n\
                 pub const ROLLOFF_B: [f64; 3] = [{}, {}, {}];\n\
                 pub const ROLLOFF_A: [f64; 3] = [{}, {}, {}];\n\n\
                 /// The roll-off biquads (direct form II transposed), one per input channel.\n\
                 #[derive(Debug, Clone, Copy, PartialEq)]\n\
                 pub struct RollOff {{\n    s1: [f64; NU],\n    s2: [f64; NU],\n}}\n\n\
                 impl Default for RollOff {{\n    fn default() -> Self {{\n        Self::new()\n    }}\n}}\n\n\
                 impl RollOff {{\n    \
                 /// At rest: zero state.\n    \
                 pub const fn new() -> Self {{\n        Self {{ s1: [0.0; NU], s2: [0.0; NU] }}\n    }}\n\n    \
                 pub fn reset(&mut self) {{\n        *self = Self::new();\n    }}\n\n    \
                 /// One sample per channel. A non-finite input poisons the state: reset.\n    \
                 pub fn step(&mut self, input: &[f64; NU], out: &mut [f64; NU]) {{\n        \
                 for i in 0..NU {{\n            \
                 let x = input[i];\n            \
                 let y = ROLLOFF_B[0] * x + self.s1[i];\n            \
                 self.s1[i] = ROLLOFF_B[1] * x - ROLLOFF_A[1] * y + self.s2[i];\n            \
                 self.s2[i] = ROLLOFF_B[2] * x - ROLLOFF_A[2] * y;\n            \
                 out[i] = y;\n        }}\n    }}\n}}\n",
                lit(f.rate_hz),
                lit(f.sample_time_s),
                lit(f.omega_rad_s),
                lit(f.damping_ratio),
                lit(f.b[0]),
                lit(f.b[1]),
                lit(f.b[2]),
                lit(f.a[0]),
                lit(f.a[1]),
                lit(f.a[2])
            );
        }
        None => o.push_str(
            "\n/// No roll-off filter: the gain table has no `rolloff`; no filter code is generated.\n\
             pub const HAS_ROLLOFF: bool = false;\n",
        ),
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::sample;
    use std::path::Path;

    #[test]
    fn export_rust_module_uses_core_only_and_emits_the_filter_only_when_asked() {
        let g = sample::table();
        let e = Export::new(&g, Path::new("g.toml"), 100.0).unwrap();
        let m = module(&e);
        assert!(m.contains("pub fn synth_gains_eval(p0_deg_s: f64, t_s: f64, k: &mut [f64; NU * NY])"));
        assert!(m.contains("pub struct RollOff") && m.contains("pub fn step(&mut self"));
        assert!(m.contains("let mut d0 = (fabs(p0_deg_s) - 1.5e1) / 1.5e1;"), "{m}");
        for std_only in ["std::", ".abs()", ".clamp(", "Vec", "Box", "String"] {
            assert!(!m.contains(std_only), "{std_only}");
        }
        let mut g = sample::table();
        g.rolloff = None;
        let m = module(&Export::new(&g, Path::new("g.toml"), 100.0).unwrap());
        assert!(m.contains("pub const HAS_ROLLOFF: bool = false;") && !m.contains("struct RollOff"));
    }
}

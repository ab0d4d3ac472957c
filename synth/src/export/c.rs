//! The C99 export: `synth_gains.h` and `synth_gains.c`.
//!
//! Fixed-size `static const` tables, no dynamic memory, no recursion, no
//! library call but `fabs` and `isfinite`. The schedule is evaluated as
//! `ScheduleVariable::delta` and `GainSchedule::eval` do it — (x − offset) /
//! scale, then the two clamping comparisons, then K0 + d0·K1 + d1·K2 entry
//! by entry — so that a compiler that does not contract a·b + c into a fused
//! multiply-add (ISO C mode of GCC, `-ffp-contract=off`, or the STDC
//! FP_CONTRACT pragma the source sets for other compilers) gives the very
//! bits of the Rust evaluation.

use std::fmt::Write;

use super::{ident, Export};
use crate::gains::{ScheduleSource, ScheduleVariable};

/// A double as a C constant that reads back exactly.
fn lit(x: f64) -> String {
    format!("{x:e}")
}

/// Same, parenthesised when negative (to follow a binary operator).
fn plit(x: f64) -> String {
    if x.is_sign_negative() {
        format!("({x:e})")
    } else {
        lit(x)
    }
}

/// A C string literal (octal escapes for anything unusual).
fn cstr(s: &str) -> String {
    let mut o = String::from("\"");
    for b in s.bytes() {
        match b {
            b'"' | b'\\' => {
                o.push('\\');
                o.push(b as char);
            }
            b' '..=b'~' if b != b'?' => o.push(b as char),
            _ => {
                let _ = write!(o, "\\{b:03o}");
            }
        }
    }
    o.push('"');
    o
}

/// A block comment whose text cannot close it early (nor hold a trigraph).
fn comment(lines: &[String]) -> String {
    let mut o = String::from("/*\n");
    for l in lines {
        let _ = writeln!(o, "{}", format!(" * {}", l.replace("*/", "* /").replace("??", "? ?")).trim_end());
    }
    o.push_str(" */\n");
    o
}

/// The preamble under a title line.
fn titled(file: &str, e: &Export) -> Vec<String> {
    let mut l = vec![format!("{file}: gain schedule of the attitude autopilot (C99)."), String::new()];
    l.extend(e.preamble());
    l
}

fn delta_code(o: &mut String, i: usize, v: &ScheduleVariable, mirror: bool) {
    let x = match v.source {
        ScheduleSource::P0DegS => "p0_deg_s",
        ScheduleSource::TS => "t_s",
    };
    // with the mirror every P0 variable sees |P0| (GainSchedule::eval)
    let x = if v.abs || (mirror && v.source == ScheduleSource::P0DegS) { format!("fabs({x})") } else { x.to_string() };
    let _ = writeln!(o, "    /* {} */", super::ascii(&v.name).replace("*/", "* /"));
    let _ = writeln!(o, "    d{i} = ({x} - {}) / {};", plit(v.offset), plit(v.scale));
    // an infinite bound never clamps: its comparison is left out
    if v.lo.is_finite() {
        let _ = writeln!(o, "    if (d{i} < {}) {{\n        d{i} = {};\n    }}", lit(v.lo), lit(v.lo));
    }
    if v.hi.is_finite() {
        let _ = writeln!(o, "    if (d{i} > {}) {{\n        d{i} = {};\n    }}", lit(v.hi), lit(v.hi));
    }
}

fn table(o: &mut String, name: &str, k: &[f64], e: &Export) {
    let _ = writeln!(o, "static const double {name}[SYNTH_GAINS_NU * SYNTH_GAINS_NY] = {{");
    for (i, row) in k.chunks(e.ny()).enumerate() {
        let _ = writeln!(o, "    /* {} */", super::ascii(&e.gains.inputs[i]).replace("*/", "* /"));
        for chunk in row.chunks(4) {
            let _ = writeln!(o, "    {},", chunk.iter().map(|x| lit(*x)).collect::<Vec<_>>().join(", "));
        }
    }
    o.push_str("};\n\n");
}

/// `synth_gains.h`.
pub fn header(e: &Export) -> String {
    let g = e.gains;
    let p = &g.provenance;
    let mut o = comment(&titled("synth_gains.h", e));
    o.push_str("#ifndef SYNTH_GAINS_H\n#define SYNTH_GAINS_H\n\n");
    let _ = writeln!(o, "#define SYNTH_GAINS_SCHEMA_VERSION {}", g.schema_version);
    let _ = writeln!(o, "#define SYNTH_GAINS_NU {}", e.nu());
    let _ = writeln!(o, "#define SYNTH_GAINS_NY {}", e.ny());
    for (m, v) in [
        ("TOOL_VERSION", &e.tool_version),
        ("EXPORTED_UTC", &e.exported_utc),
        ("CREATED_UTC", &p.created_utc),
        ("VEHICLE_HASH", &p.vehicle_hash),
        ("DESIGN_HASH", &p.design_hash),
    ] {
        let _ = writeln!(o, "#define SYNTH_GAINS_{m} {}", cstr(v));
    }
    o.push_str("\n/* Rows of K: the inputs u. */\n");
    for (i, n) in g.inputs.iter().enumerate() {
        let _ = writeln!(o, "#define SYNTH_GAINS_U_{} {i}", ident(n));
    }
    o.push_str("/* Columns of K: the measurements y. */\n");
    for (j, n) in g.measurements.iter().enumerate() {
        let _ = writeln!(o, "#define SYNTH_GAINS_Y_{} {j}", ident(n));
    }
    o.push_str(
        "\n#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n\
         /* 1 when P0 (deg/s) and T (s) are both finite, 0 otherwise. synth_gains_eval\n \
         * gives NaN gains for a NaN argument: check first, hold the last good gains. */\n\
         int synth_gains_valid(double p0_deg_s, double t_s);\n\n\
         /* K at roll rate P0 (deg/s) and flight time T (s), row-major NU x NY:\n \
         * u[i] = sum_j k[i * SYNTH_GAINS_NY + j] * y[j]. Outside the scheduling range\n \
         * the variables are clamped. Reentrant, no side effect but writing k. */\n\
         void synth_gains_eval(double p0_deg_s, double t_s, double k[SYNTH_GAINS_NU * SYNTH_GAINS_NY]);\n",
    );
    match &e.filter {
        Some(f) => {
            let _ = write!(
                o,
                "\n#define SYNTH_GAINS_HAS_ROLLOFF 1\n\
                 /* The filter coefficients hold at this rate only: step it exactly\n \
                 * SYNTH_ROLLOFF_RATE_HZ times per second. */\n\
                 #define SYNTH_ROLLOFF_RATE_HZ {}\n\
                 #define SYNTH_ROLLOFF_SAMPLE_TIME_S {}\n\
                 #define SYNTH_ROLLOFF_OMEGA_RAD_S {}\n\
                 #define SYNTH_ROLLOFF_DAMPING_RATIO {}\n\n\
                 /* State of the roll-off biquads, one per input channel. */\n\
                 typedef struct {{\n    double s1[SYNTH_GAINS_NU];\n    double s2[SYNTH_GAINS_NU];\n}} synth_rolloff_state;\n\n\
                 /* At rest: zero state (zero output for zero input). */\n\
                 void synth_rolloff_init(synth_rolloff_state *state);\n\n\
                 /* One sample: out = H(z) in, per channel (in and out may be the same\n \
                 * array). A non-finite input poisons the state: init again. */\n\
                 void synth_rolloff_step(synth_rolloff_state *state, const double in[SYNTH_GAINS_NU],\n                        double out[SYNTH_GAINS_NU]);\n",
                lit(f.rate_hz),
                lit(f.sample_time_s),
                lit(f.omega_rad_s),
                lit(f.damping_ratio)
            );
        }
        None => o.push_str(
            "\n/* No roll-off filter: the gain table has no `rolloff`; no filter code is generated. */\n\
             #define SYNTH_GAINS_HAS_ROLLOFF 0\n",
        ),
    }
    o.push_str("\n#ifdef __cplusplus\n}\n#endif\n\n#endif /* SYNTH_GAINS_H */\n");
    o
}

/// `synth_gains.c`.
pub fn source(e: &Export) -> String {
    let mut o = comment(&titled("synth_gains.c", e));
    o.push_str(
        "#include \"synth_gains.h\"\n\n#include <math.h>\n\n\
         /* No fused multiply-add: the sums must be rounded as in the reference.\n \
         * (GCC does not know the pragma; in ISO C mode it does not contract.) */\n\
         #if defined(__clang__) || !defined(__GNUC__)\n#pragma STDC FP_CONTRACT OFF\n#endif\n\n",
    );
    let terms = e.terms();
    table(&mut o, "synth_k0", &super::flat(&e.gains.k0), e);
    for (i, (_, k)) in terms.iter().enumerate() {
        table(&mut o, &format!("synth_k{}", i + 1), k, e);
    }
    let signs = e.gains.mirror_signs();
    if let Some(signs) = &signs {
        o.push_str(
            "/* The mirror y -> -y: K = S_u K(|P0|) S_y for P0 < 0: the gains between the planes (-1\n \
             * below) take the sign of P0, passing linearly through 0 near P0 = 0; the others keep it. */\n",
        );
        table(&mut o, "synth_mirror", &super::flat(signs), e);
    }
    o.push_str(
        "int synth_gains_valid(double p0_deg_s, double t_s)\n{\n    \
         return isfinite(p0_deg_s) && isfinite(t_s);\n}\n\n\
         void synth_gains_eval(double p0_deg_s, double t_s, double k[SYNTH_GAINS_NU * SYNTH_GAINS_NY])\n{\n    int i;\n",
    );
    // every declaration first (C90 style, -Wdeclaration-after-statement clean)
    for i in 0..terms.len() {
        let _ = writeln!(o, "    double d{i};");
    }
    if signs.is_some() {
        o.push_str("    double s;\n");
    }
    for (src, name) in [(ScheduleSource::P0DegS, "p0_deg_s"), (ScheduleSource::TS, "t_s")] {
        let used = terms.iter().any(|(v, _)| v.source == src) || (signs.is_some() && src == ScheduleSource::P0DegS);
        if !used {
            let _ = writeln!(o, "    (void)({name});");
        }
    }
    for (i, (v, _)) in terms.iter().enumerate() {
        delta_code(&mut o, i, v, signs.is_some());
    }
    o.push_str("    for (i = 0; i < SYNTH_GAINS_NU * SYNTH_GAINS_NY; ++i) {\n        double x = synth_k0[i];\n");
    for i in 0..terms.len() {
        let _ = writeln!(o, "        x += d{i} * synth_k{}[i];", i + 1);
    }
    o.push_str("        k[i] = x;\n    }\n");
    if let Some(m) = &e.gains.mirror {
        let _ = write!(
            o,
            "    /* the mirror's sign, passing linearly through 0 within |P0| < {} deg/s */\n    \
             s = p0_deg_s / {};\n    if (s < -1.0) {{\n        s = -1.0;\n    }}\n    if (s > 1.0) {{\n        s = 1.0;\n    }}\n    \
             for (i = 0; i < SYNTH_GAINS_NU * SYNTH_GAINS_NY; ++i) {{\n        if (synth_mirror[i] < 0.0) {{\n            \
             k[i] *= s;\n        }}\n    }}\n",
            lit(m.blend_p0_deg_s),
            plit(m.blend_p0_deg_s)
        );
    }
    o.push_str("}\n");
    if let Some(f) = &e.filter {
        let _ = write!(
            o,
            "\n/* Roll-off biquad, Tustin prewarped at w = SYNTH_ROLLOFF_OMEGA_RAD_S, at SYNTH_ROLLOFF_RATE_HZ:\n \
             * H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2). */\n\
             static const double synth_rolloff_b[3] = {{{}, {}, {}}};\n\
             static const double synth_rolloff_a[3] = {{{}, {}, {}}};\n\n\
             void synth_rolloff_init(synth_rolloff_state *state)\n{{\n    int i;\n    \
             for (i = 0; i < SYNTH_GAINS_NU; ++i) {{\n        state->s1[i] = 0.0;\n        state->s2[i] = 0.0;\n    }}\n}}\n\n\
             void synth_rolloff_step(synth_rolloff_state *state, const double in[SYNTH_GAINS_NU],\n                        double out[SYNTH_GAINS_NU])\n{{\n    int i;\n    \
             for (i = 0; i < SYNTH_GAINS_NU; ++i) {{\n        \
             const double x = in[i];\n        \
             const double y = synth_rolloff_b[0] * x + state->s1[i];\n        \
             state->s1[i] = synth_rolloff_b[1] * x - synth_rolloff_a[1] * y + state->s2[i];\n        \
             state->s2[i] = synth_rolloff_b[2] * x - synth_rolloff_a[2] * y;\n        \
             out[i] = y;\n    }}\n}}\n",
            lit(f.b[0]),
            lit(f.b[1]),
            lit(f.b[2]),
            lit(f.a[0]),
            lit(f.a[1]),
            lit(f.a[2])
        );
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::sample;
    use std::path::Path;

    #[test]
    fn export_c_literals_read_back_exactly_and_strings_are_escaped() {
        for x in [0.1, -1.0 / 3.0, 1e-300, -0.0, 6.02e23, f64::MIN_POSITIVE, f64::MAX] {
            let s = lit(x);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
            assert!(s.contains('e'), "{s}: a C floating constant needs the exponent");
        }
        assert_eq!(plit(-2.0), "(-2e0)");
        assert_eq!(cstr("a\"b\\c?\n"), "\"a\\\"b\\\\c\\077\\012\"");
        assert_eq!(comment(&["x */ y".into()]), "/*\n * x * / y\n */\n");
    }

    #[test]
    fn export_c_has_the_api_and_emits_the_filter_only_when_asked() {
        let g = sample::table();
        let e = Export::new(&g, Path::new("g.toml"), 100.0).unwrap();
        let (h, c) = (header(&e), source(&e));
        for s in [
            "#define SYNTH_GAINS_NU 2",
            "#define SYNTH_GAINS_NY 8",
            "#define SYNTH_GAINS_SCHEMA_VERSION 1",
            "void synth_gains_eval(double p0_deg_s, double t_s, double k[SYNTH_GAINS_NU * SYNTH_GAINS_NY]);",
            "int synth_gains_valid(double p0_deg_s, double t_s);",
            "#define SYNTH_ROLLOFF_RATE_HZ 1e2",
            "void synth_rolloff_init(synth_rolloff_state *state);",
            "#define SYNTH_GAINS_Y_INT_THETA 7",
            "#define SYNTH_GAINS_DESIGN_HASH \"def\"",
        ] {
            assert!(h.contains(s), "header lacks {s}");
        }
        assert!(c.contains("    d0 = (fabs(p0_deg_s) - 1.5e1) / 1.5e1;"), "{c}");
        assert!(c.contains("x += d1 * synth_k2[i];") && c.contains("synth_rolloff_step"));
        assert!(!c.contains("malloc") && !c.contains("free("));
        let mut g = sample::table();
        g.rolloff = None;
        let e = Export::new(&g, Path::new("g.toml"), 100.0).unwrap();
        let (h, c) = (header(&e), source(&e));
        assert!(h.contains("#define SYNTH_GAINS_HAS_ROLLOFF 0") && h.contains("No roll-off filter"));
        assert!(!h.contains("synth_rolloff_step") && !c.contains("synth_rolloff"));
    }
}

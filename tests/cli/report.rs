//! `synth report`: the files, their sections and figures, bad input, and the
//! HTML as headless Chromium renders it (issue 8).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use super::{gains_dir, nan_max, nan_min, stderr, synth, tmp};

/// The section headings every report has, in order.
const HEADINGS: [&str; 7] = [
    "Design summary",
    "Closed-loop pole maps",
    "Step responses",
    "Stability margins",
    "Bending-mode stabilisation margins",
    "Robust stability (µ)",
    "Validation runs",
];

const GRID_T: &str = "15,55,95";
const GRID_P0: &str = "0,20";

/// The gain table of the README's first step, made once.
fn table() -> &'static Path {
    static TABLE: OnceLock<PathBuf> = OnceLock::new();
    TABLE.get_or_init(|| {
        let out = tmp("report-rmc");
        let design = gains_dir().join("t55_p20.toml");
        let o = synth(&["rmc", "--models", design.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        out.join("t55_p20.gains.toml")
    })
}

/// A µ result file as `synth mu` writes it: one model, the cheapest
/// uncertainty (the aerodynamic coefficients only) on a short frequency grid.
fn mu_file() -> &'static Path {
    static FILE: OnceLock<PathBuf> = OnceLock::new();
    FILE.get_or_init(|| {
        let out = tmp("report-mu");
        let g = table();
        let o = synth(&[
            "mu",
            "--gains",
            g.to_str().unwrap(),
            "--t",
            "55",
            "--p0",
            "20",
            "--uncertain",
            "cna=0.2",
            "--points",
            "12",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        out.join("margins.json")
    })
}

/// A validation metrics file as `synth validate` writes it: the rigid nominal run, 11 s.
fn validation_file() -> &'static Path {
    static FILE: OnceLock<PathBuf> = OnceLock::new();
    FILE.get_or_init(|| {
        let out = tmp("report-validate");
        let g = table();
        let o = synth(&[
            "validate",
            "--gains",
            g.to_str().unwrap(),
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
        out.join("metrics.json")
    })
}

/// The full report (flexible models, µ and validation given), made once, and how long it took.
fn full_report() -> &'static (PathBuf, Duration) {
    static DIR: OnceLock<(PathBuf, Duration)> = OnceLock::new();
    DIR.get_or_init(|| {
        let out = tmp("report-full");
        let (g, mu, val) = (table(), mu_file(), validation_file());
        let start = Instant::now();
        let o = synth(&[
            "report",
            "--gains",
            g.to_str().unwrap(),
            "--t",
            GRID_T,
            "--p0",
            GRID_P0,
            "--flex",
            "--mu",
            mu.to_str().unwrap(),
            "--validation",
            val.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let took = start.elapsed();
        assert!(o.status.success(), "{}", stderr(&o));
        eprintln!("synth report (6 models, --flex): {took:.1?}");
        (out, took)
    })
}

/// The text of `html` with every tag removed and entities left as they are.
fn strip_tags(html: &str) -> String {
    let mut out = String::new();
    let mut in_tag = false;
    for c in html.chars() {
        match c {
            '<' => in_tag = true,
            '>' => in_tag = false,
            c if !in_tag => out.push(c),
            _ => {}
        }
    }
    out
}

/// `(heading, inner HTML)` of every `<section>` of the report.
fn html_sections(html: &str) -> Vec<(String, String)> {
    html.split("<section id=\"")
        .skip(1)
        .map(|s| {
            let body = &s[..s.find("</section>").expect("closed section")];
            let h = &body[body.find("<h2>").unwrap() + 4..body.find("</h2>").unwrap()];
            (h.replace("&amp;", "&"), body[body.find("</h2>").unwrap() + 5..].to_string())
        })
        .collect()
}

/// Every `<svg …>…</svg>` element of the HTML (plotters does not nest them).
fn svg_elements(html: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(i) = rest.find("<svg") {
        let end = rest[i..].find("</svg>").expect("closed svg") + i + "</svg>".len();
        out.push(&rest[i..end]);
        rest = &rest[end..];
    }
    out
}

/// Parse an SVG element as XML; return how many drawing elements it holds.
fn drawn_elements(svg: &str) -> usize {
    let doc = roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("SVG not well-formed: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc.descendants()
        .filter(|n| {
            matches!(n.tag_name().name(), "polyline" | "path" | "circle" | "line" | "rect" | "polygon" | "text")
        })
        .count()
}

#[test]
fn report_has_every_section_and_well_formed_figures() {
    let (out, _) = full_report();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();

    // every heading, in order, each section with text of its own
    let sections = html_sections(&html);
    let headings: Vec<&str> = sections.iter().map(|(h, _)| h.as_str()).collect();
    assert_eq!(headings, HEADINGS);
    for (h, body) in &sections {
        let text = strip_tags(body);
        assert!(text.split_whitespace().count() >= 5, "section `{h}` is (nearly) empty: {text:?}");
    }
    // the same in the Markdown twin
    let md_sections: Vec<(&str, &str)> =
        md.split("\n## ").skip(1).filter_map(|s| s.split_once('\n')).filter(|(h, _)| *h != "Contents").collect();
    let md_headings: Vec<String> = md_sections.iter().map(|(h, _)| h.replace('\\', "")).collect();
    assert_eq!(md_headings, HEADINGS);
    for (h, body) in &md_sections {
        let body = body.split("\n<a id=").next().unwrap();
        assert!(body.split_whitespace().count() >= 5, "Markdown section `{h}` is (nearly) empty");
    }

    // figures: rigid and flexible pole maps, the step grid, the µ curves
    // (the µ file holds one model with its curve)
    let expected = 4;
    let svgs = svg_elements(&html);
    assert_eq!(svgs.len(), expected, "inline SVG figures");
    assert_eq!(html.matches("<figure").count(), expected);
    for s in &svgs {
        assert!(drawn_elements(s) > 10, "an SVG with almost nothing drawn");
    }
    // the Markdown twin references as many SVG files, all beside it and well-formed
    let refs: Vec<&str> =
        md.lines().filter(|l| l.starts_with("![")).map(|l| &l[l.rfind("](").unwrap() + 2..l.len() - 1]).collect();
    assert_eq!(refs.len(), expected, "{refs:?}");
    for r in &refs {
        assert!(!r.contains('/'), "relative, beside report.md: {r}");
        let text = std::fs::read_to_string(out.join(r)).unwrap_or_else(|e| panic!("{r}: {e}"));
        assert!(drawn_elements(&text[text.find("<svg").unwrap()..]) > 10, "{r}");
    }
    // self-contained: nothing loaded from elsewhere
    for needle in [" src=", "<link", "url(", "href=\"http", "@import"] {
        assert!(!html.contains(needle), "report.html refers to another resource: {needle}");
    }
}

#[test]
fn report_highlights_the_worst_margins_that_synth_margins_computes() {
    let (out, _) = full_report();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let g = table();
    let o = synth(&["margins", "--gains", g.to_str().unwrap(), "--t", GRID_T, "--p0", GRID_P0, "--format", "json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let models = v["models"].as_array().unwrap();
    assert_eq!(models.len(), 6);
    let worst_disk = nan_min(models.iter().map(|m| m["disk_alpha_multiloop"].as_f64().unwrap()));
    // the lower gain margin (dB, ≤ 0) nearest 0 is the worst; this table has no upper one
    let loops: Vec<&serde_json::Value> = models.iter().flat_map(|m| m["loops"].as_array().unwrap().iter()).collect();
    assert!(loops.iter().all(|l| l["gm_upper_db"].is_null()), "an upper gain margin: the worst is then another");
    let worst_lower = nan_max(loops.iter().filter_map(|l| l["gm_lower_db"].as_f64()));
    assert!(worst_lower.is_finite() && worst_lower < 0.0, "{worst_lower}");
    // the rigid margin table is the first table after the margins heading
    let margins = &html[html.find("<section id=\"margins\"").unwrap()..];
    let rigid = &margins[..margins.find("</table>").unwrap()];
    let worst_cells: Vec<String> =
        rigid.split("<td class=\"worst\">").skip(1).map(|s| s[..s.find("</td>").unwrap()].to_string()).collect();
    assert!(worst_cells.contains(&format!("{worst_disk:.3}")), "{worst_disk} not highlighted: {worst_cells:?}");
    assert!(worst_cells.contains(&format!("{worst_lower:.2}")), "{worst_lower} not highlighted: {worst_cells:?}");
    // and nothing better than the worst is highlighted in the multi-loop column: the
    // cells of that column (the 10th, multi-loop disk α at the input) that are highlighted all
    // show the worst value
    let mut highlighted = 0;
    for row in rigid.split("<tr>").skip(2) {
        let cells: Vec<&str> = row.split("<td").skip(1).collect();
        if cells[9].contains("worst") {
            assert!(cells[9].contains(&format!(">{worst_disk:.3}<")), "{row}");
            highlighted += 1;
        }
    }
    assert!(highlighted >= 1, "no multi-loop disk margin highlighted: {rigid}");
}

/// `synth mu`'s worst case re-evaluated on the true closed loop (re-trimmed at the worst
/// parameters, the gain law exact): with the aerodynamic coefficients alone the fit is exact
/// (fit error at round-off), so the true loop has its pole on the axis there, as the LFT does,
/// and is stable at the corners of the box the lower bound calls stable.
#[test]
fn mu_worst_case_puts_the_true_closed_loop_on_the_axis() {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(mu_file()).unwrap()).unwrap();
    let m = &v["models"][0];
    assert!(m["fit_error"].as_f64().unwrap() < 1e-10, "{m}");
    assert!(m["k_max_upper"].as_f64().unwrap().is_finite(), "{m}");
    let check = &m["worst_case_check"];
    let truth = check["abscissa_true_rad_s"].as_f64().unwrap_or_else(|| panic!("no true abscissa: {check}"));
    // measured −6.4e-12 rad/s at (55 s, 20 deg/s), cna = 0.3085 of nominal
    assert!(truth.abs() < 1e-8, "true loop's largest real part {truth:e} at the worst case");
    assert!(check.get("true_unavailable").is_none(), "{check}");
    // the true loop at the two corners of the box the lower bound calls stable: stable, and the
    // status says nothing against the bounds
    let corners = &m["true_corners"];
    assert_eq!((corners["computed"].as_u64(), corners["of"].as_u64()), (Some(2), Some(2)), "{corners}");
    assert_eq!(corners["size"].as_f64(), m["k_max_lower"].as_f64());
    let top = corners["abscissa_rad_s"].as_f64().unwrap();
    assert!(top < 0.0, "the true loop at the lower bound's corners: {top:e}");
    assert!(!m["status"].as_str().unwrap().contains("not confirmed on the true"), "{m}");
    let md = std::fs::read_to_string(mu_file().with_file_name("margins.md")).unwrap();
    assert!(md.contains("true loop's largest Re"), "{md}");
    assert!(md.contains("true loop at the 2/2 corners of the lower bound's box"), "{md}");
}

#[test]
fn report_without_optional_inputs_says_what_is_missing() {
    let out = tmp("report-bare");
    let g = table();
    let o =
        synth(&["report", "--gains", g.to_str().unwrap(), "--t", "55", "--p0", "20", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let sections = html_sections(&html);
    assert_eq!(sections.iter().map(|(h, _)| h.as_str()).collect::<Vec<_>>(), HEADINGS);
    let body = |h: &str| strip_tags(&sections.iter().find(|(x, _)| x == h).unwrap().1);
    let mu = body("Robust stability (µ)");
    assert!(mu.contains("No µ analysis was supplied") && mu.contains("synth mu --gains"), "{mu}");
    let val = body("Validation runs");
    assert!(val.contains("No validation run was supplied") && val.contains("synth validate --gains"), "{val}");
    assert!(body("Bending-mode stabilisation margins").contains("--flex"));
    // rigid pole map and step grid only
    assert_eq!(svg_elements(&html).len(), 2);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("No µ analysis was supplied"));
}

#[test]
fn report_bad_inputs_exit_2_name_the_file_and_key_and_write_nothing() {
    let dir = tmp("report-bad");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out");
    let g = table();
    let g = g.to_str().unwrap();
    let out_s = out.to_str().unwrap();
    let run = |gains: &str, extra: &[&str]| {
        let mut a = vec!["report", "--gains", gains, "--t", "55", "--p0", "20", "--out", out_s];
        a.extend_from_slice(extra);
        synth(&a)
    };
    // missing gain table
    let o = run("/nonexistent/g.gains.toml", &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("/nonexistent/g.gains.toml") && stderr(&o).contains("hint:"), "{}", stderr(&o));
    // a µ file with a bad value
    let mut mu: serde_json::Value = serde_json::json!({"gains": "g", "kind": "rigid", "models": [{
        "t_s": 55.0, "p0_deg_s": 20.0, "parameters": ["cna"], "blocks": [[-2, 0]], "fit_error": 0.0,
        "k_max_lower": "large", "k_max_upper": 2.0, "critical_frequency_rad_s": 1.0, "worst_case": [], "status": "ok"}]});
    let bad_mu = dir.join("bad-mu.json");
    std::fs::write(&bad_mu, mu.to_string()).unwrap();
    let o = run(g, &["--mu", bad_mu.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("bad-mu.json") && e.contains("models[0].k_max_lower") && e.contains("\"large\""), "{e}");
    // a µ file without a required key
    mu["models"][0].as_object_mut().unwrap().remove("status");
    mu["models"][0]["k_max_lower"] = serde_json::json!(1.0);
    std::fs::write(&bad_mu, mu.to_string()).unwrap();
    let o = run(g, &["--mu", bad_mu.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("bad-mu.json") && e.contains("models[0].status") && e.contains("missing"), "{e}");
    // a validation file that is not JSON, and one that is missing
    let bad_val = dir.join("metrics.json");
    std::fs::write(&bad_val, "{\"runs\": [").unwrap();
    let o = run(g, &["--validation", bad_val.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("metrics.json") && stderr(&o).contains("not valid JSON"), "{}", stderr(&o));
    let o = run(g, &["--validation", dir.join("absent.json").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("absent.json"), "{}", stderr(&o));
    assert!(!out.exists(), "nothing written on bad input");
}

// ---- headless Chromium -----------------------------------------------------

const CHROMIUM: &str = "/usr/bin/chromium";

/// Debian's chromium, installed with apt when absent. Failing to install
/// fails the test: the check must not pass by not running.
fn chromium() -> PathBuf {
    if !Path::new(CHROMIUM).exists() {
        eprintln!("{CHROMIUM} absent: installing Debian's chromium package");
        let install = || {
            Command::new("apt-get")
                .args(["install", "-y", "--no-install-recommends", "chromium"])
                .env("DEBIAN_FRONTEND", "noninteractive")
                .status()
                .is_ok_and(|s| s.success())
        };
        if !install() {
            // the package lists may be missing or stale
            let _ = Command::new("apt-get").arg("update").status();
            assert!(
                install(),
                "headless Chromium is needed to check the report's rendering: `apt-get install -y chromium` failed \
                 (run as root with Debian's package archive reachable)"
            );
        }
        assert!(Path::new(CHROMIUM).exists(), "apt installed chromium but {CHROMIUM} is absent");
    }
    PathBuf::from(CHROMIUM)
}

/// Appended to a copy of the report: measures, once the document is parsed
/// and laid out, every figure's SVG (its layout box and the bounding box of
/// what it draws) and every section's rendered text, and writes the verdict
/// as JSON into `<pre id="verdict">`.
const PROBE: &str = r#"<pre id="verdict">no verdict: the probe did not run</pre>
<script>
(function () {
  var figures = Array.prototype.map.call(document.querySelectorAll("figure"), function (f) {
    var svg = f.querySelector("svg");
    if (!svg) { return { id: f.id, svg: false }; }
    var box = svg.getBoundingClientRect();
    var drawn = svg.getBBox();
    return {
      id: f.id, svg: true, width: box.width, height: box.height,
      drawn_width: drawn.width, drawn_height: drawn.height,
      elements: svg.querySelectorAll("polyline, path, circle, line, rect, polygon, text").length
    };
  });
  var sections = Array.prototype.map.call(document.querySelectorAll("section"), function (s) {
    var h = s.querySelector("h2");
    var text = s.innerText.replace(h ? h.innerText : "", "").trim();
    return { id: s.id, heading: h ? h.innerText : "", text_chars: text.length };
  });
  document.getElementById("verdict").textContent = JSON.stringify({
    figures: figures, sections: sections, svgs: document.querySelectorAll("svg").length
  });
})();
</script>
"#;

/// Run chromium on `page` and return the DOM it dumps, killing it after `limit`.
/// Its output goes to files, not pipes: the DOM is larger than a pipe's
/// buffer, and nothing reads a pipe while the child runs.
fn dump_dom(chromium: &Path, page: &Path, profile: &Path, limit: Duration) -> String {
    let dir = page.parent().unwrap();
    let (dom_file, log_file) = (dir.join("dom.html"), dir.join("chromium.log"));
    let mut child = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            &format!("--user-data-dir={}", profile.display()),
            "--dump-dom",
            &format!("file://{}", page.display()),
        ])
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&dom_file).unwrap())
        .stderr(std::fs::File::create(&log_file).unwrap())
        .spawn()
        .expect("start chromium");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for chromium") {
            break status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within {limit:?}; its log is {}", log_file.display());
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let log = std::fs::read_to_string(&log_file).unwrap_or_default();
    assert!(status.success(), "chromium failed ({status}): {log}");
    std::fs::read_to_string(&dom_file).expect("the dumped DOM")
}

#[test]
fn report_renders_in_headless_chromium() {
    let browser = chromium();
    let (out, _) = full_report();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let dir = tmp("report-chromium");
    std::fs::create_dir_all(&dir).unwrap();
    let page = dir.join("probe.html");
    let at = html.rfind("</body>").expect("</body>");
    std::fs::write(&page, format!("{}{PROBE}{}", &html[..at], &html[at..])).unwrap();
    let start = Instant::now();
    let dom = dump_dom(&browser, &page, &dir.join("profile"), Duration::from_secs(90));
    eprintln!("chromium --dump-dom: {:.1?}", start.elapsed());
    let verdict = dom
        .split("<pre id=\"verdict\">")
        .nth(1)
        .and_then(|s| s.split("</pre>").next())
        .unwrap_or_else(|| panic!("no verdict in the dumped DOM ({} bytes)", dom.len()))
        .replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    let v: serde_json::Value =
        serde_json::from_str(&verdict).unwrap_or_else(|e| panic!("verdict is not JSON ({e}): {verdict}"));
    eprintln!("chromium verdict: {v}");
    let figures = v["figures"].as_array().unwrap();
    assert_eq!(figures.len(), 4, "figures rendered: {v}");
    assert_eq!(v["svgs"], 4);
    for f in figures {
        assert_eq!(f["svg"], true, "{f}");
        for k in ["width", "height", "drawn_width", "drawn_height"] {
            assert!(f[k].as_f64().unwrap() > 50.0, "figure {} has {k} {}", f["id"], f[k]);
        }
        assert!(f["elements"].as_u64().unwrap() > 10, "{f}");
    }
    let sections = v["sections"].as_array().unwrap();
    let headings: Vec<&str> = sections.iter().map(|s| s["heading"].as_str().unwrap()).collect();
    assert_eq!(headings, HEADINGS);
    for s in sections {
        assert!(s["text_chars"].as_u64().unwrap() > 20, "section {} renders (nearly) empty: {s}", s["id"]);
    }
}

//! The report as one self-contained HTML file: the CSS is inline, every figure
//! is an inline `<svg>` element, and nothing refers to any other file or
//! address, so the file can be mailed or archived on its own.

use std::fmt::Write as _;

use super::document::{Block, Document, Table};

/// Text made safe for HTML element content and quoted attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str = "\
body{font-family:sans-serif;margin:2em auto;max-width:1200px;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.6em;margin-bottom:.2em}
.byline{color:#555;margin:.1em 0}
nav ol{columns:2}
section{border-top:1px solid #ccc;margin-top:2em;padding-top:.5em}
h2{font-size:1.3em}
h3{font-size:1.1em;margin-top:1.5em}
table{border-collapse:collapse;margin:.5em 0 1.5em;font-size:.85em}
caption{text-align:left;font-weight:bold;padding:.3em 0}
th,td{border:1px solid #bbb;padding:.2em .5em;text-align:right}
th{background:#eee}
td.text{text-align:left}
td.worst{background:#fde2b8;font-weight:bold}
td.alarm{color:#b00000;font-weight:bold}
.notice{background:#fff4d6;border-left:4px solid #e0a000;padding:.5em 1em}
pre.command{background:#f4f4f4;padding:.5em 1em;overflow-x:auto}
figure{margin:1em 0}
figure svg{max-width:100%;height:auto;display:block}
figcaption{color:#444;font-style:italic;margin-top:.3em}
.legend{font-size:.85em;color:#555}
";

/// Render the document.
pub fn render(doc: &Document) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n{STYLE}</style>\n</head>\n<body>\n<header>\n<h1>{}</h1>\n",
        escape(&doc.title),
        escape(&doc.title)
    );
    for line in &doc.byline {
        let _ = writeln!(s, "<p class=\"byline\">{}</p>", escape(line));
    }
    s.push_str("</header>\n<nav>\n<ol>\n");
    for sec in &doc.sections {
        let _ = writeln!(s, "<li><a href=\"#{}\">{}</a></li>", escape(&sec.id), escape(&sec.heading));
    }
    s.push_str("</ol>\n</nav>\n");
    let mut figure_number = 0;
    for sec in &doc.sections {
        let _ = writeln!(s, "<section id=\"{}\">\n<h2>{}</h2>", escape(&sec.id), escape(&sec.heading));
        for b in &sec.blocks {
            match b {
                Block::Subheading(t) => {
                    let _ = writeln!(s, "<h3>{}</h3>", escape(t));
                }
                Block::Paragraph(t) => {
                    let _ = writeln!(s, "<p>{}</p>", escape(t));
                }
                Block::Notice(t) => {
                    let _ = writeln!(s, "<p class=\"notice\">{}</p>", escape(t));
                }
                Block::Command(t) => {
                    let _ = writeln!(s, "<pre class=\"command\"><code>{}</code></pre>", escape(t));
                }
                Block::Table(t) => table(&mut s, t),
                Block::Figure(f) => {
                    figure_number += 1;
                    // the SVG is plotters' output, already well-formed markup: inlined as is
                    let _ = writeln!(
                        s,
                        "<figure id=\"figure-{figure_number}\">\n{}\n<figcaption>Figure {figure_number}: {}</figcaption>\n</figure>",
                        f.svg,
                        escape(&f.caption)
                    );
                }
            }
        }
        s.push_str("</section>\n");
    }
    s.push_str("</body>\n</html>\n");
    s
}

fn table(s: &mut String, t: &Table) {
    let mask = t.worst_mask();
    let _ = writeln!(s, "<table>\n<caption>{}</caption>\n<thead><tr>", escape(&t.caption));
    for c in &t.columns {
        let _ = write!(s, "<th>{}</th>", escape(&c.header));
    }
    s.push_str("</tr></thead>\n<tbody>\n");
    for (r, row) in t.rows.iter().enumerate() {
        s.push_str("<tr>");
        for (c, cell) in row.iter().enumerate() {
            let mut classes = Vec::new();
            if cell.value.is_none() {
                classes.push("text");
            }
            if mask[r][c] {
                classes.push("worst");
            }
            if cell.alarm {
                classes.push("alarm");
            }
            if classes.is_empty() {
                let _ = write!(s, "<td>{}</td>", escape(&cell.text));
            } else {
                let _ = write!(s, "<td class=\"{}\">{}</td>", classes.join(" "), escape(&cell.text));
            }
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody>\n</table>\n");
    if t.columns.iter().any(|c| c.worst.is_some()) {
        s.push_str("<p class=\"legend\">Highlighted: the worst case of each column.</p>\n");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::document::{Cell, Column, Figure, Section, Worst};

    fn doc_with(blocks: Vec<Block>) -> Document {
        Document {
            title: "T <&> \"q\"".into(),
            byline: vec!["by <me>".into()],
            sections: vec![Section { id: "s".into(), heading: "H & h".into(), blocks }],
        }
    }

    #[test]
    fn text_is_escaped_everywhere_and_svg_is_inlined() {
        let html = render(&doc_with(vec![
            Block::Paragraph("a < b && c > d".into()),
            Block::Command("synth report --gains 'x y'".into()),
            Block::Table(Table {
                caption: "<caption>".into(),
                columns: vec![Column::plain("<th>")],
                rows: vec![vec![Cell::text("<script>alert(1)</script>")]],
            }),
            Block::Figure(Figure { file: "f.svg".into(), caption: "fig & co".into(), svg: "<svg><g/></svg>".into() }),
        ]));
        assert!(html.contains("<title>T &lt;&amp;&gt; &quot;q&quot;</title>"), "{html}");
        assert!(html.contains("<p>a &lt; b &amp;&amp; c &gt; d</p>"));
        assert!(html.contains("synth report --gains &#39;x y&#39;"));
        assert!(html.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
        assert!(!html.contains("<script>"), "no markup gets through from text");
        assert!(html.contains("<h2>H &amp; h</h2>") && html.contains("by &lt;me&gt;"));
        assert!(html.contains("<svg><g/></svg>\n<figcaption>Figure 1: fig &amp; co</figcaption>"));
        // self-contained: no address of another resource
        for needle in ["src=", "href=\"http", "<link", "url("] {
            assert!(!html.contains(needle), "{needle}");
        }
    }

    #[test]
    fn worst_cells_get_the_class_in_the_row_computed_independently() {
        // phase margins with signs: the worst is the one of smallest magnitude
        let pm = [35.0, -12.5, 48.0, 20.0, -60.0];
        // lower gain margins in dB (≤ 0): the worst is the one nearest 0, the largest
        let gm = [-6.0, -3.5, -9.0, -2.0, -4.0];
        let t = Table {
            caption: "margins".into(),
            columns: vec![
                Column::plain("model"),
                Column::worst("PM", Worst::SmallestMagnitude),
                Column::worst("GM lower", Worst::Largest),
            ],
            rows: pm
                .iter()
                .zip(&gm)
                .enumerate()
                .map(|(i, (p, g))| {
                    vec![Cell::text(format!("m{i}")), Cell::number(Some(*p), 1), Cell::number(Some(*g), 1)]
                })
                .collect(),
        };
        let expect_pm = (0..pm.len()).min_by(|&a, &b| pm[a].abs().total_cmp(&pm[b].abs())).unwrap();
        let expect_gm = (0..gm.len()).max_by(|&a, &b| gm[a].total_cmp(&gm[b])).unwrap();
        let html = render(&doc_with(vec![Block::Table(t)]));
        let rows: Vec<&str> = html.split("<tr>").skip(2).map(|r| &r[..r.find("</tr>").unwrap()]).collect();
        assert_eq!(rows.len(), pm.len());
        for (i, row) in rows.iter().enumerate() {
            let cells: Vec<&str> = row.split("<td").skip(1).collect();
            assert_eq!(cells[1].contains("worst"), i == expect_pm, "PM row {i}: {row}");
            assert_eq!(cells[2].contains("worst"), i == expect_gm, "GM row {i}: {row}");
            assert!(!cells[0].contains("worst"));
        }
    }
}

//! The report's Markdown twin: the same sections and tables as the HTML, the
//! figures as SVG files beside it referenced by relative path, and the worst
//! cases in bold.

use std::fmt::Write as _;

use super::document::{Block, Document, Table};

/// Text made literal in Markdown: the characters that would start emphasis,
/// code, links, raw HTML or (in tables) a new cell are backslash-escaped.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '\\' | '*' | '_' | '`' | '[' | ']' | '|' | '#' => {
                out.push('\\');
                out.push(c);
            }
            // an escaped `<` still starts raw HTML in some renderers; the entity never does
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '\n' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// Render the document; figures are referenced as `Figure::file`, relative to the Markdown file.
pub fn render(doc: &Document) -> String {
    let mut s = format!("# {}\n\n", escape(&doc.title));
    for line in &doc.byline {
        let _ = writeln!(s, "{}  ", escape(line));
    }
    s.push_str("\n## Contents\n\n");
    for (i, sec) in doc.sections.iter().enumerate() {
        let _ = writeln!(s, "{}. [{}](#{})", i + 1, escape(&sec.heading), sec.id);
    }
    let mut figure_number = 0;
    for sec in &doc.sections {
        // an explicit anchor: heading slugs differ between renderers
        let _ = write!(s, "\n<a id=\"{}\"></a>\n\n## {}\n\n", sec.id, escape(&sec.heading));
        for b in &sec.blocks {
            match b {
                Block::Subheading(t) => {
                    let _ = write!(s, "### {}\n\n", escape(t));
                }
                Block::Paragraph(t) => {
                    let _ = write!(s, "{}\n\n", escape(t));
                }
                Block::Notice(t) => {
                    let _ = write!(s, "> **{}**\n\n", escape(t));
                }
                Block::Command(t) => {
                    let _ = write!(s, "```sh\n{t}\n```\n\n");
                }
                Block::Table(t) => table(&mut s, t),
                Block::Figure(f) => {
                    figure_number += 1;
                    let caption = escape(&f.caption);
                    let _ = write!(
                        s,
                        "![Figure {figure_number}: {caption}]({})\n\n*Figure {figure_number}: {caption}*\n\n",
                        f.file
                    );
                }
            }
        }
    }
    s
}

fn table(s: &mut String, t: &Table) {
    let mask = t.worst_mask();
    let _ = write!(s, "**{}**\n\n|", escape(&t.caption));
    for c in &t.columns {
        let _ = write!(s, " {} |", escape(&c.header));
    }
    s.push_str("\n|");
    for (c, col) in t.columns.iter().enumerate() {
        // numbers right-aligned, text left
        let numeric = col.worst.is_some() || t.rows.iter().any(|r| r.get(c).is_some_and(|x| x.value.is_some()));
        s.push_str(if numeric { "---:|" } else { "---|" });
    }
    s.push('\n');
    for (r, row) in t.rows.iter().enumerate() {
        s.push('|');
        for (c, cell) in row.iter().enumerate() {
            let text = escape(&cell.text);
            if mask[r][c] || cell.alarm {
                let _ = write!(s, " **{text}** |");
            } else {
                let _ = write!(s, " {text} |");
            }
        }
        s.push('\n');
    }
    if t.columns.iter().any(|c| c.worst.is_some()) {
        s.push_str("\nIn bold: the worst case of each column.\n");
    }
    s.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::document::{Cell, Column, Figure, Section, Worst};

    #[test]
    fn markdown_escapes_text_bolds_the_worst_and_links_figures() {
        let values = [0.8_f64, 0.35, 0.9];
        let expect = (0..3).min_by(|&a, &b| values[a].total_cmp(&values[b])).unwrap();
        let doc = Document {
            title: "gains_t55 | *x*".into(),
            byline: vec![],
            sections: vec![Section {
                id: "margins".into(),
                heading: "Margins".into(),
                blocks: vec![
                    Block::Paragraph("<b>not html</b> a|b".into()),
                    Block::Table(Table {
                        caption: "disk".into(),
                        columns: vec![Column::plain("name"), Column::worst("α", Worst::Smallest)],
                        rows: values
                            .iter()
                            .enumerate()
                            .map(|(i, v)| vec![Cell::text(format!("l{i}")), Cell::number(Some(*v), 2)])
                            .collect(),
                    }),
                    Block::Figure(Figure {
                        file: "poles_rigid.svg".into(),
                        caption: "poles".into(),
                        svg: String::new(),
                    }),
                ],
            }],
        };
        let md = render(&doc);
        assert!(md.starts_with("# gains\\_t55 \\| \\*x\\*\n"), "{md}");
        assert!(md.contains("&lt;b&gt;not html&lt;/b&gt; a\\|b"));
        let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| l")).collect();
        assert_eq!(rows.len(), 3);
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(r.contains("**"), i == expect, "{r}");
        }
        assert!(md.contains("![Figure 1: poles](poles_rigid.svg)"));
        assert!(md.contains("<a id=\"margins\"></a>\n\n## Margins"));
    }
}

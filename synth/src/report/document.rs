//! The report as a layout-neutral document: sections of paragraphs, commands,
//! tables and figures. [`super::data`] builds it from the computed results;
//! [`super::html`] and [`super::markdown`] only render it, so both files say
//! exactly the same thing.

/// The whole report.
#[derive(Debug, Clone, PartialEq)]
pub struct Document {
    pub title: String,
    /// Lines under the title (what was analysed, when, by which tool).
    pub byline: Vec<String>,
    pub sections: Vec<Section>,
}

/// One top-level section (an `<section id>` in HTML, a `##` heading in Markdown).
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// HTML id and anchor: lowercase letters, digits and hyphens.
    pub id: String,
    pub heading: String,
    pub blocks: Vec<Block>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// A third-level heading inside a section.
    Subheading(String),
    /// Plain text.
    Paragraph(String),
    /// A statement the reader must not miss (an analysis not supplied, a model
    /// that is unstable).
    Notice(String),
    /// A command line to run, shown verbatim.
    Command(String),
    Table(Table),
    Figure(Figure),
}

/// Which value of a column is the worst case, for highlighting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Worst {
    /// The smallest value (a gain margin above 1, a disk margin, a delay margin).
    Smallest,
    /// The largest value (a settling time, an overshoot, the lower gain margin in dB, which is ≤ 0).
    Largest,
    /// The value nearest zero (a phase margin, whose sign is kept but whose size is what protects).
    SmallestMagnitude,
}

/// One table cell: its text, the number it shows (for worst-case search), and
/// whether it reports a failure in itself (an unstable loop, a failed run).
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub text: String,
    pub value: Option<f64>,
    pub alarm: bool,
}

impl Cell {
    pub fn text(text: impl Into<String>) -> Self {
        Self { text: text.into(), value: None, alarm: false }
    }

    /// A number shown with `decimals` decimals; "—" (and no value) when absent or not finite.
    ///
    /// The value kept is the one shown, rounded: the worst case of a column is
    /// then what the reader sees, and cells that read the same are all worst.
    pub fn number(value: Option<f64>, decimals: usize) -> Self {
        match value.filter(|v| v.is_finite()) {
            Some(v) => Self::shown(format!("{v:.decimals$}")),
            None => Self::text("—"),
        }
    }

    /// A number in scientific notation (the value kept rounded, as for [`Cell::number`]).
    pub fn scientific(value: f64, decimals: usize) -> Self {
        if value.is_finite() {
            Self::shown(format!("{value:.decimals$e}"))
        } else {
            Self::text("—")
        }
    }

    fn shown(text: String) -> Self {
        let value = text.parse::<f64>().ok();
        Self { text, value, alarm: false }
    }

    pub fn alarm(text: impl Into<String>) -> Self {
        Self { text: text.into(), value: None, alarm: true }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    pub header: String,
    pub worst: Option<Worst>,
}

impl Column {
    pub fn plain(header: &str) -> Self {
        Self { header: header.into(), worst: None }
    }

    pub fn worst(header: &str, worst: Worst) -> Self {
        Self { header: header.into(), worst: Some(worst) }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub caption: String,
    pub columns: Vec<Column>,
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// The rows holding the worst value of column `col` (all of them when
    /// several tie), in row order; empty when the column has no worst case or
    /// no numbers. Cells without a value (no margin, not finite) are not
    /// candidates: a loop without a margin is flagged by its own alarm cell.
    pub fn worst_rows(&self, col: usize) -> Vec<usize> {
        let Some(worst) = self.columns.get(col).and_then(|c| c.worst) else {
            return Vec::new();
        };
        // the key is smallest for the worst value
        let key = |v: f64| match worst {
            Worst::Smallest => v,
            Worst::Largest => -v,
            Worst::SmallestMagnitude => v.abs(),
        };
        let keys: Vec<Option<f64>> =
            self.rows.iter().map(|r| r.get(col).and_then(|c| c.value).filter(|v| v.is_finite()).map(key)).collect();
        let Some(best_key) = keys.iter().flatten().copied().reduce(f64::min) else {
            return Vec::new();
        };
        keys.iter().enumerate().filter(|(_, k)| **k == Some(best_key)).map(|(i, _)| i).collect()
    }

    /// `worst[row][col]`: whether that cell is a worst case of its column.
    pub fn worst_mask(&self) -> Vec<Vec<bool>> {
        let worst: Vec<Vec<usize>> = (0..self.columns.len()).map(|c| self.worst_rows(c)).collect();
        self.rows
            .iter()
            .enumerate()
            .map(|(r, row)| (0..row.len()).map(|c| worst.get(c).is_some_and(|w| w.contains(&r))).collect())
            .collect()
    }
}

/// A figure, drawn as SVG by the gathering code.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File name of the SVG beside report.md (letters, digits, `_`, `-`, ending in `.svg`).
    pub file: String,
    pub caption: String,
    /// The `<svg>…</svg>` element, without an XML declaration.
    pub svg: String,
}

impl Document {
    /// Every figure, in document order.
    pub fn figures(&self) -> Vec<&Figure> {
        self.sections
            .iter()
            .flat_map(|s| &s.blocks)
            .filter_map(|b| match b {
                Block::Figure(f) => Some(f),
                _ => None,
            })
            .collect()
    }
}

/// The `<svg …>…</svg>` element of an SVG file: what precedes the element (an
/// XML declaration, a doctype, comments) is dropped so that it can be inlined
/// in HTML. None when the text has no `<svg` element.
pub fn svg_element(file_text: &str) -> Option<String> {
    let start = file_text.find("<svg")?;
    let end = file_text.rfind("</svg>")? + "</svg>".len();
    (end > start).then(|| file_text[start..end].to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(worst: Worst, values: &[Option<f64>]) -> Table {
        Table {
            caption: "t".into(),
            columns: vec![Column::plain("name"), Column::worst("x", worst)],
            rows: values
                .iter()
                .enumerate()
                .map(|(i, v)| vec![Cell::text(format!("r{i}")), Cell::number(*v, 3)])
                .collect(),
        }
    }

    #[test]
    fn worst_rows_follow_the_column_rule_and_skip_missing_values() {
        let v = [Some(3.0), None, Some(-0.5), Some(7.0), Some(-0.5), Some(f64::NAN)];
        assert_eq!(table(Worst::Smallest, &v).worst_rows(1), vec![2, 4], "ties are all worst");
        assert_eq!(table(Worst::Largest, &v).worst_rows(1), vec![3]);
        assert_eq!(table(Worst::SmallestMagnitude, &v).worst_rows(1), vec![2, 4]);
        assert!(table(Worst::Smallest, &v).worst_rows(0).is_empty(), "no rule, no worst");
        assert!(table(Worst::Smallest, &[None, None]).worst_rows(1).is_empty());
    }

    #[test]
    fn cells_that_read_the_same_are_worst_together() {
        // 0.8004 and 0.7996 both read 0.800: the reader cannot tell them apart
        let t = table(Worst::Smallest, &[Some(0.8004), Some(0.7996), Some(0.9)]);
        assert_eq!(t.worst_rows(1), vec![0, 1]);
        assert_eq!(Cell::scientific(1.23456e-7, 2).value, Some(1.23e-7));
    }

    #[test]
    fn svg_element_drops_the_prolog() {
        let s = svg_element("<?xml version=\"1.0\"?>\n<svg a=\"1\"><g/></svg>\n").unwrap();
        assert_eq!(s, "<svg a=\"1\"><g/></svg>");
        assert!(svg_element("<html/>").is_none());
    }
}

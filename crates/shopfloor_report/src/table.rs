//! Markdown tables with aligned columns, for terminals and `.md` reports.

/// A table of strings with a header row.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
    right_align: Vec<bool>,
}

impl Table {
    /// A table with these column names.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        let header: Vec<String> = header.into_iter().map(Into::into).collect();
        let n = header.len();
        Self {
            header,
            rows: Vec::new(),
            right_align: vec![false; n],
        }
    }

    /// Adds a row (shorter rows are padded with empty cells).
    pub fn row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) -> &mut Self {
        let mut r: Vec<String> = cells.into_iter().map(Into::into).collect();
        r.resize(self.header.len(), String::new());
        for (i, c) in r.iter().enumerate() {
            if self.rows.is_empty() {
                self.right_align[i] = looks_numeric(c);
            } else if !looks_numeric(c) && !c.is_empty() {
                self.right_align[i] = false;
            }
        }
        self.rows.push(r);
        self
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Renders as a Markdown table with padded columns.
    pub fn to_markdown(&self) -> String {
        let n = self.header.len();
        let mut width: Vec<usize> = self
            .header
            .iter()
            .map(|h| h.chars().count().max(3))
            .collect();
        for r in &self.rows {
            for (i, c) in r.iter().enumerate() {
                width[i] = width[i].max(c.chars().count());
            }
        }
        let line = |cells: &[String], out: &mut String| {
            out.push('|');
            for i in 0..n {
                let c = &cells[i];
                let pad = width[i] - c.chars().count();
                if self.right_align[i] {
                    out.push_str(&format!(" {}{} |", " ".repeat(pad), c));
                } else {
                    out.push_str(&format!(" {}{} |", c, " ".repeat(pad)));
                }
            }
            out.push('\n');
        };
        let mut out = String::new();
        line(&self.header, &mut out);
        out.push('|');
        for (w, right) in width.iter().zip(&self.right_align) {
            if *right {
                out.push_str(&format!(" {}: |", "-".repeat(w - 1)));
            } else {
                out.push_str(&format!(" {} |", "-".repeat(*w)));
            }
        }
        out.push('\n');
        for r in &self.rows {
            line(r, &mut out);
        }
        out
    }
}

fn looks_numeric(s: &str) -> bool {
    let t = s.trim().trim_end_matches('%');
    !t.is_empty()
        && t.split_whitespace()
            .next()
            .is_some_and(|w| w.parse::<f64>().is_ok())
}

impl std::fmt::Display for Table {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.to_markdown())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_aligned() {
        let mut t = Table::new(["arm", "success"]);
        t.row(["late", "95.0%"]).row(["pure", "12.5%"]);
        let md = t.to_markdown();
        assert_eq!(
            md,
            "| arm  | success |\n| ---- | ------: |\n| late |   95.0% |\n| pure |   12.5% |\n"
        );
    }
}

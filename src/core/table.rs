//! Tables as plain data: what a study wants shown as a table (column headers, rows of
//! cells holding numbers with their format, or text), stored with the study's record and
//! written as Markdown by the report. Nothing here renders; [`Table::markdown`] is the
//! one text form the report uses.

use serde::{Deserialize, Serialize};

/// How a number is written.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    /// Fixed point with this many decimals: `0.12345`.
    Fixed(usize),
    /// Fixed point with an explicit sign: `+0.123`.
    SignedFixed(usize),
    /// Scientific with this many decimals: `1.23e-4`.
    Scientific(usize),
    /// As [`Format::Scientific`] with an explicit sign: `+1.23e-4`.
    SignedScientific(usize),
    /// The value times 100 with this many decimals and ` %`: `1.23 %`.
    Percent(usize),
    /// As [`Format::Percent`] with an explicit sign: `+1.23 %`.
    SignedPercent(usize),
    /// Shortest text that reads back as the same f64 (Rust's `{}`): `0.01`, `5000`.
    Plain,
}

impl Format {
    /// `value` written in this format.
    pub fn write(self, value: f64) -> String {
        match self {
            Format::Fixed(d) => format!("{value:.d$}"),
            Format::SignedFixed(d) => format!("{value:+.d$}"),
            Format::Scientific(d) => format!("{value:.d$e}"),
            Format::SignedScientific(d) => format!("{value:+.d$e}"),
            Format::Percent(d) => format!("{:.d$} %", 100.0 * value),
            Format::SignedPercent(d) => format!("{:+.d$} %", 100.0 * value),
            Format::Plain => format!("{value}"),
        }
    }
}

/// One cell of a table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Entry {
    /// Text as written.
    Text(String),
    /// A number and how to write it (stored as a JSON number, or `"inf"`, `"-inf"`,
    /// `"nan"`: an infinite contrast is a row label).
    Number {
        #[serde(with = "real_serde")]
        value: f64,
        format: Format,
    },
    /// A mean and the half-width of its interval, both in `format`: `m ± h`.
    Interval {
        #[serde(with = "real_serde")]
        mean: f64,
        #[serde(with = "real_serde")]
        half_width: f64,
        format: Format,
    },
    /// Entries written one after the other, separated by a space (e.g. a value and its
    /// error in parentheses).
    Joined(Vec<Entry>),
    /// An entry in parentheses.
    Parenthesized(Box<Entry>),
}

impl Entry {
    /// Text.
    pub fn text(s: impl Into<String>) -> Entry {
        Entry::Text(s.into())
    }

    /// A number in `format`.
    pub fn number(value: f64, format: Format) -> Entry {
        Entry::Number { value, format }
    }

    /// A mean ± half-width in `format`.
    pub fn interval(mean: f64, half_width: f64, format: Format) -> Entry {
        Entry::Interval {
            mean,
            half_width,
            format,
        }
    }

    /// This entry followed by `other` in parentheses: `value (error)`.
    pub fn with_note(self, other: Entry) -> Entry {
        Entry::Joined(vec![self, Entry::Parenthesized(Box::new(other))])
    }

    /// This entry followed by the unit `unit`: `2.50 s`.
    pub fn unit(self, unit: &str) -> Entry {
        Entry::Joined(vec![self, Entry::text(unit)])
    }

    /// The entry as Markdown cell text.
    pub fn write(&self) -> String {
        match self {
            Entry::Text(s) => s.clone(),
            Entry::Number { value, format } => format.write(*value),
            Entry::Interval {
                mean,
                half_width,
                format,
            } => format!("{} ± {}", format.write(*mean), format.write(*half_width)),
            Entry::Joined(parts) => parts.iter().map(Entry::write).collect::<Vec<_>>().join(" "),
            Entry::Parenthesized(inner) => format!("({})", inner.write()),
        }
    }

    /// The number the entry holds (the mean of an interval, the first number of a joined
    /// entry), if any.
    pub fn value(&self) -> Option<f64> {
        match self {
            Entry::Text(_) => None,
            Entry::Number { value, .. } => Some(*value),
            Entry::Interval { mean, .. } => Some(*mean),
            Entry::Joined(parts) => parts.iter().find_map(Entry::value),
            Entry::Parenthesized(inner) => inner.value(),
        }
    }
}

impl From<&str> for Entry {
    fn from(s: &str) -> Entry {
        Entry::Text(s.to_string())
    }
}

impl From<String> for Entry {
    fn from(s: String) -> Entry {
        Entry::Text(s)
    }
}

/// A table: an identifier (the study's Markdown names it by [`Table::placeholder`]),
/// column headers and rows of entries (each row as long as the headers).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table {
    pub id: String,
    pub headers: Vec<String>,
    pub rows: Vec<Vec<Entry>>,
}

impl Table {
    /// An empty table `id` with `headers`.
    pub fn new<S: Into<String>>(id: &str, headers: impl IntoIterator<Item = S>) -> Table {
        Table {
            id: id.to_string(),
            headers: headers.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row.
    pub fn push(&mut self, row: Vec<Entry>) {
        self.rows.push(row);
    }

    /// The line of a study's Markdown that the report replaces by this table.
    pub fn placeholder(&self) -> String {
        placeholder(&self.id)
    }

    /// The table in Markdown (header, separator, rows; every line ends with a newline).
    pub fn markdown(&self) -> String {
        // An empty cell is written `| |`.
        let line = |cells: Vec<String>| {
            let mut l = String::from("|");
            for c in cells {
                if c.is_empty() {
                    l.push_str(" |");
                } else {
                    l.push_str(&format!(" {c} |"));
                }
            }
            l.push('\n');
            l
        };
        let mut s = line(self.headers.clone());
        s.push('|');
        for _ in &self.headers {
            s.push_str("---|");
        }
        s.push('\n');
        for row in &self.rows {
            s.push_str(&line(row.iter().map(Entry::write).collect()));
        }
        s
    }
}

/// The placeholder line of the table `id` (see [`Table::placeholder`]).
pub fn placeholder(id: &str) -> String {
    format!("<!-- table {id} -->")
}

/// `markdown` with every placeholder line of a table of `tables` replaced by that table
/// (the table's lines end with a newline, as the placeholder line's did).
pub fn fill(markdown: &str, tables: &[Table]) -> String {
    if tables.is_empty() {
        return markdown.to_string();
    }
    let mut out = String::with_capacity(markdown.len());
    for line in markdown.split_inclusive('\n') {
        let bare = line.trim_end_matches('\n');
        match tables.iter().find(|t| t.placeholder() == bare) {
            Some(t) => {
                let table = t.markdown();
                if line.ends_with('\n') {
                    out.push_str(&table);
                } else {
                    out.push_str(table.trim_end_matches('\n'));
                }
            }
            None => out.push_str(line),
        }
    }
    out
}

/// Serde form of any `f64`: a JSON number, or the string `"inf"`, `"-inf"` or `"nan"`
/// (JSON has neither infinity nor NaN, which serde_json would write as `null` and not
/// read back).
mod real_serde {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    enum Stored {
        Number(f64),
        Text(String),
    }

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        let stored = match *x {
            x if x.is_finite() => Stored::Number(x),
            x if x.is_nan() => Stored::Text("nan".into()),
            x if x > 0.0 => Stored::Text("inf".into()),
            _ => Stored::Text("-inf".into()),
        };
        stored.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match Stored::deserialize(d)? {
            Stored::Number(x) => Ok(x),
            Stored::Text(t) => match t.as_str() {
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                "nan" => Ok(f64::NAN),
                _ => Err(serde::de::Error::custom(format!(
                    "'{t}' is not a number, \"inf\", \"-inf\" or \"nan\""
                ))),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_of_a_table_and_its_placeholder() {
        let mut t = Table::new("t", ["quantity", "value"]);
        t.push(vec![
            Entry::text("E"),
            Entry::interval(1.234567, 0.0123, Format::Fixed(5))
                .with_note(Entry::number(-0.01234, Format::SignedPercent(2))),
        ]);
        t.push(vec![
            "G".into(),
            Entry::number(2.5e-5, Format::Scientific(2)),
        ]);
        assert_eq!(
            t.markdown(),
            "| quantity | value |\n|---|---|\n| E | 1.23457 ± 0.01230 (-1.23 %) |\n\
             | G | 2.50e-5 |\n"
        );
        let text = format!("before\n\n{}\nafter\n", t.placeholder());
        assert_eq!(
            fill(&text, &[t.clone()]),
            format!("before\n\n{}after\n", t.markdown())
        );
        assert_eq!(t.rows[0][1].value(), Some(1.234567));
        // Text without a placeholder is left as it is.
        assert_eq!(fill("no table\n", &[t]), "no table\n");
    }

    /// A stored table reads back as the same table, infinite and NaN numbers included
    /// (a rigid fibre's contrast is a row label), so a stored study is reused.
    #[test]
    fn a_table_with_infinite_and_nan_numbers_reads_back_the_same() {
        let mut t = Table::new("t", ["contrast", "value"]);
        for c in [0.0, 1e-2, f64::INFINITY, f64::NEG_INFINITY] {
            t.push(vec![
                Entry::number(c, Format::Plain),
                Entry::interval(c, 0.5, Format::Fixed(2)),
            ]);
        }
        t.push(vec![Entry::number(f64::NAN, Format::Plain), "x".into()]);
        let json = serde_json::to_string(&t).unwrap();
        assert!(!json.contains("null"), "{json}");
        let back: Table = serde_json::from_str(&json).unwrap();
        assert_eq!(back.rows[..4], t.rows[..4]);
        assert!(back.rows[4][0].value().unwrap().is_nan());
        assert_eq!(back.markdown(), t.markdown());
        let bad = json.replacen("\"inf\"", "\"infinite\"", 1);
        assert!(serde_json::from_str::<Table>(&bad).is_err());
    }
}

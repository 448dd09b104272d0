//! Comparison tables in the paper's Table 2 layout: one row per method, one column per
//! contrast, for each property; and their relative differences to the FEM row.

use std::fmt::Write as _;

use crate::core::case::{Problem, Property, TopEdge};
use crate::harness::store::CaseRecord;

/// Which problem feeds which table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableSpec {
    /// File stem, e.g. `table_conductivity`.
    pub stem: &'static str,
    pub property: Property,
    pub problem: Problem,
    pub title: &'static str,
}

/// The tables the harness writes.
pub const TABLES: [TableSpec; 5] = [
    TableSpec {
        stem: "table_conductivity",
        property: Property::Conductivity,
        problem: Problem::Thermal,
        title: "Normalized effective conductivity lambda_yy*/lambda_m, heat flow along y (paper Table 2)",
    },
    TableSpec {
        stem: "table_young",
        property: Property::Young,
        problem: Problem::Tension {
            top: TopEdge::Plane,
        },
        title: "Normalized Young modulus E_x*/E_m, tension along x with plane top (paper Fig. 8)",
    },
    TableSpec {
        stem: "table_shear",
        property: Property::Shear,
        problem: Problem::Shear,
        title: "Normalized shear modulus G_xy*/G_m, anti-symmetric shear test",
    },
    TableSpec {
        stem: "table_poisson",
        property: Property::Poisson,
        problem: Problem::Tension {
            top: TopEdge::Plane,
        },
        title: "Poisson ratio nu_xy* (contraction along y under tension along x), plane top",
    },
    TableSpec {
        stem: "table_young_free",
        property: Property::Young,
        problem: Problem::Tension { top: TopEdge::Free },
        title: "Normalized Young modulus E_x*/E_m, tension along x with free top",
    },
];

/// The row label that relative differences are taken against.
pub const REFERENCE_ROW: &str = "FEM";

/// One row of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct TableRow {
    /// Method id (`fem`, `hashin`, ...).
    pub method: String,
    /// Row label (`FEM`, `HM`, ...).
    pub label: String,
    /// One value per contrast column; `None` where the case is missing or failed.
    pub values: Vec<Option<f64>>,
    /// The 95 % half-width of each value that is a mean over packing seeds
    /// (`info.extra["ci95_<property>"]`); `None` for a single answer.
    pub half_widths: Vec<Option<f64>>,
}

/// A filled table.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub spec: TableSpec,
    pub contrasts: Vec<f64>,
    pub rows: Vec<TableRow>,
}

impl Table {
    /// Builds the table of `spec` from `records`; rows follow `order` (method ids in
    /// registry order), then any other method in alphabetical order.
    pub fn build(
        spec: TableSpec,
        contrasts: &[f64],
        order: &[&str],
        records: &[CaseRecord],
    ) -> Table {
        let relevant: Vec<&CaseRecord> = records
            .iter()
            .filter(|r| {
                r.problem == spec.problem && r.values.iter().any(|(p, _)| *p == spec.property)
            })
            .collect();
        // Two registered methods may share an id (the thermal and elastic DEM): one row.
        let mut methods: Vec<String> = Vec::new();
        for id in order {
            if relevant.iter().any(|r| r.method == *id) && !methods.iter().any(|m| m == id) {
                methods.push(id.to_string());
            }
        }
        let mut others: Vec<String> = relevant
            .iter()
            .map(|r| r.method.clone())
            .filter(|m| !methods.contains(m))
            .collect();
        others.sort();
        others.dedup();
        methods.extend(others);
        let rows = methods
            .into_iter()
            .map(|method| {
                let label = relevant
                    .iter()
                    .find(|r| r.method == method)
                    .map(|r| r.row.clone())
                    .unwrap_or_default();
                let record = |c: f64| {
                    relevant
                        .iter()
                        .find(|r| r.method == method && r.contrast == c)
                };
                let values = contrasts
                    .iter()
                    .map(|&c| record(c).and_then(|r| r.value(spec.property)))
                    .collect();
                let half_width = format!("ci95_{}", spec.property.name());
                let half_widths = contrasts
                    .iter()
                    .map(|&c| record(c).and_then(|r| r.info.extra.get(&half_width).copied()))
                    .collect();
                TableRow {
                    method,
                    label,
                    values,
                    half_widths,
                }
            })
            .collect();
        Table {
            spec,
            contrasts: contrasts.to_vec(),
            rows,
        }
    }

    /// The row with label `label`.
    pub fn row(&self, label: &str) -> Option<&TableRow> {
        self.rows.iter().find(|r| r.label == label)
    }

    /// CSV text: `method,<c1>,...`, values with 6 decimals, empty where missing.
    pub fn to_csv(&self) -> String {
        self.csv_with(|_, v| v.map(|x| format!("{x:.6}")))
    }

    /// CSV of the 95 % half-widths of the rows that are means over packing seeds (same
    /// layout as [`Table::to_csv`]), if any row is.
    pub fn half_width_csv(&self) -> Option<String> {
        if !self
            .rows
            .iter()
            .any(|r| r.half_widths.iter().any(Option::is_some))
        {
            return None;
        }
        let mut s = String::from("method");
        for c in &self.contrasts {
            let _ = write!(s, ",{c}");
        }
        s.push('\n');
        for row in self
            .rows
            .iter()
            .filter(|r| r.half_widths.iter().any(Option::is_some))
        {
            s.push_str(&row.label);
            for h in &row.half_widths {
                s.push(',');
                if let Some(h) = h {
                    let _ = write!(s, "{h:.6}");
                }
            }
            s.push('\n');
        }
        Some(s)
    }

    /// Relative differences (percent, 4 decimals) of every row to the FEM row, if any.
    pub fn reldiff_csv(&self) -> Option<String> {
        let reference = self.row(REFERENCE_ROW)?.values.clone();
        Some(self.csv_with(|k, v| match (v, reference[k]) {
            (Some(x), Some(r)) if r != 0.0 => Some(format!("{:.4}", 100.0 * (x - r) / r)),
            _ => None,
        }))
    }

    fn csv_with(&self, cell: impl Fn(usize, Option<f64>) -> Option<String>) -> String {
        let mut s = String::from("method");
        for c in &self.contrasts {
            let _ = write!(s, ",{c}");
        }
        s.push('\n');
        for row in &self.rows {
            s.push_str(&row.label);
            for (k, v) in row.values.iter().enumerate() {
                s.push(',');
                if let Some(text) = cell(k, *v) {
                    s.push_str(&text);
                }
            }
            s.push('\n');
        }
        s
    }

    /// Markdown table with `decimals` decimals; a mean over packing seeds is written
    /// `mean ± ci95`.
    pub fn to_markdown(&self, decimals: usize) -> String {
        let mut s = markdown_header("method", &self.contrasts);
        for row in &self.rows {
            let _ = write!(s, "| {} |", row.label);
            for (v, h) in row.values.iter().zip(&row.half_widths) {
                match (v, h) {
                    (Some(x), Some(h)) => {
                        let _ = write!(s, " {x:.decimals$} ± {h:.decimals$} |");
                    }
                    (Some(x), None) => {
                        let _ = write!(s, " {x:.decimals$} |");
                    }
                    (None, _) => s.push_str(" - |"),
                }
            }
            s.push('\n');
        }
        s
    }
}

/// The header and rule of a Markdown table with one column per contrast.
pub fn markdown_header(first: &str, contrasts: &[f64]) -> String {
    let mut s = format!("| {first} |");
    for c in contrasts {
        let _ = write!(s, " {c} |");
    }
    s.push_str("\n|---|");
    for _ in contrasts {
        s.push_str("---|");
    }
    s.push('\n');
    s
}

/// Long-form results (`method,row,problem,property,contrast,value`), full precision: the
/// input of `demhom check`.
pub fn results_csv(records: &[CaseRecord]) -> String {
    let mut lines: Vec<String> = records
        .iter()
        .flat_map(|r| {
            r.values.iter().map(move |(p, v)| {
                format!(
                    "{},{},{},{},{},{:e}",
                    r.method,
                    r.row,
                    r.problem.name(),
                    p.name(),
                    r.contrast,
                    v
                )
            })
        })
        .collect();
    lines.sort();
    let mut s = String::from("method,row,problem,property,contrast,value\n");
    for l in lines {
        s.push_str(&l);
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::case::SolveInfo;

    fn record(method: &str, contrast: f64, value: f64, half_width: Option<f64>) -> CaseRecord {
        let mut info = SolveInfo::default();
        if let Some(h) = half_width {
            info.extra.insert("ci95_conductivity".into(), h);
            info.seeds = Some(vec![1, 2, 3, 4]);
        }
        CaseRecord {
            method: method.into(),
            row: method.to_uppercase(),
            problem: Problem::Thermal,
            contrast,
            key: String::new(),
            code: String::new(),
            values: vec![(Property::Conductivity, value)],
            tensor: None,
            info,
            seconds: 0.0,
        }
    }

    #[test]
    fn means_over_seeds_carry_their_interval_into_the_tables() {
        let records = [
            record("dem", 0.1, 0.7242, Some(0.0035)),
            record("dem", 10.0, 1.3804, Some(0.0007)),
            record("fem", 0.1, 0.7227, None),
            record("fem", 10.0, 1.3893, None),
        ];
        let table = Table::build(TABLES[0], &[0.1, 10.0], &["dem", "fem"], &records);
        let markdown = table.to_markdown(4);
        assert!(markdown.contains("| DEM | 0.7242 ± 0.0035 | 1.3804 ± 0.0007 |"));
        assert!(markdown.contains("| FEM | 0.7227 | 1.3893 |"));
        assert_eq!(
            table.half_width_csv().as_deref(),
            Some("method,0.1,10\nDEM,0.003500,0.000700\n")
        );
        let single = Table::build(TABLES[0], &[0.1], &["fem"], &records[2..]);
        assert_eq!(single.half_width_csv(), None);
    }
}

//! Case results: the answer of one method to one case, as stored by the harness and read
//! by the studies and the report.

use serde::{Deserialize, Serialize};

use crate::core::case::{Problem, Property, SolveInfo};

/// A finished case as stored on disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseRecord {
    pub method: String,
    pub row: String,
    pub problem: Problem,
    pub contrast: f64,
    pub key: String,
    pub values: Vec<(Property, f64)>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tensor: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    pub info: SolveInfo,
    /// Wall-clock time of the case (s); for cases solved together in a sweep, the time
    /// since the previous case of the same sweep finished.
    pub seconds: f64,
}

impl CaseRecord {
    /// The value of `property` in this record.
    pub fn value(&self, property: Property) -> Option<f64> {
        self.values
            .iter()
            .find(|(p, _)| *p == property)
            .map(|(_, v)| *v)
    }
}

/// The record of `method` for `problem` at `contrast` among `records`.
pub fn find<'a>(
    records: &'a [CaseRecord],
    method: &str,
    problem: Problem,
    contrast: f64,
) -> Option<&'a CaseRecord> {
    records
        .iter()
        .find(|r| r.method == method && r.problem == problem && r.contrast == contrast)
}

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
    #[serde(with = "crate::core::results::contrast_serde")]
    pub contrast: f64,
    pub key: String,
    /// Fingerprint of the code that computed the record (`core::code`); a record from
    /// other code (or one written before fingerprints) is recomputed, never reused.
    #[serde(default)]
    pub code: String,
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
    /// True when the record answers the single packing of seed `seed`: not a mean over
    /// several packings (a record over the one seed `seed` counts).
    pub fn is_single_packing(&self, seed: u64) -> bool {
        self.info.seeds.as_deref().is_none_or(|s| s == [seed])
    }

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

/// Serde form of a contrast: a JSON number, or the string `"inf"` for a perfect
/// conductor or rigid fibre (JSON has no infinity); `#[serde(with = ...)]` on an `f64`.
pub mod contrast_serde {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// A number or `"inf"` in the stored form.
    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    enum Stored {
        Number(f64),
        Text(String),
    }

    fn stored(c: f64) -> Stored {
        if c == f64::INFINITY {
            Stored::Text("inf".into())
        } else {
            Stored::Number(c)
        }
    }

    fn read<E: serde::de::Error>(s: Stored) -> Result<f64, E> {
        match s {
            Stored::Number(c) => Ok(c),
            Stored::Text(t) if t == "inf" => Ok(f64::INFINITY),
            Stored::Text(t) => Err(E::custom(format!(
                "contrast '{t}' is not a number or \"inf\""
            ))),
        }
    }

    pub fn serialize<S: Serializer>(c: &f64, s: S) -> Result<S::Ok, S::Error> {
        stored(*c).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        read(Stored::deserialize(d)?)
    }

    /// The same for a list of contrasts.
    pub mod list {
        use super::*;

        pub fn serialize<S: Serializer>(c: &[f64], s: S) -> Result<S::Ok, S::Error> {
            c.iter()
                .map(|&x| stored(x))
                .collect::<Vec<_>>()
                .serialize(s)
        }

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
            Vec::<Stored>::deserialize(d)?
                .into_iter()
                .map(read)
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record at contrast inf round-trips through JSON (stored as "inf").
    #[test]
    fn infinite_contrast_round_trips() {
        let r = CaseRecord {
            method: "m".into(),
            row: "M".into(),
            problem: Problem::Thermal,
            contrast: f64::INFINITY,
            key: "k".into(),
            code: "c".into(),
            values: vec![(Property::Conductivity, 1.5)],
            tensor: None,
            info: SolveInfo::default(),
            seconds: 0.0,
        };
        let text = serde_json::to_string(&r).unwrap();
        assert!(text.contains("\"contrast\":\"inf\""), "{text}");
        assert_eq!(serde_json::from_str::<CaseRecord>(&text).unwrap(), r);
        let zero = CaseRecord { contrast: 0.0, ..r };
        let text = serde_json::to_string(&zero).unwrap();
        assert_eq!(serde_json::from_str::<CaseRecord>(&text).unwrap(), zero);
    }
}

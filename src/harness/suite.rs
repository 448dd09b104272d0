//! Benchmark suites, the part that needs no configuration: the values of every instance
//! of a suite gathered into ensembles (mean, standard deviation, 95 % Student t
//! confidence interval over geometry and packing seeds), the relative error of each
//! method against the reference of its microstructure, the estimated discretization
//! error a method states for its own answers, the accuracy-versus-cost points of the
//! resolution ladders, and the suite's band check.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::core::case::{Property, SolveInfo};

/// Prefix of the diagnostic in which any method states the estimated discretization
/// error of one of its values: `info.extra["error_estimate_<property>"]` (e.g.
/// `error_estimate_conductivity`, `error_estimate_young`), an absolute error >= 0 in
/// the units of the reported value (normalized by the matrix; the Poisson ratio as is).
/// External methods put it in their `diagnostics`.
pub const ERROR_ESTIMATE_PREFIX: &str = "error_estimate_";

/// The estimated error of `property` that `info` states (see
/// [`ERROR_ESTIMATE_PREFIX`]); `None` when absent, negative or not finite.
pub fn stated_error_estimate(info: &SolveInfo, property: Property) -> Option<f64> {
    info.extra
        .get(&format!("{ERROR_ESTIMATE_PREFIX}{}", property.name()))
        .copied()
        .filter(|e| e.is_finite() && *e >= 0.0)
}

/// One value of one case of one instance of a suite.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Microstructure id of the suite.
    pub microstructure: String,
    /// Instance folder name (microstructure, seeds, rung).
    pub instance: String,
    pub method: String,
    pub row: String,
    /// Ladder rung (index into the method's ladder), `None` for the method's base
    /// settings.
    pub rung: Option<usize>,
    /// Problem name (`thermal`, `tension-plane`, ...).
    pub problem: String,
    pub property: Property,
    pub contrast: f64,
    /// Geometry seed and packing seed of the instance, when the suite varies them.
    pub geometry_seed: Option<u64>,
    pub packing_seed: Option<u64>,
    pub value: f64,
    /// The estimated discretization error of `value` the method stated
    /// ([`stated_error_estimate`]).
    pub error_estimate: Option<f64>,
    /// True when the method declares its answers exact for the cell
    /// ([`crate::core::method::Method::is_exact`]).
    pub exact: bool,
    /// Wall-clock seconds of the case.
    pub seconds: f64,
}

pub use crate::core::statistics::{student_t_975, Ensemble};

/// How accurate the values of an entry are, as their method states it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Accuracy {
    /// The method declares its answers exact (to round-off), e.g. the converged
    /// multipole solution of an array.
    Exact,
    /// The method stated an error estimate for `estimated` of the ensemble's values.
    Estimated {
        /// The largest stated estimate over the ensemble: a bound on the error of the
        /// ensemble mean when each estimate bounds its value's error (|mean of e_i| <=
        /// max |e_i|).
        largest: f64,
        /// The mean of the stated estimates.
        mean: f64,
        /// How many of the ensemble's values carry an estimate.
        estimated: usize,
    },
    /// No estimate stated.
    NotEstimated,
}

impl Accuracy {
    /// The accuracy of an ensemble of samples (all of one method).
    fn of(group: &[&Sample]) -> Accuracy {
        if !group.is_empty() && group.iter().all(|s| s.exact) {
            return Accuracy::Exact;
        }
        let estimates: Vec<f64> = group.iter().filter_map(|s| s.error_estimate).collect();
        if estimates.is_empty() {
            return Accuracy::NotEstimated;
        }
        Accuracy::Estimated {
            largest: estimates.iter().cloned().fold(0.0, f64::max),
            mean: estimates.iter().sum::<f64>() / estimates.len() as f64,
            estimated: estimates.len(),
        }
    }

    /// The largest stated estimate, when there is one.
    pub fn largest(&self) -> Option<f64> {
        match self {
            Accuracy::Estimated { largest, .. } => Some(*largest),
            _ => None,
        }
    }

    /// `exact`, `estimated` or `not estimated`.
    pub fn name(&self) -> &'static str {
        match self {
            Accuracy::Exact => "exact",
            Accuracy::Estimated { .. } => "estimated",
            Accuracy::NotEstimated => "not estimated",
        }
    }
}

/// One aggregated value: one method (at one rung) on one microstructure, one problem,
/// property and contrast, over the seeds of the suite.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub microstructure: String,
    pub method: String,
    pub row: String,
    pub rung: Option<usize>,
    pub problem: String,
    pub property: Property,
    pub contrast: f64,
    pub ensemble: Ensemble,
    /// The estimated discretization error of the values, as their method states it.
    pub accuracy: Accuracy,
    /// Mean wall-clock seconds per case.
    pub seconds: f64,
    /// The reference method of this microstructure and problem.
    pub reference_method: Option<String>,
    /// The reference's ensemble (its base settings, same microstructure, problem,
    /// property and contrast).
    pub reference: Option<Ensemble>,
    /// The accuracy of the reference's values (`None` without a reference value).
    pub reference_accuracy: Option<Accuracy>,
}

impl Entry {
    /// mean / reference mean - 1, when the reference is known and non-zero.
    pub fn rel_error(&self) -> Option<f64> {
        let r = self.reference?.mean;
        (r != 0.0 && r.is_finite()).then(|| self.ensemble.mean / r - 1.0)
    }
}

type EntryKey = (String, String, Option<usize>, String, Property, u64);

/// Groups `samples` into entries (one per microstructure, method, rung, problem,
/// property and contrast, in the order first seen); `reference(microstructure,
/// problem)` names the reference method whose base-settings ensemble each entry is
/// compared with.
pub fn aggregate(
    samples: &[Sample],
    reference: impl Fn(&str, &str) -> Option<String>,
) -> Vec<Entry> {
    let mut order: Vec<EntryKey> = Vec::new();
    let mut groups: BTreeMap<EntryKey, Vec<&Sample>> = BTreeMap::new();
    for s in samples {
        let key = (
            s.microstructure.clone(),
            s.method.clone(),
            s.rung,
            s.problem.clone(),
            s.property,
            s.contrast.to_bits(),
        );
        let group = groups.entry(key.clone()).or_default();
        if group.is_empty() {
            order.push(key);
        }
        group.push(s);
    }
    let ensemble_of = |group: &[&Sample]| {
        Ensemble::of(&group.iter().map(|s| s.value).collect::<Vec<_>>())
            .expect("a group holds at least one sample")
    };
    order
        .iter()
        .map(|key| {
            let group = &groups[key];
            let first = group[0];
            let reference_method = reference(&first.microstructure, &first.problem);
            let reference_group = reference_method.as_ref().and_then(|m| {
                let ref_key = (key.0.clone(), m.clone(), None, key.3.clone(), key.4, key.5);
                groups.get(&ref_key)
            });
            Entry {
                microstructure: first.microstructure.clone(),
                method: first.method.clone(),
                row: first.row.clone(),
                rung: first.rung,
                problem: first.problem.clone(),
                property: first.property,
                contrast: first.contrast,
                ensemble: ensemble_of(group),
                accuracy: Accuracy::of(group),
                seconds: group.iter().map(|s| s.seconds).sum::<f64>() / group.len() as f64,
                reference_method,
                reference: reference_group.map(|g| ensemble_of(g)),
                reference_accuracy: reference_group.map(|g| Accuracy::of(g)),
            }
        })
        .collect()
}

/// A point of the accuracy-versus-cost figure: one method at one rung of its ladder.
#[derive(Debug, Clone, PartialEq)]
pub struct CostPoint {
    pub method: String,
    pub row: String,
    /// `None` for the base settings.
    pub rung: Option<usize>,
    /// What the rung sets, e.g. `fft.resolution=64`.
    pub label: String,
    /// `thermal` or `elastic`.
    pub kind: &'static str,
    /// Mean wall-clock seconds per case.
    pub seconds: f64,
    /// Mean |relative error| against the reference over the entries of the point.
    pub error: f64,
    /// Entries averaged.
    pub entries: usize,
}

/// The accuracy-versus-cost points of the laddered methods: for each method with rungs
/// and each problem kind, one point per rung and one for the base settings, each the
/// mean seconds per case and the mean |relative error| over the entries of the
/// microstructures where the rungs ran (the base point over the same microstructures).
/// `labels(method, rung)` describes a rung. Entries without a reference, or of the
/// reference itself at its base settings (error 0 by definition), are left out.
pub fn cost_points(
    entries: &[Entry],
    labels: impl Fn(&str, Option<usize>) -> String,
) -> Vec<CostPoint> {
    let kind = |problem: &str| {
        if problem == "thermal" {
            "thermal"
        } else {
            "elastic"
        }
    };
    let mut points = Vec::new();
    let mut methods: Vec<&str> = Vec::new();
    for e in entries.iter().filter(|e| e.rung.is_some()) {
        if !methods.contains(&e.method.as_str()) {
            methods.push(&e.method);
        }
    }
    for method in methods {
        for k in ["thermal", "elastic"] {
            let laddered: Vec<&str> = entries
                .iter()
                .filter(|e| e.method == method && e.rung.is_some() && kind(&e.problem) == k)
                .map(|e| e.microstructure.as_str())
                .collect();
            let mut rungs: Vec<Option<usize>> = vec![None];
            for e in entries
                .iter()
                .filter(|e| e.method == method && kind(&e.problem) == k)
            {
                if e.rung.is_some() && !rungs.contains(&e.rung) {
                    rungs.push(e.rung);
                }
            }
            for rung in rungs {
                let chosen: Vec<&Entry> = entries
                    .iter()
                    .filter(|e| {
                        e.method == method
                            && e.rung == rung
                            && kind(&e.problem) == k
                            && laddered.contains(&e.microstructure.as_str())
                    })
                    .collect();
                let errors: Vec<f64> = chosen
                    .iter()
                    .filter(|e| {
                        !(e.rung.is_none() && e.reference_method.as_deref() == Some(method))
                    })
                    .filter_map(|e| e.rel_error())
                    .filter(|d| d.is_finite())
                    .map(f64::abs)
                    .collect();
                if errors.is_empty() {
                    continue;
                }
                points.push(CostPoint {
                    method: method.to_string(),
                    row: chosen[0].row.clone(),
                    rung,
                    label: labels(method, rung),
                    kind: k,
                    seconds: chosen.iter().map(|e| e.seconds).sum::<f64>() / chosen.len() as f64,
                    error: errors.iter().sum::<f64>() / errors.len() as f64,
                    entries: errors.len(),
                });
            }
        }
    }
    points
}

/// A tolerance band of a suite: the (ensemble mean) value of `method` must lie within
/// max(abs_tol, rel_tol |reference|) of the reference's value of the same
/// microstructure, problem, property and contrast, widened by the error the reference
/// states for that value (its largest estimate over the ensemble, e.g. a refinement
/// check's Richardson estimate): the band is about the method, not about how far the
/// reference is from the cell's exact answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteBand {
    pub method: String,
    /// Relative half-width (times |reference|).
    #[serde(default)]
    pub rel_tol: f64,
    /// Absolute half-width.
    #[serde(default)]
    pub abs_tol: f64,
    /// `full` or `quick`; both when unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    /// Problem names (`thermal`, `tension-plane`, `tension-free`, `shear`, or `elastic`
    /// for the three elastic ones); every problem when empty.
    #[serde(default)]
    pub problems: Vec<String>,
    /// Property names; every property when empty.
    #[serde(default)]
    pub properties: Vec<String>,
    /// Microstructure ids; every microstructure when empty.
    #[serde(default)]
    pub microstructures: Vec<String>,
    /// Contrasts; every contrast when empty.
    #[serde(default)]
    pub contrasts: Vec<f64>,
    /// Another method of the same microstructure to compare with instead of the
    /// reference (e.g. the DEM against the FE with the same boundary conditions, where
    /// the reference answers the periodic problem); the microstructure's reference when
    /// unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub against: Option<String>,
    /// Where the width comes from.
    #[serde(default)]
    pub source: String,
}

impl SuiteBand {
    /// True when this band checks `entry` (base settings only) in profile `profile`.
    pub fn applies(&self, entry: &Entry, profile: &str) -> bool {
        let problem_matches =
            |p: &String| p == &entry.problem || (p == "elastic" && entry.problem != "thermal");
        entry.rung.is_none()
            && entry.method == self.method
            && self.profile.as_deref().is_none_or(|p| p == profile)
            && (self.problems.is_empty() || self.problems.iter().any(problem_matches))
            && (self.properties.is_empty()
                || self.properties.iter().any(|p| p == entry.property.name()))
            && (self.microstructures.is_empty()
                || self.microstructures.contains(&entry.microstructure))
            && (self.contrasts.is_empty() || self.contrasts.contains(&entry.contrast))
    }
}

/// The outcome of a suite's check.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SuiteCheck {
    pub profile: String,
    /// Entries compared with a band (an entry checked by two bands counts twice).
    pub checked: usize,
    /// One line per failing value: outside its band, without a reference value, or
    /// planned and missing.
    pub violations: Vec<String>,
}

/// Checks the base-settings entries against `bands` of `profile`; `missing` lists the
/// planned values that no record holds (each is a violation).
pub fn check(
    entries: &[Entry],
    bands: &[SuiteBand],
    profile: &str,
    missing: &[String],
) -> SuiteCheck {
    let mut report = SuiteCheck {
        profile: profile.to_string(),
        ..SuiteCheck::default()
    };
    for m in missing {
        report.violations.push(format!(
            "MISSING  {m}: planned, no value (the case failed or did not run)"
        ));
    }
    for band in bands {
        for e in entries.iter().filter(|e| band.applies(e, profile)) {
            report.checked += 1;
            let what = format!(
                "{} {} {} c={} on {}",
                e.method,
                e.problem,
                e.property.name(),
                e.contrast,
                e.microstructure
            );
            // The band's own comparison method, else the microstructure's reference.
            let (against, compared) = match &band.against {
                Some(id) => (
                    Some(id.as_str()),
                    entries
                        .iter()
                        .find(|o| {
                            &o.method == id
                                && o.rung.is_none()
                                && o.microstructure == e.microstructure
                                && o.problem == e.problem
                                && o.property == e.property
                                && o.contrast.to_bits() == e.contrast.to_bits()
                        })
                        .map(|o| (o.ensemble, Some(o.accuracy))),
                ),
                None => (
                    e.reference_method.as_deref(),
                    e.reference.map(|r| (r, e.reference_accuracy)),
                ),
            };
            let Some((reference, reference_accuracy)) = compared else {
                report.violations.push(format!(
                    "NOREF  {what}: {:.6}, the reference {} has no value",
                    e.ensemble.mean,
                    against.unwrap_or("(none)")
                ));
                continue;
            };
            let r = reference.mean;
            let reference_error = reference_accuracy.and_then(|a| a.largest()).unwrap_or(0.0);
            let tol = band.abs_tol.max(band.rel_tol * r.abs()) + reference_error;
            let v = e.ensemble.mean;
            if !(v.is_finite() && (v - r).abs() <= tol) {
                let widened = if reference_error > 0.0 {
                    format!(", of which {reference_error:.2e} the reference's estimated error")
                } else {
                    String::new()
                };
                report.violations.push(format!(
                    "OUT  {what}: {}{v:.6} not in {r:.6} +- {tol:.2e}{widened} (reference {}, relative error {:+.3e}; {})",
                    if e.ensemble.n > 1 { "mean " } else { "" },
                    against.unwrap_or(""),
                    v / r - 1.0,
                    band.source
                ));
            }
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ensemble_of_known_values() {
        // 1, 2, 3, 4: mean 2.5, sd sqrt(5/3), half-width t_{0.975,3} sd / 2.
        let e = Ensemble::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(e.n, 4);
        assert!((e.mean - 2.5).abs() < 1e-15);
        let sd = (5.0f64 / 3.0).sqrt();
        assert!((e.sd.unwrap() - sd).abs() < 1e-15);
        assert!((e.half_width.unwrap() - 3.182 * sd / 2.0).abs() < 1e-12);
        let one = Ensemble::of(&[7.0]).unwrap();
        assert_eq!((one.mean, one.sd, one.half_width), (7.0, None, None));
        assert!(Ensemble::of(&[]).is_none());
    }

    /// A 2 % band of `method` on every value, against `against` or the reference.
    fn relative_band(method: &str, against: Option<&str>) -> SuiteBand {
        SuiteBand {
            method: method.into(),
            rel_tol: 0.02,
            abs_tol: 0.0,
            profile: None,
            problems: vec![],
            properties: vec![],
            microstructures: vec![],
            contrasts: vec![],
            against: against.map(str::to_string),
            source: String::new(),
        }
    }

    /// The band widens by the reference's stated error: 1.03 is 3 % from the reference
    /// 1.0, outside a 2 % band, inside it once the reference states an error of 0.015.
    #[test]
    fn a_band_widens_by_the_error_the_reference_states() {
        let entry = |accuracy: Accuracy| Entry {
            microstructure: "cell".into(),
            method: "fft".into(),
            row: "FFT".into(),
            rung: None,
            problem: "thermal".into(),
            property: Property::Conductivity,
            contrast: 10.0,
            ensemble: Ensemble::of(&[1.03]).unwrap(),
            accuracy: Accuracy::NotEstimated,
            seconds: 0.0,
            reference_method: Some("fem-p2".into()),
            reference: Ensemble::of(&[1.0]),
            reference_accuracy: Some(accuracy),
        };
        let band = relative_band("fft", None);
        let estimated = |largest: f64| Accuracy::Estimated {
            largest,
            mean: largest,
            estimated: 1,
        };
        for (accuracy, failing) in [
            (Accuracy::NotEstimated, 1),
            (Accuracy::Exact, 1),
            (estimated(0.005), 1),
            (estimated(0.015), 0),
        ] {
            let c = check(&[entry(accuracy)], std::slice::from_ref(&band), "full", &[]);
            assert_eq!(
                c.violations.len(),
                failing,
                "{accuracy:?}: {:?}",
                c.violations
            );
        }
        let c = check(&[entry(estimated(0.005))], &[band], "full", &[]);
        assert!(c.violations[0].contains("5.00e-3 the reference's estimated error"));
    }

    /// A band checks the mean against the reference, or against the method it names:
    /// 1.05 is 5 % from the reference 1.0 and 1 % from the other method's 1.04.
    #[test]
    fn a_band_compares_with_the_reference_or_the_method_it_names() {
        let entry = |method: &str, value: f64| Entry {
            microstructure: "cell".into(),
            method: method.into(),
            row: method.into(),
            rung: None,
            problem: "thermal".into(),
            property: Property::Conductivity,
            contrast: 10.0,
            ensemble: Ensemble::of(&[value]).unwrap(),
            accuracy: Accuracy::NotEstimated,
            seconds: 0.0,
            reference_method: Some("exact".into()),
            reference: Ensemble::of(&[1.0]),
            reference_accuracy: Some(Accuracy::Exact),
        };
        let entries = [entry("dem", 1.05), entry("fem", 1.04)];
        let band = |against: Option<&str>| relative_band("dem", against);
        let to_reference = check(&entries, &[band(None)], "full", &[]);
        assert_eq!(to_reference.checked, 1);
        assert_eq!(
            to_reference.violations.len(),
            1,
            "{:?}",
            to_reference.violations
        );
        assert!(to_reference.violations[0].contains("reference exact"));
        let to_fem = check(&entries, &[band(Some("fem"))], "full", &[]);
        assert!(to_fem.violations.is_empty(), "{:?}", to_fem.violations);
        let to_missing = check(&entries, &[band(Some("fft"))], "full", &[]);
        assert!(to_missing.violations[0].starts_with("NOREF"));
    }

    fn sample(method: &str, value: f64, estimate: Option<f64>, exact: bool) -> Sample {
        Sample {
            microstructure: "cell".into(),
            instance: "cell".into(),
            method: method.into(),
            row: method.into(),
            rung: None,
            problem: "thermal".into(),
            property: Property::Conductivity,
            contrast: 10.0,
            geometry_seed: None,
            packing_seed: None,
            value,
            error_estimate: estimate,
            exact,
            seconds: 0.0,
        }
    }

    /// The ensemble's stated error is the largest and the mean of its values' estimates
    /// (2e-3 and 1.5e-3 of 1e-3 and 2e-3), counted when only some values carry one;
    /// the reference's accuracy travels with every entry compared with it.
    #[test]
    fn an_ensemble_states_the_largest_and_mean_estimate_of_its_values() {
        let samples = [
            sample("fe", 1.0, Some(1e-3), false),
            sample("fe", 1.1, Some(2e-3), false),
            sample("partial", 1.0, Some(4e-3), false),
            sample("partial", 1.0, None, false),
            sample("exact", 1.05, None, true),
            sample("exact", 1.05, None, true),
            sample("model", 1.2, None, false),
        ];
        let entries = aggregate(&samples, |_, _| Some("fe".to_string()));
        let of = |m: &str| entries.iter().find(|e| e.method == m).unwrap();
        match of("fe").accuracy {
            Accuracy::Estimated {
                largest,
                mean,
                estimated,
            } => {
                assert_eq!((largest, estimated), (2e-3, 2));
                assert!((mean - 1.5e-3).abs() < 1e-18);
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            of("partial").accuracy,
            Accuracy::Estimated { estimated: 1, .. }
        ));
        assert_eq!(of("exact").accuracy, Accuracy::Exact);
        assert_eq!(of("model").accuracy, Accuracy::NotEstimated);
        assert_eq!(of("model").accuracy.largest(), None);
        assert_eq!(of("model").reference_accuracy, Some(of("fe").accuracy));
    }

    /// Only a finite, non-negative `error_estimate_<property>` counts.
    #[test]
    fn a_stated_estimate_is_read_by_property_and_checked() {
        let mut info = SolveInfo::default();
        info.extra.insert("error_estimate_young".into(), 2e-4);
        info.extra.insert("error_estimate_poisson".into(), f64::NAN);
        info.extra.insert("error_estimate_shear".into(), -1.0);
        assert_eq!(stated_error_estimate(&info, Property::Young), Some(2e-4));
        assert_eq!(stated_error_estimate(&info, Property::Poisson), None);
        assert_eq!(stated_error_estimate(&info, Property::Shear), None);
        assert_eq!(stated_error_estimate(&info, Property::Conductivity), None);
    }

    #[test]
    fn student_t_table_and_expansion_agree_at_the_seam() {
        // t_{0.975, 30} = 2.042, t_{0.975, 40} = 2.021, t_{0.975, 120} = 1.980.
        assert_eq!(student_t_975(30), 2.042);
        assert!((student_t_975(31) - 2.040).abs() < 1e-3);
        assert!((student_t_975(40) - 2.021).abs() < 1e-3);
        assert!((student_t_975(120) - 1.980).abs() < 1e-3);
        assert!(student_t_975(1) > student_t_975(2));
    }
}

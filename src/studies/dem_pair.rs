//! The thermal and elastic DEM of one packing, for the studies that vary the packing.

use super::Setup;
use crate::core::case::{Case, Problem, Property};
use crate::core::error::Result;
use crate::stages::dem::elastic::DemElasticConfig;
use crate::stages::packing::PackingConfig;

/// The thermal and elastic DEM of one packing (the studies that vary the packing).
pub struct DemPair {
    pub thermal: crate::stages::dem::thermal::DemThermal,
    pub elastic: crate::stages::dem::elastic::DemElastic,
}

impl DemPair {
    /// The DEM's `property` for `case`: the thermal DEM for the conduction problem, the
    /// lattice for the others.
    pub fn value(&self, case: &Case, property: Property) -> Result<f64> {
        use crate::core::method::Method;
        let answer = match case.problem {
            Problem::Thermal => self.thermal.solve(case)?,
            _ => self.elastic.solve(case)?,
        };
        answer.get(property).ok_or_else(|| {
            crate::core::error::Error::numerical(format!("no {} in the DEM", property.name()))
        })
    }
}

impl DemPair {
    /// The DEM's `properties[k]` for `cases[k]`, every case of one problem solved as one
    /// sweep of its method (the packing, the calibration and the symbolic factorization
    /// shared across the contrasts).
    pub fn values(&self, cases: &[Case], properties: &[Property]) -> Result<Vec<f64>> {
        use crate::core::method::Method;
        let answers: Vec<std::sync::Mutex<Option<Result<f64>>>> =
            cases.iter().map(|_| std::sync::Mutex::new(None)).collect();
        for thermal in [true, false] {
            let picked: Vec<usize> = (0..cases.len())
                .filter(|&k| (cases[k].problem == Problem::Thermal) == thermal)
                .collect();
            if picked.is_empty() {
                continue;
            }
            let group: Vec<Case> = picked.iter().map(|&k| cases[k].clone()).collect();
            let done = |i: usize, answer: Result<crate::core::case::Effective>| {
                let k = picked[i];
                let value = answer.and_then(|a| {
                    a.get(properties[k]).ok_or_else(|| {
                        crate::core::error::Error::numerical(format!(
                            "no {} in the DEM",
                            properties[k].name()
                        ))
                    })
                });
                *answers[k].lock().unwrap_or_else(|p| p.into_inner()) = Some(value);
            };
            if thermal {
                self.thermal.solve_sweep(&group, &done);
            } else {
                self.elastic.solve_sweep(&group, &done);
            }
        }
        answers
            .into_iter()
            .map(|a| {
                a.into_inner()
                    .unwrap_or_else(|p| p.into_inner())
                    .unwrap_or_else(|| {
                        Err(crate::core::error::Error::numerical(
                            "a DEM case was not solved",
                        ))
                    })
            })
            .collect()
    }
}

/// The thermal and elastic DEM of `setup` on `packing`, with the lattice
/// settings `elastic`, sharing `context` (the studies that vary the packing).
pub fn dem_methods(
    setup: &Setup,
    packing: PackingConfig,
    elastic: DemElasticConfig,
    context: &std::sync::Arc<crate::core::context::RunContext>,
) -> DemPair {
    let thermal = crate::stages::dem::thermal::DemThermal::new(
        setup.dem_thermal.clone(),
        packing.clone(),
        &setup.homogeneous_test,
    )
    .in_context(context);
    let elastic =
        crate::stages::dem::elastic::DemElastic::new(packing, elastic).in_context(context);
    DemPair { thermal, elastic }
}

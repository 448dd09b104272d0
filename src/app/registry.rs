//! The method registry: every method built from the aggregate configuration.

use std::sync::Arc;

use crate::app::config::Config;
use crate::core::case::Problem;
use crate::core::context::RunContext;
use crate::core::error::Result;
use crate::core::method::Method;
use crate::stages::dem::elastic::DemElastic;
use crate::stages::dem::thermal::DemThermal;
use crate::stages::fem::FemMethod;
use crate::stages::fft::FftMethod;

/// Every method, in table row order (the paper's: DEM, FEM, 2SFEM, FFT, then the
/// analytical rows), built from `config`, sharing the intermediate results of `context`.
pub fn registry(config: &Config, context: &Arc<RunContext>) -> Vec<Box<dyn Method>> {
    let mut methods: Vec<Box<dyn Method>> = Vec::new();
    methods.push(Box::new(
        DemThermal::new(
            config.dem_thermal.clone(),
            config.packing.clone(),
            &config.homogeneous_test,
        )
        .in_context(context),
    ));
    methods.push(Box::new(
        DemElastic::new(config.packing.clone(), config.dem_elastic.clone()).in_context(context),
    ));
    for periodic in [false, true] {
        methods.push(Box::new(
            FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test)
                .in_context(context),
        ));
    }
    methods.push(Box::new(
        FftMethod::new(config.fft.clone()).in_context(context),
    ));
    methods.extend(crate::stages::analytic::methods());
    methods
}

/// Finds the method with command-line name `id` that answers `problem` (two methods may
/// share an id when they answer different problems, e.g. the thermal and elastic DEM).
pub fn find(config: &Config, id: &str, problem: &Problem) -> Result<Box<dyn Method>> {
    find_in(config, id, problem, &RunContext::shared())
}

/// As [`find`], the method sharing the intermediate results of `context`.
pub fn find_in(
    config: &Config,
    id: &str,
    problem: &Problem,
    context: &Arc<RunContext>,
) -> Result<Box<dyn Method>> {
    let all = registry(config, context);
    let mut ids: Vec<&str> = all
        .iter()
        .filter(|m| m.supports(problem))
        .map(|m| m.id())
        .collect();
    ids.dedup();
    let joined = ids.join(", ");
    let known_elsewhere = all.iter().any(|m| m.id() == id);
    all.into_iter()
        .find(|m| m.id() == id && m.supports(problem))
        .ok_or_else(|| {
            if known_elsewhere {
                crate::core::error::Error::invalid(format!(
                    "method '{id}' does not solve the {} problem (methods that do: {joined})",
                    problem.name()
                ))
            } else {
                crate::core::error::Error::invalid(format!(
                    "unknown method '{id}' for the {} problem (known: {joined})",
                    problem.name()
                ))
            }
        })
}

//! The method registry: every method built from the aggregate configuration.

use std::sync::Arc;

use crate::app::config::Config;
use crate::core::case::Problem;
use crate::core::context::RunContext;
use crate::core::error::Result;
use crate::core::method::{Method, OverSeeds};
use crate::stages::dem::elastic::DemElastic;
use crate::stages::dem::thermal::DemThermal;
use crate::stages::fem::FemMethod;
use crate::stages::fft::FftMethod;
use crate::stages::packing::PackingConfig;

/// Every method, in table row order (the paper's: DEM, FEM, 2SFEM, FFT, then the
/// analytical rows), built from `config`, sharing the intermediate results of `context`.
pub fn registry(config: &Config, context: &Arc<RunContext>) -> Vec<Box<dyn Method>> {
    let mut methods: Vec<Box<dyn Method>> = Vec::new();
    let dem_thermal = |packing: PackingConfig| -> Box<dyn Method> {
        Box::new(
            DemThermal::new(
                config.dem_thermal.clone(),
                packing,
                &config.homogeneous_test,
            )
            .in_context(context),
        )
    };
    let dem_elastic = |packing: PackingConfig| -> Box<dyn Method> {
        Box::new(DemElastic::new(packing, config.dem_elastic.clone()).in_context(context))
    };
    methods.push(over_packing_seeds(&config.packing, dem_thermal));
    methods.push(over_packing_seeds(&config.packing, dem_elastic));
    for periodic in [false, true] {
        methods.push(Box::new(
            FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test)
                .in_context(context),
        ));
    }
    methods.push(Box::new(
        FftMethod::new(config.fft.clone()).in_context(context),
    ));
    methods.push(Box::new(
        FftMethod::voxel_elements(config.fft.clone()).in_context(context),
    ));
    methods.extend(crate::stages::analytic::methods());
    methods
}

/// The method `build` makes from `packing`; with `packing.seeds`, the mean over one
/// member per seed ([`OverSeeds`]).
fn over_packing_seeds(
    packing: &PackingConfig,
    build: impl Fn(PackingConfig) -> Box<dyn Method>,
) -> Box<dyn Method> {
    if packing.seeds.is_empty() {
        return build(packing.clone());
    }
    let members = packing
        .seeds
        .iter()
        .map(|&seed| {
            build(PackingConfig {
                seed,
                seeds: Vec::new(),
                ..packing.clone()
            })
        })
        .collect();
    Box::new(OverSeeds::new(packing.seeds.clone(), members))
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

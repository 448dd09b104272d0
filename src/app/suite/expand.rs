//! Instance expansion: every microstructure x geometry seed x packing seed x ladder
//! rung of a suite, with its cell, methods and planned cases.

use std::sync::Arc;

use crate::app::config::Config;
use crate::core::case::{Domain, Problem};
use crate::core::context::RunContext;
use crate::core::error::{Error, Result};
use crate::core::method::Method;
use crate::harness::store::CaseSpec;
use crate::report::suite::Declined;

use super::*;

/// One run folder of a suite.
pub struct Instance {
    /// Folder name under the output folder.
    pub id: String,
    pub microstructure: String,
    pub geometry_seed: Option<u64>,
    pub packing_seed: Option<u64>,
    /// (method id, rung index) of a ladder instance.
    pub rung: Option<(String, usize)>,
    /// The cell (2D) or box (3D) of the instance.
    pub domain: Domain,
    pub methods: Vec<Box<dyn Method>>,
    /// Every planned case.
    pub specs: Vec<CaseSpec>,
    /// The suite's contrasts a method of this instance does not take, with its reason:
    /// never planned, they reach the report as a note instead of `missing`.
    pub declined: Vec<Declined>,
}

/// The folder name of an instance.
fn instance_id(micro: &str, g: Option<u64>, p: Option<u64>, rung: Option<(&str, usize)>) -> String {
    let mut id = micro.to_string();
    if let Some(g) = g {
        id.push_str(&format!("-g{g}"));
    }
    if let Some(p) = p {
        id.push_str(&format!("-p{p}"));
    }
    if let Some((m, k)) = rung {
        id.push_str(&format!("--{m}-r{}", k + 1));
    }
    id
}

/// Every instance of the suite `file` (quick overrides already applied) with its
/// methods and planned cases; errors on unknown methods, bad settings, a microstructure
/// without a reference for a planned problem or a reference that cannot answer it.
pub(super) fn instances(
    base: &Config,
    suite: &Suite,
    file: &SuiteFile,
    context: &Arc<RunContext>,
) -> Result<Vec<Instance>> {
    let what = format!("suite `{}`", file.name);
    let problems = problems_of(&what, &file.problems)?;
    let packing: Vec<Option<u64>> = if file.packing_seeds.is_empty() {
        vec![None]
    } else {
        file.packing_seeds.iter().map(|&s| Some(s)).collect()
    };
    let mut out = Vec::new();
    for micro in &file.microstructures {
        let entries: Vec<&MethodEntry> = file
            .methods
            .iter()
            .filter(|m| micro.methods.is_empty() || micro.methods.contains(&m.id))
            .filter(|m| !micro.exclude.contains(&m.id))
            .collect();
        let reference = micro
            .reference
            .as_ref()
            .or(file.reference.as_ref())
            .ok_or_else(|| {
                Error::invalid(format!(
                    "{what}: microstructure `{}` has no reference",
                    micro.id
                ))
            })?;
        let seeds: Vec<Option<u64>> = if micro.geometry_seeds.is_empty() {
            vec![None]
        } else {
            micro.geometry_seeds.iter().map(|&s| Some(s)).collect()
        };
        for &g in &seeds {
            let mut spec = micro.cell.clone();
            if let Some(g) = g {
                spec.geometry_seed = g;
            }
            let domain = spec.build_domain().map_err(|e| {
                Error::invalid(format!("{what}, microstructure `{}`: {e}", micro.id))
            })?;
            // The methods at the first packing seed; the other seeds add only the methods
            // whose settings depend on the packing.
            let first: Vec<Vec<Box<dyn Method>>> = entries
                .iter()
                .map(|e| build_methods(e, base, suite, packing[0], None, context))
                .collect::<Result<_>>()?;
            if g == seeds[0] {
                check_references(&what, micro, reference, &entries, &first, &problems)?;
            }
            let settings_of = |ms: &[Box<dyn Method>]| -> Vec<serde_json::Value> {
                ms.iter().map(|m| m.settings()).collect()
            };
            let first_settings: Vec<_> = first.iter().map(|ms| settings_of(ms)).collect();
            let mut first = Some(first);
            for (pi, &p) in packing.iter().enumerate() {
                let per_entry: Vec<Vec<Box<dyn Method>>> = match first.take() {
                    Some(f) => f,
                    None => entries
                        .iter()
                        .map(|e| build_methods(e, base, suite, p, None, context))
                        .collect::<Result<_>>()?,
                };
                let mut variants: Vec<Variant> = Vec::new();
                let mut base_list = Vec::new();
                for (ei, methods) in per_entry.into_iter().enumerate() {
                    if pi > 0 && settings_of(&methods) == first_settings[ei] {
                        continue;
                    }
                    base_list.extend(methods);
                    let entry = entries[ei];
                    if entry.ladder_on.is_empty() || entry.ladder_on.contains(&micro.id) {
                        for k in 0..entry.ladder.len() {
                            variants.push((
                                Some((ei, k)),
                                build_methods(entry, base, suite, p, Some(k), context)?,
                            ));
                        }
                    }
                }
                variants.insert(0, (None, base_list));
                for (rung, methods) in variants {
                    if methods.is_empty() {
                        continue;
                    }
                    let rung = rung.map(|(ei, k)| (entries[ei].id.clone(), k));
                    let id = instance_id(
                        &micro.id,
                        g,
                        p,
                        rung.as_ref().map(|(m, k)| (m.as_str(), *k)),
                    );
                    let mut specs = Vec::new();
                    let mut declined = Vec::new();
                    for (index, method) in methods.iter().enumerate() {
                        if !method.takes_dim(domain.dim()) {
                            continue;
                        }
                        for problem in &problems {
                            if !method.supports(problem) {
                                continue;
                            }
                            for &c in &file.contrasts {
                                if !method.takes_contrast(problem, c) {
                                    declined.push(Declined {
                                        microstructure: micro.id.clone(),
                                        method: method.id().to_string(),
                                        problem: problem.name().to_string(),
                                        contrast: c,
                                        note: method.declined(problem, c),
                                    });
                                    continue;
                                }
                                let case = base.case_on(&domain, *problem, c)?;
                                specs.push(CaseSpec::new(index, method.as_ref(), case)?);
                            }
                        }
                    }
                    out.push(Instance {
                        id,
                        microstructure: micro.id.clone(),
                        geometry_seed: g,
                        packing_seed: p,
                        rung,
                        domain: domain.clone(),
                        methods,
                        specs,
                        declined,
                    });
                }
            }
        }
    }
    Ok(out)
}

/// Every planned problem of `micro` has a reference among its methods that answers it.
fn check_references(
    what: &str,
    micro: &MicrostructureEntry,
    reference: &ReferenceSpec,
    entries: &[&MethodEntry],
    built: &[Vec<Box<dyn Method>>],
    problems: &[Problem],
) -> Result<()> {
    for problem in problems {
        let planned = built.iter().flatten().any(|m| m.supports(problem));
        if !planned {
            continue;
        }
        let Some(id) = reference.of(*problem) else {
            return Err(Error::invalid(format!(
                "{what}: microstructure `{}` has no reference for the {} problem (e.g. reference = {{ thermal = \"rayleigh\", elastic = \"fem-periodic\" }})",
                micro.id,
                problem.name()
            )));
        };
        let Some(k) = entries.iter().position(|e| e.id == id) else {
            return Err(Error::invalid(format!(
                "{what}: the reference `{id}` of microstructure `{}` is not among its methods",
                micro.id
            )));
        };
        if !built[k].iter().any(|m| m.supports(problem)) {
            return Err(Error::invalid(format!(
                "{what}: the reference `{id}` of microstructure `{}` does not answer the {} problem",
                micro.id,
                problem.name()
            )));
        }
    }
    Ok(())
}

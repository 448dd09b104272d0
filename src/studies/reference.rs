//! The FE references of the studies: the conforming P2 FE with its refinement error
//! estimate, one solve per case and run context.

use super::StudyInput;
use crate::core::case::{Case, Property};
use crate::core::error::Result;
use crate::stages::fem::FemConfig;

/// The FE of the studies' references: conforming mesh (fibres as mesh edges), curved P2
/// elements, h = 0.03 of the cell width with the refinement check at h / 2, whose
/// Richardson estimate is each value's stated error; quick: h = 0.06 without the check.
/// The paper's FE rows (the contrast tables) keep the structured mesh of the cases.
pub fn reference_fem(quick: bool) -> FemConfig {
    FemConfig {
        mesh: crate::stages::fem::MeshKind::Conforming,
        element: crate::stages::fem::ElementKind::P2,
        mesh_size: Some(if quick { 0.06 } else { 0.03 }),
        refine_check: !quick,
        ..FemConfig::default()
    }
}

/// An FE reference value: the value and the error the FE states for it (absolute, the
/// Richardson estimate of the refinement check; `None` without the check).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    pub value: f64,
    pub error_estimate: Option<f64>,
}

/// The FE reference of `case`'s `property` ([`reference_fem`]): periodic when
/// `periodic`, else with the DEM-style conditions of the plate. Solved once per run
/// context, so every study asking for the same case shares the solve.
pub fn fe_reference(
    input: &StudyInput<'_>,
    case: &Case,
    property: Property,
    periodic: bool,
) -> Result<Reference> {
    use crate::core::method::Method;
    let fem = crate::stages::fem::FemMethod::new(
        reference_fem(input.quick),
        periodic,
        &input.setup.homogeneous_test,
    )
    .in_context(input.context);
    let answer = fem.solve(case)?;
    let value = answer.get(property).ok_or_else(|| {
        crate::core::error::Error::numerical(format!("no {} in the FE reference", property.name()))
    })?;
    let name = format!("{property:?}").to_lowercase();
    let error_estimate = answer
        .info
        .extra
        .get(&format!("error_estimate_{name}"))
        .copied();
    Ok(Reference {
        value,
        error_estimate,
    })
}

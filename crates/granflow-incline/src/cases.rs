//! The inclined-flow cases of the thesis with the parameters of their tables: model parameters
//! from granflow-rheology's presets, geometry and base from Tables 6.4–6.6, N = H/d nodes and
//! h = N − 1 (docs/thesis-conventions.md, "Node count and depth ratio"). The shipped configs
//! `examples/incline/table-6.*.toml` describe the same problems (a CLI test checks that they agree).

use granflow_rheology::ModelKind;
use granflow_rheology::presets::preset;

use crate::problem::{Boundary, FlowModel, Geometry, InclineProblem};

/// Names accepted by [`thesis_case`].
pub const THESIS_CASES: [&str; 3] = ["table-6.4", "table-6.5", "table-6.6"];

/// A thesis case with the stress-coefficient model, or `None` for an unknown name:
///
/// | name | source | θ | N, h | d | ρ | ε = ε_w | φ_cs = δ | specularity φ |
/// |---|---|---|---|---|---|---|---|---|
/// | `table-6.4` | Silbert et al. (2001), rough base | 26° | 40, 39 | 1 mm | 2500 kg/m³ | 0.6 | 24.5° | 0.7854 |
/// | `table-6.5` | thesis DEM, 4 mm beads, flat base | 23° | 19, 18 | 4 mm | 1095 kg/m³ | 0.65 | 22.5° | 0.2443 |
/// | `table-6.6` | thesis DEM, 4 cm beads, flat base | 23° | 27, 26 | 4 cm | 1095 kg/m³ | 0.7 | 22.5° | 0.2443 |
// Table 6.4 prints the specularity 0.7854 (π/4 to four digits); the printed value is used.
#[allow(clippy::approx_constant)]
pub fn thesis_case(name: &str) -> Option<InclineProblem> {
    let (angle, nodes, diameter, density, restitution, friction_deg, specularity) = match name {
        "table-6.4" => (26.0, 40, 0.001, 2500.0, 0.6, 24.5, 0.7854),
        "table-6.5" => (23.0, 19, 0.004, 1095.0, 0.65, 22.5, 0.2443),
        "table-6.6" => (23.0, 27, 0.04, 1095.0, 0.7, 22.5, 0.2443),
        _ => return None,
    };
    let model = FlowModel::try_from(preset(name)?.build(ModelKind::StressCoefficient).ok()?).ok()?;
    Some(InclineProblem {
        model,
        geometry: Geometry {
            inclination: f64::to_radians(angle),
            depth_ratio: (nodes - 1) as f64,
            nodes,
            diameter,
            density,
            gravity: 9.81,
        },
        boundary: Boundary {
            specularity,
            wall_restitution: restitution,
            wall_friction_angle: f64::to_radians(friction_deg),
        },
    })
}

//! The DEM points the fits read: one steady state of a shear cell per row.
//!
//! The table is the `points.csv` of `granflow campaign` (docs/campaigns.md): one column per
//! summary key of the cell (`void_ratio`, `sigma_z`, `tau_xz`, `shear_velocity`, …), each value
//! with an `_err` twin (its standard error), plus the campaign's own columns (`point`, `status`,
//! the swept keys). Any table with the required columns will do, e.g. one typed from the thesis's
//! Table 3.2.

use std::collections::HashMap;

use serde::Serialize;

/// Errors of the fits, each naming what was wrong.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The points table could not be read.
    #[error("points table: {0}")]
    Table(String),
    /// A value is outside its valid range.
    #[error("{field} = {value} is out of range: {expected}")]
    OutOfRange {
        /// The column or parameter.
        field: String,
        /// The offending value.
        value: f64,
        /// The valid range, in words.
        expected: String,
    },
    /// Too few points (or points of the wrong kind) for a fit.
    #[error("{what}: {reason}")]
    NotEnoughPoints {
        /// What was being fitted.
        what: String,
        /// Why it could not be.
        reason: String,
    },
    /// A model evaluation failed.
    #[error(transparent)]
    Rheology(#[from] granflow_rheology::RheologyError),
    /// A parameter named for a fit is not one the model reads, or is both fixed and freed.
    #[error("parameter `{key}`: {reason}")]
    Parameter {
        /// The key as in a `--params` file.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The bounds given for a parameter are not a valid interval within its physical range.
    #[error("bounds of `{key}` [{lower}, {upper}]: {reason}")]
    Bounds {
        /// The parameter's key.
        key: String,
        /// Lower bound given.
        lower: f64,
        /// Upper bound given.
        upper: f64,
        /// What is wrong.
        reason: String,
    },
    /// No start of a fit could be evaluated, or the fit found no minimum.
    #[error("fit of {what}: {reason}")]
    NoFit {
        /// What was being fitted.
        what: String,
        /// Why it failed.
        reason: String,
    },
}

/// A measured value and its standard error (`None` where the table gives none).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Measured {
    /// The value.
    pub value: f64,
    /// Its standard error, ≥ 0, if known.
    pub err: Option<f64>,
}

/// One steady state of a DEM shear cell (SI units).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DemPoint {
    /// The row's name (`point` column; the 1-based row number if the table has none).
    pub name: String,
    /// Void ratio e of the measurement region.
    pub void_ratio: Measured,
    /// Vertical normal stress σz, Pa (> 0).
    pub sigma_z: Measured,
    /// Shear stress τxz, Pa.
    pub tau_xz: Measured,
    /// Shear velocity γ̇d, m/s (≥ 0).
    pub shear_velocity: Measured,
    /// Shear rate γ̇, 1/s (NaN-free; derived as γ̇d / d when the column is missing).
    pub shear_rate: Measured,
    /// Mean particle diameter d, m.
    pub diameter: f64,
    /// Particle density ρ, kg/m³.
    pub density: f64,
    /// Granular temperature T, m²/s², if the table has it.
    pub granular_temperature: Option<Measured>,
    /// Whether the cell's drift test found a steady state (`true` when the column is missing).
    pub steady_state_found: bool,
    /// The value of the column the framework's γ̇d groups are formed by, when one is chosen
    /// ([`parse_points_csv_grouped`]; e.g. the prescribed `shear.bottom_velocity` of a
    /// campaign): points with equal values form one supercritical state line.
    pub group_value: Option<f64>,
}

impl DemPoint {
    /// μ = τxz/σz.
    pub fn friction(&self) -> f64 {
        self.tau_xz.value / self.sigma_z.value
    }

    /// Inverse Savage number Sa⁻¹ = σz/(ρ (γ̇d)²) (thesis Eq. 3.8).
    pub fn inverse_savage(&self) -> f64 {
        granflow_rheology::inverse_savage_number(self.shear_velocity.value, self.density, self.sigma_z.value)
    }

    /// Inertial number I = γ̇d √(ρ/σz) (GDR MiDi 2004).
    pub fn inertial_number(&self) -> f64 {
        granflow_rheology::inertial_number(self.shear_velocity.value, self.density, self.sigma_z.value)
    }
}

/// Parses the text of a points table (CSV with a header row).
///
/// Required columns: `void_ratio`, `sigma_z`, `tau_xz`, `shear_velocity`, `diameter`, `density`.
/// Optional: each one's `_err`, `shear_rate`, `granular_temperature`, `point`,
/// `steady_state_found`, `status` (rows whose status is not `done` are skipped: a campaign's
/// unfinished or failed points). Errors name the row and column of a missing or bad value.
pub fn parse_points_csv(text: &str) -> Result<Vec<DemPoint>, FitError> {
    parse_points_csv_grouped(text, None)
}

/// As [`parse_points_csv`], with each point's [`DemPoint::group_value`] read from the column
/// `group_column` (a number in every row that is used).
pub fn parse_points_csv_grouped(text: &str, group_column: Option<&str>) -> Result<Vec<DemPoint>, FitError> {
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(text.as_bytes());
    let header: Vec<String> =
        reader.headers().map_err(|e| FitError::Table(e.to_string()))?.iter().map(str::to_string).collect();
    let col: HashMap<&str, usize> = header.iter().enumerate().map(|(i, h)| (h.as_str(), i)).collect();
    if let Some(g) = group_column
        && !col.contains_key(g)
    {
        return Err(FitError::Table(format!(
            "no column `{g}` to group by (the columns are: {})",
            header.join(", ")
        )));
    }
    for req in ["void_ratio", "sigma_z", "tau_xz", "shear_velocity", "diameter", "density"] {
        if !col.contains_key(req) {
            return Err(FitError::Table(format!(
                "no column `{req}` (the columns are: {})",
                header.join(", ")
            )));
        }
    }
    let mut points = Vec::new();
    for (i, rec) in reader.records().enumerate() {
        let row = i + 1;
        let rec = rec.map_err(|e| FitError::Table(format!("row {row}: {e}")))?;
        let text = |name: &str| col.get(name).and_then(|&c| rec.get(c)).filter(|s| !s.is_empty());
        if let Some(s) = text("status")
            && s != "done"
        {
            continue;
        }
        let number = |name: &str| -> Result<Option<f64>, FitError> {
            match text(name) {
                None => Ok(None),
                Some(s) => {
                    let v: f64 = s.parse().map_err(|_| {
                        FitError::Table(format!("row {row}, column `{name}`: `{s}` is not a number"))
                    })?;
                    if !v.is_finite() {
                        return Err(FitError::Table(format!(
                            "row {row}, column `{name}`: {v} is not finite"
                        )));
                    }
                    Ok(Some(v))
                }
            }
        };
        let required = |name: &str| -> Result<f64, FitError> {
            number(name)?.ok_or_else(|| FitError::Table(format!("row {row}: column `{name}` is empty")))
        };
        let measured = |name: &str| -> Result<Measured, FitError> {
            let err = number(&format!("{name}_err"))?;
            if let Some(e) = err
                && e < 0.0
            {
                return Err(FitError::Table(format!("row {row}, column `{name}_err`: {e} is negative")));
            }
            Ok(Measured { value: required(name)?, err })
        };
        let diameter = required("diameter")?;
        let density = required("density")?;
        let sigma_z = measured("sigma_z")?;
        for (field, v) in [("diameter", diameter), ("density", density), ("sigma_z", sigma_z.value)] {
            if v <= 0.0 {
                return Err(FitError::OutOfRange {
                    field: format!("row {row}, column `{field}`"),
                    value: v,
                    expected: "> 0".into(),
                });
            }
        }
        let shear_velocity = measured("shear_velocity")?;
        let shear_rate = match number("shear_rate")? {
            Some(_) => measured("shear_rate")?,
            None => Measured {
                value: shear_velocity.value / diameter,
                err: shear_velocity.err.map(|e| e / diameter),
            },
        };
        let granular_temperature = match number("granular_temperature")? {
            Some(_) => Some(measured("granular_temperature")?),
            None => None,
        };
        let steady_state_found = match text("steady_state_found") {
            None | Some("true") | Some("1") => true,
            Some("false") | Some("0") => false,
            Some(s) => {
                return Err(FitError::Table(format!(
                    "row {row}, column `steady_state_found`: `{s}` is not true or false"
                )));
            }
        };
        points.push(DemPoint {
            name: text("point").map_or_else(|| format!("{row}"), str::to_string),
            void_ratio: measured("void_ratio")?,
            sigma_z,
            tau_xz: measured("tau_xz")?,
            shear_velocity,
            shear_rate,
            diameter,
            density,
            granular_temperature,
            steady_state_found,
            group_value: match group_column {
                Some(g) => Some(
                    number(g)?.ok_or_else(|| FitError::Table(format!("row {row}: column `{g}` is empty")))?,
                ),
                None => None,
            },
        });
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_campaign_table_and_skips_unfinished_points() {
        let t = "point,status,void_ratio,void_ratio_err,sigma_z,sigma_z_err,tau_xz,shear_velocity,diameter,density\n\
                 p0,done,0.999,0.01,984,5,500,0.381,0.04,1095\n\
                 p1,failed,,,,,,,0.04,1095\n";
        let p = parse_points_csv(t).expect("parse");
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].name, "p0");
        assert_eq!(p[0].void_ratio.err, Some(0.01));
        assert_eq!(p[0].tau_xz.err, None);
        assert!((p[0].shear_rate.value - 9.525).abs() < 1e-12);
        // Thesis Table 3.2 case C: Sa⁻¹ = 984 / (1095 · 0.381²) = 6.19.
        assert!((p[0].inverse_savage() - 6.19).abs() < 0.01);
    }

    #[test]
    fn bad_tables_are_named() {
        let e = parse_points_csv("void_ratio,sigma_z\n1,2\n").expect_err("columns");
        assert!(e.to_string().contains("tau_xz"), "{e}");
        let e = parse_points_csv("void_ratio,sigma_z,tau_xz,shear_velocity,diameter,density\n1,x,1,1,1,1\n")
            .expect_err("number");
        assert!(e.to_string().contains("row 1, column `sigma_z`"), "{e}");
        let e = parse_points_csv("void_ratio,sigma_z,tau_xz,shear_velocity,diameter,density\n1,-2,1,1,1,1\n")
            .expect_err("range");
        assert!(e.to_string().contains("sigma_z"), "{e}");
    }
}

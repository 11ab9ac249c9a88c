//! Differences between a solved [`Profile`] and measured (experimental or DEM) profile points.
//!
//! Pure computation, no I/O: the caller reads the measured columns (e.g. `granflow incline
//! --compare FILE.csv`) and passes them as slices of optional values, one entry per measured row
//! (`None`: an empty cell or a missing column).
//!
//! # What is computed
//! For each quantity q ∈ {v_s, û, T̂} with at least one measured value:
//! - the model is interpolated linearly in Z between its two neighbouring nodes (the model is
//!   piecewise linear between nodes, as in the App. B discretisation's nodal representation):
//!   q_m(Z) = q_i + (q_{i+1} − q_i) (Z − Z_i)/(Z_{i+1} − Z_i) for Z_i ≤ Z ≤ Z_{i+1};
//! - the difference at every usable measured point k is d_k = q_m(Z_k) − q_k (model minus
//!   measured);
//! - `max_abs_difference` = max_k |d_k|, `rms_difference` = (Σ_k d_k² / n)^{1/2},
//!   `mean_difference` = Σ_k d_k / n (standard definitions);
//! - with an error column (`q_err` = σ_k, one standard error or deviation as the measurement
//!   reports it), over the points with σ_k > 0: `rms_difference_over_error` =
//!   (Σ_k (d_k/σ_k)² / n_σ)^{1/2} (the square root of χ²/n_σ, without a degrees-of-freedom
//!   correction: nothing is fitted) and `share_within_two_errors` = #{k : |d_k| ≤ 2 σ_k} / n_σ.
//!
//! A measured value whose Z is missing, non-finite or outside the model's Z range [Z_0, Z_{N−1}]
//! (= [0, 1], with a rounding allowance of [`Z_TOLERANCE`]) is not used and is counted as
//! `skipped`; a non-finite measured value or error is treated like an empty cell.

use serde::Serialize;

use crate::profile::Profile;

/// Allowance on the model's Z range for rounding: a measured Z within this distance outside
/// [Z_0, Z_{N−1}] is taken at the nearest end (so that Z = 1 written as 0.9999999999999999 or
/// 1.0000000000000002 is not skipped).
pub const Z_TOLERANCE: f64 = 1e-12;

/// Measured profile columns, one entry per measured row; `None` is an empty cell. A column that
/// the measured file lacks is an empty slice or all `None`. Slices may differ in length: an
/// entry beyond the end of a slice is `None`.
#[derive(Clone, Copy, Debug, Default)]
pub struct MeasuredProfile<'a> {
    /// Z = z/H of each row.
    pub z: &'a [Option<f64>],
    /// v_s, solid volume fraction.
    pub solid_fraction: &'a [Option<f64>],
    /// Uncertainty σ of v_s (column `v_s_err`).
    pub solid_fraction_err: &'a [Option<f64>],
    /// û = u/(g H sin θ)^{1/2} (Eq. 6.22j).
    pub velocity_hat: &'a [Option<f64>],
    /// Uncertainty σ of û (column `u_hat_err`).
    pub velocity_hat_err: &'a [Option<f64>],
    /// T̂ = T/(g d cos θ) (Eq. 6.22j).
    pub temperature_hat: &'a [Option<f64>],
    /// Uncertainty σ of T̂ (column `T_hat_err`).
    pub temperature_hat_err: &'a [Option<f64>],
}

/// Model-minus-measured statistics of one quantity (see the module documentation for the
/// formulas). The statistics are `None` when no measured point could be used.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QuantityComparison {
    /// Measured points used (a value and a Z within the model's range).
    pub points: usize,
    /// Measured values not used: no Z, or Z outside the model's range.
    pub skipped: usize,
    /// max_k |d_k|, d_k = model − measured.
    pub max_abs_difference: Option<f64>,
    /// Z of the point with the largest |d_k| (the first such point on ties).
    pub z_of_max_abs_difference: Option<f64>,
    /// The signed difference d_k at that point.
    pub difference_at_max: Option<f64>,
    /// (Σ d_k² / n)^{1/2}.
    pub rms_difference: Option<f64>,
    /// Σ d_k / n (bias of the model).
    pub mean_difference: Option<f64>,
    /// Used points with an error σ_k > 0 (present only when the measured file has an error
    /// column for the quantity).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub points_with_error: Option<usize>,
    /// (Σ (d_k/σ_k)² / n_σ)^{1/2} over the points with σ_k > 0 (present only with an error
    /// column; `null` if no point has σ_k > 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rms_difference_over_error: Option<Option<f64>>,
    /// #{k : |d_k| ≤ 2 σ_k} / n_σ, a fraction in [0, 1] (present only with an error column;
    /// `null` if no point has σ_k > 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub share_within_two_errors: Option<Option<f64>>,
}

/// The model's û at one end of the layer against a measured û near it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EndpointComparison {
    /// Model û at the end (Z = 0 for the slip velocity, Z = 1 for the surface velocity).
    pub model: f64,
    /// The measured û taken (not extrapolated) at [`EndpointComparison::measured_z`].
    pub measured: f64,
    /// Z of the measured point used: the lowest (slip) or highest (surface) usable measured Z.
    pub measured_z: f64,
    /// `model − measured`.
    pub difference: f64,
    /// Model û interpolated at `measured_z`, to tell a real difference from the distance
    /// between `measured_z` and the end.
    pub model_at_measured_z: f64,
}

/// The comparison of a model profile with measured points: serialised as
/// `granflow incline --compare`'s `comparison.json` (keys `v_s`, `u_hat`, `T_hat`,
/// `slip_velocity_hat`, `surface_velocity_hat`, `not_compared`; a quantity without measured
/// values is left out).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProfileComparison {
    /// Solid fraction v_s.
    #[serde(rename = "v_s", skip_serializing_if = "Option::is_none")]
    pub solid_fraction: Option<QuantityComparison>,
    /// Dimensionless velocity û.
    #[serde(rename = "u_hat", skip_serializing_if = "Option::is_none")]
    pub velocity_hat: Option<QuantityComparison>,
    /// Dimensionless granular temperature T̂.
    #[serde(rename = "T_hat", skip_serializing_if = "Option::is_none")]
    pub temperature_hat: Option<QuantityComparison>,
    /// Model û at Z = 0 (the slip velocity) against the measured û at the lowest usable
    /// measured Z, taken as it is: no extrapolation to Z = 0, which would amplify the noise of
    /// the lowest points (DEM layer averages often start half a diameter above the base).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slip_velocity_hat: Option<EndpointComparison>,
    /// Model û at Z = 1 (the free surface) against the measured û at the highest usable
    /// measured Z ≤ 1, taken as it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface_velocity_hat: Option<EndpointComparison>,
    /// Why a quantity with measured values was not compared (e.g. T̂ against a μ(I) profile,
    /// which has no temperature).
    pub not_compared: Vec<String>,
}

/// Entry `i` of a column (`None` beyond its end or when not finite).
fn at(col: &[Option<f64>], i: usize) -> Option<f64> {
    col.get(i).copied().flatten().filter(|x| x.is_finite())
}

/// The model column as (Z, q) nodes, Z increasing.
struct ModelColumn {
    z: Vec<f64>,
    q: Vec<f64>,
}

impl ModelColumn {
    /// q at `z` by linear interpolation between the neighbouring nodes; `None` outside
    /// [Z_0 − tol, Z_{N−1} + tol] (a point within the allowance is taken at the end).
    fn at(&self, z: f64) -> Option<f64> {
        let (&first, &last) = (self.z.first()?, self.z.last()?);
        if !(z >= first - Z_TOLERANCE && z <= last + Z_TOLERANCE) {
            return None;
        }
        let z = z.clamp(first, last);
        // First node with Z_j > z; the segment is [j − 1, j].
        let j = self.z.partition_point(|&x| x <= z);
        if j == 0 {
            return Some(self.q[0]);
        }
        if j >= self.z.len() {
            return self.q.last().copied();
        }
        let (z0, z1, q0, q1) = (self.z[j - 1], self.z[j], self.q[j - 1], self.q[j]);
        if z1 <= z0 {
            return Some(q0);
        }
        Some(q0 + (q1 - q0) * (z - z0) / (z1 - z0))
    }
}

/// Used measured points of one column: (row, Z, value), and the number of skipped values.
fn usable(
    model: &ModelColumn,
    z: &[Option<f64>],
    values: &[Option<f64>],
) -> (Vec<(usize, f64, f64, f64)>, usize) {
    let rows = z.len().max(values.len());
    let mut used = Vec::new();
    let mut skipped = 0;
    for i in 0..rows {
        let Some(q) = at(values, i) else { continue };
        match at(z, i).and_then(|zi| model.at(zi).map(|m| (zi, m))) {
            Some((zi, m)) => used.push((i, zi, q, m)),
            None => skipped += 1,
        }
    }
    (used, skipped)
}

fn compare_quantity(
    model: &ModelColumn,
    z: &[Option<f64>],
    values: &[Option<f64>],
    errors: &[Option<f64>],
) -> QuantityComparison {
    let (used, skipped) = usable(model, z, values);
    let n = used.len();
    let mut max: Option<(f64, f64, f64)> = None;
    let (mut sum, mut sum_sq) = (0.0, 0.0);
    let (mut n_err, mut sum_sq_err, mut within) = (0usize, 0.0, 0usize);
    for &(row, zi, q, m) in &used {
        let d = m - q;
        if max.is_none_or(|(a, _, _)| d.abs() > a) {
            max = Some((d.abs(), zi, d));
        }
        sum += d;
        sum_sq += d * d;
        if let Some(s) = at(errors, row).filter(|&s| s > 0.0) {
            n_err += 1;
            sum_sq_err += (d / s).powi(2);
            if d.abs() <= 2.0 * s {
                within += 1;
            }
        }
    }
    let stat = |x: f64| (n > 0).then_some(x);
    let has_errors = (0..errors.len()).any(|i| at(errors, i).is_some());
    let err_stat = |x: f64| has_errors.then_some((n_err > 0).then_some(x));
    QuantityComparison {
        points: n,
        skipped,
        max_abs_difference: max.map(|m| m.0),
        z_of_max_abs_difference: max.map(|m| m.1),
        difference_at_max: max.map(|m| m.2),
        rms_difference: stat((sum_sq / n as f64).sqrt()),
        mean_difference: stat(sum / n as f64),
        points_with_error: has_errors.then_some(n_err),
        rms_difference_over_error: err_stat((sum_sq_err / n_err as f64).sqrt()),
        share_within_two_errors: err_stat(within as f64 / n_err as f64),
    }
}

/// The model's û at one end against the measured û at the lowest (`lowest`) or highest usable
/// measured Z.
fn compare_end(model: &ModelColumn, measured: &MeasuredProfile, lowest: bool) -> Option<EndpointComparison> {
    let (used, _) = usable(model, measured.z, measured.velocity_hat);
    let pick = used.into_iter().reduce(|a, b| {
        let better = if lowest { b.1 < a.1 } else { b.1 > a.1 };
        if better { b } else { a }
    })?;
    let (_, zi, q, m_at) = pick;
    let end = if lowest { model.q.first() } else { model.q.last() };
    let &model_end = end?;
    Some(EndpointComparison {
        model: model_end,
        measured: q,
        measured_z: zi,
        difference: model_end - q,
        model_at_measured_z: m_at,
    })
}

/// Compares `profile` with `measured` (see the module documentation for what is computed).
/// Never fails: a quantity without measured values is left out, one that the model lacks is
/// listed in [`ProfileComparison::not_compared`].
pub fn compare(profile: &Profile, measured: &MeasuredProfile) -> ProfileComparison {
    let z: Vec<f64> = profile.points.iter().map(|p| p.height_hat).collect();
    let column = |q: Vec<f64>| ModelColumn { z: z.clone(), q };
    let solid = column(profile.points.iter().map(|p| p.solid_fraction).collect());
    let velocity = column(profile.points.iter().map(|p| p.velocity_hat).collect());
    let temperature: Option<Vec<f64>> = profile.points.iter().map(|p| p.temperature_hat).collect();
    let temperature = temperature.filter(|t| !t.is_empty()).map(column);
    let present = |col: &[Option<f64>]| (0..col.len()).any(|i| at(col, i).is_some());
    let mut not_compared = Vec::new();
    let quantity = |model: &ModelColumn, values: &[Option<f64>], errors: &[Option<f64>]| {
        present(values).then(|| compare_quantity(model, measured.z, values, errors))
    };
    let temperature_hat = match &temperature {
        Some(t) => quantity(t, measured.temperature_hat, measured.temperature_hat_err),
        None => {
            if present(measured.temperature_hat) {
                not_compared.push("T_hat: the model profile has no granular temperature (μ(I))".to_string());
            }
            None
        }
    };
    let velocity_hat = quantity(&velocity, measured.velocity_hat, measured.velocity_hat_err);
    let has_velocity = velocity_hat.as_ref().is_some_and(|v| v.points > 0);
    if velocity_hat.is_some() && !has_velocity {
        not_compared.push(
            "slip_velocity_hat, surface_velocity_hat: no measured u_hat within the model's Z range"
                .to_string(),
        );
    }
    ProfileComparison {
        solid_fraction: quantity(&solid, measured.solid_fraction, measured.solid_fraction_err),
        velocity_hat,
        temperature_hat,
        slip_velocity_hat: compare_end(&velocity, measured, true),
        surface_velocity_hat: compare_end(&velocity, measured, false),
        not_compared,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::ProfilePoint;
    use granflow_rheology::Regime;

    /// A profile with the given nodes (Z, v_s, û, T̂); the other fields are placeholders.
    fn profile(nodes: &[(f64, f64, f64, Option<f64>)]) -> Profile {
        let points = nodes
            .iter()
            .map(|&(z, v, u, t)| ProfilePoint {
                height_hat: z,
                height: z,
                solid_fraction: v,
                void_ratio: 1.0 / v - 1.0,
                velocity_hat: u,
                velocity: u,
                temperature_hat: t,
                temperature: t,
                shear_velocity: 0.0,
                shear_rate: 0.0,
                coefficients: None,
                sigma_z: 0.0,
                tau_xz: 0.0,
                frictional_normal_stress: None,
                collisional_normal_stress: None,
                frictional_shear_stress: None,
                collisional_shear_stress: None,
                overburden: 0.0,
                energy_flux: None,
                inertial_number: 0.0,
                regime: Regime::Intermediate,
            })
            .collect();
        Profile { points, base_wall_shear_stress: None, base_wall_energy_flux: None }
    }

    /// Three nodes at Z = 0, 0.5, 1: v_s 0.5, 0.55, 0.6; û 0.2, 1.0, 1.6; T̂ 0.05, 0.03, 0.01.
    fn three_nodes() -> Profile {
        profile(&[(0.0, 0.5, 0.2, Some(0.05)), (0.5, 0.55, 1.0, Some(0.03)), (1.0, 0.6, 1.6, Some(0.01))])
    }

    fn some(x: &[f64]) -> Vec<Option<f64>> {
        x.iter().copied().map(Some).collect()
    }

    fn close(a: Option<f64>, b: f64) {
        let a = a.expect("a value");
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }

    #[test]
    fn the_model_against_itself_differs_by_nothing() {
        let p = three_nodes();
        let z = some(&[0.0, 0.5, 1.0]);
        let (v, u, t) = (some(&[0.5, 0.55, 0.6]), some(&[0.2, 1.0, 1.6]), some(&[0.05, 0.03, 0.01]));
        let m = MeasuredProfile {
            z: &z,
            solid_fraction: &v,
            velocity_hat: &u,
            temperature_hat: &t,
            ..Default::default()
        };
        let c = compare(&p, &m);
        for q in [&c.solid_fraction, &c.velocity_hat, &c.temperature_hat] {
            let q = q.as_ref().expect("compared");
            assert_eq!((q.points, q.skipped), (3, 0));
            assert_eq!(q.max_abs_difference, Some(0.0));
            assert_eq!(q.rms_difference, Some(0.0));
            assert_eq!(q.points_with_error, None);
        }
        let slip = c.slip_velocity_hat.expect("slip");
        assert_eq!((slip.model, slip.measured, slip.measured_z, slip.difference), (0.2, 0.2, 0.0, 0.0));
        let surface = c.surface_velocity_hat.expect("surface");
        assert_eq!((surface.model, surface.measured, surface.measured_z), (1.6, 1.6, 1.0));
        assert!(c.not_compared.is_empty());
    }

    #[test]
    fn a_constant_offset_gives_max_and_rms_equal_to_it() {
        let p = three_nodes();
        let z = some(&[0.0, 0.25, 0.5, 0.75, 1.0]);
        // Model û at those Z: 0.2, 0.6, 1.0, 1.3, 1.6; measured 0.1 lower everywhere.
        let u = some(&[0.1, 0.5, 0.9, 1.2, 1.5]);
        let err = some(&[0.1, 0.04, 0.1, 0.2, 0.0]);
        let m = MeasuredProfile { z: &z, velocity_hat: &u, velocity_hat_err: &err, ..Default::default() };
        let c = compare(&p, &m);
        let q = c.velocity_hat.expect("u_hat");
        assert_eq!(q.points, 5);
        close(q.max_abs_difference, 0.1);
        close(q.rms_difference, 0.1);
        close(q.mean_difference, 0.1);
        // Errors: the last point (σ = 0) is left out; d/σ = 1, 2.5, 1, 0.5: three of four within 2σ.
        assert_eq!(q.points_with_error, Some(4));
        close(q.rms_difference_over_error.flatten(), ((1.0 + 6.25 + 1.0 + 0.25) / 4.0f64).sqrt());
        close(q.share_within_two_errors.flatten(), 0.75);
        assert!(c.solid_fraction.is_none() && c.temperature_hat.is_none());
        let slip = c.slip_velocity_hat.expect("slip");
        close(Some(slip.difference), 0.1);
    }

    #[test]
    fn linear_interpolation_by_hand_and_points_outside_are_skipped() {
        let p = three_nodes();
        // Z = 0.1: model û = 0.2 + 0.8·0.2 = 0.36; Z = 0.8: 1.0 + 0.6·0.6 = 1.36.
        // Measured 0.30 and 1.40: d = 0.06, −0.04.
        // v_s at Z = 0.1: 0.5 + 0.05·0.2 = 0.51; at 0.8: 0.55 + 0.05·0.6 = 0.58; measured equal.
        let z = vec![Some(-0.1), Some(0.1), None, Some(0.8), Some(1.2)];
        let u = vec![Some(0.0), Some(0.30), Some(1.0), Some(1.40), Some(2.0)];
        let v = vec![None, Some(0.51), None, Some(0.58)];
        let m = MeasuredProfile { z: &z, velocity_hat: &u, solid_fraction: &v, ..Default::default() };
        let c = compare(&p, &m);
        let q = c.velocity_hat.expect("u_hat");
        assert_eq!((q.points, q.skipped), (2, 3));
        close(q.max_abs_difference, 0.06);
        close(q.z_of_max_abs_difference, 0.1);
        close(q.difference_at_max, 0.06);
        close(q.rms_difference, ((0.06f64.powi(2) + 0.04f64.powi(2)) / 2.0).sqrt());
        close(q.mean_difference, 0.01);
        let v = c.solid_fraction.expect("v_s");
        assert_eq!((v.points, v.skipped), (2, 0));
        assert!(v.max_abs_difference.expect("max") < 1e-12);
        // Ends: the lowest and highest usable Z are 0.1 and 0.8 (−0.1 and 1.2 are outside).
        let slip = c.slip_velocity_hat.expect("slip");
        assert_eq!((slip.measured_z, slip.measured, slip.model), (0.1, 0.30, 0.2));
        close(Some(slip.difference), -0.1);
        close(Some(slip.model_at_measured_z), 0.36);
        let surface = c.surface_velocity_hat.expect("surface");
        assert_eq!((surface.measured_z, surface.measured, surface.model), (0.8, 1.40, 1.6));
        close(Some(surface.difference), 0.2);
    }

    #[test]
    fn quantities_the_model_lacks_or_that_cannot_be_placed_are_reported_not_invented() {
        // A μ(I)-like profile: no T̂.
        let p = profile(&[(0.0, 0.5, 0.2, None), (1.0, 0.6, 1.6, None)]);
        let z = some(&[2.0]);
        let (u, t) = (some(&[1.0]), some(&[0.02]));
        let err = vec![Some(0.0)];
        let m = MeasuredProfile {
            z: &z,
            velocity_hat: &u,
            velocity_hat_err: &err,
            temperature_hat: &t,
            ..Default::default()
        };
        let c = compare(&p, &m);
        assert!(c.temperature_hat.is_none());
        let q = c.velocity_hat.expect("u_hat");
        assert_eq!((q.points, q.skipped, q.rms_difference), (0, 1, None));
        assert_eq!(q.points_with_error, Some(0));
        assert_eq!(q.rms_difference_over_error, Some(None));
        assert!(c.slip_velocity_hat.is_none() && c.surface_velocity_hat.is_none());
        assert_eq!(c.not_compared.len(), 2, "{:?}", c.not_compared);
        // An empty profile compares nothing and does not panic.
        let c = compare(&profile(&[]), &m);
        assert_eq!(c.velocity_hat.expect("u_hat").skipped, 1);
    }

    #[test]
    fn a_real_solution_against_its_own_nodes() {
        let problem = crate::test_cases::thesis_case("6.5");
        let result = crate::solve(&problem, &crate::SolverOptions::default(), None).expect("solve");
        let p = result.profile().expect("profile");
        let z: Vec<Option<f64>> = p.points.iter().map(|x| Some(x.height_hat)).collect();
        let u: Vec<Option<f64>> = p.points.iter().map(|x| Some(x.velocity_hat + 0.05)).collect();
        let err = vec![Some(0.05); u.len()];
        let m = MeasuredProfile { z: &z, velocity_hat: &u, velocity_hat_err: &err, ..Default::default() };
        let c = compare(&p, &m);
        let q = c.velocity_hat.expect("u_hat");
        assert_eq!((q.points, q.skipped), (19, 0));
        assert!((q.rms_difference.expect("rms") - 0.05).abs() < 1e-12);
        assert!((q.mean_difference.expect("mean") + 0.05).abs() < 1e-12);
        assert!((q.rms_difference_over_error.flatten().expect("rms/σ") - 1.0).abs() < 1e-9);
        let slip = c.slip_velocity_hat.expect("slip");
        assert!((slip.difference + 0.05).abs() < 1e-12 && slip.model == p.slip_velocity_hat());
        let surface = c.surface_velocity_hat.expect("surface");
        assert!((surface.difference + 0.05).abs() < 1e-12 && surface.model == p.surface_velocity_hat());
    }
}

//! Kinetic theory (Lun et al. 1984, thesis Eq. 6.2) with the Table 6.1 parameters against the
//! inverse Savage numbers of the thesis's DEM plane-shear simulations, Table 4.1 cases B–F (and
//! case A, the Savage & Sayed 1984 experiment), at the same void ratios. Data and provenance:
//! `tests/data/table_4_1.csv` and `tests/data/README.md`.
//!
//! In homogeneous collisional shear the kinetic theory gives σz = ρ g1 T with T = (g2/g5)(γ̇d)²
//! (Eq. 6.2a, 6.2n), so Sa⁻¹ = σz/(ρ (γ̇d)²) = g1 g2/g5 depends on e (and v_s^m, ε) only: Bagnold
//! scaling. The thesis compares this with its DEM only graphically, on the log σz axis of Fig. 5.2(b)
//! ("KT … using v_s^m = 0.61 and ε = 0.81", ε having been chosen to best predict the simulations;
//! the DEM particles had ε = 0.75).
//!
//! **Tolerance and why.** A curve "tracks" points on a logarithmic axis spanning several decades
//! to about a tenth of a decade (a factor 10^0.1 ≈ 1.26, the size of a plotted symbol); that is the
//! agreement the thesis's figure can support, so the test asserts |log10(Sa⁻¹_KT/Sa⁻¹_DEM)| ≤ 0.1.
//! Nothing is fitted here.
//!
//! **Result** (this implementation; reproduced independently, with Eq. 6.2 and Table 4.1 typed
//! from the thesis, by `validation/table_4_1_kinetic_theory.py`, standard library only: run
//! `python3 validation/table_4_1_kinetic_theory.py` from the repository root; see
//! `validation/README.md`): KT is above every point: +3.5 % (B) and +0.7 % (C) at σz ≈ 1 kPa,
//! +14.9 % (D), +12.4 % (E), +11.3 % (F) at σz ≈ 25 kPa (+3.2 % for the experiment A). Kinetic
//! theory has no stress-level dependence at fixed e, while the DEM's Sa⁻¹ at e ≈ 0.99 falls by
//! ~10 % from 1 to 25 kPa. With the DEM's own ε = 0.75 the theory would be 17–28 % *below* the
//! points.

mod common;

use granflow_rheology::kinetic::solid_fraction;
use granflow_rheology::{KineticParams, ModelKind, inverse_savage_number};

/// One row of `table_4_1.csv`.
struct Case {
    name: String,
    kind: String,
    void_ratio: f64,
    sigma_z: f64,
    diameter_mm: f64,
    shear_rate: f64,
    density: f64,
    inverse_savage: f64,
}

fn cases() -> Vec<Case> {
    let text = include_str!("data/table_4_1.csv");
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let num = |i: usize| c[i].parse::<f64>().unwrap_or_else(|e| panic!("{l}: column {i}: {e}"));
            Case {
                name: c[0].into(),
                kind: c[1].into(),
                void_ratio: num(2),
                sigma_z: num(3),
                diameter_mm: num(4),
                shear_rate: num(5),
                density: num(6),
                inverse_savage: num(7),
            }
        })
        .collect()
}

/// Table 6.1's kinetic-theory parameters.
const TABLE_6_1: KineticParams = KineticParams { max_solid_fraction: 0.61, restitution: 0.81 };

#[test]
fn table_4_1_inverse_savage_numbers_are_consistent_with_their_own_columns() {
    // Guards the transcription: Sa⁻¹ = σz/(ρ (γ̇d)²) from the printed σz, ρ, d, γ̇ must give the
    // printed Sa⁻¹ to its 4 significant digits (B: 6.005 vs printed 6.008, rounding of γ̇ and σz).
    for c in cases() {
        let gd = c.shear_rate * c.diameter_mm * 1e-3;
        let sa = inverse_savage_number(gd, c.density, c.sigma_z);
        assert!((sa / c.inverse_savage - 1.0).abs() < 1e-3, "case {}: {sa} vs {}", c.name, c.inverse_savage);
    }
}

#[test]
fn kinetic_theory_tracks_the_dem_inverse_savage_numbers_of_table_4_1() {
    let mut report = Vec::new();
    for c in cases() {
        let v = solid_fraction(c.void_ratio);
        let kt = TABLE_6_1.g1(v) * TABLE_6_1.g2(v) / TABLE_6_1.g5(v);
        let decades = (kt / c.inverse_savage).log10();
        report.push(format!(
            "{} ({}): KT {kt:.4} vs {:.3} ({:+.1} %)",
            c.name,
            c.kind,
            c.inverse_savage,
            100.0 * (kt / c.inverse_savage - 1.0)
        ));
        assert!(
            decades.abs() <= 0.1,
            "case {}: KT Sa⁻¹ = {kt}, thesis {} ({decades} decades)",
            c.name,
            c.inverse_savage
        );
        // The documented finding: kinetic theory lies above every point of Table 4.1.
        assert!(kt > c.inverse_savage, "case {}: KT {kt} ≤ {}", c.name, c.inverse_savage);
    }
    println!("{}", report.join("\n"));
}

#[test]
fn the_models_reduce_to_the_same_kinetic_theory_at_the_table_4_1_states() {
    // At e ≈ 0.99 ≥ e* the stress-coefficient model (Table 6.3) is pure kinetic theory, and the
    // Savage (1982) frictional part 10^((Γ−e)/λ) ≤ 1.1·10⁻⁵ Pa is below 2·10⁻⁸ of σz: both give
    // the Sa⁻¹ of Lun et al. with Table 6.1's v_s^m and ε, at the DEM's own γ̇d and ρ, to 10⁻⁷.
    let sc = common::model("table-6.3", ModelKind::StressCoefficient);
    let s82 = common::model("table-6.1", ModelKind::Savage1982);
    for c in cases() {
        let gd = c.shear_rate * c.diameter_mm * 1e-3;
        let v = solid_fraction(c.void_ratio);
        let kt = TABLE_6_1.g1(v) * TABLE_6_1.g2(v) / TABLE_6_1.g5(v);
        for m in [&sc, &s82] {
            let s = m.state(c.void_ratio, gd, c.density).expect("state");
            let sa = inverse_savage_number(gd, c.density, s.sigma_z);
            assert!((sa / kt - 1.0).abs() < 1e-7, "{} case {}: {sa} vs {kt}", m.kind(), c.name);
        }
    }
}

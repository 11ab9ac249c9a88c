//! The LAMMPS chute benchmark reproduced step by step: granflow's `gran/hooke/history`
//! implementation, data-file reader, velocity-Verlet integration, chute gravity and frozen
//! base give LAMMPS's thermo output (tests/data/README.md).
//!
//! Two references:
//! - a small chute (1838 spheres) whose state and reference thermo were produced by LAMMPS
//!   itself from the scripts in tests/data (self-contained, runs in the default suite);
//! - the standard 32,000-sphere benchmark `bench/in.chute`, whose data file is LAMMPS's (GPL) and
//!   is not copied here: `#[ignore]`d, run with
//!   `GRANFLOW_CHUTE_DATA=/path/to/data.chute.gz cargo test --release -p granflow-dem --test
//!   lammps_chute -- --ignored` (LAMMPS's `bench/data.chute`, gzipped; tests/data/README.md).

use std::path::{Path, PathBuf};

use granflow_dem::problems;

fn read_gz(path: &Path) -> granflow_dem::io::lammps_data::DataFile {
    let f = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    granflow_dem::io::lammps_data::read(std::io::BufReader::new(flate2::read::GzDecoder::new(f)))
        .expect("data")
}

/// Runs the chute from `data` and compares (step, ke, erotate) with the reference, each within
/// `tol(value)`.
fn compare(
    data: &granflow_dem::io::lammps_data::DataFile,
    reference: &[(u64, f64, f64)],
    tol: impl Fn(f64) -> f64,
) {
    let mut sim = problems::chute(data, false).expect("set-up");
    for &(step, ke, er) in reference {
        sim.run(step - sim.step_count()).expect("run");
        let th = sim.thermo();
        println!(
            "step {step}: ke {} (LAMMPS {ke}), erot {} (LAMMPS {er})",
            th.kinetic_energy, th.rotational_energy
        );
        assert!((th.kinetic_energy - ke).abs() <= tol(ke), "ke at {step}: {} vs {ke}", th.kinetic_energy);
        assert!(
            (th.rotational_energy - er).abs() <= tol(er),
            "erot at {step}: {} vs {er}",
            th.rotational_energy
        );
    }
}

#[test]
fn small_chute_matches_lammps_thermo() {
    let data = read_gz(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/mini-chute.data.gz"));
    // LAMMPS's output with `thermo_modify format float %.15g` (tests/data/mini-chute.thermo.txt).
    let lammps = [
        (0u64, 626.523069311724, 17.7609855622557),
        (100, 627.926079451548, 17.5930494153645),
        (200, 629.256586678962, 17.6013218499747),
        (300, 630.951120055957, 17.5796821540519),
    ];
    // The two codes sum forces in different orders, so round-off differences grow over 300 steps
    // of a dense flow; measured 2.4e-13 relative at step 300 (erotate). 1e-10 leaves room for
    // summation-order changes while any modelling difference (a factor, a missing term) shows as
    // 1e-4 or more.
    compare(&data, &lammps, |v| 1e-10 * v.abs());
}

#[test]
#[ignore = "needs LAMMPS's bench/data.chute, gzipped, at the path in GRANFLOW_CHUTE_DATA"]
fn standard_chute_matches_lammps_thermo() {
    let path = std::env::var_os("GRANFLOW_CHUTE_DATA")
        .map(PathBuf::from)
        .expect("set GRANFLOW_CHUTE_DATA to LAMMPS's bench/data.chute, gzipped (tests/data/README.md)");
    let data = read_gz(&path);
    // (step, ke, erotate) as printed by LAMMPS: 8 significant digits.
    let lammps = [
        (0u64, 784139.13, 1601.1263),
        (100, 784292.08, 1571.0968),
        (200, 784422.71, 1573.8634),
        (300, 784563.48, 1580.4742),
    ];
    // Half a unit of the last printed digit.
    compare(&data, &lammps, |v| if v > 1e5 { 0.005 + 1e-9 * v } else { 0.00005 + 1e-9 * v });
}

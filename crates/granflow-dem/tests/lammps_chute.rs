//! The LAMMPS chute benchmark reproduced step by step: granflow's `gran/hooke/history`
//! implementation, data-file reader, velocity-Verlet integration, chute gravity and frozen
//! base give LAMMPS's printed thermo output (tests/data/README.md) to every printed digit.

use std::path::PathBuf;

use granflow_dem::problems;

fn data_file() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/bench/lammps-chute/data.chute.gz")
}

#[test]
fn chute_hooke_matches_lammps_thermo() {
    let path = data_file();
    let f = std::fs::File::open(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (the LAMMPS chute data of shared/bench/lammps-chute must sit beside the repository)",
            path.display()
        )
    });
    let data = granflow_dem::io::lammps_data::read(std::io::BufReader::new(flate2::read::GzDecoder::new(f)))
        .expect("data");
    let mut sim = problems::chute(&data, false).expect("set-up");
    // (step, ke, erotate) as printed by LAMMPS: 8 significant digits.
    let lammps = [
        (0u64, 784139.13, 1601.1263),
        (100, 784292.08, 1571.0968),
        (200, 784422.71, 1573.8634),
        (300, 784563.48, 1580.4742),
    ];
    for (step, ke, er) in lammps {
        sim.run(step - sim.step_count()).expect("run");
        let th = sim.thermo();
        println!(
            "step {step}: ke {} (LAMMPS {ke}), erot {} (LAMMPS {er})",
            th.kinetic_energy, th.rotational_energy
        );
        // Half a unit of the last printed digit.
        assert!((th.kinetic_energy - ke).abs() <= 0.005 + 1e-9 * ke, "ke at {step}");
        assert!((th.rotational_energy - er).abs() <= 0.00005 + 1e-9 * er, "erot at {step}");
    }
}

//! Fuzzing of everything the engine reads from outside, bounded in time for the default suite
//! (proptest; `PROPTEST_CASES` raises the number of cases): LAMMPS data files (arbitrary bytes
//! and mutated valid files), checkpoints (flipped, cut and extended bytes) and `dem run`
//! configs with arbitrary numbers. Every input must give a value or an error, never a panic,
//! an abort or an unbounded allocation. An input that found a bug stays below as a regression
//! test of its own.

use granflow_dem::config::RunConfig;
use granflow_dem::io::lammps_data;
use granflow_dem::{Domain, Material, ParticleSpec, SimConfig, Simulation, checkpoint};
use proptest::prelude::*;

const VALID: &str = "c\n\n2 atoms\n2 atom types\n\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # sphere\n\n1 1 0.1 1000 0.2 0.5 0.5\n2 2 0.1 1000 0.7 0.5 0.5\n\nVelocities\n\n1 0 0 0 0 0 0\n2 1 2 3 4 5 6\n";

fn read(text: &str) -> Result<lammps_data::DataFile, granflow_dem::DemError> {
    lammps_data::read(std::io::BufReader::new(text.as_bytes()))
}

/// Numbers that break careless parsers and allocators.
fn nasty_number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("4294967295".to_string()),
        Just("18446744073709551615".to_string()),
        Just("99999999999".to_string()),
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("".to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:e}")),
    ]
}

/// A `dem run` config with the given numbers (written as TOML floats).
fn run_config(hi: f64, diameter: f64, count: usize, gravity: f64, safety: f64, periodic: bool) -> String {
    format!(
        "gravity = [0.0, 0.0, {gravity:?}]\n\
         [domain]\nlo = [0.0, 0.0, 0.0]\nhi = [{hi:?}, 0.1, 0.1]\nperiodic = [{periodic}, {periodic}, {periodic}]\n\
         [[materials]]\ndensity = 2500.0\nyoungs_modulus = 6.0e10\npoisson_ratio = 0.23\nfriction = 0.3\nrestitution = 0.9\n\
         [particles]\nsource = \"random\"\nseed = 3\nmax_attempts = 1000\nclasses = [{{ diameter = {diameter:?}, count = {count} }}]\n\
         [run]\nsteps = 20\nsafety_factor = {safety:?}\n"
    )
}

/// The fuzzed config is a config: at ordinary numbers it parses and builds (so the property
/// above exercises the engine, not only the parser).
#[test]
fn the_fuzzed_config_builds_at_ordinary_numbers() {
    let cfg: RunConfig = toml::from_str(&run_config(0.1, 0.004, 10, -9.81, 0.25, true)).expect("parse");
    let mut sim = cfg.build(None).expect("build");
    sim.run(20).expect("run");
    assert_eq!(sim.particles.len(), 10);
}

fn small_sim() -> Simulation {
    let domain = Domain { lo: [0.0; 3], hi: [0.2, 0.2, 0.2], periodic: [true; 3] };
    let mut sim = Simulation::new(SimConfig::new(domain, Material::thesis_table_3_1(), 0.04)).unwrap();
    let mut a = ParticleSpec::new([0.05, 0.1, 0.1], 0.02);
    a.velocity = [1.0, 0.0, 0.0];
    sim.add_particle(a).unwrap();
    sim.add_particle(ParticleSpec::new([0.09, 0.1, 0.1], 0.02)).unwrap();
    sim.set_time_step_from_safety_factor(0.25).unwrap();
    sim.run(30).unwrap();
    sim
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn data_files_of_arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let _ = lammps_data::read(std::io::BufReader::new(&bytes[..]));
    }

    #[test]
    fn mutated_data_files_never_panic(token in 0usize..64, value in nasty_number()) {
        // Replace one whitespace-separated token of a valid file by a nasty number.
        let mut k = 0;
        let text: String = VALID
            .split_inclusive(|c: char| c.is_whitespace())
            .map(|w| {
                let t = w.trim_end();
                let out = if !t.is_empty() && k == token { format!("{value}{}", &w[t.len()..]) } else { w.to_string() };
                if !t.is_empty() {
                    k += 1;
                }
                out
            })
            .collect();
        if let Ok(d) = read(&text) {
            prop_assert!(d.atoms.len() <= 2);
        }
    }

    #[test]
    fn damaged_checkpoints_are_refused_or_restore_the_same_state(
        flips in proptest::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 0..4),
        cut in any::<prop::sample::Index>(),
        extend in proptest::collection::vec(any::<u8>(), 0..8),
        mode in 0u8..3,
    ) {
        let sim = small_sim();
        let bytes = checkpoint::to_bytes(&sim, b"blob").unwrap();
        let mut bad = bytes.clone();
        match mode {
            0 => for (i, x) in &flips { let i = i.index(bad.len()); bad[i] ^= x; },
            1 => bad.truncate(cut.index(bad.len())),
            _ => bad.extend_from_slice(&extend),
        }
        match checkpoint::from_bytes(&bad) {
            Ok((restored, blob)) => {
                // Only an undamaged checkpoint may be accepted.
                prop_assert_eq!(&bad, &bytes);
                prop_assert_eq!(blob, b"blob".to_vec());
                prop_assert_eq!(restored.particles.position, sim.particles.position);
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }

    #[test]
    fn run_configs_with_arbitrary_numbers_never_panic(
        hi in prop_oneof![Just(0.1), Just(1e308), Just(-1.0), Just(0.0), 1e-6f64..10.0],
        diameter in prop_oneof![Just(0.004), Just(0.0), Just(-1.0), Just(1e308), Just(f64::NAN), 1e-6f64..0.2],
        count in prop_oneof![Just(0usize), Just(10), Just(1_000_000_000_000), 0usize..50],
        gravity in prop_oneof![Just(0.0), Just(-9.81), Just(1e308), Just(f64::INFINITY), -1e3f64..1e3],
        safety in prop_oneof![Just(0.25), Just(0.0), Just(1.0), Just(2.0), 0.01f64..1.0],
        periodic in any::<bool>(),
    ) {
        let text = run_config(hi, diameter, count, gravity, safety, periodic);
        // Non-finite numbers are not TOML: those configs stop at the parser, as they should.
        let Ok(cfg) = toml::from_str::<RunConfig>(&text) else { return Ok(()) };
        if let Ok(mut sim) = cfg.build(None) {
            let _ = sim.run(20);
        }
    }
}

/// Found by the data-file fuzzing's forerunner (a hand-written hostile input): a header
/// announcing more atoms than the file has lines allocated the announced count first.
#[test]
fn regression_an_announced_atom_count_beyond_the_file_is_an_error() {
    let e = read(&VALID.replace("2 atoms", "99999999999 atoms")).unwrap_err().to_string();
    assert!(e.contains("announces 99999999999 atoms"), "{e}");
}

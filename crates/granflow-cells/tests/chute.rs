//! The inclined chute (thesis Sec. 3.4): a small, fast cell run through every phase.

use granflow_cells::chute::{ChuteCell, ChuteConfig, Outcome};

/// 4 mm beads, 5 d × 3 d box, 120 spheres, short phases (about a second of wall time).
fn small(angle: f64) -> ChuteConfig {
    toml::from_str(&format!(
        r#"
[cell]
diameter = 0.004
length = 5.0
width = 3.0
height = 30.0
particles = 120

[flow]
angle_deg = {angle}

[procedure]
growth_stages = 4
growth_steps = 200
settle_time = 0.05

[measure]
sample_every = 10
record_samples = 20
min_flow_time = 0.05
min_average_time = 0.02
max_flow_time = 0.1
"#
    ))
    .expect("config")
}

fn run(c: ChuteConfig) -> ChuteCell {
    let mut cell = ChuteCell::new(c).expect("cell");
    cell.advance(u64::MAX).expect("run");
    assert!(cell.is_finished());
    cell
}

#[test]
fn a_small_chute_runs_to_an_end_with_a_finite_profile() {
    let cell = run(small(30.0));
    let s = cell.summary().expect("summary");
    // H × bulk solid fraction is the solids volume per bed area (the definition of H), which
    // the layers must hold: the spheres' volume over the bed area, up to spheres that left the
    // layers' reach.
    let volume: f64 = (0..cell.sim.particles.len())
        .filter(|&k| cell.sim.is_free(k))
        .map(|k| 4.0 / 3.0 * std::f64::consts::PI * cell.sim.particles.radius[k].powi(3))
        .sum();
    let per_area = volume / (5.0 * 3.0 * 0.004 * 0.004);
    let held = s.depth * s.mean_solid_fraction;
    assert!(held <= per_area * (1.0 + 1e-9) && held > 0.95 * per_area, "{held} vs {per_area}");
    assert!(s.mean_solid_fraction > 0.0 && s.mean_solid_fraction < 0.74, "{}", s.mean_solid_fraction);
    // A 30° slope on a flat frictional base accelerates the layer within 0.1 s.
    assert!(s.mean_velocity.value > 0.0, "{:?}", s.mean_velocity);
    assert!(!s.layers.is_empty());
    for e in [s.slip_velocity, s.surface_velocity, s.mean_velocity, s.kinetic_energy, s.mass_flow_rate] {
        assert!(e.value.is_finite() && e.std_err.is_finite(), "{e:?}");
    }
    for l in &s.layers {
        assert!(l.solid_fraction.value.is_finite() && l.velocity.value.is_finite(), "{l:?}");
        // Temperature about each sample's own mean cannot exceed the one about the time mean.
        assert!(l.temperature_own_mean.value <= l.temperature.value * (1.0 + 1e-12), "{l:?}");
    }
    // Mass flow rate per width = mass per bed area × mean velocity.
    let area = 5.0 * 3.0 * 0.004 * 0.004;
    let mass: f64 = cell
        .sim
        .particles
        .mass
        .iter()
        .enumerate()
        .filter(|(k, _)| cell.sim.is_free(*k))
        .map(|(_, m)| m)
        .sum();
    assert!(
        (s.mass_flow_rate.value - mass / area * s.mean_velocity.value).abs() < 1e-9 * s.mass_flow_rate.value
    );
}

#[test]
fn a_slope_below_the_base_friction_stops_and_says_so() {
    let mut c = small(5.0);
    c.measure.min_flow_time = 0.02;
    c.measure.stopped_velocity = 0.05;
    let cell = run(c);
    assert_eq!(cell.outcome(), Some(Outcome::Stopped));
    let s = cell.summary().expect("summary");
    assert!(!s.steady_state_found && s.outcome == "stopped");
}

#[test]
fn a_checkpointed_run_resumed_equals_one_run_and_threads_do_not_matter() {
    let one = run(small(30.0));
    let mut a = ChuteCell::new(small(30.0)).expect("cell");
    a.advance(3500).expect("part");
    let bytes = a.to_checkpoint(b"x").expect("save");
    let (mut b, extra) = ChuteCell::from_checkpoint(&bytes).expect("restore");
    assert_eq!(extra, b"x");
    b.advance(u64::MAX).expect("rest");
    assert_eq!(b.records(), one.records());
    let two =
        rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool").install(|| run(small(30.0)));
    assert_eq!(two.records(), one.records());
}

/// A finished run extended by a longer `measure.max_flow_time` (`set_run_length`) flows on and
/// ends with the records of one run made that long from the start (a 30° slope on the flat
/// base accelerates, so neither run finds a steady window earlier); an unchanged run length
/// leaves a finished run as it is.
#[test]
fn a_finished_run_extended_equals_one_longer_run() {
    let mut short = run(small(30.0));
    let n_short = short.records().len();
    let same = short.config().measure;
    short.set_run_length(&same).expect("same length");
    assert!(short.is_finished() && short.records().len() == n_short);
    let mut longer = small(30.0);
    longer.measure.max_flow_time = Some(0.2);
    short.set_run_length(&longer.measure).expect("longer");
    assert!(!short.is_finished(), "a longer max_flow_time must reopen an accelerating run");
    short.advance(u64::MAX).expect("rest");
    let one = run(longer);
    assert!(short.records().len() > n_short);
    assert_eq!(short.records(), one.records());
    assert_eq!(short.summary().expect("summary").outcome, one.summary().expect("summary").outcome);
}

#[test]
fn bad_configs_name_the_key() {
    let mut c = small(30.0);
    c.flow.angle_deg = 75.0;
    let e = ChuteCell::new(c).expect_err("angle").to_string();
    assert!(e.contains("flow.angle_deg"), "{e}");
    let mut c = small(30.0);
    c.cell.particles = 100_000;
    let e = ChuteCell::new(c).expect_err("too many").to_string();
    assert!(e.contains("cell.particles") && e.contains("cell.height"), "{e}");
    let mut c = small(30.0);
    c.measure.min_average_time = 0.001;
    let e = ChuteCell::new(c).expect_err("window").to_string();
    assert!(e.contains("measure.min_average_time") && e.contains("records"), "{e}");
    let e =
        toml::from_str::<ChuteConfig>("[cell]\ndiameter = 0.004\nparticles = 10\n[flow]\nangel_deg = 3\n")
            .expect_err("unknown key")
            .to_string();
    assert!(e.contains("angel_deg"), "{e}");
}

#[test]
fn the_shipped_chute_configs_build() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/dem/chute");
    for entry in std::fs::read_dir(dir).expect("examples") {
        let p = entry.expect("entry").path();
        if p.extension().is_some_and(|e| e == "toml") {
            let c: ChuteConfig = toml::from_str(&std::fs::read_to_string(&p).expect("read")).expect("parse");
            ChuteCell::new(c).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        }
    }
}

/// Table 6.4's config cut down to 445 spheres in a 30 d box and 0.05 s of flow: the settling
/// and the first flow of a base, in seconds of wall time.
fn shorten_to_first_flow(c: &mut ChuteConfig) {
    c.cell.particles = 445;
    c.cell.height = 30.0;
    c.measure.record_samples = 100;
    c.measure.min_flow_time = 0.05;
    c.measure.min_average_time = 0.02;
    c.measure.max_flow_time = Some(0.05);
}

/// The bumpy base of thesis Table 6.4 (Silbert et al. 2001: monodisperse, centre heights spread
/// over 0.5 d) holds the flowing spheres through settling and the first flow: before its holes
/// were closed, spheres fell through it and the run stopped in settling (about 10 s of wall time).
#[test]
fn a_bumpy_base_holds_its_spheres() {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/dem/chute/table-6.4.toml");
    let mut c: ChuteConfig = toml::from_str(&std::fs::read_to_string(&p).expect("read")).expect("parse");
    shorten_to_first_flow(&mut c);
    let cell = run(c);
    let s = cell.summary().expect("summary");
    assert!(s.depth_ratio > 5.0, "H/d = {}", s.depth_ratio);
}

/// The packing base (Silbert et al. 2001: a slice of a random packing) of thesis Table 6.4's
/// cell: every base centre lies in the slice, the slice's number density of centres is that of
/// a random packing of spheres (solid fraction between random loose packing, 0.55, Onoda &
/// Liniger 1990, and random close packing, 0.64, Scott & Kilgour 1969; a little margin for the
/// count of a 112 d³ slice), and it holds the flowing spheres through settling and the first
/// flow.
#[test]
fn a_packing_base_is_a_random_packing_slice_that_holds_its_spheres() {
    use granflow_cells::chute::BaseKind;
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/dem/chute/table-6.4.toml");
    let mut c: ChuteConfig = toml::from_str(&std::fs::read_to_string(&p).expect("read")).expect("parse");
    c.base.kind = BaseKind::Packing;
    c.base.thickness = 2.0;
    c.procedure.settle_time = 0.1;
    shorten_to_first_flow(&mut c);
    let d = c.cell.diameter;
    let (lx, ly) = (c.cell.length * d, c.cell.width * d);
    let cell = ChuteCell::new(c.clone()).expect("cell");
    let sim = &cell.sim;
    let base = sim.groups().iter().position(|g| g.name == "base").expect("base group");
    let rb = 0.5 * d;
    let zs: Vec<f64> = (0..sim.particles.len())
        .filter(|&k| sim.particles.group[k] as usize == base)
        .map(|k| sim.particles.position[k][2])
        .collect();
    assert!(zs.iter().all(|&z| z >= rb - 1e-12 && z <= rb + 2.0 * d + 1e-12), "{zs:?}");
    let phi = zs.len() as f64 * std::f64::consts::PI / 6.0 * d * d * d / (lx * ly * 2.0 * d);
    assert!((0.53..0.67).contains(&phi), "slice solid fraction {phi} ({} spheres)", zs.len());
    let cell = run(c);
    let s = cell.summary().expect("summary");
    assert!(s.depth_ratio > 5.0, "H/d = {}", s.depth_ratio);
}

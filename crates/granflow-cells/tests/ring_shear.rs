//! The ring shear cell (thesis Sec. 3.3, App. A.4): phases, checkpoints, threads, hostile
//! configs, Eq. 3.9 and Eq. 3.10.

use granflow_cells::driver::Phase;
use granflow_cells::ring_shear::{
    RingShearCell, RingShearConfig, SUMMARY_KEYS, generate_flowing_spheres, plate_ring_positions,
    torque_to_shear_stress,
};

/// A tiny cell: d = 5 mm, R_i = 2 d, R_o = 4 d (2 rings), 250 spheres, short phases. Its gap
/// holds about 5 layers of d_max.
fn tiny() -> RingShearConfig {
    let mut c = RingShearConfig::new(0.005, 0.015, 0.01, 2e4, 40.0);
    c.cell.height = 0.042;
    c.cell.particles = 250;
    c.control.servo_coefficient = 8.0;
    c.procedure.growth_stages = 5;
    c.procedure.growth_steps = 60;
    c.procedure.consolidation_steps = 1200;
    c.shear.increments = 2;
    c.shear.increment_steps = 150;
    c.shear.min_shear_time = 0.003;
    c.shear.max_shear_time = Some(0.003);
    c.shear.min_average_time = 0.002;
    c.measure.record_samples = 4;
    c.measure.sample_every = 5;
    c
}

#[test]
fn a_tiny_cell_runs_through_every_phase_to_a_finite_summary() {
    let mut cell = RingShearCell::new(tiny()).unwrap();
    assert_eq!(cell.phase(), Phase::Growth);
    let mut seen = vec![cell.phase()];
    while !cell.is_finished() {
        cell.advance(50).unwrap();
        if seen.last() != Some(&cell.phase()) {
            seen.push(cell.phase());
        }
    }
    assert_eq!(seen, [Phase::Growth, Phase::Consolidation, Phase::Ramp, Phase::Shearing, Phase::Done]);
    let s = cell.summary().unwrap();
    let json = serde_json::to_value(&s).unwrap();
    for k in SUMMARY_KEYS {
        assert!(json[k].is_number() && json[format!("{k}_err")].is_number(), "{k}: {json}");
    }
    // The cell holds its spheres, both plates carry load, and Eq. 3.10 is what the summary says.
    assert_eq!(s.particles, 250);
    assert!(s.sigma_z.value > 0.0 && s.sigma_z_bottom.value > 0.0, "{json}");
    let expected = 40.0 * 0.015 / s.effective_height.value;
    assert!((s.shear_rate.value / expected - 1.0).abs() < 1e-12);
    assert!((s.effective_height.value - (s.height.value - 0.005)).abs() < 1e-12);
    // e = A_h H_d / V_s − 1.
    let e = s.area * s.effective_height.value / s.solids_volume - 1.0;
    assert!((s.void_ratio.value - e).abs() < 1e-12);
    assert_eq!(cell.vertical_profile().len(), s.layers);
    assert_eq!(cell.radial_profile().len(), s.radial_bins);
    assert_eq!(s.radial_bins, 2);
    // The bottom plate drives the spheres in its own sense: the mean angular velocity is between
    // 0 (top plate) and ω_z.
    assert!(s.flow_angular_velocity.value > 0.0 && s.flow_angular_velocity.value < 40.0, "{json}");
}

#[test]
fn resume_from_a_checkpoint_is_bit_identical() {
    let mut a = RingShearCell::new(tiny()).unwrap();
    // Into consolidation, then on into shearing (records and the profile grid).
    a.advance(1400).unwrap();
    let bytes = a.to_checkpoint(b"blob").unwrap();
    let (mut b, extra) = RingShearCell::from_checkpoint(&bytes).unwrap();
    assert_eq!(extra, b"blob");
    for c in [&mut a, &mut b] {
        c.advance(900).unwrap();
        assert_eq!(c.phase(), Phase::Shearing);
    }
    assert_eq!(a.records(), b.records());
    assert_eq!(a.sim.particles.position, b.sim.particles.position);
    assert_eq!(a.to_checkpoint(&[]).unwrap(), b.to_checkpoint(&[]).unwrap());
}

/// A change to a config and the field its error must name.
type Hostile = (&'static str, Box<dyn Fn(&mut RingShearConfig)>);

#[test]
fn hostile_configs_are_refused_naming_the_field_and_range() {
    let cases: Vec<Hostile> = vec![
        ("cell.diameter", Box::new(|c| c.cell.diameter = f64::NAN)),
        ("cell.diameter", Box::new(|c| c.cell.diameter = -1.0)),
        ("cell.outer_radius", Box::new(|c| c.cell.outer_radius = 1e308)),
        ("cell.inner_radius", Box::new(|c| c.cell.inner_radius = -0.01)),
        ("cell.inner_radius", Box::new(|c| c.cell.inner_radius = c.cell.outer_radius)),
        ("cell.height", Box::new(|c| c.cell.height = 0.001)),
        ("cell.height", Box::new(|c| c.cell.height = f64::INFINITY)),
        ("cell.particles", Box::new(|c| c.cell.particles = 0)),
        ("cell.particles", Box::new(|c| c.cell.particles = usize::MAX)),
        ("material.density", Box::new(|c| c.material.density = 0.0)),
        ("control.sigma_z", Box::new(|c| c.control.sigma_z = 0.0)),
        ("control.sigma_z", Box::new(|c| c.control.sigma_z = 1e300)),
        ("control.servo_coefficient", Box::new(|c| c.control.servo_coefficient = 0.0)),
        ("control.servo_coefficient", Box::new(|c| c.control.servo_coefficient = f64::NAN)),
        ("shear.angular_velocity", Box::new(|c| c.shear.angular_velocity = 0.0)),
        ("shear.angular_velocity", Box::new(|c| c.shear.angular_velocity = f64::NEG_INFINITY)),
        ("shear.increments", Box::new(|c| c.shear.increments = 0)),
        ("shear.increment_steps", Box::new(|c| c.shear.increment_steps = 0)),
        ("shear.min_shear_time", Box::new(|c| c.shear.min_shear_time = -1.0)),
        ("shear.max_shear_time", Box::new(|c| c.shear.max_shear_time = Some(1e-9))),
        ("shear.min_average_time", Box::new(|c| c.shear.min_average_time = 1e9)),
        ("procedure.safety_factor", Box::new(|c| c.procedure.safety_factor = 2.0)),
        ("procedure.time_step", Box::new(|c| c.procedure.time_step = Some(-1.0))),
        ("procedure.growth_stages", Box::new(|c| c.procedure.growth_stages = 0)),
        ("procedure.skin", Box::new(|c| c.procedure.skin = 0.0)),
        ("measure.sample_every", Box::new(|c| c.measure.sample_every = 0)),
        ("measure.radial_bins", Box::new(|c| c.measure.radial_bins = Some(0))),
        ("measure.radial_bins", Box::new(|c| c.measure.radial_bins = Some(usize::MAX))),
        ("measure.drift.z", Box::new(|c| c.measure.drift.z = 0.0)),
    ];
    for (field, change) in cases {
        let mut c = tiny();
        change(&mut c);
        let e = c.validate().expect_err(field).to_string();
        assert!(e.contains(field), "{field}: {e}");
        // Building refuses it too, without panicking.
        assert!(RingShearCell::new(c).is_err(), "{field}");
    }
    // Ranges are stated.
    let mut c = tiny();
    c.control.servo_coefficient = -1.0;
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("(0, 1000]"), "{e}");
    // Too many spheres for the annulus, a plate too fast for the time step.
    let mut c = tiny();
    c.cell.particles = 100_000;
    let e = RingShearCell::new(c).unwrap_err().to_string();
    assert!(e.contains("cell.height") || e.contains("cell.particles"), "{e}");
    let mut c = tiny();
    c.shear.angular_velocity = 1e6;
    let e = RingShearCell::new(c).unwrap_err().to_string();
    assert!(e.contains("shear.angular_velocity"), "{e}");
    let mut c = tiny();
    c.control.servo_coefficient = 900.0;
    let e = RingShearCell::new(c).unwrap_err().to_string();
    assert!(e.contains("control.servo_coefficient"), "{e}");
    // Unknown keys are refused by name.
    let text = "[cell]\ndiameter = 0.005\ninner_radius = 0.02\nouter_radius = 0.04\nheight = 0.06\n\
                [control]\nsigma_z = 1e5\nsigmaz = 1.0\n[shear]\nangular_velocity = 10.0\n";
    let e = toml::from_str::<RingShearConfig>(text).unwrap_err().to_string();
    assert!(e.contains("sigmaz"), "{e}");
}

#[test]
fn torque_to_shear_stress_matches_a_hand_calculation() {
    // Table 3.3 case 12: R_i = 0.13 m, R_o = 0.17 m; τ = 59808 Pa corresponds to
    // T = τ 2π (R_o³ − R_i³)/3 = 59808 × 2π × (0.004913 − 0.002197)/3 = 340.21 N m.
    let t = 59808.0 * 2.0 * std::f64::consts::PI * (0.004913 - 0.002197) / 3.0;
    assert!((t - 340.21).abs() < 0.01, "{t}");
    assert!((torque_to_shear_stress(t, 0.13, 0.17) - 59808.0).abs() < 1e-9);
    // The same τ integrated numerically over the annulus, τ r dA summed on rings.
    let n = 100_000;
    let (ri, ro) = (0.13, 0.17);
    let dr = (ro - ri) / n as f64;
    let torque: f64 = (0..n)
        .map(|k| {
            let r = ri + (k as f64 + 0.5) * dr;
            59808.0 * r * 2.0 * std::f64::consts::PI * r * dr
        })
        .sum();
    assert!((torque_to_shear_stress(torque, ri, ro) / 59808.0 - 1.0).abs() < 1e-8);
    // The cylindrical cell (R_i = 0): T = τ 2π R_o³/3.
    assert!((torque_to_shear_stress(2.0 * std::f64::consts::PI / 3.0, 0.0, 1.0) - 1.0).abs() < 1e-15);
}

#[test]
fn plates_and_generation_are_as_app_a4() {
    // An 8-ring plate at R = 30 d, t = 8 d, d = 5 mm: 1504 spheres (the count behind the void
    // ratio convention, docs/ring-shear.md).
    assert_eq!(plate_ring_positions(0.13, 0.17, 0.005).len(), 1504);
    // App. A.4's 6665 spheres in its size classes: 222, 556, 1444, 1166, 1166, 1222, 889.
    let c = RingShearConfig::new(0.005, 0.15, 0.02, 1.5e5, 20.0);
    let k = c.size_classes();
    let counts: Vec<usize> = k.iter().map(|x| x.count).collect();
    assert_eq!(counts, [222, 556, 1444, 1166, 1166, 1222, 889]);
    // Radii 0.001015625 … 0.00138 m doubled.
    assert!((k[0].diameter - 4.0 * 0.001015625).abs() < 1e-15);
    assert!((k[6].diameter - 4.0 * 0.00138).abs() < 1e-15);
    let mut small = tiny();
    small.cell.particles = 50;
    assert_eq!(generate_flowing_spheres(&small).unwrap().len(), 50);
}

#[test]
fn table_3_3_case_12_void_ratio_from_its_own_numbers() {
    // 13,330 spheres (Sec. 3.3.2) + one 8-ring plate; H_s = 5.01 cm: e = 0.845 (Table 3.3).
    let mut c = RingShearConfig::new(0.005, 0.15, 0.04, 1.5e5, 200.0);
    c.cell.particles = 13_330;
    let vs: f64 = c
        .size_classes()
        .iter()
        .map(|k| k.count as f64 * std::f64::consts::PI / 6.0 * k.diameter.powi(3))
        .sum::<f64>()
        + 1504.0 * std::f64::consts::PI / 6.0 * 0.005f64.powi(3);
    let area = std::f64::consts::PI * (0.17f64.powi(2) - 0.13f64.powi(2));
    let e = area * (0.0501 - 0.005) / vs - 1.0;
    // The table prints three digits.
    assert!((e - 0.845).abs() < 0.001, "{e}");
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    // 4200 flowing spheres + 2 × 352 plate spheres: more than two force chunks
    // (granflow_dem::FORCE_CHUNK = 2048).
    let mut c = RingShearConfig::new(0.005, 0.07, 0.04, 5e4, 30.0);
    c.cell.particles = 4200;
    c.cell.height = 0.055;
    c.procedure.growth_stages = 2;
    c.procedure.growth_steps = 20;
    c.procedure.consolidation_steps = 20;
    c.shear.increments = 1;
    c.shear.increment_steps = 20;
    c.measure.sample_every = 5;
    c.measure.record_samples = 2;
    c.shear.min_average_time = 0.001;
    let cell = RingShearCell::new(c).unwrap();
    assert!(cell.sim.particles.len() > 2 * granflow_dem::FORCE_CHUNK, "{}", cell.sim.particles.len());
    let run = |threads: usize| {
        let mut x = cell.clone();
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| x.advance(100).unwrap());
        assert_eq!(x.phase(), Phase::Shearing);
        x.to_checkpoint(&[]).unwrap()
    };
    let one = run(1);
    assert!(one == run(2), "2 threads differ from 1");
    assert!(one == run(3), "3 threads differ from 1");
}

/// App. A.4's angular particles: a fraction of the flowing spheres replaced by clumps of the
/// thesis's template with the same volume; the cell runs through every phase, the clumps reach
/// their full size (the replaced spheres' volume, so the solid volume is unchanged), the void
/// ratio follows from the same V_s, and a checkpoint resumes bit-identically.
#[test]
fn angular_clumps_replace_spheres_and_run_through_every_phase() {
    use granflow_dem::clump::ClumpReplacement;
    let mut config = tiny();
    config.clumps = Some(ClumpReplacement { seed: 2, ..ClumpReplacement::thesis_angular(0.6) });
    let mut a = RingShearCell::new(config.clone()).unwrap();
    assert_eq!(a.sim.bodies().len(), 150);
    a.advance(700).unwrap();
    let bytes = a.to_checkpoint(&[]).unwrap();
    let (mut b, _) = RingShearCell::from_checkpoint(&bytes).unwrap();
    for c in [&mut a, &mut b] {
        while !c.is_finished() {
            c.advance(500).unwrap();
        }
    }
    assert_eq!(a.to_checkpoint(&[]).unwrap(), b.to_checkpoint(&[]).unwrap());
    let s = a.summary().unwrap();
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["particles"], 250);
    assert_eq!(json["clumps"], 150);
    // Every clump has the volume of the sphere it replaced: V_s is the spheres-only cell's.
    let v: f64 = a.sim.bodies().volume.iter().sum();
    let generated = generate_flowing_spheres(&config).unwrap();
    let plan = config.clumps.as_ref().unwrap().plan(generated.len());
    let replaced: f64 = generated
        .iter()
        .zip(&plan)
        .filter(|(_, q)| q.is_some())
        .map(|(p, _)| 4.0 / 3.0 * std::f64::consts::PI * p.radius.powi(3))
        .sum();
    assert!((v / replaced - 1.0).abs() < 1e-12, "clump volume {v} against the replaced spheres' {replaced}");
    let all: f64 = generated.iter().map(|p| 4.0 / 3.0 * std::f64::consts::PI * p.radius.powi(3)).sum();
    let plate = s.plate_spheres as f64 * std::f64::consts::PI / 6.0 * 0.005f64.powi(3);
    assert!((s.solids_volume / (all + plate) - 1.0).abs() < 1e-12);
    assert!(s.void_ratio.value.is_finite() && s.mu.value > 0.0, "{json}");
}

/// Every shipped ring-shear config reads and validates (the angular ones with their clumps).
#[test]
fn the_shipped_configs_read_and_validate() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/dem/ring-shear");
    let mut angular = 0;
    let mut count = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            let c: RingShearConfig =
                toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            c.validate().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            angular += c.clumps.is_some() as usize;
            count += 1;
        }
    }
    assert!(count >= 23 && angular == 5, "{count} configs, {angular} with clumps");
}

#[test]
fn the_cylindrical_cell_has_no_inner_wall_and_a_shear_rate_growing_with_radius() {
    // R_i = 0 (Sec. 5.3.1), R_o = 3 d: 3 plate rings down to the axis, one wall.
    let mut c = tiny();
    c.cell.inner_radius = 0.0;
    c.cell.outer_radius = 0.015;
    c.cell.particles = 180;
    let mut cell = RingShearCell::new(c).unwrap();
    assert_eq!(cell.sim.walls().len(), 1);
    assert_eq!(cell.plate_spheres(), plate_ring_positions(0.0, 0.015, 0.005).len());
    let s = cell.run_to_end().unwrap();
    assert_eq!(s.inner_radius, 0.0);
    assert!((s.mean_radius - 0.0075).abs() < 1e-15);
    // Eq. 3.10 at each radius grows with r (γ̇(r) = ω r / H_d).
    let rp = cell.radial_profile();
    assert_eq!(rp.len(), 3);
    assert!(rp.windows(2).all(|w| w[1].shear_rate_eq_3_10 > w[0].shear_rate_eq_3_10), "{rp:?}");
    assert!(s.first_non_finite().is_none());
}

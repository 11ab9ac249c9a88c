//! Ready-made set-ups shared by the benchmarks (`granflow dem bench`, criterion) and tests:
//! the LAMMPS chute benchmark in its own units and scaled to SI, and a plane-shear-like box.

use crate::contact::{ContactModel, HertzDamping, HookeParams};
use crate::domain::Domain;
use crate::error::DemError;
use crate::group::Motion;
use crate::insertion::{SizeClass, random_packing};
use crate::io::lammps_data::DataFile;
use crate::material::{Material, Mixing};
use crate::particles::ParticleSpec;
use crate::sim::{SimConfig, Simulation};

/// The seven size classes of thesis App. A.1 (radii 0.008125 … 0.01104 m, counts from the id
/// ranges, then `ini rad mult 2`), rescaled so that the count-weighted mean diameter is
/// `mean_diameter` (docs/thesis-conventions.md, "Radius classes of App. A.1"; the App. A.1 count
/// mean is 0.03896 m = 0.974 × its nominal `d_` = 0.04 m).
pub fn app_a1_size_classes(mean_diameter: f64) -> Vec<SizeClass> {
    let table = [
        (0.008125, 25),
        (0.0085, 63),
        (0.009, 162),
        (0.0095, 131),
        (0.01, 131),
        (0.0105, 138),
        (0.01104, 100),
    ];
    let n: usize = table.iter().map(|t| t.1).sum();
    let mean: f64 = table.iter().map(|&(r, c)| 4.0 * r * c as f64).sum::<f64>() / n as f64;
    table.iter().map(|&(r, c)| SizeClass { diameter: 4.0 * r * mean_diameter / mean, count: c }).collect()
}

/// The parameters of LAMMPS `bench/in.chute`: `pair gran/hooke/history 200000.0 NULL 50.0 NULL
/// 0.5 0` (kt = 2/7 kn, dampflag 0: no tangential damping), LJ units.
pub fn lammps_chute_law() -> HookeParams {
    HookeParams {
        kn: 2e5,
        kt: None,
        gamma_n: 50.0,
        gamma_t: None,
        friction: 0.5,
        tangential_damping: false,
        limit_damping: false,
    }
}

/// The LAMMPS chute benchmark (`in.chute` + `data.chute`): periodic x, y; open z; gravity 1 at
/// 26° (`fix gravity 1.0 chute 26.0`: g = (sin θ, 0, −cos θ)); type-2 atoms frozen; Δt = 10⁻⁴,
/// skin 0.1. With `si = true` the same state in SI units (lengths × d = 0.04 m, velocities ×
/// √(g d), spins × √(g/d), g = 9.81 m/s²), Hertz-Mindlin PFC form with the Table 3.1 material,
/// Δt = 0.25 × the Rayleigh step, skin 0.1 d.
pub fn chute(data: &DataFile, si: bool) -> Result<Simulation, DemError> {
    let (ls, vs, ws, g) = if si {
        let d = 0.04;
        let g: f64 = 9.81;
        (d, (g * d).sqrt(), (g / d).sqrt(), g)
    } else {
        (1.0, 1.0, 1.0, 1.0)
    };
    let th = 26f64.to_radians();
    let domain =
        Domain { lo: data.lo.map(|x| x * ls), hi: data.hi.map(|x| x * ls), periodic: [true, true, false] };
    let (material, contact) = if si {
        (
            Material::thesis_table_3_1(),
            ContactModel::HertzMindlin { damping: HertzDamping::Pfc, mixing: Mixing::Pfc },
        )
    } else {
        // Only the density is used by the Hooke law (per-atom densities override it).
        (
            Material {
                density: 1.0,
                youngs_modulus: 1.0,
                poisson_ratio: 0.3,
                friction: 0.5,
                restitution: 1.0,
            },
            ContactModel::Hooke(lammps_chute_law()),
        )
    };
    let cfg = SimConfig {
        domain,
        species: vec![material],
        contact,
        gravity: [g * th.sin(), 0.0, -g * th.cos()],
        skin: 0.1 * ls,
        sort_interval: 20,
    };
    let mut sim = Simulation::new(cfg)?;
    let base = sim.add_group("base", Motion::Prescribed, [0.0; 3]);
    for a in &data.atoms {
        let mut s = ParticleSpec::new(a.position.map(|x| x * ls), 0.5 * a.diameter * ls);
        s.id = Some(a.id);
        s.velocity = a.velocity.map(|v| v * vs);
        s.spin = a.spin.map(|w| w * ws);
        s.density = if si { None } else { Some(a.density) };
        if a.atom_type == 2 {
            s.group = base;
            s.velocity = [0.0; 3];
            s.spin = [0.0; 3];
        }
        sim.add_particle(s)?;
    }
    if si {
        sim.set_time_step_from_safety_factor(0.25)?;
    } else {
        sim.set_time_step(1e-4)?;
    }
    Ok(sim)
}

/// A plane-shear-like dense periodic box (thesis Sec. 3.2, App. A.1): 9d × 9d periodic in x, y;
/// square 9 × 9 layers of fixed spheres of diameter d at the bottom and the top (the bottom one
/// moving in x at `bottom_velocity`); 750 flowing spheres with the App. A.1 size classes —
/// 912 spheres in all. The flowing spheres are placed at 80 % of their size without overlap and
/// grown to full size in ten stages (velocities removed after each), as PFC3D's `ini rad mult`
/// does, so the box starts dense. Table 3.1 material, no gravity, PFC-form Hertz-Mindlin.
pub fn shear_cell(d: f64, bottom_velocity: f64, seed: u64) -> Result<Simulation, DemError> {
    let (lx, ly, lz) = (9.0 * d, 9.0 * d, 10.0 * d);
    let domain = Domain { lo: [0.0; 3], hi: [lx, ly, lz], periodic: [true, true, false] };
    let mut cfg = SimConfig::new(domain, Material::thesis_table_3_1(), d);
    cfg.contact = ContactModel::HertzMindlin { damping: HertzDamping::Pfc, mixing: Mixing::Pfc };
    let mut sim = Simulation::new(cfg)?;
    let bottom = sim.add_group("bottom", Motion::Prescribed, [lx / 2.0, ly / 2.0, 0.5 * d]);
    let top = sim.add_group("top", Motion::Prescribed, [lx / 2.0, ly / 2.0, lz - 0.5 * d]);
    for (g, z) in [(bottom, 0.5 * d), (top, lz - 0.5 * d)] {
        for i in 0..9 {
            for j in 0..9 {
                let mut s = ParticleSpec::new([(i as f64 + 0.5) * d, (j as f64 + 0.5) * d, z], 0.5 * d);
                s.group = g;
                sim.add_particle(s)?;
            }
        }
    }
    let shrink = 0.8;
    let classes: Vec<SizeClass> = app_a1_size_classes(d)
        .into_iter()
        .map(|c| SizeClass { diameter: c.diameter * shrink, count: c.count })
        .collect();
    let placed = random_packing(&domain, [0.0, 0.0, d], [lx, ly, lz - d], &classes, 0.0, seed, 1_000_000)?;
    let first = sim.particles.len();
    for p in &placed {
        sim.add_particle(ParticleSpec::new(p.position, p.radius))?;
    }
    sim.set_time_step_from_safety_factor(0.25)?;
    let dt = sim.time_step();
    for stage in 1..=10 {
        let f = (shrink + (1.0 - shrink) * stage as f64 / 10.0) / shrink;
        for (k, p) in placed.iter().enumerate() {
            let idx = sim.index_of(sim_id(first, k)).expect("inserted");
            sim.set_radius(idx, p.radius * f)?;
        }
        sim.set_time_step(dt)?;
        sim.run(300)?;
        for k in 0..sim.particles.len() {
            if sim.is_free(k) {
                sim.particles.velocity[k] = [0.0; 3];
                sim.particles.spin[k] = [0.0; 3];
            }
        }
    }
    sim.set_group_velocity(bottom, [bottom_velocity, 0.0, 0.0], [0.0; 3])?;
    Ok(sim)
}

/// Id given to the k-th flowing sphere (ids are sequential from 1 in insertion order).
fn sim_id(first: usize, k: usize) -> u32 {
    (first + k + 1) as u32
}

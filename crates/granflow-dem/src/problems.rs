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

/// Diameter of the sphere whose volume each clump of [`clump_packing`] has, m (thesis Sec. 3.3.2:
/// d = 5 mm in the ring-shear cell).
pub const CLUMP_PACKING_DIAMETER: f64 = 0.005;

/// Solid fraction of the clumps in the region they are grown in. In a first version (1000
/// clumps inserted at 0.8 of their size, no lid) 0.55 left 72 % of the clumps touching at the
/// end of the growth and 0.62 left 95 %; with the lid and this growth every clump touches and
/// ≈ 1.9 contacts per sphere persist through 1000 steps (docs/dem.md, "Clumps against LAMMPS").
pub const CLUMP_PACKING_FRACTION: f64 = 0.62;

/// Size of the clumps at insertion relative to their final size ([`shear_cell`] uses 0.8; 0.7
/// here keeps the random insertion far from its jamming limit, so it is fast at 13,330 clumps).
pub const CLUMP_PACKING_SHRINK: f64 = 0.7;

/// Growth stages from [`CLUMP_PACKING_SHRINK`] to full size, and steps of relaxation per stage
/// (≈ 2 Hertz contact durations of a member at 0.1 m/s; the last stage relaxes 4 times, put at rest
/// after each).
pub const CLUMP_PACKING_STAGES: (usize, u64) = (15, 100);

/// Largest number of clumps of [`clump_packing`].
pub const MAX_PACKING_CLUMPS: usize = 1_000_000;

/// A clump at rest: centroid, template orientation (as [`crate::ClumpSpec`] takes it), length factor.
type Placement = (crate::vec3::Vec3, crate::quat::Quat, f64);

/// A dense packing of `n_clumps` angular clumps (thesis App. A.4's template,
/// [`crate::clump::ClumpTemplate::thesis_angular`]), each of the volume of a sphere of diameter
/// [`CLUMP_PACKING_DIAMETER`], at uniformly random orientations (Shoemake 1992) in a box
/// periodic in x and y (side L) between a floor wall at z = 0 and a lid at z = L (the box's
/// top), with gravity 9.81 m/s² along −z;
/// Table 3.1 material, Hertz-Mindlin PFC form, Δt = 0.25 × the Rayleigh step of the members,
/// skin 0.1 × the member diameter (`SimConfig::new` with the member's size).
///
/// How the packing is made dense (a settle under gravity from a loose insertion would take
/// ~0.1 s of falling, ~70,000 steps at this Δt, far more than the benchmark itself):
/// 1. random sequential addition of the clumps at [`CLUMP_PACKING_SHRINK`] of their size,
///    each trial rejected if a member overlaps a member of a placed clump (through the periodic
///    sides) or leaves the region [0, L]² × [0, H], with L = H chosen so that the full-size
///    clumps fill [`CLUMP_PACKING_FRACTION`] of it (solid fraction 0.62 × 0.7³ = 0.21 at
///    insertion);
/// 2. growth to full size in [`CLUMP_PACKING_STAGES`] equal factors, each followed by a short
///    relaxation, after which every clump is put back at rest (the simulation is rebuilt from
///    the clumps' positions and orientations, which also drops the tangential histories), as
///    [`shear_cell`] grows its spheres (PFC3D's `ini rad mult`); at full size four such
///    relaxations. The lid keeps the jammed packing from springing apart once at rest.
///
/// The result is at rest, without contact history, with most clumps touching their neighbours
/// (the growth jams them): the state `granflow dem bench clumps` times and writes for LAMMPS.
pub fn clump_packing(n_clumps: usize, seed: u64) -> Result<Simulation, DemError> {
    use crate::clump::{ClumpShape, ClumpTemplate};
    if n_clumps == 0 || n_clumps > MAX_PACKING_CLUMPS {
        return Err(DemError::OutOfRange {
            field: "clumps".into(),
            value: n_clumps as f64,
            expected: format!("1 to {MAX_PACKING_CLUMPS} clumps"),
        });
    }
    let shape = ClumpShape::new(ClumpTemplate::thesis_angular())?;
    let d = CLUMP_PACKING_DIAMETER;
    let full = shape.scale_for_volume(d);
    let solid = n_clumps as f64 * std::f64::consts::PI / 6.0 * d.powi(3);
    let side = (solid / CLUMP_PACKING_FRACTION).cbrt().max(4.0 * shape.bounding_radius() * full);
    let placed = place_clumps(&shape, n_clumps, full * CLUMP_PACKING_SHRINK, side, seed)?;
    let (stages, relax) = CLUMP_PACKING_STAGES;
    let factor = (1.0 / CLUMP_PACKING_SHRINK).powf(1.0 / stages as f64);
    let mut state = placed;
    for stage in 1..=stages {
        for p in &mut state {
            p.2 = if stage == stages { full } else { p.2 * factor };
        }
        // At full size, four relaxations each ended by putting the clumps at rest (a quench:
        // the elastic energy of the last growth leaves as kinetic energy each time instead of
        // pushing the packing apart).
        for _ in 0..if stage == stages { 4 } else { 1 } {
            let mut sim = packing_sim(&shape, &state, side)?;
            sim.run(relax)?;
            state = read_back(&sim, &shape);
        }
    }
    packing_sim(&shape, &state, side)
}

/// The simulation of [`clump_packing`] with the clumps of `state` at rest.
fn packing_sim(
    shape: &crate::clump::ClumpShape,
    state: &[Placement],
    side: f64,
) -> Result<Simulation, DemError> {
    let member_d = 2.0 * shape.template.spheres[0].radius * shape.scale_for_volume(CLUMP_PACKING_DIAMETER);
    // The box's top is a lid (as the ring-shear cell's top ring confines its sample): without
    // it the jammed packing springs apart once at rest, and the contacts are gone within the
    // timed steps.
    let domain = Domain { lo: [0.0; 3], hi: [side, side, side], periodic: [true, true, false] };
    let mut cfg = SimConfig::new(domain, Material::thesis_table_3_1(), member_d);
    cfg.contact = ContactModel::HertzMindlin { damping: HertzDamping::Pfc, mixing: Mixing::Pfc };
    cfg.gravity = [0.0, 0.0, -9.81];
    let mut sim = Simulation::new(cfg)?;
    let mu = Material::thesis_table_3_1().friction;
    sim.add_wall(crate::wall::PlaneWall::new([0.0; 3], [0.0, 0.0, 1.0], mu))?;
    sim.add_wall(crate::wall::PlaneWall::new([0.0, 0.0, side], [0.0, 0.0, -1.0], mu))?;
    for &(x, q, s) in state {
        sim.add_clump(&crate::ClumpSpec::new(shape, s, x, q))?;
    }
    // 0.25 × the Rayleigh step of the (current) members, as `chute(.., true)` and `shear_cell`.
    sim.set_time_step_from_safety_factor(0.25)?;
    Ok(sim)
}

/// The clumps of `sim` as placements (template orientation: the body frame's orientation
/// times the inverse of the template's principal frame).
fn read_back(sim: &Simulation, shape: &crate::clump::ClumpShape) -> Vec<Placement> {
    use crate::quat;
    let b = sim.bodies();
    let s0 = shape.template.spheres[0].radius;
    (0..b.len())
        .map(|k| {
            let first = sim.index_of(b.member_ids[b.members(k).start]).expect("member exists");
            let scale = sim.particles.radius[first] / s0;
            (
                b.position[k],
                quat::normalize(quat::mul(b.orientation[k], quat::conj(shape.principal_to_template))),
                scale,
            )
        })
        .collect()
}

/// Random sequential addition of `n` clumps of length factor `scale` in [0, side]² × [0, side]
/// (periodic in x and y): uniform centroids and orientations, a trial rejected if one of its
/// members overlaps a placed member or leaves the region in z. Members are hashed in cells of
/// at least one member diameter, so each trial is O(1).
fn place_clumps(
    shape: &crate::clump::ClumpShape,
    n: usize,
    scale: f64,
    side: f64,
    seed: u64,
) -> Result<Vec<Placement>, DemError> {
    use crate::quat;
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let radii: Vec<f64> = shape.template.spheres.iter().map(|m| m.radius * scale).collect();
    let rmax = radii.iter().cloned().fold(0.0, f64::max);
    let cells = ((side / (2.0 * rmax)).floor() as usize).max(1);
    let h = side / cells as f64;
    let nz = cells;
    let mut grid: Vec<Vec<(crate::vec3::Vec3, f64)>> = vec![Vec::new(); cells * cells * nz];
    let cell_of = |p: crate::vec3::Vec3| -> [usize; 3] {
        let c = |x: f64, m: usize| ((x / h).floor().max(0.0) as usize).min(m - 1);
        [c(p[0].rem_euclid(side), cells), c(p[1].rem_euclid(side), cells), c(p[2], nz)]
    };
    let max_attempts = 1_000_000;
    let mut out = Vec::with_capacity(n);
    let mut attempts = 0usize;
    let mut members = Vec::with_capacity(radii.len());
    while out.len() < n {
        let x = [rng.random::<f64>() * side, rng.random::<f64>() * side, rng.random::<f64>() * side];
        let q = quat::uniform_random([rng.random(), rng.random(), rng.random()]);
        members.clear();
        let mut ok = true;
        for (k, &r) in radii.iter().enumerate() {
            let p = shape.member_position(k, x, q, scale);
            if p[2] < r || p[2] > side - r {
                ok = false;
                break;
            }
            members.push((p, r));
        }
        if ok {
            'check: for &(p, r) in &members {
                let c = cell_of(p);
                for dx in [cells - 1, 0, 1] {
                    for dy in [cells - 1, 0, 1] {
                        for dz in [-1i64, 0, 1] {
                            let cz = c[2] as i64 + dz;
                            if cz < 0 || cz >= nz as i64 {
                                continue;
                            }
                            let cell =
                                ((c[0] + dx) % cells) + cells * (((c[1] + dy) % cells) + cells * cz as usize);
                            for &(o, ro) in &grid[cell] {
                                let mut dd = crate::vec3::sub(p, o);
                                for c in dd.iter_mut().take(2) {
                                    *c -= side * (*c / side).round();
                                }
                                if crate::vec3::norm2(dd) < (r + ro).powi(2) {
                                    ok = false;
                                    break 'check;
                                }
                            }
                        }
                    }
                }
            }
        }
        if !ok {
            attempts += 1;
            if attempts >= max_attempts {
                return Err(DemError::InsertionFailed { placed: out.len(), requested: n, attempts });
            }
            continue;
        }
        attempts = 0;
        for &(p, r) in &members {
            let c = cell_of(p);
            grid[c[0] + cells * (c[1] + cells * c[2])].push((p, r));
        }
        out.push((x, q, scale));
    }
    Ok(out)
}

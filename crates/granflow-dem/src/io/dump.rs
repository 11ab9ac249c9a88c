//! LAMMPS-style text dumps (readable by OVITO and LAMMPS tools): particle snapshots
//! (`ITEM: ATOMS id type x y z vx vy vz radius …`) and contact-force dumps in the `dump local`
//! layout (`ITEM: ENTRIES id1 id2 …`).

use std::io::Write;

use crate::sim::Simulation;

fn header(w: &mut impl Write, sim: &Simulation, what: &str, count: usize) -> std::io::Result<()> {
    let d = &sim.config().domain;
    writeln!(w, "ITEM: TIMESTEP\n{}", sim.step_count())?;
    writeln!(w, "ITEM: NUMBER OF {what}\n{count}")?;
    let b: String = d.periodic.iter().map(|&p| if p { "pp " } else { "ff " }).collect();
    writeln!(w, "ITEM: BOX BOUNDS {}", b.trim_end())?;
    for k in 0..3 {
        writeln!(w, "{} {}", d.lo[k], d.hi[k])?;
    }
    Ok(())
}

/// Writes one particle snapshot. `type` is the group index + 1 (LAMMPS types are 1-based).
/// Columns: id type x y z vx vy vz radius omegax omegay omegaz fx fy fz (SI units), then
/// `mol` (the rigid body: a clump's id for its members, the sphere's own id otherwise) and
/// `quatw quati quatj quatk` (the body's orientation, identity for single spheres), which OVITO
/// reads as Molecule Identifier and Orientation.
pub fn write_particles(w: &mut impl Write, sim: &Simulation) -> std::io::Result<()> {
    let p = &sim.particles;
    header(w, sim, "ATOMS", p.len())?;
    writeln!(
        w,
        "ITEM: ATOMS id type x y z vx vy vz radius omegax omegay omegaz fx fy fz mol quatw quati quatj quatk"
    )?;
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&k| p.id[k]);
    for k in order {
        let (x, v, o, f) = (p.position[k], p.velocity[k], p.spin[k], p.force[k]);
        let q = sim.clump_of(k).map_or(crate::quat::IDENTITY, |b| sim.bodies().orientation[b]);
        writeln!(
            w,
            "{} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {}",
            p.id[k],
            p.group[k] + 1,
            x[0],
            x[1],
            x[2],
            v[0],
            v[1],
            v[2],
            p.radius[k],
            o[0],
            o[1],
            o[2],
            f[0],
            f[1],
            f[2],
            p.body[k],
            q[0],
            q[1],
            q[2],
            q[3]
        )?;
    }
    Ok(())
}

/// Writes the sphere–sphere contacts of the last force pass in the `dump local` layout.
/// Columns: id1 id2 (id1 < id2) fx fy fz (force on id1, N) fn (normal force, N) lx ly lz
/// (branch vector id1 → id2, m) overlap (m) sliding (0/1).
pub fn write_contacts(w: &mut impl Write, sim: &Simulation) -> std::io::Result<()> {
    let contacts: Vec<_> = sim.contacts().collect();
    header(w, sim, "ENTRIES", contacts.len())?;
    writeln!(w, "ITEM: ENTRIES id1 id2 fx fy fz fn lx ly lz overlap sliding")?;
    for mut c in contacts {
        if c.id_a > c.id_b {
            std::mem::swap(&mut c.id_a, &mut c.id_b);
            c.force = c.force.map(|x| -x);
            c.branch = c.branch.map(|x| -x);
        }
        writeln!(
            w,
            "{} {} {} {} {} {} {} {} {} {} {}",
            c.id_a,
            c.id_b,
            c.force[0],
            c.force[1],
            c.force[2],
            c.normal_force,
            c.branch[0],
            c.branch[1],
            c.branch[2],
            c.overlap,
            c.sliding as u8
        )?;
    }
    Ok(())
}

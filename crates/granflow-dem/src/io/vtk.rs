//! Legacy VTK (`.vtk`, ASCII POLYDATA) particle snapshots for ParaView: one vertex per sphere
//! with point data `id`, `body` (a clump's id for its members, the sphere's own id otherwise),
//! `group`, `radius`, `velocity`, `angular_velocity`, `force` and `orientation` (the body's
//! quaternion w, x, y, z; identity for single spheres). Use a Glyph filter scaled by `radius` to
//! draw the spheres (a clump shows as its member spheres; colour by `body`).

use std::io::Write;

use crate::sim::Simulation;

/// Writes one snapshot.
pub fn write_particles(w: &mut impl Write, sim: &Simulation) -> std::io::Result<()> {
    let p = &sim.particles;
    let n = p.len();
    writeln!(w, "# vtk DataFile Version 3.0")?;
    writeln!(w, "granflow DEM step {} time {}", sim.step_count(), sim.time())?;
    writeln!(w, "ASCII\nDATASET POLYDATA\nPOINTS {n} double")?;
    for x in &p.position {
        writeln!(w, "{} {} {}", x[0], x[1], x[2])?;
    }
    writeln!(w, "VERTICES {n} {}", 2 * n)?;
    for k in 0..n {
        writeln!(w, "1 {k}")?;
    }
    writeln!(w, "POINT_DATA {n}")?;
    writeln!(w, "SCALARS id int 1\nLOOKUP_TABLE default")?;
    for id in &p.id {
        writeln!(w, "{id}")?;
    }
    writeln!(w, "SCALARS body int 1\nLOOKUP_TABLE default")?;
    for b in &p.body {
        writeln!(w, "{b}")?;
    }
    writeln!(w, "SCALARS group int 1\nLOOKUP_TABLE default")?;
    for g in &p.group {
        writeln!(w, "{g}")?;
    }
    writeln!(w, "SCALARS radius double 1\nLOOKUP_TABLE default")?;
    for r in &p.radius {
        writeln!(w, "{r}")?;
    }
    for (name, col) in [("velocity", &p.velocity), ("angular_velocity", &p.spin), ("force", &p.force)] {
        writeln!(w, "VECTORS {name} double")?;
        for v in col.iter() {
            writeln!(w, "{} {} {}", v[0], v[1], v[2])?;
        }
    }
    writeln!(w, "SCALARS orientation double 4\nLOOKUP_TABLE default")?;
    for k in 0..n {
        let q = sim.clump_of(k).map_or(crate::quat::IDENTITY, |b| sim.bodies().orientation[b]);
        writeln!(w, "{} {} {} {}", q[0], q[1], q[2], q[3])?;
    }
    Ok(())
}

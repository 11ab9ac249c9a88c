//! Reader of LAMMPS data files with `atom_style sphere` (LAMMPS `read_data` documentation):
//! a header (`N atoms`, `N atom types`, `xlo xhi`, `ylo yhi`, `zlo zhi`), an `Atoms` section
//! with `id type diameter density x y z [ix iy iz]` and an optional `Velocities` section with
//! `id vx vy vz wx wy wz`. Values are returned in the file's units; scaling is the caller's.
//!
//! Also reads and writes (`write_hybrid`) the `atom_style hybrid sphere molecular` files that
//! LAMMPS `fix rigid/small … molecule` needs: for a hybrid style the `Atoms` columns are
//! `id type x y z` followed by each sub-style's own columns in the order the sub-styles are
//! listed (LAMMPS `read_data` documentation, "Atoms section", style hybrid: "atom-ID atom-type
//! x y z sub-style1 sub-style2 …"), here sphere's `diameter density` then molecular's
//! `molecule-ID`, with image flags `ix iy iz` after them; the `Velocities` section is
//! `id vx vy vz` plus sphere's `wx wy wz` (molecular adds none), as for `atom_style sphere`.
//! The column order was checked against LAMMPS 29 Sep 2021 (Debian's `lammps` 20220106):
//! `write_data` of an `atom_style hybrid sphere molecular` system writes the same columns.

use std::io::BufRead;

use crate::error::DemError;
use crate::vec3::Vec3;

/// One atom of a data file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DataAtom {
    /// Atom id.
    pub id: u32,
    /// Atom type (1-based).
    pub atom_type: u32,
    /// Diameter.
    pub diameter: f64,
    /// Density.
    pub density: f64,
    /// Position.
    pub position: Vec3,
    /// Velocity (zero without a `Velocities` section).
    pub velocity: Vec3,
    /// Angular velocity.
    pub spin: Vec3,
    /// Molecule id (`atom_style hybrid sphere molecular`; 0 for `atom_style sphere`).
    pub molecule: u32,
}

/// Contents of a data file.
#[derive(Clone, Debug, PartialEq)]
pub struct DataFile {
    /// Box lower corner.
    pub lo: Vec3,
    /// Box upper corner.
    pub hi: Vec3,
    /// Number of atom types.
    pub atom_types: u32,
    /// Atoms, in file order.
    pub atoms: Vec<DataAtom>,
}

fn perr(line: usize, message: impl Into<String>) -> DemError {
    DemError::Parse { line, message: message.into() }
}

fn num<T: std::str::FromStr>(tok: Option<&str>, line: usize, what: &str) -> Result<T, DemError> {
    let t = tok.ok_or_else(|| perr(line, format!("missing {what}")))?;
    t.parse::<T>().map_err(|_| perr(line, format!("cannot read {what} from {t:?}")))
}

/// Largest data file read, in bytes (after decompression): a gzip bomb or a mistaken path stops
/// here instead of filling the memory.
pub const MAX_DATA_BYTES: u64 = 4 << 30;

/// Parses a data file (at most [`MAX_DATA_BYTES`]).
pub fn read(reader: impl BufRead) -> Result<DataFile, DemError> {
    let mut limited = reader.take(MAX_DATA_BYTES + 1);
    let mut lines = Vec::new();
    let mut bytes: u64 = 0;
    let mut line = String::new();
    loop {
        line.clear();
        let n = limited.read_line(&mut line)?;
        if n == 0 {
            break;
        }
        bytes += n as u64;
        if bytes > MAX_DATA_BYTES {
            return Err(perr(lines.len() + 1, format!("the file is larger than {MAX_DATA_BYTES} bytes")));
        }
        lines.push(line.trim_end_matches(['\n', '\r']).to_string());
    }
    let mut natoms: Option<usize> = None;
    let mut types = 1u32;
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    let mut k = 1; // first line is a comment
    // Header.
    while k < lines.len() {
        let t = lines[k].split('#').next().unwrap_or("").trim().to_string();
        if t.is_empty() {
            k += 1;
            continue;
        }
        let w: Vec<&str> = t.split_whitespace().collect();
        if w.len() >= 2 && w[1] == "atoms" {
            natoms = Some(num(Some(w[0]), k + 1, "atom count")?);
        } else if w.len() >= 3 && w[1] == "atom" && w[2] == "types" {
            types = num(Some(w[0]), k + 1, "atom types")?;
        } else if w.len() >= 4 && w[3].ends_with("hi") && w[2].ends_with("lo") {
            let axis = match w[2] {
                "xlo" => 0,
                "ylo" => 1,
                "zlo" => 2,
                other => return Err(perr(k + 1, format!("unknown box keyword {other}"))),
            };
            lo[axis] = num(Some(w[0]), k + 1, "box lower bound")?;
            hi[axis] = num(Some(w[1]), k + 1, "box upper bound")?;
        } else if w.len() >= 4 && w[3] == "yz" {
            return Err(perr(k + 1, "triclinic boxes (xy xz yz) are not supported"));
        } else if w[0].chars().next().is_some_and(|c| c.is_ascii_alphabetic()) {
            break; // first section
        } else if w.iter().any(|s| s.chars().any(|c| c.is_ascii_alphabetic())) {
            // Other header counts (bonds, …): irrelevant for spheres, but a non-zero count means
            // the file is not a plain sphere file.
            let n: f64 = num(Some(w[0]), k + 1, "header count")?;
            if n != 0.0 {
                return Err(perr(k + 1, format!("unsupported header line {t:?}")));
            }
        }
        k += 1;
    }
    let natoms = natoms.ok_or_else(|| perr(1, "header has no `N atoms` line"))?;
    // Each atom needs a line of its own: a count beyond the file's lines is refused before
    // anything is allocated for it.
    if natoms > lines.len() {
        return Err(perr(
            1,
            format!("the header announces {natoms} atoms but the file has only {} lines", lines.len()),
        ));
    }
    let mut atoms: Vec<DataAtom> = Vec::with_capacity(natoms);
    let mut index: std::collections::HashMap<u32, usize> = std::collections::HashMap::with_capacity(natoms);
    while k < lines.len() {
        let title = lines[k].split('#').next().unwrap_or("").trim().to_string();
        if title.is_empty() {
            k += 1;
            continue;
        }
        let is_atoms = title == "Atoms";
        let is_vel = title == "Velocities";
        if !is_atoms && !is_vel {
            return Err(perr(k + 1, format!("unsupported section {title:?} (only Atoms and Velocities)")));
        }
        let mut hybrid = false;
        if is_atoms && let Some(style) = lines[k].split('#').nth(1) {
            match style.trim() {
                "sphere" => {}
                // Only the hybrid granflow writes: sphere then molecular.
                "hybrid" => hybrid = true,
                other => {
                    return Err(perr(
                        k + 1,
                        format!("atom style {other:?}, expected sphere or hybrid (sphere molecular)"),
                    ));
                }
            }
        }
        k += 1;
        let mut read = 0;
        while k < lines.len() && read < natoms {
            let t = lines[k].split('#').next().unwrap_or("").trim();
            if t.is_empty() {
                k += 1;
                continue;
            }
            let mut w = t.split_whitespace();
            let ln = k + 1;
            if is_atoms {
                // `atom_style sphere`: id type diameter density x y z; `hybrid sphere
                // molecular`: id type x y z diameter density molecule-ID.
                let id: u32 = num(w.next(), ln, "atom id")?;
                let atom_type: u32 = num(w.next(), ln, "atom type")?;
                let mut position: [f64; 3] = [0.0; 3];
                let (mut diameter, mut density) = (0.0, 0.0);
                if !hybrid {
                    diameter = num(w.next(), ln, "diameter")?;
                    density = num(w.next(), ln, "density")?;
                }
                for (c, name) in position.iter_mut().zip(["x", "y", "z"]) {
                    *c = num(w.next(), ln, name)?;
                }
                let mut molecule = 0;
                if hybrid {
                    diameter = num(w.next(), ln, "diameter")?;
                    density = num(w.next(), ln, "density")?;
                    molecule = num(w.next(), ln, "molecule id")?;
                }
                if index.insert(id, atoms.len()).is_some() {
                    return Err(perr(ln, format!("atom id {id} appears twice")));
                }
                atoms.push(DataAtom {
                    id,
                    atom_type,
                    diameter,
                    density,
                    position,
                    velocity: [0.0; 3],
                    spin: [0.0; 3],
                    molecule,
                });
            } else {
                let id: u32 = num(w.next(), ln, "atom id")?;
                let mut v = [0.0; 6];
                for (c, name) in v.iter_mut().zip(["vx", "vy", "vz", "wx", "wy", "wz"]) {
                    *c = num(w.next(), ln, name)?;
                }
                let a = index.get(&id).ok_or_else(|| perr(ln, format!("velocity for unknown atom {id}")))?;
                atoms[*a].velocity = [v[0], v[1], v[2]];
                atoms[*a].spin = [v[3], v[4], v[5]];
            }
            read += 1;
            k += 1;
        }
        if read < natoms {
            return Err(perr(k, format!("section {title} has {read} lines, the header announced {natoms}")));
        }
    }
    if atoms.len() != natoms {
        return Err(perr(lines.len(), format!("{} atoms read, header announced {natoms}", atoms.len())));
    }
    Ok(DataFile { lo, hi, atom_types: types, atoms })
}

/// Writes the state of `sim` as a LAMMPS data file for `atom_style hybrid sphere molecular`
/// (see the module documentation for the columns), SI units (LAMMPS `units si`): every sphere
/// is an atom with its id, diameter 2R and density, of type 1 + its motion group's index (free
/// spheres and clump members type 1; the first prescribed group, e.g. a shear cell's bottom
/// layer, type 2, and so on, so that a LAMMPS input can select the groups by type); a clump member's molecule id is
/// its clump's id (the `body` column, its first member's id) and its density the clump's M/V, a single sphere's
/// molecule id is 0 and its density m/(4/3 π R³). The box is the domain, widened along
/// non-periodic axes where spheres reach past it (a servo-driven layer can); along periodic axes
/// the positions are wrapped into it and the image flags say where each member lies unwrapped
/// (x_i = X + R(q) b_i from its clump's centre of mass), so that LAMMPS rebuilds every clump
/// whole across the periodic sides. Numbers are written in Rust's shortest round-trip form, so
/// reading the file back gives the same bits.
///
/// Note for `fix rigid/small molecule`: LAMMPS treats all atoms of molecule id 0 as one body,
/// so a state with single spheres needs a group that leaves them out.
pub fn write_hybrid(sim: &crate::Simulation, mut w: impl std::io::Write) -> Result<(), DemError> {
    use crate::vec3::add;
    let p = &sim.particles;
    let dom = sim.config().domain;
    let len = dom.lengths();
    let bodies = sim.bodies();
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&k| p.id[k]);
    // Unwrapped member positions from the clump's centre of mass and arm.
    let mut unwrapped: Vec<Vec3> = p.position.clone();
    let mut density: Vec<f64> =
        (0..p.len()).map(|k| p.mass[k] / (4.0 / 3.0 * std::f64::consts::PI * p.radius[k].powi(3))).collect();
    for b in 0..bodies.len() {
        let r = crate::quat::to_matrix(bodies.orientation[b]);
        for j in bodies.members(b) {
            let k = sim.index_of(bodies.member_ids[j]).ok_or_else(|| {
                DemError::InvalidSetup(format!("clump member {} is missing", bodies.member_ids[j]))
            })?;
            unwrapped[k] = add(bodies.position[b], crate::quat::mat_vec(&r, bodies.member_offsets[j]));
            density[k] = bodies.mass[b] / bodies.volume[b];
        }
    }
    writeln!(w, "LAMMPS data file from granflow (atom_style hybrid sphere molecular, units si)")?;
    writeln!(w)?;
    let types = p.group.iter().max().map_or(1, |&g| g as usize + 1);
    writeln!(w, "{} atoms", p.len())?;
    writeln!(w, "{types} atom types")?;
    writeln!(w)?;
    for (a, name) in ["x", "y", "z"].iter().enumerate() {
        // LAMMPS drops atoms outside a fixed boundary; granflow lets a prescribed group (a
        // servo-driven layer) leave the domain along a non-periodic axis, so the box there
        // is widened to hold every sphere whole.
        let (mut lo, mut hi) = (dom.lo[a], dom.hi[a]);
        if !dom.periodic[a] {
            for (x, r) in unwrapped.iter().zip(&p.radius) {
                lo = lo.min(x[a] - r);
                hi = hi.max(x[a] + r);
            }
        }
        writeln!(w, "{lo} {hi} {name}lo {name}hi")?;
    }
    writeln!(w)?;
    writeln!(w, "Atoms # hybrid")?;
    writeln!(w)?;
    for &k in &order {
        let mut x = unwrapped[k];
        let mut image = [0i64; 3];
        for a in 0..3 {
            if dom.periodic[a] {
                let n = ((x[a] - dom.lo[a]) / len[a]).floor();
                x[a] -= n * len[a];
                // Rounding can leave x = hi exactly: LAMMPS wants lo <= x < hi.
                if x[a] >= dom.hi[a] {
                    x[a] -= len[a];
                    image[a] = n as i64 + 1;
                } else {
                    image[a] = n as i64;
                }
            }
        }
        let molecule = if sim.clump_of(k).is_some() { p.body[k] } else { 0 };
        writeln!(
            w,
            "{} {} {} {} {} {} {} {} {} {} {}",
            p.id[k],
            p.group[k] as usize + 1,
            x[0],
            x[1],
            x[2],
            2.0 * p.radius[k],
            density[k],
            molecule,
            image[0],
            image[1],
            image[2]
        )?;
    }
    writeln!(w)?;
    writeln!(w, "Velocities")?;
    writeln!(w)?;
    for &k in &order {
        let (v, o) = (p.velocity[k], p.spin[k]);
        writeln!(w, "{} {} {} {} {} {} {}", p.id[k], v[0], v[1], v[2], o[0], o[1], o[2])?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_atoms_and_velocities() {
        let text = "comment\n\n2 atoms\n2 atom types\n\n0 4 xlo xhi\n0 2 ylo yhi\n-1 3 zlo zhi\n\nAtoms # sphere\n\n1 1 1 1 0.5 0.5 0.5 0 0 0\n2 2 1.5 2 1 1 1\n\nVelocities\n\n2 1 2 3 4 5 6\n1 0 0 0 0 0 0\n";
        let d = read(text.as_bytes()).unwrap();
        assert_eq!(d.atoms.len(), 2);
        assert_eq!(d.lo, [0.0, 0.0, -1.0]);
        assert_eq!(d.atoms[1].diameter, 1.5);
        assert_eq!(d.atoms[1].spin, [4.0, 5.0, 6.0]);
    }

    #[test]
    fn bad_number_names_line_and_field() {
        let text = "c\n1 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\nAtoms\n\n1 1 x 1 0 0 0\n";
        let e = read(text.as_bytes()).unwrap_err().to_string();
        assert!(e.contains("line 8") && e.contains("diameter"), "{e}");
    }

    /// A clump across the periodic x side (x = 0), a spinning clump and a single sphere, written and
    /// read back: the same ids, diameters, velocities and spins to the bit, molecule ids = the
    /// clump ids (0 for the sphere), positions wrapped into the box, and each clump whole again
    /// once its members are shifted back by their image flags.
    #[test]
    fn hybrid_round_trip() {
        use crate::clump::{ClumpShape, ClumpTemplate};
        use crate::{ClumpSpec, Domain, Material, ParticleSpec, SimConfig, Simulation};
        let domain = Domain { lo: [0.0; 3], hi: [0.1, 0.1, 0.2], periodic: [true, true, false] };
        let mut sim = Simulation::new(SimConfig::new(domain, Material::thesis_table_3_1(), 0.005)).unwrap();
        let shape = ClumpShape::new(ClumpTemplate::thesis_angular()).unwrap();
        let s = shape.scale_for_volume(0.005);
        let q = crate::quat::uniform_random([0.3, 0.6, 0.9]);
        let mut a = ClumpSpec::new(&shape, s, [0.0001, 0.05, 0.05], q);
        a.velocity = [0.1, -0.2, 0.3];
        a.angular_velocity = [5.0, -3.0, 1.0];
        sim.add_clump(&a).unwrap();
        sim.add_clump(&ClumpSpec::new(&shape, s, [0.03, 0.0004, 0.02], [1.0, 0.0, 0.0, 0.0])).unwrap();
        sim.add_particle(ParticleSpec::new([0.07, 0.07, 0.07], 0.002)).unwrap();
        let mut text = Vec::new();
        write_hybrid(&sim, &mut text).unwrap();
        let text = String::from_utf8(text).unwrap();
        let d = read(text.as_bytes()).unwrap();
        assert_eq!((d.lo, d.hi, d.atoms.len()), (domain.lo, domain.hi, 7));
        let p = &sim.particles;
        for atom in &d.atoms {
            let k = sim.index_of(atom.id).unwrap();
            assert_eq!(atom.diameter, 2.0 * p.radius[k]);
            assert_eq!((atom.velocity, atom.spin), (p.velocity[k], p.spin[k]));
            let expected = if sim.clump_of(k).is_some() { p.body[k] } else { 0 };
            assert_eq!(atom.molecule, expected);
            assert!((0..2).all(|c| atom.position[c] >= 0.0 && atom.position[c] < 0.1), "{atom:?}");
            let rho = if expected == 0 {
                p.mass[k] / (4.0 / 3.0 * std::f64::consts::PI * p.radius[k].powi(3))
            } else {
                1095.0
            };
            assert!((atom.density - rho).abs() < 1e-9 * rho, "{} vs {rho}", atom.density);
        }
        // Unwrapped by the image flags, the members sit at the clump's centre plus their arms.
        let b = sim.bodies();
        let mut straddles = false;
        for line in text.lines().skip_while(|l| !l.starts_with("Atoms")).skip(2).take(7) {
            let w: Vec<f64> = line.split_whitespace().map(|t| t.parse().unwrap()).collect();
            let k = sim.index_of(w[0] as u32).unwrap();
            let Some(c) = sim.clump_of(k) else { continue };
            straddles |= w[8] != 0.0;
            let j = b.members(c).find(|&j| b.member_ids[j] == w[0] as u32).unwrap();
            let arm = crate::quat::mat_vec(&crate::quat::to_matrix(b.orientation[c]), b.member_offsets[j]);
            for a in 0..3 {
                let unwrapped = w[2 + a] + w[8 + a] * domain.lengths()[a];
                assert!((unwrapped - (b.position[c][a] + arm[a])).abs() < 1e-15, "{line}");
            }
        }
        // The first clump straddles x = 0: some member has an image along x.
        assert!(straddles, "{text}");
    }

    /// Motion groups become atom types (free 1, the first prescribed group 2, …), and a
    /// prescribed layer above the domain's top widens the box there so LAMMPS keeps it.
    #[test]
    fn groups_are_atom_types_and_the_box_holds_every_sphere() {
        use crate::{Domain, Material, Motion, ParticleSpec, SimConfig, Simulation};
        let domain = Domain { lo: [0.0; 3], hi: [0.1, 0.1, 0.1], periodic: [true, true, false] };
        let mut sim = Simulation::new(SimConfig::new(domain, Material::thesis_table_3_1(), 0.01)).unwrap();
        let bottom = sim.add_group("bottom", Motion::Prescribed, [0.05, 0.05, 0.005]);
        let top = sim.add_group("top", Motion::Prescribed, [0.05, 0.05, 0.1]);
        for (g, z) in [(bottom, 0.005), (top, 0.1)] {
            let mut s = ParticleSpec::new([0.05, 0.05, z], 0.005);
            s.group = g;
            sim.add_particle(s).unwrap();
        }
        sim.add_particle(ParticleSpec::new([0.05, 0.05, 0.05], 0.005)).unwrap();
        let mut text = Vec::new();
        write_hybrid(&sim, &mut text).unwrap();
        let d = read(text.as_slice()).unwrap();
        assert_eq!(d.atom_types, 3);
        let types: Vec<u32> = d.atoms.iter().map(|a| a.atom_type).collect();
        assert_eq!(types, [2, 3, 1]);
        assert_eq!((d.lo[2], d.hi[2]), (0.0, 0.1 + 0.005));
        assert_eq!((d.lo[0], d.hi[0]), (0.0, 0.1));
    }
}

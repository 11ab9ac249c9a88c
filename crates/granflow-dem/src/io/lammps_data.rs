//! Reader of LAMMPS data files with `atom_style sphere` (LAMMPS `read_data` documentation):
//! a header (`N atoms`, `N atom types`, `xlo xhi`, `ylo yhi`, `zlo zhi`), an `Atoms` section
//! with `id type diameter density x y z [ix iy iz]` and an optional `Velocities` section with
//! `id vx vy vz wx wy wz`. Values are returned in the file's units; scaling is the caller's.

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
        if is_atoms
            && let Some(style) = lines[k].split('#').nth(1)
            && style.trim() != "sphere"
        {
            return Err(perr(k + 1, format!("atom style {:?}, expected sphere", style.trim())));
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
                let id: u32 = num(w.next(), ln, "atom id")?;
                let atom_type: u32 = num(w.next(), ln, "atom type")?;
                let diameter: f64 = num(w.next(), ln, "diameter")?;
                let density: f64 = num(w.next(), ln, "density")?;
                let x: f64 = num(w.next(), ln, "x")?;
                let y: f64 = num(w.next(), ln, "y")?;
                let z: f64 = num(w.next(), ln, "z")?;
                if index.insert(id, atoms.len()).is_some() {
                    return Err(perr(ln, format!("atom id {id} appears twice")));
                }
                atoms.push(DataAtom {
                    id,
                    atom_type,
                    diameter,
                    density,
                    position: [x, y, z],
                    velocity: [0.0; 3],
                    spin: [0.0; 3],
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
}

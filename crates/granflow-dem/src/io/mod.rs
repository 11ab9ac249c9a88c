//! Text formats: LAMMPS data files (input), LAMMPS dumps, VTK snapshots and contact dumps
//! (output). Everything reads from `BufRead` or writes to `Write`; opening files, gzip and
//! atomic renames are the caller's (the CLI's) business.

pub mod dump;
pub mod lammps_data;
pub mod vtk;

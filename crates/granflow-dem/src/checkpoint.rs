//! Checkpoints: the full state of a simulation as bytes, restorable bit for bit.
//!
//! Format: the 8-byte magic `GFDEMCK1`, a little-endian u32 format version, a little-endian u64
//! payload length, the little-endian u32 CRC-32 (IEEE, `crc32fast`) of the payload, then the
//! payload: [postcard](https://docs.rs/postcard) (serde, compact
//! varints; `f64` stored as its exact IEEE-754 bits) of the engine state — configuration,
//! every particle column in its current order, groups with their prescribed motion and last
//! loads, walls, time, step counter, rebuild counters, the reference positions of the current
//! neighbour list, every pair slot (contact history, last forces), the random stream — followed
//! by an opaque `user` blob that callers use for controller state. A restored simulation
//! rebuilds its neighbour list from the saved reference positions (checked to give the same
//! pairs) and continues bit-identically. The caller writes the bytes atomically (the CLI does).
//!
//! Reading checks, before decoding anything: the magic, the version, that the file is exactly
//! header + payload long (a shorter file is "truncated", a longer one has "trailing bytes"),
//! and the checksum (a damaged payload is refused: one flipped byte of a checkpoint would
//! otherwise resume into different physics).

use serde::{Deserialize, Serialize};

use crate::error::DemError;
use crate::sim::{SavedState, Simulation};

const MAGIC: &[u8; 8] = b"GFDEMCK1";
/// Format version: 2 since walls are saved with their shape (plane or cylinder), 3 since the
/// header carries a checksum, 4 since rigid clumps are saved; older checkpoints are refused with
/// a message naming both versions.
const VERSION: u32 = 4;
/// Header: magic, version, payload length, checksum.
const HEADER: usize = 8 + 4 + 8 + 4;

#[derive(Serialize, Deserialize)]
struct Payload {
    state: SavedState,
    user: Vec<u8>,
}

/// Serialises the simulation and an opaque caller blob (controller state, counters).
pub fn to_bytes(sim: &Simulation, user: &[u8]) -> Result<Vec<u8>, DemError> {
    let payload = Payload { state: sim.save_state(), user: user.to_vec() };
    let body = postcard::to_allocvec(&payload).map_err(|e| DemError::Checkpoint(e.to_string()))?;
    let mut out = Vec::with_capacity(body.len() + HEADER);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&body).to_le_bytes());
    out.extend_from_slice(&body);
    Ok(out)
}

/// Restores a simulation and the caller blob from [`to_bytes`] output.
pub fn from_bytes(bytes: &[u8]) -> Result<(Simulation, Vec<u8>), DemError> {
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Err(DemError::Checkpoint("not a granflow DEM checkpoint (bad magic)".into()));
    }
    if bytes.len() < HEADER {
        return Err(DemError::Checkpoint(format!(
            "truncated: {} bytes, shorter than the {HEADER}-byte header",
            bytes.len()
        )));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != VERSION {
        return Err(DemError::Checkpoint(format!("format version {version}, this build reads {VERSION}")));
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let present = (bytes.len() - HEADER) as u64;
    if present < len {
        return Err(DemError::Checkpoint(format!(
            "truncated: payload of {len} bytes announced, {present} present"
        )));
    }
    if present > len {
        return Err(DemError::Checkpoint(format!(
            "{} trailing bytes after the payload of {len} bytes announced",
            present - len
        )));
    }
    let stored = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes"));
    let body = &bytes[HEADER..];
    let computed = crc32fast::hash(body);
    if stored != computed {
        return Err(DemError::Checkpoint(format!(
            "checksum mismatch (stored {stored:08x}, computed {computed:08x}): the file is damaged"
        )));
    }
    let payload: Payload = postcard::from_bytes(body).map_err(|e| DemError::Checkpoint(e.to_string()))?;
    Ok((Simulation::from_saved(payload.state)?, payload.user))
}

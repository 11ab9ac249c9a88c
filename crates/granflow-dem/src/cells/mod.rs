//! Shear cells built on the engine: set-up, control, measurement and steady state of the
//! thesis's numerical experiments (Ch. 3).
//!
//! - [`plane_shear`]: the plane-shear cell of Sec. 3.2 and App. A.1/A.3.

pub mod plane_shear;

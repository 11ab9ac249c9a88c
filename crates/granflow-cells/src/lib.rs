//! Numerical experiments on the granflow DEM engine (`granflow-dem`): the thesis's shear cells
//! (Ch. 3) and what every cell shares — stress control by a servo, measurements over slabs and
//! layers, and steady-state statistics.
//!
//! The engine knows nothing of experiments; this crate knows nothing of files: it builds,
//! drives and measures a [`granflow_dem::Simulation`], and returns summaries and records that
//! the command-line tool and the Python package write out.
//!
//! # Module map
//! | module | job |
//! |---|---|
//! | [`driver`] | the phase sequence every cell follows, [`driver::Experiment`] and the run loop with checkpoints |
//! | [`plane_shear`] | the plane-shear cell of thesis Sec. 3.2 (App. A.1, A.3) |
//! | [`chute`] | the inclined chute of thesis Sec. 3.4 (App. A.2, A.3) |
//! | [`ring_shear`] | the ring shear cell of thesis Sec. 3.3 (App. A.4) and the cylindrical shear cell of Sec. 5.3.1 |
//! | [`servo`] | stress control by the servo law of thesis Eq. 3.4 |
//! | [`measure`] | slab stress (contact + kinetic, Eq. 3.5), layer profiles (Eq. 3.6, 3.11), coordination, sliding |
//! | [`steady`] | block averaging (Flyvbjerg–Petersen), steady-state detection |

pub mod chute;
pub mod driver;
pub mod measure;
pub mod plane_shear;
pub mod ring_shear;
pub mod servo;
pub mod steady;

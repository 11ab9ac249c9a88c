//! Constitutive models of dry granular flow, from quasi-static (frictional) to collisional.
//!
//! This crate holds pure computation only (no I/O). See `docs/models.md` for the model cards.

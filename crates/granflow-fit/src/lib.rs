//! Fits to DEM shear-cell points: the extended critical-state framework of thesis Ch. 5
//! ([`framework`]) and the parameters of a constitutive model ([`calibrate`]).
//!
//! Input is a table of steady states ([`points::DemPoint`]), one row a shear-cell experiment, as
//! `granflow campaign` writes it to `points.csv` (the keys of a plane-shear `summary.json`).
//! This crate does no I/O: [`points::parse_points_csv`] reads the text of such a table.

pub mod calibrate;
pub mod framework;
pub mod points;

pub use points::{DemPoint, FitError, parse_points_csv, parse_points_csv_grouped};

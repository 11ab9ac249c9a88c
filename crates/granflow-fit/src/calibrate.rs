//! Constitutive-model parameters fitted to DEM points (thesis Sec. 6.3).

//! The extended critical-state framework fitted to DEM points (thesis Ch. 5).

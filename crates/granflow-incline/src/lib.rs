//! Steady fully developed (SFD) inclined granular flow: the boundary-value problem of thesis
//! Sec. 6.4 (Eq. 6.18–6.29), for any rheology of `granflow-rheology`.

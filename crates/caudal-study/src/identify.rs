//! Identification of hydrodynamic coefficients (being written).

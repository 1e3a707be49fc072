//! Study files and sweeps (being written).

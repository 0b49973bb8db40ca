//! Design sweeps (being built).

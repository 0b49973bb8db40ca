//! The paper's boom-lift model: parameters, equations (1)-(3), solvers, bench cycles, sweeps.
//!
//! Pure numerics: no dataframes, no plotting, so the acquisition binary can run it for
//! the virtual stand.
#![warn(missing_docs)]

pub mod trace;

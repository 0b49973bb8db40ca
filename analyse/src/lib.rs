//! hydrobench-analyse.
#![warn(missing_docs)]

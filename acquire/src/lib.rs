//! hydrobench-acquire.
#![warn(missing_docs)]

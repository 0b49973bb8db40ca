//! hydrobench-reports.
#![warn(missing_docs)]

//! One module per subcommand: its arguments and its `run`.

pub mod analyse;
pub mod check;
pub mod demo;
pub mod fit;
pub mod report;
pub mod simulate;
pub mod sweep;
pub mod table1;
pub mod table2;

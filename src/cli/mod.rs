//! One module per subcommand: its arguments and its `run`, which prints to the `out` it is
//! given (stdout, locked once in `main`). `print` writes the tables several commands print.

pub mod analyse;
pub mod args;
pub mod catalog;
pub mod check;
pub mod demo;
pub mod design;
pub mod diagnose;
pub mod fit;
pub mod print;
pub mod progress;
pub mod report;
pub mod simulate;
pub mod sweep;
pub mod table1;
pub mod table2;
pub mod trends;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use hydrobench_reports::Lang;
use hydrobench_reports::units::PressureUnit;

/// The parser of every command's `--lang`: `en` or `ru` (any case), listed in `--help`.
pub fn lang_parser() -> impl TypedValueParser<Value = Lang> {
    PossibleValuesParser::new(["en", "ru"]).try_map(|s| s.parse::<Lang>())
}

/// The parser of `--units`: `bar`, `MPa` or `psi` (any case), listed in `--help`.
pub fn units_parser() -> impl TypedValueParser<Value = PressureUnit> {
    PossibleValuesParser::new(["bar", "MPa", "psi"])
        .map(|s| s.parse::<PressureUnit>().unwrap_or_default())
}

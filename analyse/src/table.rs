//! Trace tables as polars frames: conversion from and to [`Trace`], CSV and Parquet files.
//!
//! A file's format is chosen by its extension: `.csv` or `.parquet` (any other is an
//! [`Error::Extension`]). Columns are `f64`; a trace's first column is
//! [`T_S`].

use std::fs::File;
use std::path::Path;

use hydrobench_model::trace::{T_S, Trace};
use polars::prelude::*;

use crate::{Error, Result};

/// The two table file formats, chosen by the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Comma-separated values with a header line (`.csv`).
    Csv,
    /// Apache Parquet (`.parquet`).
    Parquet,
}

impl Format {
    /// The format of `path` from its extension (case-insensitive).
    pub fn of(path: &Path) -> Result<Format> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        match ext.as_str() {
            "csv" => Ok(Format::Csv),
            "parquet" => Ok(Format::Parquet),
            _ => Err(Error::Extension { found: ext }),
        }
    }
}

/// Writes equally long `f64` columns to `path`, CSV or Parquet by its extension.
///
/// The extension is checked before the file is created, so a wrong one leaves nothing behind.
pub fn write_columns(path: &Path, columns: &[(&str, &[f64])]) -> Result<()> {
    let format = Format::of(path)?;
    let height = columns.first().map_or(0, |(_, v)| v.len());
    let cols = columns
        .iter()
        .map(|(name, values)| {
            if values.len() != height {
                return Err(Error::Length {
                    name: (*name).to_owned(),
                    expected: height,
                    found: values.len(),
                });
            }
            Ok(Column::new((*name).into(), *values))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut df = DataFrame::new(height, cols)?;
    write_frame(path, format, &mut df)
}

/// Writes a frame to `path`, CSV or Parquet by its extension.
pub fn write_table(path: &Path, df: &mut DataFrame) -> Result<()> {
    let format = Format::of(path)?;
    write_frame(path, format, df)
}

fn write_frame(path: &Path, format: Format, df: &mut DataFrame) -> Result<()> {
    let file = File::create(path)?;
    match format {
        Format::Csv => CsvWriter::new(file).include_header(true).finish(df)?,
        Format::Parquet => {
            ParquetWriter::new(file).finish(df)?;
        }
    }
    Ok(())
}

/// Reads a CSV (with a header line) or Parquet table, by the path's extension.
pub fn read_table(path: &Path) -> Result<DataFrame> {
    let df = match Format::of(path)? {
        // Opened here: polars' own open error names the path three times.
        Format::Csv => CsvReadOptions::default()
            .with_has_header(true)
            .into_reader_with_file_handle(File::open(path)?)
            .finish()?,
        Format::Parquet => ParquetReader::new(File::open(path)?).finish()?,
    };
    Ok(df)
}

/// The names of a frame's columns, in order.
pub fn column_names(df: &DataFrame) -> Vec<String> {
    df.get_column_names()
        .iter()
        .map(|n| n.as_str().to_owned())
        .collect()
}

/// A numeric column as `f64`, with missing cells (nulls) left out, and how many were left out.
///
/// Integer columns are converted; text or other columns are [`Error::NotNumeric`].
/// This is how Excel treats a range with blank cells: they are not counted.
pub fn numeric_values(df: &DataFrame, name: &str) -> Result<(Vec<f64>, usize)> {
    let ca = f64_column(df, name)?;
    let values: Vec<f64> = ca.iter().flatten().collect();
    let missing = ca.len() - values.len();
    Ok((values, missing))
}

fn f64_column(df: &DataFrame, name: &str) -> Result<Float64Chunked> {
    let col = df.column(name).map_err(|_| Error::MissingColumn {
        name: name.to_owned(),
        available: column_names(df),
    })?;
    if !col.dtype().is_primitive_numeric() {
        return Err(Error::NotNumeric {
            name: name.to_owned(),
            dtype: col.dtype().to_string(),
        });
    }
    Ok(col.cast(&DataType::Float64)?.f64()?.clone())
}

/// A numeric column of a table file, as read by [`read_numeric_columns`].
#[derive(Debug, Clone, PartialEq)]
pub struct NumericColumn {
    /// The column's name in the file.
    pub name: String,
    /// Its values, blank cells left out.
    pub values: Vec<f64>,
    /// How many blank cells were left out.
    pub missing: usize,
}

/// Reads the named numeric columns of a CSV or Parquet file (all numeric columns, in file
/// order, when `names` is empty).
pub fn read_numeric_columns(path: &Path, names: &[String]) -> Result<Vec<NumericColumn>> {
    let df = read_table(path)?;
    let names: Vec<String> = if names.is_empty() {
        df.columns()
            .iter()
            .filter(|c| c.dtype().is_primitive_numeric())
            .map(|c| c.name().as_str().to_owned())
            .collect()
    } else {
        names.to_vec()
    };
    names
        .into_iter()
        .map(|name| {
            let (values, missing) = numeric_values(&df, &name)?;
            Ok(NumericColumn {
                name,
                values,
                missing,
            })
        })
        .collect()
}

/// A frame with one `f64` column per trace column, same names and order.
pub fn frame_from_trace(trace: &Trace) -> Result<DataFrame> {
    let cols = trace
        .columns()
        .map(|(name, values)| Column::new(name.into(), values))
        .collect::<Vec<_>>();
    Ok(DataFrame::new(trace.len(), cols)?)
}

/// The trace held in a frame: [`T_S`] becomes the time column, every other numeric column
/// follows in order; non-numeric columns (run metadata such as `operator`) are skipped.
///
/// Missing cells become NaN (a trace has no nulls); the time column must have none.
pub fn trace_from_frame(df: &DataFrame) -> Result<Trace> {
    let t = f64_column(df, T_S)?;
    if t.null_count() > 0 {
        return Err(Error::Undefined {
            statistic: "trace time base",
            reason: format!("column {T_S} has {} missing values", t.null_count()),
        });
    }
    let mut trace = Trace::new(t.into_no_null_iter().collect());
    for col in df.columns() {
        let name = col.name().as_str();
        if name == T_S || !col.dtype().is_primitive_numeric() {
            continue;
        }
        let values = f64_column(df, name)?
            .iter()
            .map(|v| v.unwrap_or(f64::NAN))
            .collect();
        trace.set_column(name, values);
    }
    Ok(trace)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hydrobench_model::trace::{P_PISTON_MPA, PHI_RAD};

    fn sample_trace() -> Trace {
        let mut trace = Trace::new(vec![0.0, 0.001, 0.002]);
        trace.set_column(PHI_RAD, vec![0.1, 0.2, 0.3]);
        trace.set_column(P_PISTON_MPA, vec![12.5, 17.933, 10.46]);
        trace
    }

    #[test]
    fn trace_round_trips_through_csv_and_parquet() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("hb-analyse-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        let trace = sample_trace();
        for ext in ["csv", "parquet"] {
            let path = dir.join(format!("trace.{ext}"));
            let cols: Vec<(&str, &[f64])> = trace.columns().collect();
            write_columns(&path, &cols)?;
            let back = trace_from_frame(&read_table(&path)?)?;
            assert_eq!(back, trace, "{ext}");
            let mut df = frame_from_trace(&trace)?;
            assert_eq!(column_names(&df), [T_S, PHI_RAD, P_PISTON_MPA]);
            write_table(&path, &mut df)?;
            assert_eq!(trace_from_frame(&read_table(&path)?)?, trace, "{ext}");
        }
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }

    #[test]
    fn unknown_extension_is_refused_before_writing() {
        let path = std::env::temp_dir().join("hb-analyse-table.xlsx");
        let err = write_columns(&path, &[("a", &[1.0][..])]).expect_err("xlsx is not supported");
        assert!(
            matches!(&err, Error::Extension { found } if found == "xlsx"),
            "{err}"
        );
        assert!(!path.exists());
    }

    #[test]
    fn unequal_columns_are_refused() {
        let path = std::env::temp_dir().join("hb-analyse-unequal.csv");
        let err = write_columns(&path, &[("a", &[1.0, 2.0][..]), ("b", &[1.0][..])])
            .expect_err("lengths differ");
        assert!(
            matches!(&err, Error::Length { name, expected: 2, found: 1 } if name == "b"),
            "{err}"
        );
    }

    #[test]
    fn blank_cells_are_left_out_and_counted() -> Result<()> {
        let path = std::env::temp_dir().join(format!("hb-blank-{}.csv", std::process::id()));
        std::fs::write(&path, "a,b\n1,x\n,y\n3.5,z\n")?;
        let df = read_table(&path)?;
        assert_eq!(numeric_values(&df, "a")?, (vec![1.0, 3.5], 1));
        assert!(matches!(
            numeric_values(&df, "b"),
            Err(Error::NotNumeric { .. })
        ));
        assert!(matches!(
            numeric_values(&df, "c"),
            Err(Error::MissingColumn { .. })
        ));
        std::fs::remove_file(&path)?;
        Ok(())
    }
}

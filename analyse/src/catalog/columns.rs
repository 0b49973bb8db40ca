//! A small builder of polars frames of nullable columns, and the Parquet writer of the
//! catalog's parts (temporary name, then rename; the schema version in the footer).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use polars::prelude::*;

use super::{SCHEMA_VERSION, io_at, temp_beside};
use crate::Result;

/// Columns of equal height, added in order. Non-finite floats are written as nulls (a
/// NaN cell of the trace is a missing value, and SQL engines treat NaN as a number).
pub(super) struct Frame {
    height: usize,
    cols: Vec<Column>,
}

impl Frame {
    pub(super) fn new(height: usize) -> Frame {
        Frame {
            height,
            cols: Vec::new(),
        }
    }

    pub(super) fn f64(&mut self, name: &str, values: impl IntoIterator<Item = Option<f64>>) {
        let v: Vec<Option<f64>> = values
            .into_iter()
            .map(|x| x.filter(|x| x.is_finite()))
            .collect();
        self.cols.push(Column::new(name.into(), v));
    }

    pub(super) fn i64(&mut self, name: &str, values: impl IntoIterator<Item = Option<i64>>) {
        let v: Vec<Option<i64>> = values.into_iter().collect();
        self.cols.push(Column::new(name.into(), v));
    }

    pub(super) fn text(&mut self, name: &str, values: impl IntoIterator<Item = Option<String>>) {
        let v: Vec<Option<String>> = values.into_iter().collect();
        self.cols.push(Column::new(name.into(), v));
    }

    pub(super) fn boolean(&mut self, name: &str, values: impl IntoIterator<Item = Option<bool>>) {
        let v: Vec<Option<bool>> = values.into_iter().collect();
        self.cols.push(Column::new(name.into(), v));
    }

    /// One row: the same calls with one value.
    pub(super) fn f64_1(&mut self, name: &str, v: Option<f64>) {
        self.f64(name, [v]);
    }

    pub(super) fn i64_1(&mut self, name: &str, v: Option<i64>) {
        self.i64(name, [v]);
    }

    pub(super) fn text_1(&mut self, name: &str, v: Option<&str>) {
        self.text(name, [v.map(str::to_owned)]);
    }

    pub(super) fn finish(self) -> Result<DataFrame> {
        Ok(DataFrame::new(self.height, self.cols)?)
    }
}

/// The footer key that holds [`SCHEMA_VERSION`] in every part.
pub const SCHEMA_KEY: &str = "hydrobench.catalog.schema_version";

/// The write buffer of a part: the catalog's parts are 10-50 KB, so most go out in one
/// write.
const PART_BUFFER_BYTES: usize = 64 << 10;

/// Writes `df` as Parquet to `path` (its folder created), through a temporary file.
pub(super) fn write_part(path: &Path, mut df: DataFrame) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io_at("creating", dir))?;
    }
    let tmp = temp_beside(path);
    let file = File::create(&tmp).map_err(io_at("writing", path))?;
    // Buffered: the writer's thrift footer goes out a field at a time, and one write(2)
    // per field was 11 % of a catalog's CPU time.
    let mut out = BufWriter::with_capacity(PART_BUFFER_BYTES, file);
    let written = ParquetWriter::new(&mut out)
        // One file per task already keeps the cores busy.
        .set_parallel(false)
        .with_key_value_metadata(Some(KeyValueMetadata::from_static(vec![(
            SCHEMA_KEY.to_owned(),
            SCHEMA_VERSION.to_string(),
        )])))
        .finish(&mut df)
        .map(|_| ())
        .map_err(|e| e.to_string())
        .and_then(|()| out.flush().map_err(|e| e.to_string()));
    drop(out);
    if let Err(e) = written {
        // Best effort: the error says what failed; a leftover temporary file is invisible.
        let _ = std::fs::remove_file(&tmp);
        return Err(crate::Error::Catalog {
            path: path.to_owned(),
            reason: format!("writing Parquet: {e}"),
        });
    }
    std::fs::rename(&tmp, path).map_err(io_at("writing", path))
}

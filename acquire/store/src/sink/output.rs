//! Where a recording goes: creating an output file without overwriting one, the rotation
//! names that must be free too, and the `--out` patterns of unattended runs.
//!
//! No command overwrites a file unless told to (`--force`): a technician who repeats a
//! command from the shell history must not lose yesterday's run. The file is created with
//! `O_EXCL` (`create_new`), so the check and the creation are one step: two recorders
//! started on one name at once cannot both get it.
//!
//! A pattern names each run anew: `{date}` (UTC, `2026-12-23`), `{time}` (UTC, `232451`)
//! and `{n}` (the lowest free number from 001) in the file name, e.g.
//! `--out 'run-{date}-{n}.mcap'` gives `run-2026-12-23-001.mcap`, then `-002`, ...
//!
//! ```
//! use std::path::Path;
//! use hydrobench_store::sink::output::Pattern;
//!
//! let p = Pattern::parse(Path::new("runs/run-{date}-{n}.mcap"));
//! assert!(p.numbered());
//! // 2026-12-23 23:24:51 UTC
//! let name = p.expand(1_798_068_291_000_000_000, 7);
//! assert_eq!(name, Path::new("runs/run-2026-12-23-007.mcap"));
//! ```

use std::fs::{File, OpenOptions};
use std::io;
use std::path::{Path, PathBuf};

use crate::{Error, Result};

/// The placeholders a pattern may hold.
const PLACEHOLDERS: [&str; 3] = ["{date}", "{time}", "{n}"];

/// Creates `path` for writing: a new file, or with `force` truncating one that exists.
/// An existing file without `force` is [`Error::Exists`] and is left as it was. A device
/// or a pipe that exists (`/dev/null`, `/dev/full`, a FIFO) is opened for writing as it
/// is: writing into it destroys no file.
pub fn create(path: &Path, force: bool) -> Result<File> {
    let mut open = OpenOptions::new();
    open.write(true);
    if force {
        open.create(true).truncate(true);
    } else {
        open.create_new(true);
    }
    let creating = |e| Error::file(format!("creating {}", path.display()), e);
    match open.open(path) {
        Ok(f) => Ok(f),
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
            if holds_data(path) {
                Err(Error::Exists {
                    path: path.to_owned(),
                })
            } else {
                OpenOptions::new().write(true).open(path).map_err(creating)
            }
        }
        Err(e) => Err(creating(e)),
    }
}

/// Whether writing to the existing `path` would destroy what it holds: a regular file (or
/// a link to one, or a link to nothing), not a device or a pipe.
fn holds_data(path: &Path) -> bool {
    match std::fs::metadata(path) {
        Ok(m) => m.is_file(),
        Err(_) => path.symlink_metadata().is_ok(),
    }
}

/// [`Error::Exists`] when `path` holds data (see [`create`]) and `force` is not given:
/// an early check, before a long simulation or survey; [`create`] checks again when it
/// creates the file.
pub fn refuse_existing(path: &Path, force: bool) -> Result<()> {
    if !force && holds_data(path) {
        return Err(Error::Exists {
            path: path.to_owned(),
        });
    }
    Ok(())
}

/// True when `a` and `b` name the same file (both exist and share device and inode; or,
/// when one does not exist yet, when their paths are equal once made absolute).
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    match (std::path::absolute(a), std::path::absolute(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// [`Error::Recording`] naming `what` when `out` is the input `input` (even `--force`
/// cannot write a file while it is being read).
pub fn refuse_input(input: &Path, out: &Path, what: &str) -> Result<()> {
    if same_file(input, out) {
        return Err(Error::Recording(format!(
            "{what} {} is the input file; write the output elsewhere",
            out.display()
        )));
    }
    Ok(())
}

/// An `--out` name, with or without placeholders.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pattern {
    path: PathBuf,
}

impl Pattern {
    /// Reads `out`; any of `{date}`, `{time}`, `{n}` in its file name are placeholders.
    pub fn parse(out: &Path) -> Pattern {
        Pattern {
            path: out.to_owned(),
        }
    }

    fn name(&self) -> String {
        self.path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }

    /// Whether the name has placeholders at all.
    pub fn is_pattern(&self) -> bool {
        let name = self.name();
        PLACEHOLDERS.iter().any(|p| name.contains(p))
    }

    /// Whether the name holds `{n}` (a free number is searched for).
    pub fn numbered(&self) -> bool {
        self.name().contains("{n}")
    }

    /// The name at Unix time `unix_ns` with number `n` (three digits at least).
    pub fn expand(&self, unix_ns: i128, n: u32) -> PathBuf {
        if !self.is_pattern() {
            return self.path.clone();
        }
        let (date, time) = hydrobench_model::bench::utc(unix_ns);
        let name = self
            .name()
            .replace("{date}", &date)
            .replace("{time}", &time.replace(':', ""))
            .replace("{n}", &format!("{n:03}"));
        self.path.with_file_name(name)
    }
}

/// The rotation file `n` of `out` (`stem-000.mcap`, `stem-001.mcap`, ...).
pub fn rotation_name(out: &Path, n: usize) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    out.with_file_name(format!("{stem}-{n:03}.mcap"))
}

/// The first existing rotation file of `out` (`stem-NNN.mcap`, any number of digits from
/// three), so that a rotating recorder started again on one name refuses at once rather
/// than at its first rotation.
pub fn existing_rotation(out: &Path) -> Option<PathBuf> {
    let stem = out.file_stem()?.to_string_lossy().into_owned();
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    };
    let prefix = format!("{stem}-");
    let mut found: Vec<PathBuf> = std::fs::read_dir(&dir)
        .ok()?
        .filter_map(|e| e.ok())
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.strip_prefix(&prefix)
                .and_then(|rest| rest.strip_suffix(".mcap"))
                .is_some_and(|n| n.len() >= 3 && n.bytes().all(|b| b.is_ascii_digit()))
        })
        .map(|e| out.with_file_name(e.file_name()))
        .collect();
    found.sort();
    found.into_iter().next()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_existing_file_is_refused_and_left_as_it_was() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let p = dir.path().join("a1.mcap");
        std::fs::write(&p, b"yesterday")?;
        let e = create(&p, false).expect_err("exists");
        assert!(matches!(&e, Error::Exists { path } if path == &p), "{e}");
        assert!(e.to_string().contains("a1.mcap exists"), "{e}");
        assert_eq!(std::fs::read(&p)?, b"yesterday");
        assert!(refuse_existing(&p, false).is_err());
        refuse_existing(&p, true)?;
        drop(create(&p, true)?);
        assert_eq!(std::fs::read(&p)?, b"", "--force truncates");
        // a device destroys nothing: written without --force
        refuse_existing(Path::new("/dev/null"), false)?;
        drop(create(Path::new("/dev/null"), false)?);
        Ok(())
    }

    #[test]
    fn the_placeholders_expand_in_the_file_name_only() {
        // 1970-01-02 03:04:05 UTC = 97445 s
        let t = 97_445_000_000_000;
        let p = Pattern::parse(Path::new("{n}/r-{date}T{time}-{n}.mcap"));
        assert_eq!(
            p.expand(t, 12),
            Path::new("{n}/r-1970-01-02T030405-012.mcap")
        );
        assert_eq!(
            p.expand(t, 1234),
            Path::new("{n}/r-1970-01-02T030405-1234.mcap")
        );
        let plain = Pattern::parse(Path::new("run.mcap"));
        assert!(!plain.is_pattern() && !plain.numbered());
        assert_eq!(plain.expand(t, 3), Path::new("run.mcap"));
    }

    #[test]
    fn rotation_files_of_a_stem_are_found() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let out = dir.path().join("run.mcap");
        assert_eq!(existing_rotation(&out), None);
        for name in ["run.mcap", "run-x01.mcap", "run-01.mcap", "runs-000.mcap"] {
            std::fs::write(dir.path().join(name), b"")?;
        }
        assert_eq!(
            existing_rotation(&out),
            None,
            "none of those is a rotation file"
        );
        std::fs::write(dir.path().join("run-002.mcap"), b"")?;
        std::fs::write(dir.path().join("run-001.mcap"), b"")?;
        assert_eq!(
            existing_rotation(&out),
            Some(dir.path().join("run-001.mcap"))
        );
        assert_eq!(rotation_name(&out, 4), dir.path().join("run-004.mcap"));
        Ok(())
    }

    #[test]
    fn the_input_is_never_an_output() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let a = dir.path().join("same.mcap");
        std::fs::write(&a, b"x")?;
        let dotted = dir.path().join(".").join("same.mcap");
        assert!(same_file(&a, &dotted));
        assert!(refuse_input(&a, &dotted, "--candump").is_err());
        assert!(!same_file(&a, &dir.path().join("other.mcap")));
        Ok(())
    }
}

//! What produced a report: the software version and the SHA-256 of every input file.

use std::io::Read;
use std::path::Path;

use sha2::{Digest, Sha256};

use crate::{Error, Result};

/// The program that made the report.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Software {
    /// Program name, e.g. `"hydrobench"`.
    pub name: String,
    /// Its version, e.g. `env!("CARGO_PKG_VERSION")` of the binary.
    pub version: String,
    /// Further lines shown as they are (git commit, solver, command line), escaped.
    pub details: Vec<(String, String)>,
}

impl Software {
    /// `name` at `version` with no details.
    pub fn new(name: &str, version: &str) -> Self {
        Software {
            name: name.to_owned(),
            version: version.to_owned(),
            details: Vec::new(),
        }
    }
}

/// An input of the report (a recording, a parameter file) and its SHA-256.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct InputFile {
    /// The path as the user gave it (shown escaped).
    pub path: String,
    /// Size \[bytes\].
    pub bytes: u64,
    /// SHA-256 of the content, 64 lowercase hex digits.
    pub sha256: String,
}

impl InputFile {
    /// Reads `path` (streaming, 64 KiB at a time) and hashes it.
    pub fn hash(path: &Path) -> Result<Self> {
        let io = |source| Error::Io {
            action: "reading",
            path: path.display().to_string(),
            source,
        };
        let mut file = std::fs::File::open(path).map_err(io)?;
        let mut hasher = Sha256::new();
        let mut buf = vec![0u8; 64 * 1024];
        let mut bytes = 0u64;
        loop {
            let n = file.read(&mut buf).map_err(io)?;
            if n == 0 {
                break;
            }
            hasher.update(&buf[..n]);
            bytes += n as u64;
        }
        Ok(InputFile {
            path: path.display().to_string(),
            bytes,
            sha256: hex(&hasher.finalize()),
        })
    }

    /// An input held in memory (a generated parameter set, for instance) under `name`.
    pub fn from_bytes(name: &str, content: &[u8]) -> Self {
        InputFile {
            path: name.to_owned(),
            bytes: content.len() as u64,
            sha256: sha256_hex(content),
        }
    }
}

/// SHA-256 of `bytes` as 64 lowercase hex digits.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_matches_fips_180_vectors() {
        // FIPS 180-2, appendix B.1 ("abc") and the empty message.
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }

    #[test]
    fn file_hash_streams_past_one_buffer() -> Result<()> {
        let dir = tempfile::tempdir().map_err(|source| Error::Io {
            action: "creating",
            path: "tempdir".into(),
            source,
        })?;
        let path = dir.path().join("big.bin");
        let content: Vec<u8> = (0..200_000u32).map(|i| (i % 251) as u8).collect();
        crate::write_file(&path, &content)?;
        let f = InputFile::hash(&path)?;
        assert_eq!(f.bytes, 200_000);
        assert_eq!(f.sha256, sha256_hex(&content));
        Ok(())
    }

    #[test]
    fn missing_input_names_the_path() {
        let err = InputFile::hash(Path::new("/nonexistent/run.mcap")).expect_err("must fail");
        assert!(err.to_string().contains("/nonexistent/run.mcap"), "{err}");
    }
}

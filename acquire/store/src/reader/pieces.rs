//! A file read in pieces for a file-order walk (and for unpacking its chunks ahead).

/// Pieces of a file read for a file-order walk: [`Pieces::buf`] holds the file's bytes
/// from [`Pieces::base`] on. Reading an hour's 470 MB recording whole cost page faults and
/// memory (a tenth of its analysis, and 470 MB of peak RSS); a piece is reused.
pub(super) struct Pieces {
    pub(super) file: std::fs::File,
    /// The bytes read and not yet walked.
    pub(super) buf: Vec<u8>,
    /// The file offset of `buf[0]`.
    pub(super) base: usize,
    /// Bytes to hold at least (more when one record is longer).
    piece: usize,
    /// True when `buf` reaches the end of the file.
    pub(super) eof: bool,
}

impl Pieces {
    /// The file from after its magic, first piece read.
    pub(super) fn new(file: std::fs::File, piece: usize) -> std::io::Result<Pieces> {
        use std::io::{Seek, SeekFrom};
        let mut file = file;
        file.seek(SeekFrom::Start(mcap::MAGIC.len() as u64))?;
        let mut pieces = Pieces {
            file,
            buf: Vec::with_capacity(piece),
            base: mcap::MAGIC.len(),
            piece,
            eof: false,
        };
        pieces.fill(piece)?;
        Ok(pieces)
    }

    /// Reads on until `buf` holds `want` bytes or the file ends.
    fn fill(&mut self, want: usize) -> std::io::Result<()> {
        use std::io::Read;
        let missing = want.saturating_sub(self.buf.len());
        let got = (&mut self.file)
            .take(missing as u64)
            .read_to_end(&mut self.buf)?;
        self.eof = got < missing;
        Ok(())
    }

    /// Drops the walked bytes before `pos` and reads on: a piece, and at least the whole
    /// record that starts at `pos` (as far as the file goes). A `pos` past `buf` skips the
    /// file's bytes up to it unread (a chunk another thread unpacked).
    pub(super) fn advance(&mut self, pos: usize) -> std::io::Result<()> {
        use std::io::{Seek, SeekFrom};
        if pos > self.buf.len() {
            let skip = pos - self.buf.len();
            self.file
                .seek(SeekFrom::Current(i64::try_from(skip).unwrap_or(i64::MAX)))?;
            self.buf.clear();
        } else {
            self.buf.drain(..pos);
        }
        self.base += pos;
        let record = match self.buf.get(..9) {
            Some(head) => {
                let len = u64::from_le_bytes(head[1..9].try_into().unwrap_or_default());
                usize::try_from(len).map_or(usize::MAX, |l| l.saturating_add(9))
            }
            None => 9,
        };
        self.fill(record.max(self.piece))
    }
}

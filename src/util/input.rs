//! Reading a text file a user hands repose (a study, a table it names, a
//! scene preset, a model, a set-up): only a regular file, only up to a size
//! no such file reaches, and with the place of the first byte that is not
//! UTF-8.
//!
//! `std::fs::read_to_string` would wait forever on a FIFO nobody writes,
//! read `/dev/zero` until memory runs out, and say of a stray Latin-1 byte
//! only that the stream "did not contain valid UTF-8".

use std::fmt;
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::Path;

/// No study, table, preset or model repose reads is near this; a file
/// beyond it is something else named by mistake.
pub const MAX_INPUT_BYTES: u64 = 64 << 20;

#[derive(Debug)]
pub enum InputError {
    /// The file cannot be opened or read.
    Io(std::io::Error),
    /// A directory, FIFO, socket or device: what it is.
    NotRegular(&'static str),
    /// Larger than the limit.
    TooLarge { limit: u64 },
    /// The first byte that is not part of UTF-8 text, 1-based.
    NotUtf8 {
        line: usize,
        column: usize,
        byte: u8,
    },
}

impl InputError {
    /// Where in the file the problem is, if it is at a place.
    pub fn location(&self) -> Option<(usize, usize)> {
        match self {
            InputError::NotUtf8 { line, column, .. } => Some((*line, *column)),
            _ => None,
        }
    }

    /// What to do about it.
    pub fn fix(&self) -> &'static str {
        match self {
            InputError::Io(_) => "check the path",
            InputError::NotRegular(_) | InputError::TooLarge { .. } => {
                "name a regular text file (a FIFO, device or directory is never read)"
            }
            InputError::NotUtf8 { .. } => {
                "save the file as UTF-8 (in most editors: save with encoding UTF-8)"
            }
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputError::Io(e) => write!(f, "{e}"),
            InputError::NotRegular(kind) => write!(f, "it is {kind}, not a regular file"),
            InputError::TooLarge { limit } => {
                write!(f, "it is larger than {} MiB", limit >> 20)
            }
            InputError::NotUtf8 { line, column, byte } => write!(
                f,
                "byte 0x{byte:02x} at line {line}, column {column} is not UTF-8 text"
            ),
        }
    }
}

impl std::error::Error for InputError {}

/// The text of `path`, a regular file of at most `MAX_INPUT_BYTES`.
pub fn read_text(path: &Path) -> Result<String, InputError> {
    read_text_limited(path, MAX_INPUT_BYTES)
}

pub fn read_text_limited(path: &Path, limit: u64) -> Result<String, InputError> {
    // Opened without blocking, so that a FIFO is opened at once and then
    // refused by what it is (a blocking open waits for a writer).
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(InputError::Io)?;
    let kind = file.metadata().map_err(InputError::Io)?.file_type();
    if !kind.is_file() {
        return Err(InputError::NotRegular(if kind.is_dir() {
            "a directory"
        } else if kind.is_fifo() {
            "a FIFO"
        } else if kind.is_socket() {
            "a socket"
        } else if kind.is_char_device() || kind.is_block_device() {
            "a device"
        } else {
            "not a file"
        }));
    }
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(InputError::Io)?;
    if bytes.len() as u64 > limit {
        return Err(InputError::TooLarge { limit });
    }
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let bad = e.utf8_error().valid_up_to();
        // The text before the bad byte is valid, and ends at it.
        let before = std::str::from_utf8(&bytes[..bad]).unwrap_or_default();
        let (line, column) = super::source::line_col(before, bad);
        InputError::NotUtf8 {
            line,
            column,
            byte: bytes[bad],
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_regular_file_is_read_whole() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("s.toml");
        std::fs::write(&p, "a = 1\nb = \"é\"\n").unwrap();
        assert_eq!(read_text(&p).unwrap(), "a = 1\nb = \"é\"\n");
    }

    #[test]
    fn a_fifo_is_refused_at_once_without_waiting_for_a_writer() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("f.toml");
        let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read_text(&p).unwrap_err();
        assert!(matches!(e, InputError::NotRegular("a FIFO")), "{e}");
        assert!(e.to_string().contains("a FIFO, not a regular file"));
    }

    #[test]
    fn devices_and_directories_are_refused_without_reading() {
        let e = read_text(Path::new("/dev/zero")).unwrap_err();
        assert!(matches!(e, InputError::NotRegular("a device")), "{e}");
        let d = tempfile::tempdir().unwrap();
        let e = read_text(d.path()).unwrap_err();
        assert!(matches!(e, InputError::NotRegular("a directory")), "{e}");
    }

    #[test]
    fn a_file_beyond_the_limit_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("big.csv");
        std::fs::write(&p, "x".repeat(1025)).unwrap();
        let e = read_text_limited(&p, 1024).unwrap_err();
        assert!(matches!(e, InputError::TooLarge { limit: 1024 }), "{e}");
        assert_eq!(read_text_limited(&p, 1025).unwrap().len(), 1025);
    }

    #[test]
    fn the_first_byte_that_is_not_utf8_is_located_by_line_and_character() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("latin1.toml");
        // Line 2, after "name = \"é" (é is one character of two bytes).
        std::fs::write(&p, b"[study]\nname = \"\xc3\xa9\xe9t\xe9\"\n").unwrap();
        let e = read_text(&p).unwrap_err();
        assert_eq!(e.location(), Some((2, 10)), "{e}");
        assert_eq!(
            e.to_string(),
            "byte 0xe9 at line 2, column 10 is not UTF-8 text"
        );
    }

    #[test]
    fn a_missing_file_is_the_system_error() {
        let e = read_text(Path::new("/nonexistent/study.toml")).unwrap_err();
        assert!(matches!(e, InputError::Io(ref io) if io.kind() == std::io::ErrorKind::NotFound));
    }
}

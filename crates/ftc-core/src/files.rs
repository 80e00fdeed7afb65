//! Reading the user's input files with a bound on their size.
//!
//! A scenario, model or problem file is a few kilobytes; `ftc care /dev/zero` must not read
//! until memory runs out. [`read_input`] refuses anything beyond [`MAX_INPUT_BYTES`] before
//! reading it whole (by its size when the file system knows it, by reading at most one byte
//! past the limit otherwise, as for a pipe or a device).

use std::io::Read;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The largest input file read: 16 MiB, a thousand times the largest shipped model file.
pub const MAX_INPUT_BYTES: u64 = 16 << 20;

/// Why an input file could not be read.
#[derive(Debug, Error)]
pub enum InputFileError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path} is larger than the {limit} bytes an input file may have{}", size.map_or(String::new(), |s| format!(" ({s} bytes)")))]
    TooLarge {
        path: PathBuf,
        limit: u64,
        size: Option<u64>,
    },
    #[error("{path} is not UTF-8 text (byte {offset} starts an invalid sequence)")]
    NotText { path: PathBuf, offset: usize },
}

/// Reads a UTF-8 text file of at most [`MAX_INPUT_BYTES`].
pub fn read_input(path: &Path) -> Result<String, InputFileError> {
    read_input_bounded(path, MAX_INPUT_BYTES)
}

/// [`read_input`] with another bound.
pub fn read_input_bounded(path: &Path, limit: u64) -> Result<String, InputFileError> {
    let io = |source| InputFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let too_large = |size| InputFileError::TooLarge {
        path: path.to_path_buf(),
        limit,
        size,
    };
    if let Ok(meta) = file.metadata() {
        if meta.is_file() && meta.len() > limit {
            return Err(too_large(Some(meta.len())));
        }
    }
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(None));
    }
    String::from_utf8(bytes).map_err(|e| InputFileError::NotText {
        path: path.to_path_buf(),
        offset: e.utf8_error().valid_up_to(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_and_endless_inputs_are_refused() {
        let dir = std::env::temp_dir().join(format!("ftc-core-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("big.toml");
        std::fs::write(&path, vec![b'#'; 2000]).unwrap();
        let e = read_input_bounded(&path, 1000).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("is larger than the 1000 bytes an input file may have (2000 bytes)"),
            "{e}"
        );
        assert_eq!(read_input_bounded(&path, 2000).unwrap().len(), 2000);
        std::fs::write(&path, [b'a', 0xff, b'b']).unwrap();
        let e = read_input(&path).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("is not UTF-8 text (byte 1 starts an invalid sequence)"),
            "{e}"
        );
        // A device has no size: at most one byte past the bound is read.
        let e = read_input_bounded(Path::new("/dev/zero"), 4096).unwrap_err();
        assert!(
            matches!(
                e,
                InputFileError::TooLarge {
                    size: None,
                    limit: 4096,
                    ..
                }
            ),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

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
#[non_exhaustive]
pub enum InputFileError {
    /// Opening or reading failed.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file is larger than the bound.
    #[error("{path} is larger than the {limit} bytes an input file may have{}", size.map_or(String::new(), |s| format!(" ({s} bytes)")))]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The bound, bytes ([`MAX_INPUT_BYTES`] unless the caller gave another).
        limit: u64,
        /// Its size in bytes from its metadata; `None` when it has none (a device or pipe:
        /// reading stopped one byte past the bound).
        size: Option<u64>,
    },
    /// The bytes are not UTF-8.
    #[error("{path} is not UTF-8 text (byte {offset} starts an invalid sequence)")]
    NotText {
        /// The file.
        path: PathBuf,
        /// 0-based byte offset where the invalid sequence starts.
        offset: usize,
    },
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

#[cfg(feature = "toml")]
/// Parses a TOML document into `T` with errors a person can act on:
/// - syntax: `FILE:LINE:COLUMN: TOML syntax error: reason` (`line L, column C: ...` without
///   a file);
/// - a missing, unknown or mistyped key: `FILE: key.path: reason (line L, column C)`.
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    path: Option<&Path>,
) -> Result<T, String> {
    let file = path.map(|p| p.display().to_string());
    if let Err(e) = text.parse::<toml::Table>() {
        let msg = e.message().trim().replace('\n', " ");
        let (line, column) = e
            .span()
            .map(|s| line_column(text, s.start))
            .unwrap_or((1, 1));
        return Err(match file {
            Some(f) => format!("{f}:{line}:{column}: TOML syntax error: {msg}"),
            None => format!("line {line}, column {column}: TOML syntax error: {msg}"),
        });
    }
    toml::from_str::<T>(text).map_err(|e| {
        let msg = e.message().trim().replace('\n', " ");
        let described = match e.span() {
            Some(s) => {
                let (line, column) = line_column(text, s.start);
                let (_, key) = key_path_at(text, s.start);
                if key.is_empty() {
                    format!("{msg} (line {line}, column {column})")
                } else {
                    format!("{key}: {msg} (line {line}, column {column})")
                }
            }
            None => msg,
        };
        match file {
            Some(f) => format!("{f}: {described}"),
            None => described,
        }
    })
}

/// The 1-based line and column (in characters) of byte `offset` of `text`.
#[cfg(feature = "toml")]
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rfind('\n')
        .map_or(before, |i| &before[i + 1..])
        .chars()
        .count()
        + 1;
    (line, column)
}

/// The 1-based line of byte `offset` and the dotted key path there: the nearest table
/// header above it (`[a.b]` or `[[a]]`, with the index of that array-of-tables entry) and
/// the key on the line.
#[cfg(feature = "toml")]
fn key_path_at(text: &str, offset: usize) -> (usize, String) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line_no = before.matches('\n').count() + 1;
    let lines: Vec<&str> = text.lines().collect();
    let mut header = String::new();
    let mut header_line = 0;
    for (i, l) in lines.iter().enumerate().take(line_no) {
        let t = l.trim();
        if t.starts_with('[') {
            header = t.trim_matches(|c| c == '[' || c == ']').trim().to_owned();
            header_line = i;
            if t.starts_with("[[") {
                let count = lines[..=i]
                    .iter()
                    .filter(|x| {
                        x.trim()
                            .trim_end_matches(']')
                            .trim_start_matches('[')
                            .trim()
                            == header
                            && x.trim().starts_with("[[")
                    })
                    .count();
                header = format!("{header}[{}]", count.saturating_sub(1));
            }
        }
    }
    let key = lines
        .get(line_no.saturating_sub(1))
        .and_then(|l| {
            let t = l.trim();
            if t.starts_with('[') || t.starts_with('#') {
                None
            } else {
                t.split('=').next().map(|k| k.trim().to_owned())
            }
        })
        .filter(|k| !k.is_empty() && line_no - 1 != header_line);
    let path = match (header.is_empty(), key) {
        (true, Some(k)) => k,
        (false, Some(k)) => format!("{header}.{k}"),
        (false, None) => header,
        (true, None) => String::new(),
    };
    (line_no, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "toml")]
    #[test]
    fn toml_errors_name_the_file_the_key_path_and_the_line() {
        #[derive(Debug, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Entry {
            x: f64,
        }
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct Doc {
            entry: Vec<Entry>,
        }
        let text = "[[entry]]\nx = 1.0\n[[entry]]\ny = 2.0\n";
        let e = parse_toml::<Doc>(text, Some(Path::new("a.toml"))).unwrap_err();
        assert!(
            e.starts_with("a.toml: entry[1].y: unknown field `y`"),
            "{e}"
        );
        assert!(e.contains("(line 4, column 1)"), "{e}");
        let e = parse_toml::<Doc>("[[entry]\n", None).unwrap_err();
        assert!(e.starts_with("line 1, column"), "{e}");
        assert!(e.contains("TOML syntax error"), "{e}");
    }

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

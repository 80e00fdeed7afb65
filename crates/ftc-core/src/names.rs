//! Names that become file or directory names.
//!
//! A scenario written by someone else names its outputs (`name = "fig5_7"`, a plot's
//! `name`). Such a name is used as a path component only when it is a *file stem*: ASCII
//! letters, digits, `-`, `_` and `.`, not starting with `.`, at most [`MAX_STEM_LEN`]
//! characters. That rules out `..`, `/`, absolute paths, hidden files and names that differ
//! only by Unicode normalisation, so an output can only land inside the output directory.

use thiserror::Error;

/// The longest file stem accepted.
pub const MAX_STEM_LEN: usize = 100;

/// Why a name cannot be a file stem.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{key} = {name:?}: {reason}; a name that becomes a file uses only ASCII letters, digits, `-`, `_` and `.` (not first), at most {MAX_STEM_LEN} characters")]
pub struct NameError {
    /// The key path of the name in its file, e.g. `scenario.name` or `plots[2].name`.
    pub key: String,
    /// The name as given.
    pub name: String,
    /// The rule it breaks (e.g. empty, too long, a character outside the set).
    pub reason: &'static str,
}

/// Checks that `name` (found at `key`) can be used as a file or directory name.
pub fn check_file_stem(key: &str, name: &str) -> Result<(), NameError> {
    let reason = if name.is_empty() {
        Some("it is empty")
    } else if name.len() > MAX_STEM_LEN {
        Some("it is too long")
    } else if name.starts_with('.') {
        Some("it starts with `.`")
    } else if name.contains(['/', '\\']) {
        Some("it contains a path separator")
    } else if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
    {
        Some("it contains a character other than a letter, a digit, `-`, `_` or `.`")
    } else {
        None
    };
    match reason {
        None => Ok(()),
        Some(reason) => Err(NameError {
            key: key.to_string(),
            name: name.to_string(),
            reason,
        }),
    }
}

/// A label as a file stem: lower-case ASCII letters and digits, every other run of
/// characters one `_` (`"Nominal + Theorem 2"` -> `nominal_theorem_2`); `run` if nothing is left.
pub fn slug(label: &str) -> String {
    let s: String = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    let s = s
        .split('_')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("_");
    if s.is_empty() {
        "run".into()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stems_are_accepted_and_paths_refused() {
        for ok in ["fig5_7", "a.b-c_D9", "x"] {
            assert_eq!(check_file_stem("k", ok), Ok(()));
        }
        let cases = [
            ("", "it is empty"),
            ("..", "it starts with `.`"),
            (".hidden", "it starts with `.`"),
            ("../../escape", "it starts with `.`"),
            ("a/../b", "it contains a path separator"),
            ("/etc/passwd", "it contains a path separator"),
            ("c:\\x", "it contains a path separator"),
            (
                "fig 5",
                "it contains a character other than a letter, a digit, `-`, `_` or `.`",
            ),
            (
                "Ä",
                "it contains a character other than a letter, a digit, `-`, `_` or `.`",
            ),
            (
                "a\u{0}b",
                "it contains a character other than a letter, a digit, `-`, `_` or `.`",
            ),
        ];
        for (name, reason) in cases {
            let e = check_file_stem("plots[0].name", name).unwrap_err();
            assert_eq!(e.reason, reason, "{name:?}");
            assert!(e
                .to_string()
                .starts_with(&format!("plots[0].name = {name:?}: ")));
        }
        assert_eq!(
            check_file_stem("k", &"a".repeat(101)).unwrap_err().reason,
            "it is too long"
        );
    }
}

//! What a stage needs of the file it is configured from, without knowing
//! that file's format: errors located at a key (file, line, column and the
//! fix), the text of a file it names, and the folder such names are
//! relative to. The study file implements it; the simulators' set-up takes
//! it, so nothing below the pipeline reads a study.

use std::path::PathBuf;

/// 1-based line and column (in characters) of byte `offset` in `text`:
/// where an editor shows it. Every located message counts this way.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |p| p + 1);
    (line, before[line_start..].chars().count() + 1)
}

pub trait Source {
    /// The file's name as errors show it.
    fn name(&self) -> String;
    /// An error located at the table or key `path` (e.g. `["simulator",
    /// "template"]`), with the fix.
    fn located(&self, path: &[&str], message: &dyn std::fmt::Display, fix: &str) -> String;
    /// An error located at entry `index` of an array of tables (e.g. the
    /// third `[[responses]]`), at its `key`.
    fn located_entry(
        &self,
        array: &str,
        index: usize,
        key: &str,
        message: &str,
        fix: &str,
    ) -> String;
    /// The text of a file the source names, relative to it.
    fn read_referenced(&self, rel: &str) -> Result<String, String>;
    /// The folder the source's relative names resolve against (for a
    /// built-in source, a folder its built-in files are written to).
    fn base_dir(&self) -> Result<PathBuf, String>;
}

#[cfg(test)]
mod tests {
    #[test]
    fn line_and_column_count_characters_from_one() {
        let text = "a = 1\nb = \"é\" x\n";
        assert_eq!(super::line_col(text, 0), (1, 1));
        // `x` on line 2: after `b = "é" `, 8 characters but 9 bytes.
        assert_eq!(super::line_col(text, text.find('x').unwrap()), (2, 9));
        assert_eq!(super::line_col(text, 1000), (3, 1));
    }
}

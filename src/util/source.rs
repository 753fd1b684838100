//! What a stage needs of the file it is configured from, without knowing
//! that file's format: errors located at a key (file, line, column and the
//! fix), the text of a file it names, and the folder such names are
//! relative to. The study file implements it; the simulators' set-up takes
//! it, so nothing below the pipeline reads a study.

use std::path::PathBuf;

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

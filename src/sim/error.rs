//! Why a simulator cannot be set up. A run that fails is not an error here:
//! it is a `RunResult` with status `Failed` and its reason, recorded in the
//! store like any other outcome.

/// Why a simulator could not be built from a study.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The study's `[simulator]` or `[scene]` cannot be used as written.
    /// The message names the file, the line and the key, and says the fix.
    #[error("{0}")]
    Setup(String),
    /// A replay table cannot be read or does not fit the study (the
    /// message names the table and the row or column).
    #[error("{0}")]
    Table(String),
    /// A factor or response of the study has no column in the replay
    /// table: typed, so the study can put the error at the factor's table
    /// or the response's entry.
    #[error("{table} has no column `{column}` for the {of} `{column}`; its columns are: {columns}")]
    NoColumn {
        table: String,
        column: String,
        /// "factor" or "response".
        of: &'static str,
        columns: String,
    },
}

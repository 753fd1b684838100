//! Studies built into the binary, so `repose run` works with no argument on
//! a fresh machine, and the files they name.

/// The default study run by `repose run` without a study file.
pub const DEFAULT_NAME: &str = "spherolac100-paper.toml";
pub const DEFAULT_TEXT: &str = include_str!("../../studies/spherolac100-paper.toml");

/// Files an embedded study may name, by the path written in the study.
pub fn file(rel: &str) -> Option<&'static str> {
    match rel {
        "../data/spherolac100_table3.csv" => {
            Some(include_str!("../../data/spherolac100_table3.csv"))
        }
        "../data/inhalac251_table4.csv" => Some(include_str!("../../data/inhalac251_table4.csv")),
        _ => None,
    }
}

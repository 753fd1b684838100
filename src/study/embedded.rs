//! Studies built into the binary, so `repose run` works with no argument on
//! a fresh machine, and the files they name.

use std::path::PathBuf;

/// The default study run by `repose run` without a study file.
pub const DEFAULT_NAME: &str = "quickstart.toml";
pub const DEFAULT_TEXT: &str = include_str!("../../studies/quickstart.toml");

/// Files an embedded study may name, by the path written in the study.
pub fn file(rel: &str) -> Option<&'static str> {
    match rel {
        "quickstart-scene.toml" => Some(include_str!("../../studies/quickstart-scene.toml")),
        "scene-5g.toml" => Some(include_str!("../../studies/scene-5g.toml")),
        "scene-5g-fast.toml" => Some(include_str!("../../studies/scene-5g-fast.toml")),
        "scene-5g-fast-damped.toml" => {
            Some(include_str!("../../studies/scene-5g-fast-damped.toml"))
        }
        "../data/spherolac100_table3.csv" => {
            Some(include_str!("../../data/spherolac100_table3.csv"))
        }
        "../data/inhalac251_table4.csv" => Some(include_str!("../../data/inhalac251_table4.csv")),
        _ => None,
    }
}

/// A folder holding the embedded files, for readers that need a path (the
/// scene's preset loader). Written once per process, under the system's
/// temporary folder.
pub fn materialise() -> std::io::Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("repose-embedded-{}", std::process::id()));
    // The presets the embedded studies name.
    const PRESETS: &[&str] = &[
        "quickstart-scene.toml",
        "scene-5g.toml",
        "scene-5g-fast.toml",
        "scene-5g-fast-damped.toml",
    ];
    for name in PRESETS {
        let text = file(name).expect("listed above");
        let path = dir.join(name);
        if !path.exists() {
            crate::util::atomic::write_atomic(&path, text.as_bytes())?;
        }
    }
    Ok(dir)
}

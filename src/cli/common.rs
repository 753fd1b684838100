//! Helpers shared by the subcommands.

use std::path::{Path, PathBuf};

use anyhow::Result;

use crate::study::embedded::{DEFAULT_NAME, DEFAULT_TEXT};
use crate::study::{Origin, Study};

/// Load the named study, or the embedded default when none is given.
pub fn load_study(path: Option<&Path>) -> Result<Study> {
    let study = match path {
        Some(p) => Study::load(p)?,
        None => Study::from_text(DEFAULT_TEXT, Origin::Embedded(DEFAULT_NAME))?,
    };
    Ok(study)
}

/// The output folder: the one given, or `out/<study name>`.
pub fn out_dir(study: &Study, out: Option<&Path>) -> PathBuf {
    out.map_or_else(|| crate::pipeline::default_out(study), Path::to_path_buf)
}

/// The saved models of the study's responses (`DIR/models/<response>.json`);
/// an error when there are none.
pub fn load_models(study: &Study, out: &Path) -> Result<Vec<crate::fit::FittedModel>> {
    let layout = crate::layout::OutputLayout::new(out);
    let mut models = Vec::new();
    for r in &study.responses {
        let path = layout.model(&r.name);
        if path.exists() {
            models.push(crate::fit::FittedModel::load(&path).map_err(anyhow::Error::msg)?);
        }
    }
    if models.is_empty() {
        anyhow::bail!(
            "{} holds no fitted models (models/<response>.json); run `repose run` or `repose fit` first",
            out.display()
        );
    }
    Ok(models)
}

//! Reading a `[scene]` table from a file: presets laid under the keys
//! given, key by key.

use std::path::Path;

/// Read `path`, take its `[scene]` table and resolve a `preset` key in it.
pub(super) fn load_scene_table(path: &Path, depth: usize) -> Result<toml::Table, String> {
    let text = crate::util::input::read_text(path)
        .map_err(|e| format!("scene.preset: cannot read {}: {e}", path.display()))?;
    // The parser's message, with the line and column, but not its snippet
    // of the file: a preset may name any readable file, and its content is
    // not to be echoed.
    let doc: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let (line, col) = e
            .span()
            .map_or((1, 1), |s| crate::util::source::line_col(&text, s.start));
        format!(
            "scene.preset: {}:{line}:{col}: not a TOML scene file ({})",
            path.display(),
            e.message().trim()
        )
    })?;
    let scene = match doc.get("scene") {
        Some(toml::Value::Table(t)) => t.clone(),
        Some(_) => return Err(format!("{}: `scene` must be a table", path.display())),
        None => {
            return Err(format!(
                "{}: no [scene] table (a scene preset is a [scene] table)",
                path.display()
            ));
        }
    };
    let base = path.parent().unwrap_or(Path::new("."));
    resolve_preset(scene, base, depth)
}

/// If `table` has `preset = "file"`, load that file's scene table and lay
/// `table`'s keys over it (tables merge key by key, other values replace).
pub(super) fn resolve_preset(
    mut table: toml::Table,
    base: &Path,
    depth: usize,
) -> Result<toml::Table, String> {
    let Some(preset) = table.remove("preset") else {
        return Ok(table);
    };
    let Some(name) = preset.as_str() else {
        return Err("scene.preset must be a file name (a string)".to_string());
    };
    if depth > 4 {
        return Err(format!(
            "scene.preset = {name:?}: presets nested more than 4 deep (a cycle?)"
        ));
    }
    let mut merged = load_scene_table(&base.join(name), depth + 1)?;
    merge(&mut merged, table);
    Ok(merged)
}

pub(super) fn merge(into: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (into.get_mut(&k), v) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) => merge(a, b),
            (_, v) => {
                into.insert(k, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::settings::SceneSettings;

    #[test]
    fn preset_files_merge() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("base.toml"),
            "[scene.powder]\nmass_g = 2.0\ndiameter_um = 1000\n[scene.funnel]\noutlet_diameter_mm = 12\n",
        )
        .unwrap();
        std::fs::write(
            dir.path().join("study.toml"),
            "[study]\nname = \"x\"\n[scene]\npreset = \"base.toml\"\n[scene.powder]\ndiameter_um = 800\n",
        )
        .unwrap();
        let s = SceneSettings::from_toml_file(&dir.path().join("study.toml")).unwrap();
        assert_eq!(s.powder.mass_g, Some(2.0));
        assert_eq!(s.powder.diameter_um, 800.0);
        assert_eq!(s.funnel.outlet_diameter_mm, 12.0);
        let e = SceneSettings::from_toml_file(&dir.path().join("missing.toml")).unwrap_err();
        assert!(e.contains("cannot read"));
    }
}

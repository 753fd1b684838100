//! The `[[factors]]`: names, ranges, levels and scales.

use super::*;

pub(super) fn validate_factors(
    loc: &Locator<'_>,
    raw: &[FactorEntry],
) -> Result<Vec<Factor>, StudyError> {
    if raw.is_empty() {
        return Err(loc.error(
            &[Seg::Key("factors")],
            "the study has no factors".into(),
            "add at least one [[factors]] table with name, low and high",
        ));
    }
    let mut out: Vec<Factor> = Vec::new();
    for (i, f) in raw.iter().enumerate() {
        let at = |key: &'static str| [Seg::Key("factors"), Seg::Index(i), Seg::Key(key)];
        if !is_identifier(&f.name) {
            return Err(loc.error(
                &at("name"),
                format!("factor name `{}` cannot be used in formulas", f.name),
                "use letters, digits and `_`, starting with a letter (for example `mu_s`)",
            ));
        }
        if out.iter().any(|o| o.name == f.name) {
            return Err(loc.error(
                &at("name"),
                format!("factor `{}` is defined twice", f.name),
                "give each factor its own name",
            ));
        }
        if !(f.low.is_finite() && f.high.is_finite()) {
            return Err(loc.error(
                &at("low"),
                format!("factor `{}`: bounds must be finite numbers", f.name),
                "give numbers for low and high",
            ));
        }
        if !(f.high - f.low).is_finite() || f.low.abs().max(f.high.abs()) > 1e300 {
            return Err(loc.error(
                &at("low"),
                format!(
                    "factor `{}`: the range {}–{} is too wide to code (its width overflows)",
                    f.name, f.low, f.high
                ),
                "give the range in units where it spans less than 1e300 (a DEM factor spans a few decades at most)",
            ));
        }
        let whose = format!("factor `{}`: its", f.name);
        printable(loc, &at("label"), &whose, "label", f.label.as_deref())?;
        printable(loc, &at("unit"), &whose, "unit", Some(&f.unit))?;
        if f.low >= f.high {
            return Err(loc.error(
                &at("low"),
                format!("factor `{}`: low ({}) must be below high ({})", f.name, f.low, f.high),
                "swap the bounds or widen the range; a factor held at one value belongs in [calibration.fixed] or the scene, not in [[factors]]",
            ));
        }
        // Coded as 2 (x - mid) / width, a range a few ulps wide has no
        // level between its ends and a model on it divides by rounding
        // noise: a slip (0.3 and 0.30000000000000004), not a range.
        let narrow = |lo: f64, hi: f64| hi - lo <= 1e-9 * lo.abs().max(hi.abs());
        let too_narrow = narrow(f.low, f.high)
            || (f.scale == Scale::Log10 && f.low > 0.0 && narrow(f.low.log10(), f.high.log10()));
        if too_narrow {
            return Err(loc.error(
                &at("high"),
                format!(
                    "factor `{}`: the range {} to {} is too narrow to vary (less than a billionth of its values)",
                    f.name, f.low, f.high
                ),
                "widen the range; a factor held at one value belongs in [calibration.fixed] or the scene, not in [[factors]]",
            ));
        }
        if f.scale == Scale::Log10 && f.low <= 0.0 {
            return Err(loc.error(
                &at("low"),
                format!("factor `{}` is on a log10 scale but its low bound is {} (must be > 0)", f.name, f.low),
                "give positive bounds (e.g. Young's modulus 2.6e7 to 2.6e9 Pa) or use scale = \"linear\"",
            ));
        }
        if f.levels < 2 {
            return Err(loc.error(
                &at("levels"),
                format!(
                    "factor `{}` has {} level(s); a factor needs at least 2",
                    f.name, f.levels
                ),
                "set levels = 2 or more (3 for a quadratic model)",
            ));
        }
        if f.levels > 101 {
            return Err(loc.error(
                &at("levels"),
                format!(
                    "factor `{}`: {} levels is more than a design can use",
                    f.name, f.levels
                ),
                "use at most 101 levels",
            ));
        }
        out.push(Factor {
            name: f.name.clone(),
            label: f.label.clone().unwrap_or_else(|| f.name.clone()),
            unit: f.unit.clone(),
            low: f.low,
            high: f.high,
            levels: f.levels as usize,
            scale: f.scale,
        });
    }
    Ok(out)
}

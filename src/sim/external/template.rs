//! Named placeholders `{{name}}` in an input template or a command line.
//!
//! A placeholder that has no value is an error naming it, found when the
//! study is loaded (never a literal `{{mu_s}}` handed to the program).

use std::collections::BTreeMap;

/// The names of the placeholders in `text`, in order of appearance.
pub fn placeholders(text: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find("{{") {
        let after = &rest[start + 2..];
        let end = after.find("}}").ok_or_else(|| {
            format!(
                "`{{{{` without a closing `}}}}` near `{}`",
                snippet(&rest[start..])
            )
        })?;
        let name = after[..end].trim();
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.')
        {
            return Err(format!(
                "`{{{{{}}}}}` is not a placeholder name (letters, digits, `_`, `.`)",
                &after[..end]
            ));
        }
        out.push(name.to_string());
        rest = &after[end + 2..];
    }
    Ok(out)
}

fn snippet(s: &str) -> String {
    s.chars().take(30).collect()
}

/// Every placeholder of `text` that `known` does not name.
pub fn unknown<'a>(text: &str, known: impl Fn(&str) -> bool + 'a) -> Result<Vec<String>, String> {
    let mut bad: Vec<String> = placeholders(text)?
        .into_iter()
        .filter(|n| !known(n))
        .collect();
    bad.dedup();
    Ok(bad)
}

/// Fill every placeholder of `text` from `values`.
pub fn render(text: &str, values: &BTreeMap<String, String>) -> Result<String, String> {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find("{{") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let end = after.find("}}").ok_or_else(|| {
            format!(
                "`{{{{` without a closing `}}}}` near `{}`",
                snippet(&rest[start..])
            )
        })?;
        let name = after[..end].trim();
        let v = values
            .get(name)
            .ok_or_else(|| format!("placeholder `{{{{{name}}}}}` has no value"))?;
        out.push_str(v);
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    Ok(out)
}

/// A number as the program reads it: shortest exact decimal (Rust's
/// `Display` never loses digits and never prints an exponent for f64, which
/// every input language accepts), integers without a fraction.
pub fn number(v: f64) -> String {
    format!("{v}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_and_fills() {
        let t = "variable mu equal {{mu_s}}\nseed {{ seed }} {{mu_s}}";
        assert_eq!(placeholders(t).unwrap(), vec!["mu_s", "seed", "mu_s"]);
        let mut v = BTreeMap::new();
        v.insert("mu_s".to_string(), number(0.5));
        v.insert("seed".to_string(), "10007".to_string());
        assert_eq!(
            render(t, &v).unwrap(),
            "variable mu equal 0.5\nseed 10007 0.5"
        );
    }

    #[test]
    fn reports_unknown_and_broken() {
        assert_eq!(unknown("{{a}} {{b}}", |n| n == "a").unwrap(), vec!["b"]);
        assert!(
            placeholders("x {{a")
                .unwrap_err()
                .contains("without a closing")
        );
        assert!(
            placeholders("{{a b}}")
                .unwrap_err()
                .contains("not a placeholder")
        );
        assert!(
            render("{{c}}", &BTreeMap::new())
                .unwrap_err()
                .contains("`{{c}}`")
        );
    }

    #[test]
    fn numbers_round_trip() {
        for v in [0.5, 2.6e7, 1e-5, 1536.1, 3.0] {
            assert_eq!(number(v).parse::<f64>().unwrap(), v);
        }
        assert_eq!(number(3.0), "3");
    }
}

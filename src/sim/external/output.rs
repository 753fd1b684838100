//! Reading a program's responses: a CSV or `key = value` file it writes, or
//! patterns over its log. A response the output does not give is missing
//! with the reason; an output file that is not there fails the run.

use std::collections::BTreeMap;
use std::path::Path;

/// Responses found, and the reasons of those not found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Parsed {
    pub values: BTreeMap<String, f64>,
    pub missing: BTreeMap<String, String>,
    /// Particle-steps the program reports it ran, where its output says.
    pub particle_steps: Option<f64>,
}

impl Parsed {
    fn put(&mut self, name: &str, text: &str, whence: &str) {
        match text.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => {
                self.values.insert(name.to_string(), v);
            }
            Ok(v) => {
                self.missing
                    .insert(name.to_string(), format!("{whence} gives {v}"));
            }
            Err(_) => {
                self.missing.insert(
                    name.to_string(),
                    format!("{whence} gives `{}`, not a number", text.trim()),
                );
            }
        }
    }

    fn finish(mut self, wanted: &[String], whence: &str) -> Parsed {
        for w in wanted {
            if !self.values.contains_key(w) && !self.missing.contains_key(w) {
                self.missing
                    .insert(w.clone(), format!("{whence} has no `{w}`"));
            }
        }
        self.values.retain(|k, _| wanted.contains(k));
        self.missing.retain(|k, _| wanted.contains(k));
        self
    }
}

fn read(path: &Path) -> Result<String, String> {
    match std::fs::read_to_string(path) {
        Ok(t) => Ok(t),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(format!(
            "the program wrote no output file {}",
            path.display()
        )),
        Err(e) => Err(format!("cannot read {}: {e}", path.display())),
    }
}

/// A CSV with a header naming the responses; the last row counts (a program
/// that appends a row per stage reports its final values last).
pub fn csv_file(path: &Path, wanted: &[String]) -> Result<Parsed, String> {
    let text = read(path)?;
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(text.as_bytes());
    let headers: Vec<String> = r
        .headers()
        .map_err(|e| format!("{}: cannot read the header: {e}", path.display()))?
        .iter()
        .map(String::from)
        .collect();
    let mut last = None;
    for rec in r.records() {
        last = Some(rec.map_err(|e| format!("{}: {e}", path.display()))?);
    }
    let Some(row) = last else {
        return Err(format!("{} has a header but no values", path.display()));
    };
    let whence = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    );
    let mut p = Parsed::default();
    for (h, cell) in headers.iter().zip(row.iter()) {
        p.put(h, cell, &whence);
    }
    Ok(p.finish(wanted, &whence))
}

/// Lines `name = value` or `name: value`; `#` starts a comment; a later
/// line overrides an earlier one.
pub fn key_value_file(path: &Path, wanted: &[String]) -> Result<Parsed, String> {
    let text = read(path)?;
    let whence = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    );
    let mut p = Parsed::default();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let Some((k, v)) = line.split_once('=').or_else(|| line.split_once(':')) else {
            continue;
        };
        let k = k.trim();
        p.values.remove(k);
        p.missing.remove(k);
        p.put(k, v, &whence);
    }
    Ok(p.finish(wanted, &whence))
}

/// A pattern `text before {} text after`: the number stands where `{}` is.
/// Checked when the study is loaded.
pub fn check_pattern(pattern: &str) -> Result<(), String> {
    match pattern.matches("{}").count() {
        1 if !pattern.split("{}").next().unwrap_or("").trim().is_empty() => Ok(()),
        1 => Err(format!(
            "pattern `{pattern}` needs some text before `{{}}` to find the line"
        )),
        _ => Err(format!(
            "pattern `{pattern}` must hold exactly one `{{}}` where the number stands"
        )),
    }
}

/// Find `{}`'s number in the last line of `log` that holds the pattern's
/// text before `{}` (a program that prints a value per stage reports its
/// final value last). Plain text matching: no regular expressions, so a
/// pattern is what it reads like (`Loop time of {} on`).
pub fn find_number(log: &str, pattern: &str) -> Option<Result<f64, String>> {
    let (pre, post) = pattern.split_once("{}")?;
    let post_first = post.chars().find(|c| !c.is_whitespace());
    for (n, line) in log
        .lines()
        .enumerate()
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
    {
        let Some(at) = line.rfind(pre) else { continue };
        let rest = line[at + pre.len()..].trim_start();
        let tok: String = rest
            .chars()
            .take_while(|c| !c.is_whitespace() && Some(*c) != post_first)
            .collect();
        return Some(match tok.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(format!(
                "log line {} matches `{pattern}` but `{tok}` is not a finite number",
                n + 1
            )),
        });
    }
    None
}

/// Each response from its pattern over the log text.
pub fn log_patterns(
    path: &Path,
    patterns: &BTreeMap<String, String>,
    wanted: &[String],
) -> Result<Parsed, String> {
    let text = read(path)?;
    let whence = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    );
    let mut p = Parsed::default();
    for (name, pat) in patterns {
        match find_number(&text, pat) {
            Some(Ok(v)) => {
                p.values.insert(name.clone(), v);
            }
            Some(Err(e)) => {
                p.missing.insert(name.clone(), format!("{whence}: {e}"));
            }
            None => {
                p.missing
                    .insert(name.clone(), format!("no line of {whence} matches `{pat}`"));
            }
        }
    }
    Ok(p.finish(wanted, &whence))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_takes_the_last_match() {
        let log = "Loop time of 1.5 on 1 procs\nstep 3\nLoop time of 2.25 on 1 procs\n";
        assert_eq!(find_number(log, "Loop time of {} on"), Some(Ok(2.25)));
        assert_eq!(find_number("aor=31.5deg", "aor={}deg"), Some(Ok(31.5)));
        assert_eq!(find_number("x", "aor={}"), None);
        assert!(matches!(find_number("aor=abc", "aor={}"), Some(Err(_))));
        assert!(check_pattern("{}").is_err());
        assert!(check_pattern("a {} {}").is_err());
        assert!(check_pattern("aor = {}").is_ok());
    }

    #[test]
    fn files_give_values_and_reasons() {
        let d = tempfile::tempdir().unwrap();
        let want = vec!["a".to_string(), "b".to_string(), "c".to_string()];
        let kv = d.path().join("r.txt");
        std::fs::write(&kv, "# comment\na = 1.5\nb: nan\na = 2\nz = 9\n").unwrap();
        let p = key_value_file(&kv, &want).unwrap();
        assert_eq!(p.values.get("a"), Some(&2.0));
        assert!(p.missing["b"].contains("NaN"));
        assert!(p.missing["c"].contains("has no `c`"));
        assert!(!p.values.contains_key("z"));
        let csv = d.path().join("r.csv");
        std::fs::write(&csv, "a,b,c\n1,2,3\n4,blocked,6\n").unwrap();
        let p = csv_file(&csv, &want).unwrap();
        assert_eq!(p.values.get("a"), Some(&4.0));
        assert!(p.missing["b"].contains("`blocked`, not a number"));
        assert!(
            csv_file(&d.path().join("none.csv"), &want)
                .unwrap_err()
                .contains("no output file")
        );
    }
}

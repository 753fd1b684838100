//! Errors that point into the study file: the file, the line, the column,
//! what is wrong and how to fix it.
//!
//! Serde reports where a wrong type or an unknown key sits; values that are
//! well-typed but impossible (low above high, a log factor below zero) are
//! found after deserialising, so their place is looked up again in the
//! spanned parse of the same text.

use std::fmt;
use std::ops::Range;

use toml::de::{DeTable, DeValue};

/// A problem in a study file, located.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyError {
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub message: String,
    pub fix: String,
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Line 0: the whole file is at fault (it cannot be read), no place
        // in it.
        if self.line == 0 {
            write!(f, "{}: {}", self.file, self.message)?;
        } else {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file, self.line, self.column, self.message
            )?;
        }
        if !self.fix.is_empty() {
            write!(f, "\n  fix: {}", self.fix)?;
        }
        Ok(())
    }
}

impl std::error::Error for StudyError {}

/// One step of a path into the document.
#[derive(Clone, Debug, PartialEq)]
pub enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

/// Finds the place of keys and values in the text of a TOML document.
pub struct Locator<'t> {
    file: String,
    text: &'t str,
    root: Option<toml::Spanned<DeTable<'t>>>,
}

impl<'t> Locator<'t> {
    pub fn new(file: &str, text: &'t str) -> Self {
        Locator {
            file: file.to_string(),
            text,
            root: DeTable::parse(text).ok(),
        }
    }

    pub fn file(&self) -> &str {
        &self.file
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        crate::util::source::line_col(self.text, offset)
    }

    /// The value at `path` with the span of its key (or array item).
    fn value_at(&self, path: &[Seg<'_>]) -> Option<(&toml::Spanned<DeValue<'t>>, Range<usize>)> {
        let root = self.root.as_ref()?;
        let mut table: &DeTable<'t> = root.get_ref();
        let mut found: Option<(&toml::Spanned<DeValue<'t>>, Range<usize>)> = None;
        for seg in path {
            match seg {
                Seg::Key(k) => {
                    if let Some((v, _)) = found {
                        table = match v.get_ref() {
                            DeValue::Table(t) => t,
                            _ => return None,
                        };
                    }
                    let (kspan, v) = table.iter().find(|(kk, _)| kk.get_ref() == k)?;
                    found = Some((v, kspan.span()));
                }
                Seg::Index(i) => {
                    let (v, _) = found?;
                    let DeValue::Array(arr) = v.get_ref() else {
                        return None;
                    };
                    let item = arr.get(*i)?;
                    found = Some((item, item.span()));
                }
            }
        }
        found
    }

    /// Span of the value at `path` (or of its key, if `key_span`).
    pub fn span(&self, path: &[Seg<'_>], key_span: bool) -> Option<Range<usize>> {
        let (v, k) = self.value_at(path)?;
        Some(if key_span { k } else { v.span() })
    }

    /// The first key named `name` anywhere under `path` (depth first).
    pub fn find_key_under(&self, path: &[Seg<'_>], name: &str) -> Option<Range<usize>> {
        fn walk_table(t: &DeTable<'_>, name: &str) -> Option<Range<usize>> {
            t.iter().find_map(|(k, v)| {
                if k.get_ref() == name {
                    Some(k.span())
                } else {
                    walk(v.get_ref(), name)
                }
            })
        }
        fn walk(v: &DeValue<'_>, name: &str) -> Option<Range<usize>> {
            match v {
                DeValue::Table(t) => walk_table(t, name),
                DeValue::Array(a) => a.iter().find_map(|x| walk(x.get_ref(), name)),
                _ => None,
            }
        }
        if path.is_empty() {
            return walk_table(self.root.as_ref()?.get_ref(), name);
        }
        walk(self.value_at(path)?.0.get_ref(), name)
    }

    /// The first key under `path` whose value is written as `text` (for
    /// messages that quote a value but not its key).
    pub fn find_value_under(&self, path: &[Seg<'_>], text: &str) -> Option<Range<usize>> {
        let (v, _) = self.value_at(path)?;
        let DeValue::Table(t) = v.get_ref() else {
            return None;
        };
        t.iter().find_map(|(k, v)| {
            let written = self.text.get(v.span())?.trim();
            (written == text).then(|| k.span())
        })
    }

    /// An error at a byte range (or at the top of the file if unknown).
    pub fn error_at(&self, span: Option<Range<usize>>, message: String, fix: &str) -> StudyError {
        let (line, column) = span.map_or((1, 1), |s| self.line_col(s.start));
        StudyError {
            file: self.file.clone(),
            line,
            column,
            message,
            fix: fix.to_string(),
        }
    }

    /// An error at the value under `path`, falling back to its parents.
    pub fn error(&self, path: &[Seg<'_>], message: String, fix: &str) -> StudyError {
        let mut span = None;
        for len in (0..=path.len()).rev() {
            span = self.span(&path[..len], false);
            if span.is_some() {
                break;
            }
        }
        self.error_at(span, message, fix)
    }

    /// A deserialisation error of a sub-table (design, scene, ...): point at
    /// the key the message names if there is one, else at the table.
    pub fn sub_table_error(
        &self,
        path: &[Seg<'_>],
        err: &dyn fmt::Display,
        fix: &str,
    ) -> StudyError {
        let msg = err.to_string();
        let msg = msg.trim().to_string();
        let named = key_candidates(&msg, path).into_iter().find_map(|cand| {
            let mut full: Vec<Seg<'_>> = path.to_vec();
            full.extend(cand.iter().map(|k| Seg::Key(k)));
            self.span(&full, true)
                .or_else(|| self.find_key_under(path, cand.last()?))
        });
        // A message that quotes only a value (`invalid value: integer
        // `-1``) points at the key holding it; a tagged enum's unknown
        // variant at its `kind`.
        let named = named
            .or_else(|| {
                msg.split('`')
                    .skip(1)
                    .step_by(2)
                    .find_map(|v| self.find_value_under(path, v))
            })
            .or_else(|| {
                let mut full: Vec<Seg<'_>> = path.to_vec();
                full.push(Seg::Key("kind"));
                msg.contains("unknown variant")
                    .then(|| self.span(&full, true))
                    .flatten()
            });
        let span = named.or_else(|| self.span(path, true));
        self.error_at(span, msg, fix)
    }

    /// Turn a toml parse or type error into a located study error.
    pub fn from_toml(&self, err: &toml::de::Error) -> StudyError {
        let mut msg = err.message().trim().to_string();
        // serde's words for a value that fits none of a key's forms name a
        // Rust type; say what the key takes instead.
        if msg.contains("untagged enum BootstrapEntry") {
            msg = "bootstrap must be true, false or a table such as { kind = \"residual\", resamples = 2000 } (resamples a whole number from 50 up)".into();
        }
        if msg == "duplicate key" {
            let key = err
                .span()
                .and_then(|s| self.text.get(s))
                .map(|k| k.trim().trim_matches(['[', ']']).trim().to_string())
                .unwrap_or_default();
            msg = format!(
                "`{key}` is defined twice{}",
                if key.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; a repeated table is written [[{key}]] (an array of tables), a repeated key once"
                    )
                }
            );
        }
        let fix = if msg.contains("unknown field") {
            "remove the key or correct its spelling; the keys this table accepts are listed above"
        } else if msg.contains("missing field") {
            "add the key named above to this table"
        } else if msg.contains("invalid type") {
            "give the value the type named above (numbers without quotes, text in quotes)"
        } else if msg.contains("unknown variant") {
            "use one of the values listed above"
        } else if msg.contains("defined twice") {
            "keep one of the two, or write a repeated table as [[name]]"
        } else if msg.starts_with("bootstrap must be") {
            "write the bootstrap as shown"
        } else {
            "correct the TOML syntax at this place"
        };
        self.error_at(err.span(), msg, fix)
    }
}

/// Keys a sub-table's error message may name, best first, as paths below
/// `path`: serde's "in `a.b`", a dotted `scene.a.b` (the table's own name
/// dropped), then each backticked word.
fn key_candidates<'m>(msg: &'m str, path: &[Seg<'_>]) -> Vec<Vec<&'m str>> {
    let mut out: Vec<Vec<&str>> = Vec::new();
    if let Some(i) = msg.rfind("in `")
        && let Some(inner) = msg[i + 4..].split('`').next()
    {
        let mut p: Vec<&str> = inner.split('.').filter(|s| !s.is_empty()).collect();
        // serde names the table an unknown field was found in, not the
        // field: the field is the message's first backticked word.
        if msg.contains("unknown field `")
            && let Some(k) = msg.split('`').nth(1)
        {
            p.push(k);
        }
        out.push(p);
    }
    if let Some(Seg::Key(table)) = path.last() {
        let prefix = format!("{table}.");
        for word in msg.split(|c: char| c.is_whitespace() || "(),:=`".contains(c)) {
            if let Some(rest) = word.strip_prefix(prefix.as_str()) {
                let p: Vec<&str> = rest.split('.').filter(|s| !s.is_empty()).collect();
                if !p.is_empty() {
                    out.push(p);
                }
            }
        }
    }
    out.extend(msg.split('`').skip(1).step_by(2).map(|k| vec![k]));
    out
}

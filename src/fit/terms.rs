//! Model terms and the formula syntax that names them.
//!
//! A term is a monomial in the factors: the intercept, a linear term `mu_s`,
//! an interaction `mu_r:mu_s`, a square `mu_s^2` (and, if a user asks, any
//! higher product). The same terms serve the fitting layer (on standardised
//! factors), the designs (on coded factors) and the saved models.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A monomial: `powers[i]` is the exponent of factor `i`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Term {
    pub powers: Vec<u8>,
}

impl Term {
    pub fn intercept(k: usize) -> Self {
        Term { powers: vec![0; k] }
    }
    pub fn linear(k: usize, i: usize) -> Self {
        let mut t = Self::intercept(k);
        t.powers[i] = 1;
        t
    }
    pub fn interaction(k: usize, i: usize, j: usize) -> Self {
        let mut t = Self::intercept(k);
        t.powers[i] += 1;
        t.powers[j] += 1;
        t
    }
    pub fn square(k: usize, i: usize) -> Self {
        let mut t = Self::intercept(k);
        t.powers[i] = 2;
        t
    }
    pub fn degree(&self) -> u32 {
        self.powers.iter().map(|&p| p as u32).sum()
    }
    pub fn is_intercept(&self) -> bool {
        self.powers.iter().all(|&p| p == 0)
    }
    /// The factors this term involves.
    pub fn factors(&self) -> impl Iterator<Item = usize> + '_ {
        self.powers
            .iter()
            .enumerate()
            .filter(|(_, p)| **p > 0)
            .map(|(i, _)| i)
    }
    /// Value of the monomial at `x` (one value per factor).
    #[inline]
    pub fn eval(&self, x: &[f64]) -> f64 {
        let mut v = 1.0;
        for (xi, &p) in x.iter().zip(&self.powers) {
            for _ in 0..p {
                v *= xi;
            }
        }
        v
    }
    /// The terms one power below this one (its parents in a hierarchical
    /// model): `a:b` has parents `a` and `b`, `a^2` has parent `a`.
    /// The intercept is not listed: it is always in a model.
    pub fn parents(&self) -> Vec<Term> {
        let mut out = Vec::new();
        for i in self.factors() {
            let mut p = self.clone();
            p.powers[i] -= 1;
            if !p.is_intercept() && !out.contains(&p) {
                out.push(p);
            }
        }
        out
    }
    /// Does `self` divide `other` (every power at most the other's)?
    pub fn divides(&self, other: &Term) -> bool {
        self.powers.iter().zip(&other.powers).all(|(a, b)| a <= b)
    }
    /// The term's name in the study's notation: `Intercept`, `mu_s`,
    /// `mu_r:mu_s`, `mu_s^2`.
    pub fn name(&self, names: &[String]) -> String {
        if self.is_intercept() {
            return "Intercept".to_string();
        }
        let parts: Vec<String> = self
            .factors()
            .map(|i| match self.powers[i] {
                1 => names[i].clone(),
                p => format!("{}^{}", names[i], p),
            })
            .collect();
        parts.join(":")
    }
}

/// The intercept, the linear terms, the two-factor interactions and the
/// squares, in that order (the usual response-surface model).
pub fn full_quadratic(k: usize) -> Vec<Term> {
    let mut t = vec![Term::intercept(k)];
    t.extend((0..k).map(|i| Term::linear(k, i)));
    for i in 0..k {
        for j in i + 1..k {
            t.push(Term::interaction(k, i, j));
        }
    }
    t.extend((0..k).map(|i| Term::square(k, i)));
    t
}

/// Intercept and linear terms.
pub fn linear_model(k: usize) -> Vec<Term> {
    let mut t = vec![Term::intercept(k)];
    t.extend((0..k).map(|i| Term::linear(k, i)));
    t
}

/// Intercept, linear terms and two-factor interactions.
pub fn interaction_model(k: usize) -> Vec<Term> {
    let mut t = linear_model(k);
    for i in 0..k {
        for j in i + 1..k {
            t.push(Term::interaction(k, i, j));
        }
    }
    t
}

/// Is every term's parent in the set (a hierarchical model)?
pub fn is_hierarchical(terms: &[Term]) -> bool {
    terms
        .iter()
        .all(|t| t.parents().iter().all(|p| terms.contains(p)))
}

/// The smallest hierarchical set containing `terms`, in a canonical order
/// (by degree, then as in [`full_quadratic`]).
pub fn hierarchical_closure(terms: &[Term]) -> Vec<Term> {
    let mut out: Vec<Term> = Vec::new();
    let mut stack: Vec<Term> = terms.to_vec();
    while let Some(t) = stack.pop() {
        if !out.contains(&t) {
            stack.extend(t.parents());
            out.push(t);
        }
    }
    if let Some(first) = terms.first() {
        let k = first.powers.len();
        if !out.iter().any(Term::is_intercept) {
            out.push(Term::intercept(k));
        }
    }
    sort_canonical(&mut out);
    out
}

/// Sort terms by degree, then by the factors they involve (linear terms in
/// factor order, interactions before squares of the same degree).
pub fn sort_canonical(terms: &mut [Term]) {
    terms.sort_by(|a, b| {
        let key = |t: &Term| {
            let distinct = t.factors().count();
            let idx: Vec<usize> = t.factors().collect();
            (
                t.degree(),
                std::cmp::Reverse(distinct),
                idx,
                t.powers.clone(),
            )
        };
        key(a).cmp(&key(b))
    });
}

/// A formula that could not be read, with the column (1-based, in characters)
/// where the problem starts.
#[derive(Debug, Clone, PartialEq)]
pub struct FormulaError {
    pub column: usize,
    pub message: String,
}

impl fmt::Display for FormulaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "formula column {}: {}", self.column, self.message)
    }
}

impl std::error::Error for FormulaError {}

/// Parse a formula in the usual syntax: terms joined by `+`; a term is
/// factors joined by `:` (product) or `*` (the factors, and all their
/// products, as in R); a factor may carry a power, `mu_s^2` or `I(mu_s**2)`.
/// The intercept is always included; a `1` term is accepted and ignored.
/// The right-hand side of `y ~ ...` is read if a `~` is present.
pub fn parse_formula(formula: &str, names: &[String]) -> Result<Vec<Term>, FormulaError> {
    let k = names.len();
    let (rhs, offset) = match formula.find('~') {
        Some(p) => (&formula[p + 1..], p + 1),
        None => (formula, 0),
    };
    let mut terms = vec![Term::intercept(k)];
    let push = |t: Term, terms: &mut Vec<Term>| {
        if !terms.contains(&t) {
            terms.push(t);
        }
    };
    let mut start = 0usize;
    for piece in split_top(rhs, '+') {
        let col = offset + start + 1 + (piece.len() - piece.trim_start().len());
        start += piece.len() + 1;
        let piece = piece.trim();
        if piece.is_empty() {
            return Err(FormulaError {
                column: col,
                message: "empty term (two `+` in a row, or a `+` at an end); remove the extra `+`"
                    .into(),
            });
        }
        if piece == "1" {
            continue;
        }
        // `a*b*c`: every non-empty product of the listed factors.
        let star_parts: Vec<&str> = piece.split('*').collect();
        let is_power_star = piece.contains("**");
        if star_parts.len() > 1 && !is_power_star {
            let mut factors = Vec::new();
            let mut c = col;
            for sp in &star_parts {
                factors.push(parse_product(sp.trim(), names, c)?);
                c += sp.len() + 1;
            }
            let n = factors.len();
            for mask in 1u32..(1 << n) {
                let mut t = Term::intercept(k);
                for (bit, f) in factors.iter().enumerate() {
                    if mask & (1 << bit) != 0 {
                        for (a, b) in t.powers.iter_mut().zip(&f.powers) {
                            *a += b;
                        }
                    }
                }
                push(t, &mut terms);
            }
        } else {
            push(parse_product(piece, names, col)?, &mut terms);
        }
    }
    Ok(terms)
}

/// Split at `sep` outside parentheses.
fn split_top(s: &str, sep: char) -> Vec<&str> {
    let mut out = Vec::new();
    let mut depth = 0i32;
    let mut last = 0;
    for (i, c) in s.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            c if c == sep && depth == 0 => {
                out.push(&s[last..i]);
                last = i + c.len_utf8();
            }
            _ => {}
        }
    }
    out.push(&s[last..]);
    out
}

/// `a:b^2:I(c**2)` → one monomial.
fn parse_product(s: &str, names: &[String], col: usize) -> Result<Term, FormulaError> {
    let mut t = Term::intercept(names.len());
    let mut c = col;
    for part in s.split(':') {
        let (i, p) = parse_power(part.trim(), names, c)?;
        t.powers[i] = t.powers[i].saturating_add(p);
        c += part.len() + 1;
    }
    if t.is_intercept() {
        return Err(FormulaError {
            column: col,
            message: format!("`{s}` names no factor"),
        });
    }
    Ok(t)
}

fn parse_power(s: &str, names: &[String], col: usize) -> Result<(usize, u8), FormulaError> {
    let mut s = s.trim();
    if let Some(inner) = s.strip_prefix("I(").and_then(|r| r.strip_suffix(')')) {
        s = inner.trim();
    }
    let (name, power) = if let Some((n, p)) = s.split_once("**") {
        (n.trim(), Some(p.trim()))
    } else if let Some((n, p)) = s.split_once('^') {
        (n.trim(), Some(p.trim()))
    } else {
        (s, None)
    };
    let p = match power {
        None => 1,
        Some(p) => match p.parse::<u8>() {
            Ok(v) if (1..=9).contains(&v) => v,
            _ => {
                return Err(FormulaError {
                    column: col,
                    message: format!("power `{p}` of `{name}` must be a whole number from 1 to 9"),
                });
            }
        },
    };
    match names.iter().position(|n| n == name) {
        Some(i) => Ok((i, p)),
        None => Err(FormulaError {
            column: col,
            message: format!(
                "unknown factor `{name}`; the study's factors are: {}",
                names.join(", ")
            ),
        }),
    }
}

/// The model matrix: one row per point, one column per term.
pub fn model_matrix(terms: &[Term], rows: &[Vec<f64>]) -> faer::Mat<f64> {
    faer::Mat::from_fn(rows.len(), terms.len(), |i, j| terms[j].eval(&rows[i]))
}

/// One row of the model matrix.
pub fn model_row(terms: &[Term], x: &[f64]) -> Vec<f64> {
    terms.iter().map(|t| t.eval(x)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        ["mu_r", "mu_s", "e"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    #[test]
    fn full_quadratic_counts() {
        assert_eq!(full_quadratic(5).len(), 21);
        assert_eq!(full_quadratic(6).len(), 28);
        assert!(is_hierarchical(&full_quadratic(6)));
    }

    #[test]
    fn parses_the_usual_syntax() {
        let n = names();
        let t = parse_formula("mu_s + mu_r + mu_r:mu_s + mu_s^2", &n).unwrap();
        let got: Vec<String> = t.iter().map(|t| t.name(&n)).collect();
        assert_eq!(got, ["Intercept", "mu_s", "mu_r", "mu_r:mu_s", "mu_s^2"]);
        let t = parse_formula("y ~ mu_r*e + I(e**2)", &n).unwrap();
        let got: Vec<String> = t.iter().map(|t| t.name(&n)).collect();
        assert_eq!(got, ["Intercept", "mu_r", "e", "mu_r:e", "e^2"]);
    }

    #[test]
    fn names_the_unknown_factor_and_its_column() {
        let err = parse_formula("mu_s + mu_x", &names()).unwrap_err();
        assert_eq!(err.column, 8);
        assert!(err.message.contains("mu_x"), "{}", err.message);
        assert!(parse_formula("mu_s + + e", &names()).is_err());
        assert!(parse_formula("mu_s^0", &names()).is_err());
    }

    #[test]
    fn closure_adds_parents() {
        let n = names();
        let t = parse_formula("mu_r:e + mu_s^2", &n).unwrap();
        assert!(!is_hierarchical(&t));
        let c = hierarchical_closure(&t);
        assert!(is_hierarchical(&c));
        let got: Vec<String> = c.iter().map(|t| t.name(&n)).collect();
        assert_eq!(got, ["Intercept", "mu_r", "mu_s", "e", "mu_r:e", "mu_s^2"]);
    }
}

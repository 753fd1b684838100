//! A condition on factor values in natural units, used to exclude
//! candidate points: `c_j_per_m3 > 60000 && (mu_s > 0.7 || !(e <= 0.3))`.
//!
//! Grammar (usual precedence: `!` binds tightest, then comparisons, `&&`, `||`):
//!
//! ```text
//! or     := and ( "||" and )*
//! and    := unary ( "&&" unary )*
//! unary  := "!" unary | "(" or ")" | cmp
//! cmp    := value op value        op: < <= > >= == !=
//! value  := number | factor name | "-" value
//! ```

use std::fmt;

/// A condition that could not be read, with the column (1-based, in
/// characters) where the problem starts.
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionError {
    pub column: usize,
    pub message: String,
}

impl fmt::Display for ConditionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "column {}: {}", self.column, self.message)
    }
}

impl std::error::Error for ConditionError {}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

#[derive(Clone, Debug, PartialEq)]
enum Value {
    Number(f64),
    Factor(usize),
    Neg(Box<Value>),
}

#[derive(Clone, Debug, PartialEq)]
enum Node {
    Or(Box<Node>, Box<Node>),
    And(Box<Node>, Box<Node>),
    Not(Box<Node>),
    Cmp(Value, Cmp, Value),
}

/// A parsed condition, ready to evaluate on points in natural units.
#[derive(Clone, Debug, PartialEq)]
pub struct Condition {
    root: Node,
}

/// Relative tolerance of `==` and `!=`: natural values written in a study
/// (0.475) and computed from coded levels differ in the last bits.
const EQ_RTOL: f64 = 1e-9;

impl Condition {
    /// Parse `text` against the study's factor names.
    pub fn parse(text: &str, names: &[String]) -> Result<Condition, ConditionError> {
        let tokens = tokenize(text)?;
        let mut p = Parser {
            tokens: &tokens,
            pos: 0,
            names,
            end_col: text.chars().count() + 1,
        };
        let root = p.or()?;
        if let Some(t) = p.tokens.get(p.pos) {
            return Err(ConditionError {
                column: t.column,
                message: format!("unexpected `{}` after a complete condition", t.text),
            });
        }
        Ok(Condition { root })
    }

    /// Does the point (natural units, one value per factor) satisfy the condition?
    pub fn matches(&self, natural: &[f64]) -> bool {
        eval(&self.root, natural)
    }
}

fn value(v: &Value, x: &[f64]) -> f64 {
    match v {
        Value::Number(c) => *c,
        Value::Factor(i) => x[*i],
        Value::Neg(inner) => -value(inner, x),
    }
}

fn eval(n: &Node, x: &[f64]) -> bool {
    match n {
        Node::Or(a, b) => eval(a, x) || eval(b, x),
        Node::And(a, b) => eval(a, x) && eval(b, x),
        Node::Not(a) => !eval(a, x),
        Node::Cmp(a, op, b) => {
            let (a, b) = (value(a, x), value(b, x));
            let equal = (a - b).abs() <= EQ_RTOL * a.abs().max(b.abs());
            match op {
                Cmp::Lt => a < b && !equal,
                Cmp::Le => a < b || equal,
                Cmp::Gt => a > b && !equal,
                Cmp::Ge => a > b || equal,
                Cmp::Eq => equal,
                Cmp::Ne => !equal,
            }
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Number(f64),
    Name(String),
    Op(&'static str),
}

#[derive(Clone, Debug)]
struct Token {
    tok: Tok,
    text: String,
    column: usize,
}

fn tokenize(text: &str) -> Result<Vec<Token>, ConditionError> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let column = i + 1;
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        if c.is_ascii_digit() || c == '.' {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            // Exponent: 6e4, 2.6E-9.
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    i = j;
                    while i < chars.len() && chars[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let s: String = chars[start..i].iter().collect();
            let v = s.parse::<f64>().map_err(|_| ConditionError {
                column,
                message: format!("`{s}` is not a number"),
            })?;
            out.push(Token {
                tok: Tok::Number(v),
                text: s,
                column,
            });
            continue;
        }
        if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            let s: String = chars[start..i].iter().collect();
            out.push(Token {
                tok: Tok::Name(s.clone()),
                text: s,
                column,
            });
            continue;
        }
        let two: String = chars[i..(i + 2).min(chars.len())].iter().collect();
        let op: &'static str = match two.as_str() {
            "&&" => "&&",
            "||" => "||",
            "<=" => "<=",
            ">=" => ">=",
            "==" => "==",
            "!=" => "!=",
            _ => match c {
                '<' => "<",
                '>' => ">",
                '!' => "!",
                '(' => "(",
                ')' => ")",
                '-' => "-",
                '&' | '|' => {
                    return Err(ConditionError {
                        column,
                        message: format!("`{c}` alone is not an operator; write `{c}{c}`"),
                    });
                }
                '=' => {
                    return Err(ConditionError {
                        column,
                        message: "`=` alone is not a comparison; write `==`".into(),
                    });
                }
                _ => {
                    return Err(ConditionError {
                        column,
                        message: format!("unexpected character `{c}`"),
                    });
                }
            },
        };
        i += op.len();
        out.push(Token {
            tok: Tok::Op(op),
            text: op.to_string(),
            column,
        });
    }
    Ok(out)
}

struct Parser<'a> {
    tokens: &'a [Token],
    pos: usize,
    names: &'a [String],
    end_col: usize,
}

impl Parser<'_> {
    fn peek_op(&self) -> Option<&'static str> {
        match self.tokens.get(self.pos).map(|t| &t.tok) {
            Some(Tok::Op(o)) => Some(o),
            _ => None,
        }
    }

    fn col(&self) -> usize {
        self.tokens
            .get(self.pos)
            .map(|t| t.column)
            .unwrap_or(self.end_col)
    }

    fn or(&mut self) -> Result<Node, ConditionError> {
        let mut left = self.and()?;
        while self.peek_op() == Some("||") {
            self.pos += 1;
            let right = self.and()?;
            left = Node::Or(Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    fn and(&mut self) -> Result<Node, ConditionError> {
        let mut left = self.unary()?;
        while self.peek_op() == Some("&&") {
            self.pos += 1;
            let right = self.unary()?;
            left = Node::And(Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    fn unary(&mut self) -> Result<Node, ConditionError> {
        match self.peek_op() {
            Some("!") => {
                self.pos += 1;
                Ok(Node::Not(Box::new(self.unary()?)))
            }
            Some("(") => {
                let open = self.col();
                self.pos += 1;
                let inner = self.or()?;
                if self.peek_op() != Some(")") {
                    return Err(ConditionError {
                        column: self.col(),
                        message: format!("missing `)` to close the `(` at column {open}"),
                    });
                }
                self.pos += 1;
                Ok(inner)
            }
            _ => self.cmp(),
        }
    }

    fn cmp(&mut self) -> Result<Node, ConditionError> {
        let a = self.value()?;
        let col = self.col();
        let op = match self.peek_op() {
            Some("<") => Cmp::Lt,
            Some("<=") => Cmp::Le,
            Some(">") => Cmp::Gt,
            Some(">=") => Cmp::Ge,
            Some("==") => Cmp::Eq,
            Some("!=") => Cmp::Ne,
            _ => {
                return Err(ConditionError {
                    column: col,
                    message: "expected a comparison (< <= > >= == !=) here".into(),
                });
            }
        };
        self.pos += 1;
        let b = self.value()?;
        Ok(Node::Cmp(a, op, b))
    }

    fn value(&mut self) -> Result<Value, ConditionError> {
        let col = self.col();
        let Some(t) = self.tokens.get(self.pos) else {
            return Err(ConditionError {
                column: col,
                message: "the condition ends where a factor name or a number is expected".into(),
            });
        };
        self.pos += 1;
        match &t.tok {
            Tok::Number(v) => Ok(Value::Number(*v)),
            Tok::Name(n) => match self.names.iter().position(|f| f == n) {
                Some(i) => Ok(Value::Factor(i)),
                None => Err(ConditionError {
                    column: col,
                    message: format!(
                        "unknown factor `{n}`; the study's factors are: {}",
                        self.names.join(", ")
                    ),
                }),
            },
            Tok::Op("-") => Ok(Value::Neg(Box::new(self.value()?))),
            Tok::Op(o) => Err(ConditionError {
                column: col,
                message: format!("expected a factor name or a number, found `{o}`"),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        ["mu_s", "e", "c_j_per_m3"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    #[test]
    fn evaluates_with_the_usual_precedence() {
        let c = Condition::parse("c_j_per_m3 > 6e4 && mu_s > 0.7 || e == 0.5", &names()).unwrap();
        assert!(c.matches(&[0.8, 0.1, 70000.0]));
        assert!(!c.matches(&[0.6, 0.1, 70000.0]));
        assert!(c.matches(&[0.6, 0.5, 30000.0]));
        let c = Condition::parse("!(mu_s <= 0.5) && (e < 0.3 || e >= 0.45)", &names()).unwrap();
        assert!(c.matches(&[0.8, 0.2, 0.0]));
        assert!(!c.matches(&[0.5, 0.2, 0.0]));
        assert!(!c.matches(&[0.8, 0.4, 0.0]));
        let c = Condition::parse("-e > -0.2", &names()).unwrap();
        assert!(c.matches(&[0.0, 0.1, 0.0]));
    }

    #[test]
    fn equality_tolerates_rounding_of_computed_levels() {
        let c = Condition::parse("mu_s == 0.475", &names()).unwrap();
        assert!(c.matches(&[0.1 + 0.5 * 0.75, 0.0, 0.0]));
        let c = Condition::parse("mu_s > 0.475", &names()).unwrap();
        assert!(!c.matches(&[0.1 + 0.5 * 0.75, 0.0, 0.0]));
    }

    #[test]
    fn locates_errors() {
        let e = Condition::parse("mu_s > 0.7 && mu_x < 1", &names()).unwrap_err();
        assert_eq!(e.column, 15);
        assert!(e.message.contains("mu_x"), "{}", e.message);
        let e = Condition::parse("(mu_s > 0.7", &names()).unwrap_err();
        assert!(e.message.contains("missing `)`"), "{}", e.message);
        let e = Condition::parse("mu_s = 0.7", &names()).unwrap_err();
        assert_eq!(e.column, 6);
        assert!(Condition::parse("mu_s > 0.7 & e < 1", &names()).is_err());
        assert!(Condition::parse("mu_s", &names()).is_err());
        assert!(Condition::parse("mu_s > ", &names()).is_err());
        assert!(Condition::parse("mu_s > 1 e < 2", &names()).is_err());
    }
}

//! Numbers and counts in words, as every message, table and chart prints
//! them.

/// A number for a tick label or a note: at most 4 significant digits, no
/// trailing zeros, scientific notation outside 0.001 ≤ |v| < 100 000.
pub fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return "n/a".to_string();
    }
    // Rounding noise from tick arithmetic (e.g. 1e-17 for 0) prints as 0.
    if v.abs() < 1e-12 {
        return "0".to_string();
    }
    let a = v.abs();
    let s = if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.3e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{}", trim_zeros(mantissa), exponent)
    } else {
        let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        trim_zeros(&format!("{v:.decimals$}")).to_string()
    };
    if s == "-0" { "0".to_string() } else { s }
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// "1 run", "3 runs": a count with its noun.
pub fn count(n: usize, noun: &str) -> String {
    format!("{n} {noun}{}", if n == 1 { "" } else { "s" })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_exact_enough() {
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_num(-1e-17), "0");
        assert_eq!(fmt_num(2.5), "2.5");
        assert_eq!(fmt_num(-0.25), "-0.25");
        assert_eq!(fmt_num(12.0), "12");
        assert_eq!(fmt_num(1234.5678), "1235");
        assert_eq!(fmt_num(1e6), "1e6");
        assert_eq!(fmt_num(3.162_277_66e6), "3.162e6");
        assert_eq!(fmt_num(0.0005), "5e-4");
        assert_eq!(fmt_num(f64::NAN), "n/a");
    }

    #[test]
    fn counts_take_their_plural() {
        assert_eq!(count(1, "run"), "1 run");
        assert_eq!(count(3, "run"), "3 runs");
    }
}

//! Two campaigns of the same points side by side: typically repose's solver
//! and LIGGGHTS on the same scene, both measured by the same end-state code.
//! Runs are grouped by the point their label names (`C/1`, `C/2` → `C`);
//! each response gets both programs' seed means and spreads, the
//! difference, and whether it lies within the seed spread (two standard
//! deviations of the program with the larger spread). The rise of a
//! response between two points (porosity from the centre to the
//! high-friction corner) is compared as a ratio.

use std::collections::BTreeMap;
use std::fmt::Write as _;

/// One program's runs at one point.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Side {
    pub runs: usize,
    pub failed: usize,
    /// Response → values over the seeds.
    pub values: BTreeMap<String, Vec<f64>>,
    pub wall_s: Vec<f64>,
    pub particle_steps: Vec<f64>,
}

/// A campaign's runs grouped by point.
pub type Campaign = BTreeMap<String, Side>;

/// One stored run, as the comparison needs it.
pub struct RunView<'a> {
    pub label: &'a str,
    pub responses: &'a BTreeMap<String, f64>,
    pub failed: bool,
    pub wall_s: f64,
    pub particle_steps: Option<f64>,
}

/// Group runs by the point their label names (the part before the first
/// `/`, or the whole label).
pub fn group<'a>(runs: impl IntoIterator<Item = RunView<'a>>) -> Campaign {
    let mut out = Campaign::new();
    for r in runs {
        let point = r.label.split('/').next().unwrap_or(r.label).to_string();
        let side = out.entry(point).or_default();
        side.runs += 1;
        side.failed += usize::from(r.failed);
        for (k, v) in r.responses {
            if v.is_finite() {
                side.values.entry(k.clone()).or_default().push(*v);
            }
        }
        side.wall_s.push(r.wall_s);
        if let Some(p) = r.particle_steps {
            side.particle_steps.push(p);
        }
    }
    out
}

pub use crate::util::stats::mean_sd;

/// One response at one point.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Cell {
    pub point: String,
    pub response: String,
    pub a: (f64, f64, usize),
    pub b: (f64, f64, usize),
    /// b − a.
    pub diff: f64,
    /// The seed spread the difference is judged against: the larger of the
    /// two standard deviations known.
    pub spread: f64,
    /// |diff| ≤ 2 spread.
    pub agrees: bool,
}

/// The rise of a response between two points, in both campaigns.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Rise {
    pub response: String,
    pub from: String,
    pub to: String,
    pub a: f64,
    pub b: f64,
    /// a / b − 1.
    pub relative_difference: f64,
}

/// Mean wall time (s) and mean particle-steps of one campaign at a point.
pub type Cost = (f64, f64);

/// The whole comparison.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Comparison {
    pub name_a: String,
    pub name_b: String,
    pub cells: Vec<Cell>,
    pub rises: Vec<Rise>,
    /// The rises asked for that a campaign cannot give, with why.
    pub rises_left_out: Vec<String>,
    /// Per point: (mean wall s, mean particle-steps) of a and of b.
    pub cost: BTreeMap<String, (Cost, Cost)>,
}

/// Compare `b` against `a` on their common points, for `responses`; the
/// rises are `(response, from, to)`.
pub fn compare(
    name_a: &str,
    a: &Campaign,
    name_b: &str,
    b: &Campaign,
    responses: &[String],
    rises: &[(&str, &str, &str)],
) -> Comparison {
    let mut cells = Vec::new();
    let mut cost = BTreeMap::new();
    for (point, sa) in a {
        let Some(sb) = b.get(point) else { continue };
        for r in responses {
            let va = sa.values.get(r).map_or(&[][..], |v| v.as_slice());
            let vb = sb.values.get(r).map_or(&[][..], |v| v.as_slice());
            if va.is_empty() && vb.is_empty() {
                continue;
            }
            let (ma, sda) = mean_sd(va);
            let (mb, sdb) = mean_sd(vb);
            let spread = [sda, sdb]
                .into_iter()
                .filter(|s| s.is_finite())
                .fold(f64::NAN, f64::max);
            let diff = mb - ma;
            cells.push(Cell {
                point: point.clone(),
                response: r.clone(),
                a: (ma, sda, va.len()),
                b: (mb, sdb, vb.len()),
                diff,
                spread,
                agrees: diff.abs() <= 2.0 * spread,
            });
        }
        cost.insert(
            point.clone(),
            (
                (mean_sd(&sa.wall_s).0, mean_sd(&sa.particle_steps).0),
                (mean_sd(&sb.wall_s).0, mean_sd(&sb.particle_steps).0),
            ),
        );
    }
    let mean_of = |c: &Campaign, p: &str, r: &str| {
        c.get(p)
            .and_then(|s| s.values.get(r))
            .map_or(f64::NAN, |v| mean_sd(v).0)
    };
    // A rise needs the response at both points in both campaigns; one
    // that lacks it is said, not written as a NaN.
    let mut rises_left_out = Vec::new();
    let mut kept = Vec::new();
    for &(r, from, to) in rises {
        // Each campaign's means at (from, to), and what it lacks.
        let mut missing = Vec::new();
        let [ra, rb] = [(name_a, a), (name_b, b)].map(|(name, c)| {
            let [m_from, m_to] = [from, to].map(|p| {
                let m = mean_of(c, p, r);
                if !m.is_finite() {
                    missing.push(format!("{name} has no {r} at {p}"));
                }
                m
            });
            m_to - m_from
        });
        if !missing.is_empty() {
            rises_left_out.push(format!("{r} from {from} to {to}: {}", missing.join(", ")));
            continue;
        }
        kept.push(Rise {
            response: r.into(),
            from: from.into(),
            to: to.into(),
            a: ra,
            b: rb,
            relative_difference: ra / rb - 1.0,
        });
    }
    Comparison {
        name_a: name_a.into(),
        name_b: name_b.into(),
        cells,
        rises: kept,
        rises_left_out,
        cost,
    }
}

impl Comparison {
    /// The comparison as markdown tables.
    pub fn markdown(&self) -> String {
        let f = |(m, sd, n): (f64, f64, usize)| {
            if n == 0 {
                "–".to_string()
            } else if n == 1 || !sd.is_finite() {
                format!("{m:.3}")
            } else {
                format!("{m:.3} ± {sd:.3} ({n})")
            }
        };
        let mut s = String::new();
        let _ = writeln!(
            s,
            "| point | response | {} | {} | difference | seed spread | within 2 spreads |",
            self.name_a, self.name_b
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for c in &self.cells {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:+.3} | {:.3} | {} |",
                c.point,
                c.response,
                f(c.a),
                f(c.b),
                c.diff,
                c.spread,
                if c.agrees { "yes" } else { "**no**" }
            );
        }
        let _ = writeln!(
            s,
            "\n| point | {a} wall (s) | {a} particle-steps | {b} wall (s) | {b} particle-steps | wall-time ratio |",
            a = self.name_a,
            b = self.name_b
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|");
        for (p, ((wa, pa), (wb, pb))) in &self.cost {
            let _ = writeln!(
                s,
                "| {p} | {wa:.1} | {pa:.3e} | {wb:.1} | {pb:.3e} | {:.2} |",
                wb / wa
            );
        }
        if !self.rises.is_empty() {
            let _ = writeln!(
                s,
                "\n| rise | {} | {} | relative difference |",
                self.name_a, self.name_b
            );
            let _ = writeln!(s, "|---|---|---|---|");
            for r in &self.rises {
                let _ = writeln!(
                    s,
                    "| {} from {} to {} | {:+.3} | {:+.3} | {:+.1} % |",
                    r.response,
                    r.from,
                    r.to,
                    r.a,
                    r.b,
                    100.0 * r.relative_difference
                );
            }
        }
        for r in &self.rises_left_out {
            let _ = writeln!(s, "\nLeft out: {r}.");
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_by_point_and_judges_by_hand() {
        let resp = |v: f64| -> BTreeMap<String, f64> { [("phi".to_string(), v)].into() };
        let a_runs = [
            ("C/1", 45.0),
            ("C/2", 46.0),
            ("C/3", 47.0),
            ("H/1", 50.0),
            ("H/2", 50.0),
        ];
        let ra: Vec<_> = a_runs.iter().map(|(l, v)| (*l, resp(*v))).collect();
        let a = group(ra.iter().map(|(l, r)| RunView {
            label: l,
            responses: r,
            failed: false,
            wall_s: 10.0,
            particle_steps: Some(1e6),
        }));
        let rb: Vec<_> = [("C/1", 48.5), ("H/1", 52.0)]
            .iter()
            .map(|(l, v)| (*l, resp(*v)))
            .collect();
        let b = group(rb.iter().map(|(l, r)| RunView {
            label: l,
            responses: r,
            failed: false,
            wall_s: 40.0,
            particle_steps: Some(1e6),
        }));
        let c = compare("A", &a, "B", &b, &["phi".into()], &[("phi", "C", "H")]);
        // C: a = 46 ± 1, b = 48.5: difference 2.5 within 2 sd = 2.
        let cc = &c.cells[0];
        assert_eq!((cc.point.as_str(), cc.a.2, cc.b.2), ("C", 3, 1));
        assert!((cc.diff - 2.5).abs() < 1e-12 && (cc.spread - 1.0).abs() < 1e-12);
        assert!(!cc.agrees);
        // H: sd 0 for a (two equal values), b one value: 2 > 0.
        assert!(!c.cells[1].agrees);
        // Rise: a 4 (46 → 50), b 3.5: a/b − 1 = 1/7.
        assert!((c.rises[0].relative_difference - 1.0 / 7.0).abs() < 1e-12);
        // A rise to a point one campaign lacks is left out, with why.
        let c = compare("A", &a, "B", &b, &["phi".into()], &[("phi", "C", "X")]);
        assert!(c.rises.is_empty());
        assert_eq!(
            c.rises_left_out,
            ["phi from C to X: A has no phi at X, B has no phi at X"]
        );
        assert!(c.markdown().contains("Left out: phi from C to X"));
        assert_eq!(c.cost["C"].1.0, 40.0);
        assert!(c.markdown().contains("| C | phi |"));
    }
}

//! The refinement in the report: its section (the rounds side by side)
//! and the input of the regions chart.

use super::record::Refinement;
use crate::study::Study;

/// The refinement's section of the report: the rounds side by side and
/// the regions chart (written beside `refine.json`).
pub fn section(h: &Refinement) -> crate::report::markdown::Section {
    use std::fmt::Write as _;
    let mut b = String::new();
    let _ = writeln!(
        b,
        "Stopped after {} round(s): {}.\n",
        h.rounds.len() - 1,
        h.stop_description
    );
    let _ = writeln!(
        b,
        "| round | runs in all | fitted on | added | regions | chosen point | intervals | confirmation | still missing |"
    );
    let _ = writeln!(b, "|---|---|---|---|---|---|---|---|---|");
    for r in &h.rounds {
        let chosen: Vec<String> = r
            .chosen
            .iter()
            .map(|(n, v)| format!("{n} {v:.4}"))
            .collect();
        let iv: Vec<String> = r
            .intervals
            .iter()
            .map(|(n, a, b)| format!("{n} [{a:.4}, {b:.4}]"))
            .collect();
        let _ = writeln!(
            b,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.round,
            r.runs_used,
            r.fitted_on,
            r.added.len(),
            r.regions.len(),
            chosen.join(", "),
            if iv.is_empty() {
                "–".into()
            } else {
                iv.join(", ")
            },
            r.confirmation,
            if r.missing.is_empty() {
                "–".into()
            } else {
                r.missing.join("; ")
            }
        );
    }
    for r in h.rounds.iter().filter(|r| r.regions.is_empty()) {
        if let Some(run) = &r.verdict.met_by_run {
            let _ = writeln!(
                b,
                "\nRound {}: the models meet no target set, but run {run} met every target, so the targets are not called out of reach, and the next round's trust region is centred on that run.",
                r.round
            );
        }
    }
    match h.rounds.first().map(|r| r.chosen.len()) {
        Some(n) if charted(n) => {
            let _ = writeln!(b, "\n![solution regions by round](refine/regions.svg)");
        }
        Some(n) => {
            let _ = writeln!(
                b,
                "\nNo chart of the regions: it draws one or two calibrated factors, and this study calibrates {n}; the table gives each round's intervals."
            );
        }
        None => {}
    }
    crate::report::markdown::Section {
        title: "Adaptive refinement".into(),
        body: b,
    }
}

/// Whether the regions chart draws a study with `free` calibrated factors
/// (one axis or a plane).
fn charted(free: usize) -> bool {
    (1..=2).contains(&free)
}

/// The regions chart's input from the history (None with more than two
/// free factors).
pub fn regions_chart(h: &Refinement, study: &Study) -> Option<crate::report::charts::RegionsInput> {
    use crate::report::charts::{RegionsInput, RoundRegions};
    let first = h.rounds.first()?;
    let names: Vec<String> = first.chosen.iter().map(|(n, _)| n.clone()).collect();
    if !charted(names.len()) {
        return None;
    }
    let axes = names
        .iter()
        .filter_map(|n| study.factor_index(n).map(|i| &study.factors[i]))
        .map(|f| (f.axis_label(), f.low, f.high))
        .collect();
    let rounds = h
        .rounds
        .iter()
        .map(|r| RoundRegions {
            label: format!("round {} ({} runs)", r.round, r.runs_used),
            regions: r
                .regions
                .iter()
                .map(|reg| reg.iter().map(|(_, a, b)| (*a, *b)).collect())
                .collect(),
            trust: r.trust_region.iter().map(|(_, a, b)| (*a, *b)).collect(),
            chosen: r.chosen.iter().map(|(_, v)| *v).collect(),
        })
        .collect();
    Some(RegionsInput {
        title: format!("{}: solution regions by round", study.name),
        axes,
        rounds,
    })
}

#[cfg(test)]
mod tests {
    use super::{Refinement, section};

    /// The report links the regions chart only where one is drawn: a study
    /// that calibrates three factors (InhaLac 251's) has none.
    #[test]
    fn the_section_links_the_regions_chart_only_when_one_is_drawn() {
        let three: Refinement = serde_json::from_str(include_str!(
            "../../../figures/inhalac251-calibrate-wide/refine/refine.json"
        ))
        .unwrap();
        assert_eq!(three.rounds[0].chosen.len(), 3);
        let body = section(&three).body;
        assert!(!body.contains("regions.svg"), "{body}");
        assert!(body.contains("No chart of the regions"), "{body}");
        let mut two = three.clone();
        for r in &mut two.rounds {
            r.chosen.truncate(2);
        }
        assert!(section(&two).body.contains("](refine/regions.svg)"));
    }
}

//! Writing a design: `design.csv` (natural and coded units) and
//! `design_report.json`, each written to a temporary file and renamed, so a
//! reader never sees half a file.

use super::{Design, DesignError, DesignReport};
use crate::factor::Factor;
// The shared atomic write: its temporary file names the host and pid, so
// two processes writing one design (two runs on one store) never collide.
use crate::util::atomic::write_atomic;
use std::path::Path;

/// Write `dir/design.csv` and `dir/design_report.json` (creating `dir`).
///
/// `design.csv` has a `run` column (1-based), one column per factor in
/// natural units, then one per factor in coded units (`<name>_coded`).
pub fn write_design(
    dir: &Path,
    factors: &[Factor],
    design: &Design,
    report: &DesignReport,
) -> Result<(), DesignError> {
    let io = |path: &Path, e: &dyn std::fmt::Display| DesignError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, &e))?;

    let layout = crate::layout::OutputLayout::new(dir);
    let csv_path = layout.design_csv();
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["run".to_string()];
    header.extend(factors.iter().map(|f| f.name.clone()));
    header.extend(factors.iter().map(|f| format!("{}_coded", f.name)));
    w.write_record(&header).map_err(|e| io(&csv_path, &e))?;
    for (i, (nat, cod)) in design.natural.iter().zip(&design.coded).enumerate() {
        let mut rec = vec![(i + 1).to_string()];
        // Shortest representation that reads back to the same f64.
        rec.extend(nat.iter().map(|v| format!("{v}")));
        rec.extend(cod.iter().map(|v| format!("{v}")));
        w.write_record(&rec).map_err(|e| io(&csv_path, &e))?;
    }
    let bytes = w.into_inner().map_err(|e| io(&csv_path, &e))?;
    write_atomic(&csv_path, &bytes).map_err(|e| io(&csv_path, &e))?;

    let json_path = layout.design_report();
    let names: Vec<String> = factors.iter().map(|f| f.name.clone()).collect();
    let mut value = serde_json::to_value(report).map_err(|e| io(&json_path, &e))?;
    if let serde_json::Value::Object(map) = &mut value {
        let term_names: Vec<String> = report.terms.iter().map(|t| t.name(&names)).collect();
        let vif: serde_json::Map<String, serde_json::Value> = term_names
            .iter()
            .zip(&report.vif)
            .filter_map(|(n, v)| v.map(|v| (n.clone(), serde_json::json!(v))))
            .collect();
        map.insert("vif".into(), serde_json::Value::Object(vif));
        map.insert("terms".into(), serde_json::json!(term_names));
        map.insert("factors".into(), serde_json::json!(names));
        map.insert("origin".into(), serde_json::json!(design.origin));
        map.insert(
            "log_base".into(),
            serde_json::json!("log_det_xtx is a natural logarithm, coded units (-1..+1)"),
        );
    }
    let text = serde_json::to_string_pretty(&value).map_err(|e| io(&json_path, &e))?;
    write_atomic(&json_path, format!("{text}\n").as_bytes()).map_err(|e| io(&json_path, &e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::report;
    use crate::factor::Scale;
    use crate::fit::terms::full_quadratic;

    #[test]
    fn writes_natural_and_coded_columns_and_a_named_report() {
        let mut y = Factor::new("young", 2.6e7, 2.6e9);
        y.scale = Scale::Log10;
        let factors = vec![Factor::new("mu_s", 0.1, 0.85), y];
        let coded = vec![vec![-1.0, -1.0], vec![1.0, 0.0], vec![0.0, 1.0]];
        let design = Design::from_coded(coded, &factors, "test".into());
        let terms = full_quadratic(2);
        let rep = report(&design.coded, &terms);
        let dir = tempfile::tempdir().unwrap();
        write_design(dir.path(), &factors, &design, &rep).unwrap();
        let mut rdr = csv::Reader::from_path(dir.path().join("design.csv")).unwrap();
        let header: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
        assert_eq!(
            header,
            ["run", "mu_s", "young", "mu_s_coded", "young_coded"]
        );
        let rows: Vec<csv::StringRecord> = rdr.records().map(Result::unwrap).collect();
        assert_eq!(rows.len(), 3);
        let young: f64 = rows[1][2].parse().unwrap();
        assert!(
            (young / 2.6e8 - 1.0).abs() < 1e-12,
            "log-scaled centre {young}"
        );
        let json: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("design_report.json")).unwrap(),
        )
        .unwrap();
        // Three runs cannot carry six terms: singular, reported as null.
        assert_eq!(json["singular"], true);
        assert!(json["log_det_xtx"].is_null());
        assert_eq!(json["terms"][3], "mu_s:young");
        assert_eq!(json["origin"], "test");
    }
}

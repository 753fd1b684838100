//! `repose predict MODEL --at "mu_s=0.5,..."`: predict from a saved model.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result, anyhow};

use crate::fit::FittedModel;

#[derive(clap::Args)]
pub struct PredictArgs {
    /// A saved model, `models/<response>.json`.
    pub model: PathBuf,
    /// Factor values, `name=value` separated by commas.
    #[arg(long)]
    pub at: String,
    /// Confidence level of the intervals.
    #[arg(long, default_value_t = 0.95)]
    pub level: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn parse_assignments(text: &str) -> Result<BTreeMap<String, f64>> {
    let mut out = BTreeMap::new();
    for part in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (k, v) = part
            .split_once('=')
            .ok_or_else(|| anyhow!("`{part}` is not name=value"))?;
        let v: f64 = v
            .trim()
            .parse()
            .map_err(|_| anyhow!("`{}` in `{part}` is not a number", v.trim()))?;
        if !v.is_finite() {
            return Err(anyhow!("`{part}`: the value must be a finite number"));
        }
        let k = k.trim();
        if out.insert(k.to_string(), v).is_some() {
            return Err(anyhow!("`{k}` is given twice"));
        }
    }
    Ok(out)
}

pub fn run(args: PredictArgs) -> Result<()> {
    let model = FittedModel::load(&args.model).map_err(anyhow::Error::msg)?;
    if !(args.level > 0.0 && args.level < 1.0) {
        return Err(anyhow!("--level {} must lie between 0 and 1", args.level));
    }
    let values = parse_assignments(&args.at).context("--at")?;
    let x = model
        .point_from_named(&values)
        .map_err(anyhow::Error::msg)?;
    let p = model.predict_with_intervals(&x, args.level);
    // Outside the fitted ranges a quadratic says little: the prediction is
    // given, flagged, never refused.
    let outside = model.extrapolation(&x);
    if args.json {
        let mut v = serde_json::to_value(&p)?;
        v["extrapolation"] = serde_json::json!(!outside.is_empty());
        v["outside_range"] = serde_json::json!(outside);
        crate::say!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        if !outside.is_empty() {
            crate::say_err!(
                "warning: extrapolation: {} outside the range the model was fitted on; the prediction and its intervals are not supported by runs",
                outside.join(", ")
            );
        }
        let pct = args.level * 100.0;
        crate::say!("{} = {:.6} {}", model.response, p.value, model.unit);
        crate::say!(
            "  {pct:.0} % confidence interval  {:.6} to {:.6}",
            p.ci.0,
            p.ci.1
        );
        crate::say!(
            "  {pct:.0} % prediction interval  {:.6} to {:.6}",
            p.pi.0,
            p.pi.1
        );
        if let Some(b) = p.bootstrap_ci {
            crate::say!("  {pct:.0} % bootstrap interval   {:.6} to {:.6}", b.0, b.1);
        }
    }
    Ok(())
}

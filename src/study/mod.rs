//! The study file: schema, loading, validation with located errors.
//!
//! [`Study::load`] reads a TOML file, checks every value a later stage
//! relies on, and returns typed settings; any problem is a [`StudyError`]
//! naming the file, line and column and saying how to fix it.

pub mod embedded;
pub mod locate;
pub mod schema;

use std::path::{Path, PathBuf};

pub use crate::factor::{Factor, Scale};
pub use locate::StudyError;

use crate::fit::terms::{Term, full_quadratic, interaction_model, linear_model, parse_formula};
use crate::fit::{BootstrapSpec, TransformChoice};
use locate::{Locator, Seg};
use schema::*;

/// Where a study came from, so the files it names can be found.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    File(PathBuf),
    /// Built into the binary (the default study).
    Embedded(&'static str),
}

/// The simulator a study runs.
#[derive(Clone, Debug)]
pub enum SimulatorSpec {
    Replay {
        table: String,
        run_column: Option<String>,
        tolerance: f64,
    },
    /// Another simulator kind, read by its own module.
    Other { kind: String, table: toml::Table },
}

/// How the runs are chosen.
#[derive(Clone, Debug)]
pub enum DesignSpec {
    /// An explicit list of runs (labels and natural values).
    Table {
        runs: Vec<String>,
        points: Vec<Vec<f64>>,
    },
    /// A sampler (full factorial, Latin hypercube, D-optimal).
    Sampler(crate::design::SamplerSpec),
}

#[derive(Clone, Debug)]
pub struct ResponseSpec {
    pub name: String,
    pub label: String,
    pub unit: String,
    pub transform: TransformChoice,
    pub terms: Vec<Term>,
    pub formula: String,
}

impl ResponseSpec {
    pub fn axis_label(&self) -> String {
        if self.label == self.name {
            format!("{} ({})", self.name, self.unit)
        } else {
            format!("{} ({})", self.label, self.unit)
        }
    }
}

#[derive(Clone, Debug)]
pub struct Exclusion {
    pub response: String,
    pub run: String,
    pub reason: String,
}

#[derive(Clone, Debug)]
pub struct FitSpec {
    pub select: bool,
    pub alpha: f64,
    pub bootstrap: Option<BootstrapSpec>,
    pub exclude: Vec<Exclusion>,
}

pub use crate::calibrate::{CalibrationSpec, Target};

/// A validated study.
#[derive(Clone, Debug)]
pub struct Study {
    pub name: String,
    pub title: String,
    pub description: String,
    pub seed: u64,
    pub origin: Origin,
    /// The file's text (kept so sub-sections can be located in errors).
    pub text: String,
    pub simulator: SimulatorSpec,
    pub factors: Vec<Factor>,
    pub design: DesignSpec,
    pub responses: Vec<ResponseSpec>,
    pub fit: FitSpec,
    pub calibration: Option<CalibrationSpec>,
    pub scene: Option<toml::Table>,
    pub uncertainty: Option<toml::Table>,
}

fn is_identifier(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

impl Study {
    /// The name a file is reported under.
    pub fn display_name(&self) -> String {
        match &self.origin {
            Origin::File(p) => p.display().to_string(),
            Origin::Embedded(n) => format!("<embedded {n}>"),
        }
    }

    pub fn factor_names(&self) -> Vec<String> {
        self.factors.iter().map(|f| f.name.clone()).collect()
    }

    pub fn factor_index(&self, name: &str) -> Option<usize> {
        self.factors.iter().position(|f| f.name == name)
    }

    pub fn response(&self, name: &str) -> Option<&ResponseSpec> {
        self.responses.iter().find(|r| r.name == name)
    }

    /// Read a study file from disk.
    pub fn load(path: &Path) -> Result<Study, StudyError> {
        let text = std::fs::read_to_string(path).map_err(|e| StudyError {
            file: path.display().to_string(),
            line: 0,
            column: 0,
            message: format!("cannot read the study file: {e}"),
            fix: "check the path; `repose check STUDY.toml` validates a file".into(),
        })?;
        Self::from_text(&text, Origin::File(path.to_path_buf()))
    }

    /// Read a file the study names (a table), relative to the study file.
    pub fn read_referenced(&self, rel: &str) -> Result<String, String> {
        match &self.origin {
            Origin::File(p) => {
                let base = p.parent().unwrap_or(Path::new("."));
                let full = base.join(rel);
                std::fs::read_to_string(&full).map_err(|e| {
                    format!(
                        "{}: cannot read `{rel}` (looked for {}): {e}",
                        self.display_name(),
                        full.display()
                    )
                })
            }
            Origin::Embedded(_) => embedded::file(rel)
                .map(str::to_string)
                .ok_or_else(|| format!("the embedded study names `{rel}`, which is not built in")),
        }
    }

    /// Path of a file the study names (for simulators that need a path).
    pub fn resolve(&self, rel: &str) -> PathBuf {
        match &self.origin {
            Origin::File(p) => p.parent().unwrap_or(Path::new(".")).join(rel),
            Origin::Embedded(_) => PathBuf::from(rel),
        }
    }

    /// Parse and validate a study from its text.
    pub fn from_text(text: &str, origin: Origin) -> Result<Study, StudyError> {
        let file = match &origin {
            Origin::File(p) => p.display().to_string(),
            Origin::Embedded(n) => format!("<embedded {n}>"),
        };
        let loc = Locator::new(&file, text);
        let raw: StudyFile = toml::from_str(text).map_err(|e| loc.from_toml(&e))?;
        let mut study = Study {
            name: raw.study.name.clone(),
            title: raw.study.title.clone(),
            description: raw.study.description.clone(),
            seed: raw.study.seed,
            origin,
            text: text.to_string(),
            simulator: SimulatorSpec::Other {
                kind: String::new(),
                table: toml::Table::new(),
            },
            factors: Vec::new(),
            design: DesignSpec::Table {
                runs: vec![],
                points: vec![],
            },
            responses: Vec::new(),
            fit: FitSpec {
                select: true,
                alpha: 0.05,
                bootstrap: None,
                exclude: vec![],
            },
            calibration: None,
            scene: raw.scene.as_ref().map(|s| s.get_ref().clone()),
            uncertainty: raw.uncertainty.as_ref().map(|s| s.get_ref().clone()),
        };
        for (key, text) in [("title", &study.title), ("description", &study.description)] {
            printable(
                &loc,
                &[Seg::Key("study"), Seg::Key(key)],
                "the study's",
                key,
                Some(text),
            )?;
        }
        if !is_identifier(&study.name.replace('-', "_")) {
            return Err(loc.error(
                &[Seg::Key("study"), Seg::Key("name")],
                format!("study name `{}` is not a plain name", study.name),
                "use letters, digits, `-` and `_` (it names the output folder)",
            ));
        }
        study.factors = validate_factors(&loc, &raw.factors)?;
        let names = study.factor_names();
        study.simulator = validate_simulator(&loc, &raw.simulator)?;
        study.responses = validate_responses(&loc, &raw, &names)?;
        study.fit = validate_fit(&loc, &raw.fit, &study.responses)?;
        study.calibration = match &raw.calibration {
            Some(c) => Some(validate_calibration(&loc, c, &study)?),
            None => None,
        };
        study.design = validate_design(&loc, &raw.design, &study)?;
        check_design_size(&loc, &study)?;
        Ok(study)
    }

    /// The model the design is made for: the union of the responses'
    /// terms, made hierarchical (the full quadratic unless the study says
    /// otherwise).
    pub fn design_terms(&self) -> Vec<Term> {
        let mut all: Vec<Term> = Vec::new();
        for r in &self.responses {
            for t in &r.terms {
                if !all.contains(t) {
                    all.push(t.clone());
                }
            }
        }
        crate::fit::terms::hierarchical_closure(&all)
    }

    /// An error located at the `name` of the `index`-th `[[responses]]`.
    pub fn response_error(&self, index: usize, message: String, fix: &str) -> StudyError {
        let loc = Locator::new(&self.display_name(), &self.text);
        loc.error(
            &[Seg::Key("responses"), Seg::Index(index), Seg::Key("name")],
            message,
            fix,
        )
    }

    /// An error located at the run of the `index`-th `[[fit.exclude]]`.
    pub fn exclusion_error(&self, index: usize, message: String, fix: &str) -> StudyError {
        let loc = Locator::new(&self.display_name(), &self.text);
        loc.error(
            &[
                Seg::Key("fit"),
                Seg::Key("exclude"),
                Seg::Index(index),
                Seg::Key("run"),
            ],
            message,
            fix,
        )
    }

    /// Exclusions must name runs of the design: one that names no run would
    /// silently leave nothing out.
    pub fn check_exclusions(&self, runs: &[&str]) -> Result<(), StudyError> {
        let refines = self
            .calibration
            .as_ref()
            .is_some_and(|c| c.refine.is_some());
        // A refinement's runs (`r1.4`, `r2.rep1`, `r1.confirm2`) exist only
        // once it has run; their labels are taken on trust.
        let refinement_run = |r: &str| {
            refines
                && r.strip_prefix('r')
                    .and_then(|t| t.split_once('.'))
                    .is_some_and(|(k, rest)| {
                        !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()) && !rest.is_empty()
                    })
        };
        for (i, e) in self.fit.exclude.iter().enumerate() {
            if !runs.contains(&e.run.as_str()) && !refinement_run(&e.run) {
                let shown: Vec<&str> = runs.iter().take(8).copied().collect();
                return Err(self.exclusion_error(
                    i,
                    format!(
                        "exclusion names run `{}`, which the design does not have",
                        e.run
                    ),
                    &format!(
                        "use a run label of the design ({}{})",
                        shown.join(", "),
                        if runs.len() > shown.len() {
                            ", …"
                        } else {
                            ""
                        }
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Locate an error in a sub-section that another module deserialises.
    pub fn sub_table_error(
        &self,
        path: &[&str],
        err: &dyn std::fmt::Display,
        fix: &str,
    ) -> StudyError {
        let loc = Locator::new(&self.display_name(), &self.text);
        let segs: Vec<Seg<'_>> = path.iter().map(|k| Seg::Key(k)).collect();
        loc.sub_table_error(&segs, err, fix)
    }
}

impl crate::util::source::Source for Study {
    fn name(&self) -> String {
        self.display_name()
    }
    fn located(&self, path: &[&str], message: &dyn std::fmt::Display, fix: &str) -> String {
        self.sub_table_error(path, message, fix).to_string()
    }
    fn located_entry(
        &self,
        array: &str,
        index: usize,
        key: &str,
        message: &str,
        fix: &str,
    ) -> String {
        let loc = Locator::new(&self.display_name(), &self.text);
        loc.error(
            &[Seg::Key(array), Seg::Index(index), Seg::Key(key)],
            message.to_string(),
            fix,
        )
        .to_string()
    }
    fn read_referenced(&self, rel: &str) -> Result<String, String> {
        Study::read_referenced(self, rel)
    }
    fn base_dir(&self) -> Result<PathBuf, String> {
        match self.origin {
            Origin::File(_) => Ok(self.resolve(".")),
            Origin::Embedded(_) => embedded::materialise()
                .map_err(|e| format!("cannot write the built-in scene presets: {e}")),
        }
    }
}

/// Text that goes into reports, charts and tables holds no control
/// character (in an SVG one makes invalid XML); only the study's
/// description, which is prose, may break lines.
fn printable(
    loc: &Locator<'_>,
    path: &[Seg<'_>],
    whose: &str,
    key: &str,
    text: Option<&str>,
) -> Result<(), StudyError> {
    let prose = key == "description";
    match text.and_then(|t| t.chars().find(|c| c.is_control() && !(prose && *c == '\n'))) {
        Some(c) => Err(loc.error(
            path,
            format!("{whose} {key} holds the control character {c:?}"),
            "use printable characters (titles, labels and units are written into charts and tables)",
        )),
        None => Ok(()),
    }
}

fn validate_factors(loc: &Locator<'_>, raw: &[FactorEntry]) -> Result<Vec<Factor>, StudyError> {
    if raw.is_empty() {
        return Err(loc.error(
            &[Seg::Key("factors")],
            "the study has no factors".into(),
            "add at least one [[factors]] table with name, low and high",
        ));
    }
    let mut out: Vec<Factor> = Vec::new();
    for (i, f) in raw.iter().enumerate() {
        let at = |key: &'static str| [Seg::Key("factors"), Seg::Index(i), Seg::Key(key)];
        if !is_identifier(&f.name) {
            return Err(loc.error(
                &at("name"),
                format!("factor name `{}` cannot be used in formulas", f.name),
                "use letters, digits and `_`, starting with a letter (for example `mu_s`)",
            ));
        }
        if out.iter().any(|o| o.name == f.name) {
            return Err(loc.error(
                &at("name"),
                format!("factor `{}` is defined twice", f.name),
                "give each factor its own name",
            ));
        }
        if !(f.low.is_finite() && f.high.is_finite()) {
            return Err(loc.error(
                &at("low"),
                format!("factor `{}`: bounds must be finite numbers", f.name),
                "give numbers for low and high",
            ));
        }
        if !(f.high - f.low).is_finite() || f.low.abs().max(f.high.abs()) > 1e300 {
            return Err(loc.error(
                &at("low"),
                format!(
                    "factor `{}`: the range {}–{} is too wide to code (its width overflows)",
                    f.name, f.low, f.high
                ),
                "give the range in units where it spans less than 1e300 (a DEM factor spans a few decades at most)",
            ));
        }
        let whose = format!("factor `{}`: its", f.name);
        printable(loc, &at("label"), &whose, "label", f.label.as_deref())?;
        printable(loc, &at("unit"), &whose, "unit", Some(&f.unit))?;
        if f.low >= f.high {
            return Err(loc.error(
                &at("low"),
                format!("factor `{}`: low ({}) must be below high ({})", f.name, f.low, f.high),
                "swap the bounds or widen the range; a factor held at one value belongs in [calibration.fixed] or the scene, not in [[factors]]",
            ));
        }
        if f.scale == Scale::Log10 && f.low <= 0.0 {
            return Err(loc.error(
                &at("low"),
                format!("factor `{}` is on a log10 scale but its low bound is {} (must be > 0)", f.name, f.low),
                "give positive bounds (e.g. Young's modulus 2.6e7 to 2.6e9 Pa) or use scale = \"linear\"",
            ));
        }
        if f.levels < 2 {
            return Err(loc.error(
                &at("levels"),
                format!(
                    "factor `{}` has {} level(s); a factor needs at least 2",
                    f.name, f.levels
                ),
                "set levels = 2 or more (3 for a quadratic model)",
            ));
        }
        if f.levels > 101 {
            return Err(loc.error(
                &at("levels"),
                format!(
                    "factor `{}`: {} levels is more than a design can use",
                    f.name, f.levels
                ),
                "use at most 101 levels",
            ));
        }
        out.push(Factor {
            name: f.name.clone(),
            label: f.label.clone().unwrap_or_else(|| f.name.clone()),
            unit: f.unit.clone(),
            low: f.low,
            high: f.high,
            levels: f.levels as usize,
            scale: f.scale,
        });
    }
    Ok(out)
}

fn kind_of(
    loc: &Locator<'_>,
    section: &'static str,
    t: &toml::Spanned<toml::Table>,
    kinds: &str,
) -> Result<String, StudyError> {
    match t.get_ref().get("kind") {
        Some(toml::Value::String(s)) => Ok(s.clone()),
        Some(_) => Err(loc.error(
            &[Seg::Key(section), Seg::Key("kind")],
            format!("[{section}] kind must be text"),
            &format!("use one of {kinds}"),
        )),
        None => Err(loc.error_at(
            Some(t.span()),
            format!("[{section}] has no `kind`"),
            &format!("add kind = one of {kinds}"),
        )),
    }
}

fn validate_simulator(
    loc: &Locator<'_>,
    t: &toml::Spanned<toml::Table>,
) -> Result<SimulatorSpec, StudyError> {
    let kind = kind_of(loc, "simulator", t, "\"replay\", \"dem\", \"external\"")?;
    match kind.as_str() {
        "replay" => {
            let r: ReplaySection = t
                .get_ref()
                .clone()
                .try_into()
                .map_err(|e: toml::de::Error| loc.sub_table_error(&[Seg::Key("simulator")], &e.message().to_string(), "a replay simulator takes kind, table, run_column and tolerance"))?;
            let tolerance = r.tolerance.unwrap_or(1e-6);
            if !(tolerance > 0.0 && tolerance < 0.5) {
                return Err(loc.error(&[Seg::Key("simulator"), Seg::Key("tolerance")], format!("tolerance {tolerance} must be between 0 and 0.5 (relative)"), "use a small relative tolerance such as 1e-6"));
            }
            Ok(SimulatorSpec::Replay {
                table: r.table,
                run_column: r.run_column,
                tolerance,
            })
        }
        "dem" | "external" => Ok(SimulatorSpec::Other {
            kind,
            table: t.get_ref().clone(),
        }),
        other => Err(loc.error(
            &[Seg::Key("simulator"), Seg::Key("kind")],
            format!("unknown simulator kind `{other}`"),
            "use kind = \"replay\" (recorded table), \"dem\" (repose's solver) or \"external\" (another program)",
        )),
    }
}

fn model_terms(
    loc: &Locator<'_>,
    path: &[Seg<'_>],
    formula: &str,
    names: &[String],
) -> Result<Vec<Term>, StudyError> {
    parse_formula(formula, names).map_err(|e| {
        // Point at the character inside the quoted formula.
        let span = loc.span(path, false).map(|s| {
            let start = s.start
                + 1
                + formula
                    .char_indices()
                    .nth(e.column - 1)
                    .map_or(0, |(b, _)| b);
            start..start + 1
        });
        loc.error_at(
            span,
            format!("in formula `{formula}`: {}", e.message),
            "write terms as `a + b + a:b + a^2` with the study's factor names",
        )
    })
}

fn default_terms(
    loc: &Locator<'_>,
    fit: &FitSection,
    k: usize,
    names: &[String],
) -> Result<(Vec<Term>, String), StudyError> {
    if let Some(f) = &fit.terms {
        return Ok((
            model_terms(loc, &[Seg::Key("fit"), Seg::Key("terms")], f, names)?,
            f.clone(),
        ));
    }
    let model = fit.model.as_deref().unwrap_or("quadratic");
    let terms = match model {
        "quadratic" => full_quadratic(k),
        "interaction" => interaction_model(k),
        "linear" => linear_model(k),
        other => {
            return Err(loc.error(
                &[Seg::Key("fit"), Seg::Key("model")],
                format!("unknown model `{other}`"),
                "use model = \"quadratic\", \"interaction\" or \"linear\", or give terms = \"...\"",
            ));
        }
    };
    Ok((terms, model.to_string()))
}

fn validate_responses(
    loc: &Locator<'_>,
    raw: &StudyFile,
    names: &[String],
) -> Result<Vec<ResponseSpec>, StudyError> {
    if raw.responses.is_empty() {
        return Err(loc.error(
            &[Seg::Key("responses")],
            "the study has no responses".into(),
            "add [[responses]] tables, e.g. name = \"aor_deg\"",
        ));
    }
    let (default, default_formula) = default_terms(loc, &raw.fit, names.len(), names)?;
    let mut out: Vec<ResponseSpec> = Vec::new();
    for (i, r) in raw.responses.iter().enumerate() {
        let at = |key: &'static str| [Seg::Key("responses"), Seg::Index(i), Seg::Key(key)];
        if !is_identifier(&r.name) {
            return Err(loc.error(
                &at("name"),
                format!("response name `{}` is not a plain name", r.name),
                "use letters, digits and `_` (it names files)",
            ));
        }
        if out.iter().any(|o| o.name == r.name) || names.contains(&r.name) {
            return Err(loc.error(
                &at("name"),
                format!("`{}` is already the name of a response or factor", r.name),
                "give each response its own name",
            ));
        }
        let whose = format!("response `{}`: its", r.name);
        printable(loc, &at("label"), &whose, "label", r.label.as_deref())?;
        printable(loc, &at("unit"), &whose, "unit", Some(&r.unit))?;
        if let TransformChoice::BoxCox { lambda: Some(l) } = r.transform
            && !(-5.0..=5.0).contains(&l)
        {
            return Err(loc.error(
                &at("transform"),
                format!("Box-Cox lambda {l} is outside -5..5"),
                "use a lambda between -3 and 3, or leave it out to estimate it",
            ));
        }
        let (terms, formula) = match &r.terms {
            Some(f) => (model_terms(loc, &at("terms"), f, names)?, f.clone()),
            None => (default.clone(), default_formula.clone()),
        };
        out.push(ResponseSpec {
            name: r.name.clone(),
            label: r.label.clone().unwrap_or_else(|| r.name.clone()),
            unit: r.unit.clone(),
            transform: r.transform,
            terms,
            formula,
        });
    }
    Ok(out)
}

fn validate_fit(
    loc: &Locator<'_>,
    fit: &FitSection,
    responses: &[ResponseSpec],
) -> Result<FitSpec, StudyError> {
    let alpha = fit.alpha.unwrap_or(0.05);
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(loc.error(
            &[Seg::Key("fit"), Seg::Key("alpha")],
            format!("alpha = {alpha} must lie between 0 and 1"),
            "use a p-value threshold such as 0.05",
        ));
    }
    let bootstrap = match &fit.bootstrap {
        None | Some(BootstrapEntry::Switch(true)) => Some(BootstrapSpec::default()),
        Some(BootstrapEntry::Switch(false)) => None,
        Some(BootstrapEntry::Settings(s)) => {
            if s.resamples > MAX_RESAMPLES {
                return Err(loc.error(
                    &[Seg::Key("fit"), Seg::Key("bootstrap")],
                    format!(
                        "{} bootstrap resamples are more than the {MAX_RESAMPLES} a fit may draw",
                        s.resamples
                    ),
                    "use resamples = 2000 (percentile intervals settle by then)",
                ));
            }
            if s.resamples < 50 {
                return Err(loc.error(
                    &[Seg::Key("fit"), Seg::Key("bootstrap")],
                    format!(
                        "{} bootstrap resamples are too few for percentile intervals",
                        s.resamples
                    ),
                    "use resamples = 1000 or more (2000 is the default)",
                ));
            }
            if !(s.level > 0.5 && s.level < 1.0) {
                return Err(loc.error(
                    &[Seg::Key("fit"), Seg::Key("bootstrap")],
                    format!("confidence level {} must lie between 0.5 and 1", s.level),
                    "use level = 0.95",
                ));
            }
            Some(s.clone())
        }
    };
    let mut exclude = Vec::new();
    for (i, e) in fit.exclude.iter().enumerate() {
        if !responses.iter().any(|r| r.name == e.response) {
            return Err(loc.error(
                &[
                    Seg::Key("fit"),
                    Seg::Key("exclude"),
                    Seg::Index(i),
                    Seg::Key("response"),
                ],
                format!(
                    "exclusion names response `{}`, which the study does not have",
                    e.response
                ),
                &format!(
                    "use one of: {}",
                    responses
                        .iter()
                        .map(|r| r.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        if e.reason.trim().is_empty() {
            return Err(loc.error(
                &[
                    Seg::Key("fit"),
                    Seg::Key("exclude"),
                    Seg::Index(i),
                    Seg::Key("reason"),
                ],
                "an exclusion needs a reason".into(),
                "say why the run is left out; the report repeats it",
            ));
        }
        exclude.push(Exclusion {
            response: e.response.clone(),
            run: e.run.clone(),
            reason: e.reason.clone(),
        });
    }
    Ok(FitSpec {
        select: fit.select.unwrap_or(true),
        alpha,
        bootstrap,
        exclude,
    })
}

/// Inversion starts a study may ask for.
pub const MAX_STARTS: usize = 100_000;
/// Confirming runs a study may ask for.
pub const MAX_CONFIRM_RUNS: usize = 1_000;
/// Simulator runs (and rounds, points per round) a refinement may take.
pub const MAX_REFINE_BUDGET: usize = 100_000;
/// Candidate levels per free factor in a trust region.
pub const MAX_REFINE_LEVELS: usize = 101;

fn validate_calibration(
    loc: &Locator<'_>,
    c: &CalibrationSection,
    study: &Study,
) -> Result<CalibrationSpec, StudyError> {
    let fixed = calibration_fixed(loc, c, study)?;
    let targets = calibration_targets(loc, c, study)?;
    if fixed.len() == study.factors.len() {
        return Err(loc.error(
            &[Seg::Key("calibration"), Seg::Key("fixed")],
            "every factor is fixed: nothing is left to calibrate".into(),
            "free at least one factor",
        ));
    }
    let desirability = match c.objective.as_deref() {
        None | Some("least_squares") => false,
        Some("desirability") => true,
        Some(o) => {
            return Err(loc.error(
                &[Seg::Key("calibration"), Seg::Key("objective")],
                format!("unknown objective `{o}`"),
                "use \"least_squares\" or \"desirability\"",
            ));
        }
    };
    for (key, value, max) in [
        ("starts", c.starts, MAX_STARTS),
        ("confirm_runs", c.confirm_runs, MAX_CONFIRM_RUNS),
    ] {
        if let Some(v) = value
            && (v == 0 || v > max)
        {
            return Err(loc.error(
                &[Seg::Key("calibration"), Seg::Key(key)],
                format!("{key} = {v} is outside 1 to {max}"),
                &format!("use a count from 1 to {max}"),
            ));
        }
    }
    let refine = match &c.refine {
        None => None,
        Some(v) => Some(calibration_refine(loc, v, study)?),
    };
    let reference = match &c.reference {
        None => None,
        Some(r) => Some(calibration_reference(loc, r, study)?),
    };
    Ok(CalibrationSpec {
        fixed,
        targets,
        starts: c.starts.unwrap_or(64).max(1),
        confirm_runs: c.confirm_runs,
        desirability,
        refine,
        reference,
    })
}

/// `[calibration.reference]`: a source, values of the study's factors, and
/// positive counts and hours.
fn calibration_reference(
    loc: &Locator<'_>,
    r: &schema::ReferenceEntry,
    study: &Study,
) -> Result<crate::calibrate::reference::Reference, StudyError> {
    let at = |k: &'static str| [Seg::Key("calibration"), Seg::Key("reference"), Seg::Key(k)];
    if r.source.trim().is_empty() {
        return Err(loc.error(
            &at("source"),
            "the reference has no source".into(),
            "say where the reference calibration comes from (paper, table, program)",
        ));
    }
    let mut values = Vec::new();
    for (name, v) in &r.values {
        let at = [
            Seg::Key("calibration"),
            Seg::Key("reference"),
            Seg::Key("values"),
            Seg::Key(name.as_str()),
        ];
        if study.factor_index(name).is_none() {
            return Err(loc.error(
                &at,
                format!("reference value `{name}` is not a factor of the study"),
                &format!("use one of: {}", study.factor_names().join(", ")),
            ));
        }
        let value = match v {
            toml::Value::Float(f) if f.is_finite() => *f,
            toml::Value::Integer(n) => *n as f64,
            _ => {
                return Err(loc.error(
                    &at,
                    format!("reference value of `{name}` must be a finite number"),
                    "write the published value as a number, without quotes",
                ));
            }
        };
        values.push((name.clone(), value));
    }
    // In the study's factor order, as the report lists them.
    values.sort_by_key(|(n, _)| study.factor_index(n));
    if let Some(h) = r.wall_hours
        && !(h > 0.0 && h.is_finite())
    {
        return Err(loc.error(
            &at("wall_hours"),
            format!("wall_hours = {h} must be a positive number"),
            "give the reference's wall time in hours",
        ));
    }
    for (key, n) in [("runs", r.runs), ("cpus", r.cpus)] {
        if n == Some(0) {
            return Err(loc.error(
                &at(key),
                format!("{key} = 0"),
                "give a count of at least 1, or leave it out",
            ));
        }
    }
    Ok(crate::calibrate::reference::Reference {
        source: r.source.clone(),
        values,
        runs: r.runs,
        wall_hours: r.wall_hours,
        cpus: r.cpus,
    })
}

/// `[calibration] fixed`: factors of the study, held at numbers inside
/// their design ranges.
fn calibration_fixed(
    loc: &Locator<'_>,
    c: &CalibrationSection,
    study: &Study,
) -> Result<Vec<(usize, f64)>, StudyError> {
    let mut fixed = Vec::new();
    for (name, v) in &c.fixed {
        let at = [
            Seg::Key("calibration"),
            Seg::Key("fixed"),
            Seg::Key(name.as_str()),
        ];
        let Some(i) = study.factor_index(name) else {
            return Err(loc.error(
                &at,
                format!("fixed factor `{name}` is not a factor of the study"),
                &format!("use one of: {}", study.factor_names().join(", ")),
            ));
        };
        let value = match v {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(n) => *n as f64,
            _ => {
                return Err(loc.error(
                    &at,
                    format!("fixed value of `{name}` must be a number"),
                    "write the value without quotes",
                ));
            }
        };
        let f = &study.factors[i];
        if !value.is_finite() {
            return Err(loc.error(
                &at,
                format!("fixed value of `{name}` is {value}"),
                "give a finite number inside the factor's range",
            ));
        }
        if value < f.low.min(f.high) || value > f.high.max(f.low) {
            return Err(loc.error(
                &at,
                format!(
                    "fixed `{name}` = {value} lies outside the design range {} to {}",
                    f.low, f.high
                ),
                "the models only hold inside the designed range: pick a value within it",
            ));
        }
        fixed.push((i, value));
    }
    Ok(fixed)
}

/// `[[calibration.targets]]`: at least one, each a response of the study
/// with a finite value, a positive weight and tolerance.
fn calibration_targets(
    loc: &Locator<'_>,
    c: &CalibrationSection,
    study: &Study,
) -> Result<Vec<Target>, StudyError> {
    if c.targets.is_empty() {
        return Err(loc.error(
            &[Seg::Key("calibration")],
            "calibration has no targets".into(),
            "add [[calibration.targets]] with response and value",
        ));
    }
    let mut targets = Vec::new();
    for (i, t) in c.targets.iter().enumerate() {
        let at = |k: &'static str| {
            [
                Seg::Key("calibration"),
                Seg::Key("targets"),
                Seg::Index(i),
                Seg::Key(k),
            ]
        };
        if study.response(&t.response).is_none() {
            return Err(loc.error(
                &at("response"),
                format!(
                    "target response `{}` is not a response of the study",
                    t.response
                ),
                &format!(
                    "use one of: {}",
                    study
                        .responses
                        .iter()
                        .map(|r| r.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        if !t.value.is_finite() {
            return Err(loc.error(
                &at("value"),
                format!("target value {} is not a finite number", t.value),
                "give the laboratory's measured value",
            ));
        }
        let weight = t.weight.unwrap_or(1.0);
        if !(weight > 0.0 && weight.is_finite()) {
            return Err(loc.error(
                &at("weight"),
                format!("weight {weight} must be positive"),
                "use a positive weight (1 by default)",
            ));
        }
        if let Some(tol) = t.tolerance
            && !(tol > 0.0 && tol.is_finite())
        {
            return Err(loc.error(
                &at("tolerance"),
                format!("tolerance {tol} must be positive"),
                "give the deviation that counts as one unit, in the response's units",
            ));
        }
        targets.push(Target {
            response: t.response.clone(),
            value: t.value,
            weight,
            tolerance: t.tolerance,
        });
    }
    Ok(targets)
}

/// `[calibration] refine`: its keys, factors named in its tolerances and
/// counts inside their bounds.
fn calibration_refine(
    loc: &Locator<'_>,
    v: &toml::Value,
    study: &Study,
) -> Result<crate::calibrate::refine::RefineSpec, StudyError> {
    let at = [Seg::Key("calibration"), Seg::Key("refine")];
    let spec: crate::calibrate::refine::RefineSpec =
        v.clone().try_into().map_err(|e: toml::de::Error| {
            loc.error(
                &at,
                format!("refine: {}", e.message()),
                "refine takes budget, rounds, add, tolerance = { factor = width }, margin, min_width, levels, replicates, local",
            )
        })?;
    for name in spec.tolerance.keys() {
        if study.factor_index(name).is_none() {
            return Err(loc.error(
                &at,
                format!("refine tolerance names `{name}`, which is not a factor of the study"),
                &format!("use one of: {}", study.factor_names().join(", ")),
            ));
        }
    }
    if spec.budget > MAX_REFINE_BUDGET
        || spec.rounds > MAX_REFINE_BUDGET
        || spec.add > MAX_REFINE_BUDGET
        || spec.replicates > MAX_REFINE_BUDGET
        || spec.levels > MAX_REFINE_LEVELS
    {
        return Err(loc.error(
            &at,
            format!(
                "refine counts are bounded: budget, rounds, add and replicates at most {MAX_REFINE_BUDGET}, levels at most {MAX_REFINE_LEVELS}"
            ),
            "lower the offending count",
        ));
    }
    if spec
        .tolerance
        .values()
        .any(|t| t.is_nan() || *t <= 0.0 || t.is_infinite())
    {
        return Err(loc.error(
            &at,
            "every refine tolerance must be a positive finite width".into(),
            "give each factor's interval width in its natural units",
        ));
    }
    if spec.budget == 0
        || spec.levels < 2
        || spec.margin.is_nan()
        || spec.margin < 0.0
        || spec.min_width.is_nan()
        || spec.min_width <= 0.0
    {
        return Err(loc.error(
            &at,
            "refine needs budget ≥ 1, levels ≥ 2, margin ≥ 0 and min_width > 0".into(),
            "fix the offending value (defaults: budget 60, levels 7, margin 0.1, min_width 0.3)",
        ));
    }
    Ok(spec)
}

/// A sampled design must be able to fit the study's model: more runs than
/// terms (n = p leaves no residual, so no test, interval or selection).
/// Tables are taken as they are (a campaign of reference runs has no model).
fn check_design_size(loc: &Locator<'_>, study: &Study) -> Result<(), StudyError> {
    let DesignSpec::Sampler(spec) = &study.design else {
        return Ok(());
    };
    let n = match spec {
        crate::design::SamplerSpec::LatinHypercube {
            n, center_points, ..
        } => n + center_points.unwrap_or(0),
        crate::design::SamplerSpec::DOptimal { n, .. } => *n,
        crate::design::SamplerSpec::FullFactorial { .. } => return Ok(()),
    };
    let p = study.design_terms().len();
    if n <= p {
        return Err(loc.error(
            &[Seg::Key("design"), Seg::Key("n")],
            format!("n = {n} runs cannot fit the study's model of {p} terms"),
            &format!(
                "use n ≥ {} (the terms plus a few runs for the residual), or a smaller model ([fit] model or terms)",
                p + 3
            ),
        ));
    }
    Ok(())
}

/// Runs a sampled design may have (centre points included): a campaign
/// of more DEM runs than this is a mistake, and an allocation for one
/// could abort the process.
pub const MAX_DESIGN_RUNS: usize = 100_000;
/// Optimiser iterations and random starts a sampler may take.
pub const MAX_SAMPLER_EFFORT: usize = 100_000;
/// Bootstrap resamples a fit (or an uncertainty stage) may draw.
pub const MAX_RESAMPLES: usize = 100_000;

/// Every count of a sampler bounded, at its key.
fn check_sampler_bounds(
    loc: &Locator<'_>,
    spec: &crate::design::SamplerSpec,
) -> Result<(), StudyError> {
    use crate::design::SamplerSpec::*;
    let counts: Vec<(&str, Option<usize>, usize)> = match spec {
        FullFactorial { center_points } => vec![("center_points", *center_points, MAX_DESIGN_RUNS)],
        LatinHypercube {
            n,
            iterations,
            starts,
            center_points,
            ..
        } => vec![
            ("n", Some(*n), MAX_DESIGN_RUNS),
            ("center_points", *center_points, MAX_DESIGN_RUNS),
            ("iterations", *iterations, MAX_SAMPLER_EFFORT),
            ("starts", *starts, MAX_SAMPLER_EFFORT),
        ],
        DOptimal {
            n,
            starts,
            center_points,
            ..
        } => vec![
            ("n", Some(*n), MAX_DESIGN_RUNS),
            ("starts", *starts, MAX_SAMPLER_EFFORT),
            ("center_points", *center_points, MAX_DESIGN_RUNS),
        ],
    };
    for (key, v, max) in counts {
        if let Some(v) = v
            && v > max
        {
            return Err(loc.error(
                &[Seg::Key("design"), Seg::Key(key)],
                format!("{key} = {v} is more than the {max} a design may ask for"),
                &format!("use {key} of at most {max}"),
            ));
        }
    }
    Ok(())
}

fn validate_design(
    loc: &Locator<'_>,
    t: &toml::Spanned<toml::Table>,
    study: &Study,
) -> Result<DesignSpec, StudyError> {
    let kind = kind_of(
        loc,
        "design",
        t,
        "\"table\", \"full_factorial\", \"latin_hypercube\", \"d_optimal\"",
    )?;
    if kind != "table" {
        let spec: crate::design::SamplerSpec = t.get_ref().clone().try_into().map_err(|e: toml::de::Error| {
            loc.sub_table_error(
                &[Seg::Key("design")],
                &e.message().to_string(),
                "kinds: \"table\", \"full_factorial\", \"latin_hypercube\" (n), \"d_optimal\" (n, starts, candidates, keep, center_points, exclude); see the book's design chapter",
            )
        })?;
        check_sampler_bounds(loc, &spec)?;
        return Ok(DesignSpec::Sampler(spec));
    }
    let d: TableDesignSection = t
        .get_ref()
        .clone()
        .try_into()
        .map_err(|e: toml::de::Error| {
            loc.sub_table_error(
                &[Seg::Key("design")],
                &e.message().to_string(),
                "a table design takes kind, table (a CSV), run_column and points",
            )
        })?;
    let k = study.factors.len();
    match (&d.table, &d.points) {
        (Some(_), Some(_)) | (None, None) => Err(loc.error_at(
            Some(t.span()),
            "a table design needs exactly one of `table` (a CSV file) or `points` (inline runs)"
                .into(),
            "keep one of the two keys",
        )),
        (None, Some(points)) => {
            for (i, p) in points.iter().enumerate() {
                if p.len() != k {
                    return Err(loc.error(
                        &[Seg::Key("design"), Seg::Key("points"), Seg::Index(i)],
                        format!("run {} has {} values for {} factors", i + 1, p.len(), k),
                        &format!(
                            "give one value per factor, in the order {}",
                            study.factor_names().join(", ")
                        ),
                    ));
                }
            }
            let runs: Vec<String> = (1..=points.len()).map(|i| i.to_string()).collect();
            crate::design::table::check_design_rows(&runs, points, &study.factors).map_err(
                |(i, msg, fix)| {
                    loc.error(
                        &[Seg::Key("design"), Seg::Key("points"), Seg::Index(i)],
                        msg,
                        &fix,
                    )
                },
            )?;
            Ok(DesignSpec::Table {
                runs,
                points: points.clone(),
            })
        }
        (Some(table), None) => {
            let text = study.read_referenced(table).map_err(|e| {
                loc.error(
                    &[Seg::Key("design"), Seg::Key("table")],
                    e,
                    "give the CSV's path relative to the study file",
                )
            })?;
            let (runs, points) = crate::design::table::read_design_table(
                &text,
                &study.factors,
                d.run_column.as_deref(),
            )
            .map_err(|e| {
                loc.error(
                    &[Seg::Key("design"), Seg::Key("table")],
                    format!("{table}: {e}"),
                    "the design table needs one column per factor, named as the factors",
                )
            })?;
            crate::design::table::check_design_rows(&runs, &points, &study.factors).map_err(
                |(i, msg, fix)| {
                    loc.error(
                        &[Seg::Key("design"), Seg::Key("table")],
                        format!("{table}, line {}: {msg}", i + 2),
                        &fix,
                    )
                },
            )?;
            Ok(DesignSpec::Table { runs, points })
        }
    }
}

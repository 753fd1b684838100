//! The study file: schema, loading, validation with located errors.
//!
//! [`Study::load`] reads a TOML file, checks every value a later stage
//! relies on, and returns typed settings; any problem is a [`StudyError`]
//! naming the file, line and column and saying how to fix it.

mod calibration;
mod design;
pub mod embedded;
mod factors;
mod fit;
pub mod locate;
pub mod matching;
mod responses;
pub mod schema;
mod simulator;

use std::path::{Path, PathBuf};

pub use crate::factor::{Factor, Scale};
pub use locate::StudyError;

use crate::fit::terms::{Term, full_quadratic, interaction_model, linear_model, parse_formula};
use crate::fit::{BootstrapSpec, TransformChoice};
use locate::{Locator, Seg};
use schema::*;

use calibration::validate_calibration;
use design::{check_design_size, validate_design};
use factors::validate_factors;
use fit::validate_fit;
use responses::validate_responses;
use simulator::validate_simulator;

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
    /// A scene matched to a recorded campaign (`[match]`).
    pub matching: Option<matching::MatchSpec>,
}

fn is_identifier(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

impl Study {
    /// The study's `[scene]` as settings, presets resolved against the
    /// study's folder (or the built-in presets of the embedded study).
    pub fn scene_settings(&self) -> Result<crate::scene::SceneSettings, String> {
        let base = crate::util::source::Source::base_dir(self)?;
        crate::scene::SceneSettings::from_table(&self.scene.clone().unwrap_or_default(), &base)
    }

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
        let text = crate::util::input::read_text(path).map_err(|e| {
            let (line, column) = e.location().unwrap_or((0, 0));
            StudyError {
                file: path.display().to_string(),
                line,
                column,
                message: format!("cannot read the study file: {e}"),
                fix: format!("{}; `repose check STUDY.toml` validates a file", e.fix()),
            }
        })?;
        Self::from_text(&text, Origin::File(path.to_path_buf()))
    }

    /// Read a file the study names (a table), relative to the study file.
    pub fn read_referenced(&self, rel: &str) -> Result<String, String> {
        match &self.origin {
            Origin::File(p) => {
                let base = p.parent().unwrap_or(Path::new("."));
                let full = base.join(rel);
                crate::util::input::read_text(&full).map_err(|e| {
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
            matching: None,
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
        // The name is a folder's (out/<name>) and a prefix of files and
        // batch jobs: most file systems take at most 255 bytes a name.
        if study.name.len() > MAX_STUDY_NAME {
            return Err(loc.error(
                &[Seg::Key("study"), Seg::Key("name")],
                format!(
                    "study name is {} bytes long, more than the {MAX_STUDY_NAME} a file name may take here",
                    study.name.len()
                ),
                &format!("use a name of at most {MAX_STUDY_NAME} characters; the description can say more"),
            ));
        }
        study.factors = validate_factors(&loc, &raw.factors)?;
        let names = study.factor_names();
        study.simulator = validate_simulator(&loc, &raw.simulator)?;
        match &raw.matching {
            Some(m) => {
                let spec = matching::validate_match(&loc, m, &study)?;
                study.responses = matching::derived_responses(&loc, &raw, &spec, &names)?;
                study.matching = Some(spec);
            }
            None => study.responses = validate_responses(&loc, &raw, &names)?,
        }
        study.fit = validate_fit(&loc, &raw.fit, &study.responses)?;
        study.calibration = match (&raw.calibration, &study.matching) {
            (Some(c), None) => Some(validate_calibration(&loc, c, &study, None)?),
            (None, None) => None,
            // A match is a calibration of the scene against the recorded
            // runs: its targets are theirs.
            (c, Some(m)) => {
                let c = c.clone().unwrap_or_default();
                Some(validate_calibration(&loc, &c, &study, Some(m.targets()))?)
            }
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

/// The `kind` of a `[section]` table, or an error naming the kinds.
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

/// Runs a sampled design may have (centre points included): a campaign
/// of more DEM runs than this is a mistake, and an allocation for one
/// could abort the process.
pub const MAX_DESIGN_RUNS: usize = 100_000;
/// The longest study name: it names the output folder and prefixes the
/// files in it (`<name>.toml`, a batch job's name), within the 255 bytes
/// most file systems give a name.
pub const MAX_STUDY_NAME: usize = 200;
/// Optimiser iterations and random starts a sampler may take.
pub const MAX_SAMPLER_EFFORT: usize = 100_000;
/// Bootstrap resamples a fit (or an uncertainty stage) may draw.
pub const MAX_RESAMPLES: usize = 100_000;
/// Inversion starts a study may ask for.
pub const MAX_STARTS: usize = 100_000;
/// Confirming runs a study may ask for.
pub const MAX_CONFIRM_RUNS: usize = 1_000;
/// Simulator runs (and rounds, points per round) a refinement may take.
pub const MAX_REFINE_BUDGET: usize = 100_000;
/// Candidate levels per free factor in a trust region.
pub const MAX_REFINE_LEVELS: usize = 101;

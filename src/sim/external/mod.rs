//! The external simulator: another program (LIGGGHTS, a script, any DEM
//! code) run once per design point.
//!
//! Configured by the study's `[simulator] kind = "external"` table: an input
//! template whose named placeholders (`{{mu_s}}`, `{{seed}}`, `{{run_dir}}`,
//! constants, and for the LIGGGHTS scene `{{scene.*}}`) are filled in per
//! run, optional LIGGGHTS-style `-var NAME VALUE` arguments, the command, a
//! time limit (the process group is killed on time-out), and how to read the
//! responses (`[simulator.output]`: a CSV or key = value file, patterns over
//! a log, or LIGGGHTS dumps measured by repose's own measurement code).
//! Each run has its own folder (`Store::work_dir`), emptied before the run so
//! no stale output can pass for a new one. A non-zero exit, a time-out or a
//! missing output is a failed run with the reason and the tail of the log.

pub mod liggghts;
pub mod output;
pub mod process;
pub mod template;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Deserialize;

use super::{RunRequest, RunResult, Setup, Simulator, Status};
use process::Exit;

/// Lines of the program's log quoted in a failure.
const TAIL_LINES: usize = 15;

/// `[simulator] kind = "external"` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExternalSection {
    pub kind: String,
    /// Program and arguments; placeholders allowed (`{{input}}` is the
    /// filled-in template's path).
    pub command: Vec<String>,
    /// Input template, relative to the study file.
    pub template: Option<String>,
    /// Name of the filled-in input in the run folder (default: the
    /// template's file name).
    pub input: Option<String>,
    /// Append `-var NAME VALUE` for every factor, `seed` and constant
    /// (LIGGGHTS/LAMMPS command-line variables).
    #[serde(default)]
    pub var_args: bool,
    /// Wall-clock limit of one run, s (default 3600).
    pub time_limit_s: Option<f64>,
    /// The program's own log in the run folder, quoted when a run fails
    /// (default: its captured standard output and error).
    pub log: Option<String>,
    /// Does the program's result depend on the seed (default true)?
    pub stochastic: Option<bool>,
    /// May several runs go at once (default true; false for an MPI program
    /// that uses every core)?
    pub parallel_runs: Option<bool>,
    /// Extra environment variables of the program.
    #[serde(default)]
    pub env: BTreeMap<String, String>,
    /// Extra placeholder values (numbers or text).
    #[serde(default)]
    pub constants: BTreeMap<String, toml::Value>,
    pub output: OutputSection,
}

/// `[simulator.output]`: where the responses come from.
#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum OutputSection {
    /// A CSV the program writes: a header naming responses, the last row.
    Csv { file: String },
    /// `name = value` lines the program writes.
    KeyValue { file: String },
    /// One pattern per response over a log (`"AOR = {}"`), default the
    /// captured output.
    LogPatterns {
        file: Option<String>,
        patterns: BTreeMap<String, String>,
    },
    /// LIGGGHTS dumps of the angle-of-repose scene, measured by repose
    /// (`liggghts.rs`); needs the study's `[scene]`.
    LiggghtsDump(liggghts::DumpOutput),
}

/// The captured standard output and error of a run.
pub const OUTPUT_LOG: &str = "output.log";

/// The longest time limit a run may be given: a year (a longer one is a
/// typing error, and past about 1.8e19 s no `Duration` holds it).
pub const MAX_TIME_LIMIT_S: f64 = 3.2e7;

/// Is `name` a plain file name, one that stays in the run folder? Not
/// empty, no folder separator, not `.` or `..`, so not absolute either.
pub fn plain_file_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("is empty".into());
    }
    if name.contains('/') || name.contains('\\') {
        return Err("has a folder separator in it".into());
    }
    if name == "." || name == ".." {
        return Err("names a folder, not a file".into());
    }
    if name.chars().any(char::is_control) {
        return Err("holds a control character".into());
    }
    Ok(())
}

/// The input, the output files and the log are files of the run folder:
/// a name that leaves it (`../x`, `/tmp/x`) would have every parallel run
/// write one outside file, take an output from before the run for each
/// run's result, or quote an unrelated file into the records.
fn check_run_folder_names(setup: &Setup<'_>, sec: &ExternalSection) -> Result<(), String> {
    let mut names: Vec<(Vec<&str>, &str)> = Vec::new();
    if let Some(i) = &sec.input {
        names.push((vec!["simulator", "input"], i));
    }
    if let Some(l) = &sec.log {
        names.push((vec!["simulator", "log"], l));
    }
    match &sec.output {
        OutputSection::Csv { file } | OutputSection::KeyValue { file } => {
            names.push((vec!["simulator", "output", "file"], file));
        }
        OutputSection::LogPatterns { file, .. } => {
            if let Some(f) = file {
                names.push((vec!["simulator", "output", "file"], f));
            }
        }
        OutputSection::LiggghtsDump(d) => {
            names.push((
                vec!["simulator", "output", "porosity_dump"],
                &d.porosity_dump,
            ));
            names.push((vec!["simulator", "output", "heap_dump"], &d.heap_dump));
            names.push((vec!["simulator", "output", "flow_file"], &d.flow_file));
        }
    }
    for (path, name) in names {
        if let Err(why) = plain_file_name(name) {
            let key = path[1..].join(".");
            return Err(setup.source.located(
                &path,
                &format!("{key} = \"{name}\" {why}: it must name a file in the run folder"),
                "give a plain file name such as \"out.txt\"; the program runs in its own run folder, which {{run_dir}} names",
            ));
        }
    }
    Ok(())
}

/// The external-program simulator.
pub struct External {
    program: String,
    args: Vec<String>,
    template: Option<(String, String)>,
    var_args: bool,
    time_limit: Duration,
    log: Option<String>,
    stochastic: bool,
    parallel: bool,
    env: Vec<(String, String)>,
    constants: BTreeMap<String, String>,
    output: OutputSection,
    scene: Option<liggghts::SceneContext>,
    factor_names: Vec<String>,
    describe: String,
}

fn constant_text(v: &toml::Value) -> Result<String, String> {
    match v {
        toml::Value::Float(f) => Ok(template::number(*f)),
        toml::Value::Integer(i) => Ok(i.to_string()),
        toml::Value::String(s) => Ok(s.clone()),
        toml::Value::Boolean(b) => Ok(if *b { "1" } else { "0" }.into()),
        other => Err(format!(
            "a constant must be a number, text or true/false, not {}",
            other.type_str()
        )),
    }
}

/// The built-in placeholders (besides factors and constants).
pub const BUILTINS: &[&str] = &["seed", "seed_prime", "run_dir", "index", "run", "input"];

impl External {
    /// Build from a `[simulator] kind = "external"` table.
    pub fn from_setup(setup: &Setup<'_>) -> Result<External, crate::sim::SimError> {
        Self::build(setup).map_err(crate::sim::SimError::Setup)
    }

    /// [`Self::from_setup`], its messages located in the study by `setup`.
    fn build(setup: &Setup<'_>) -> Result<External, String> {
        let at = |e: &dyn std::fmt::Display, key: &str, fix: &str| -> String {
            let mut path = vec!["simulator"];
            if !key.is_empty() {
                path.push(key);
            }
            setup.source.located(&path, e, fix)
        };
        let sec: ExternalSection = toml::Value::Table(setup.table.clone()).try_into().map_err(
            |e: toml::de::Error| {
                at(
                    &e,
                    "",
                    "see the external simulator's keys: command, template, input, var_args, time_limit_s, log, stochastic, parallel_runs, env, constants, [simulator.output]",
                )
            },
        )?;
        if sec.command.is_empty() || sec.command[0].trim().is_empty() {
            return Err(at(
                &"`command` is empty",
                "command",
                "give the program and its arguments, e.g. command = [\"liggghts\", \"-in\", \"{{input}}\"]",
            ));
        }
        let limit = sec.time_limit_s.unwrap_or(3600.0);
        // A limit beyond what a `Duration` holds (about 1.8e19 s) would
        // panic when made into one; no run is meant to take centuries.
        let time_limit = match Duration::try_from_secs_f64(limit) {
            Ok(d) if limit > 0.0 && limit <= MAX_TIME_LIMIT_S => d,
            _ => {
                return Err(at(
                    &format!(
                        "time_limit_s = {limit} must be a positive number of seconds, at most {MAX_TIME_LIMIT_S:e}"
                    ),
                    "time_limit_s",
                    "give the longest a run may take, in seconds",
                ));
            }
        };
        check_run_folder_names(setup, &sec)?;
        let mut constants = BTreeMap::new();
        for (k, v) in &sec.constants {
            let text = constant_text(v).map_err(|e| {
                at(
                    &format!("constants.{k}: {e}"),
                    "constants",
                    "use a number or a quoted text",
                )
            })?;
            if setup.factors.iter().any(|f| &f.name == k) || BUILTINS.contains(&k.as_str()) {
                return Err(at(
                    &format!("constant `{k}` has the name of a factor or built-in placeholder"),
                    "constants",
                    "rename the constant",
                ));
            }
            constants.insert(k.clone(), text);
        }
        let template = match &sec.template {
            None => None,
            Some(rel) => {
                let text = setup.source.read_referenced(rel)?;
                let name = sec.input.clone().unwrap_or_else(|| {
                    Path::new(rel)
                        .file_name()
                        .map_or_else(|| "input".to_string(), |n| n.to_string_lossy().into())
                });
                Some((name, text))
            }
        };
        if template.is_none() && sec.input.is_some() {
            return Err(at(
                &"`input` names the filled-in template, but there is no `template`",
                "input",
                "add template = \"FILE\" or remove input",
            ));
        }
        let scene = match &sec.output {
            OutputSection::LiggghtsDump(_) => Some(liggghts::SceneContext::from_setup(
                setup,
                template.as_ref().map(|(_, text)| text.as_str()),
            )?),
            _ => None,
        };
        if let OutputSection::LogPatterns { patterns, .. } = &sec.output {
            for (r, p) in patterns {
                output::check_pattern(p).map_err(|e| {
                    at(
                        &format!("output.patterns.{r}: {e}"),
                        "output",
                        "write the number's place as {}",
                    )
                })?;
            }
        }
        let factor_names = setup.factor_names();
        let known = |n: &str| {
            factor_names.iter().any(|f| f == n)
                || BUILTINS.contains(&n)
                || constants.contains_key(n)
                || (scene.is_some() && liggghts::SCENE_KEYS.contains(&n))
        };
        if let Some((_, text)) = &template {
            let bad = template::unknown(text, known).map_err(|e| {
                at(
                    &format!("template {}: {e}", sec.template.as_deref().unwrap_or("")),
                    "template",
                    "correct the template",
                )
            })?;
            if !bad.is_empty() {
                return Err(at(
                    &format!(
                        "template {} uses placeholders without a value: {}",
                        sec.template.as_deref().unwrap_or(""),
                        bad.iter()
                            .map(|b| format!("{{{{{b}}}}}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                    "template",
                    &format!(
                        "use a factor ({}), a built-in ({}), a [simulator.constants] entry{}",
                        factor_names.join(", "),
                        BUILTINS.join(", "),
                        if scene.is_some() {
                            " or a scene.* value"
                        } else {
                            ""
                        }
                    ),
                ));
            }
        }
        for a in &sec.command {
            let bad = template::unknown(a, known)
                .map_err(|e| at(&e, "command", "correct the argument"))?;
            if !bad.is_empty() {
                return Err(at(
                    &format!(
                        "command argument `{a}` uses unknown placeholders: {}",
                        bad.join(", ")
                    ),
                    "command",
                    "use a factor, a built-in or a constant",
                ));
            }
        }
        let describe = format!(
            "external `{}`{}",
            sec.command.join(" "),
            sec.template
                .as_deref()
                .map_or(String::new(), |t| format!(" with template {t}"))
        );
        Ok(External {
            program: sec.command[0].clone(),
            args: sec.command[1..].to_vec(),
            template,
            var_args: sec.var_args,
            time_limit,
            log: sec.log,
            stochastic: sec.stochastic.unwrap_or(true),
            parallel: sec.parallel_runs.unwrap_or(true),
            env: sec.env.into_iter().collect(),
            constants,
            output: sec.output,
            scene,
            factor_names,
            describe,
        })
    }

    /// Placeholder values of one run.
    fn values(&self, req: &RunRequest<'_>) -> Result<BTreeMap<String, String>, String> {
        let mut v = self.constants.clone();
        for (n, x) in req.factor_names.iter().zip(req.values) {
            v.insert(n.clone(), template::number(*x));
        }
        v.insert("seed".into(), req.seed.to_string());
        v.insert(
            "seed_prime".into(),
            liggghts::seed_prime(req.seed).to_string(),
        );
        v.insert("run_dir".into(), req.work_dir.display().to_string());
        v.insert("index".into(), (req.index + 1).to_string());
        v.insert("run".into(), req.run.to_string());
        if let Some((name, _)) = &self.template {
            v.insert(
                "input".into(),
                req.work_dir.join(name).display().to_string(),
            );
        }
        Ok(v)
    }

    /// Prepare the run folder, run the program, read its responses.
    fn run_inner(&self, req: &RunRequest<'_>) -> Result<RunResult, (String, f64)> {
        let dir = req.work_dir;
        let fail0 = |e: String| (e, 0.0);
        // An absolute path: the program runs inside it and may be given it.
        if dir.exists() {
            std::fs::remove_dir_all(dir).map_err(|e| {
                fail0(format!(
                    "cannot empty the run folder {}: {e}",
                    dir.display()
                ))
            })?;
        }
        std::fs::create_dir_all(dir).map_err(|e| {
            fail0(format!(
                "cannot create the run folder {}: {e}",
                dir.display()
            ))
        })?;
        let dir: PathBuf = dir
            .canonicalize()
            .map_err(|e| fail0(format!("{}: {e}", dir.display())))?;
        let req = RunRequest {
            work_dir: &dir,
            ..req.clone()
        };
        let mut values = self.values(&req).map_err(fail0)?;
        let mut scene_run = None;
        if let Some(ctx) = &self.scene {
            let sr = ctx
                .prepare(&self.factor_names, req.values, &dir)
                .map_err(fail0)?;
            values.extend(sr.values.clone());
            scene_run = Some(sr);
        }
        if let Some((name, text)) = &self.template {
            let filled = template::render(text, &values).map_err(fail0)?;
            std::fs::write(dir.join(name), filled)
                .map_err(|e| fail0(format!("cannot write the input {name}: {e}")))?;
        }
        let mut args: Vec<String> = self
            .args
            .iter()
            .map(|a| template::render(a, &values))
            .collect::<Result<_, _>>()
            .map_err(fail0)?;
        if self.var_args {
            let mut names: Vec<&String> = self.factor_names.iter().collect();
            let seed = "seed".to_string();
            names.push(&seed);
            names.extend(self.constants.keys());
            for n in names {
                args.extend(["-var".to_string(), n.clone(), values[n].clone()]);
            }
        }
        let captured = dir.join(OUTPUT_LOG);
        let (exit, wall) = process::run(
            &self.program,
            &args,
            &self.env,
            &dir,
            &captured,
            self.time_limit,
        )
        .map_err(fail0)?;
        let log_path = self.log.as_ref().map_or(captured.clone(), |l| dir.join(l));
        let with_tail = |why: String| -> (String, f64) {
            let mut t = process::tail(&log_path, TAIL_LINES);
            if t.trim().is_empty() && log_path != captured {
                t = process::tail(&captured, TAIL_LINES);
            }
            if t.trim().is_empty() {
                (format!("{why} (the log is empty)"), wall)
            } else {
                (format!("{why}; last lines of the log:\n{t}"), wall)
            }
        };
        match exit {
            Exit::Success => {}
            Exit::Failed(Some(code)) => {
                return Err(with_tail(format!(
                    "`{}` exited with code {code}",
                    self.program
                )));
            }
            Exit::Failed(None) => {
                return Err(with_tail(format!(
                    "`{}` was killed by a signal",
                    self.program
                )));
            }
            Exit::TimedOut => {
                return Err(with_tail(format!(
                    "`{}` timed out after {} s and was killed",
                    self.program,
                    self.time_limit.as_secs_f64()
                )));
            }
        }
        let parsed = match &self.output {
            OutputSection::Csv { file } => output::csv_file(&dir.join(file), req.responses),
            OutputSection::KeyValue { file } => {
                output::key_value_file(&dir.join(file), req.responses)
            }
            OutputSection::LogPatterns { file, patterns } => output::log_patterns(
                &file.as_ref().map_or(captured.clone(), |f| dir.join(f)),
                patterns,
                req.responses,
            ),
            OutputSection::LiggghtsDump(d) => match &scene_run {
                Some(sr) => d.measure(&dir, sr, req.responses, Some(&log_path)),
                None => Err("internal: LIGGGHTS output without a scene".to_string()),
            },
        }
        .map_err(with_tail)?;
        let mut notes = Vec::new();
        if let Some(sr) = &scene_run {
            notes.extend(sr.notes.iter().cloned());
        }
        Ok(RunResult {
            status: Status::Done,
            failure: None,
            responses: parsed.values,
            missing: parsed.missing,
            wall_s: wall,
            particle_steps: parsed
                .particle_steps
                .or(scene_run.as_ref().map(|s| s.particle_steps)),
            notes,
        })
    }
}

impl Simulator for External {
    fn describe(&self) -> String {
        self.describe.clone()
    }
    /// The program, its arguments, the template's text, the variables and
    /// constants, how the output is read, and the scene it is given (the
    /// time limit and the parallelism do not change a result).
    fn setup_fingerprint(&self) -> Option<String> {
        let scene = match &self.scene {
            Some(s) => serde_json::to_string(s.base()).ok()?,
            None => String::new(),
        };
        let text = format!(
            "{:?}|{:?}|{:?}|{}|{:?}|{:?}|{:?}|{scene}",
            self.program,
            self.args,
            self.template,
            self.var_args,
            self.env,
            self.constants,
            self.output,
        );
        Some(crate::util::digest::fingerprint(&text))
    }
    fn stochastic(&self) -> bool {
        self.stochastic
    }
    fn parallel_runs(&self) -> bool {
        self.parallel
    }
    fn run(&self, req: &RunRequest<'_>) -> RunResult {
        match self.run_inner(req) {
            Ok(r) => r,
            Err((why, wall)) => RunResult::failed(why, req.responses, wall),
        }
    }
}

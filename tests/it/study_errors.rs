//! Bad study files are answered with an error that names the file, the line
//! and the column and says the fix — never a panic.

use std::path::PathBuf;

use repose::pipeline;
use repose::study::{Origin, Study, StudyError};

const GOOD: &str = r#"[study]
name = "t"

[simulator]
kind = "replay"
table = "runs.csv"

[[factors]]
name = "a"
low = 0.0
high = 1.0

[[factors]]
name = "b"
low = 1e7
high = 1e9
scale = "log10"

[design]
kind = "table"
points = [[0.0, 1e7], [1.0, 1e9]]

[[responses]]
name = "y"
"#;

fn load(text: &str) -> Result<Study, StudyError> {
    Study::from_text(text, Origin::File(PathBuf::from("bad.toml")))
}

fn err(text: &str) -> StudyError {
    match load(text) {
        Ok(_) => panic!("accepted a bad study:\n{text}"),
        Err(e) => e,
    }
}

/// Line (1-based) of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).expect("needle in text")]
        .matches('\n')
        .count()
        + 1
}

#[test]
fn the_reference_study_is_accepted() {
    let s = load(GOOD).unwrap();
    assert_eq!(s.factors.len(), 2);
    assert_eq!(
        s.responses[0].terms.len(),
        6,
        "full quadratic in two factors"
    );
}

#[test]
fn malformed_toml_names_line_and_column() {
    let text = GOOD.replace("high = 1.0", "high = 1.0 ]");
    let e = err(&text);
    assert_eq!(e.file, "bad.toml");
    assert_eq!(e.line, line_of(&text, "high = 1.0 ]"));
    assert!(e.column > 1);
    assert!(!e.fix.is_empty());
}

#[test]
fn unknown_key_is_located_and_named() {
    let text = GOOD.replace("low = 0.0", "low = 0.0\nlevles = 3");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "levles"), "{e}");
    assert!(e.message.contains("levles"), "{e}");
}

#[test]
fn wrong_type_is_located() {
    let text = GOOD.replace("high = 1.0", "high = \"one\"");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "high = \"one\""), "{e}");
    assert!(e.fix.contains("type"), "{e}");
}

#[test]
fn low_not_below_high() {
    let text = GOOD.replace("low = 0.0\nhigh = 1.0", "low = 2.0\nhigh = 1.0");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "low = 2.0"), "{e}");
    assert!(e.message.contains("must be below"), "{e}");
    assert!(e.to_string().starts_with("bad.toml:"), "{e}");
}

#[test]
fn log_factor_with_a_bound_at_or_below_zero() {
    let text = GOOD.replace("low = 1e7", "low = 0.0");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "low = 0.0\nhigh = 1e9"), "{e}");
    assert!(e.message.contains("log10"), "{e}");
}

#[test]
fn fewer_than_two_levels() {
    let text = GOOD.replace("high = 1.0", "high = 1.0\nlevels = 1");
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "levels = 1"), "{e}");
    assert!(e.message.contains("at least 2"), "{e}");
}

#[test]
fn unknown_factor_in_a_formula_points_at_it() {
    let text = GOOD.replace(
        "[[responses]]",
        "[fit]\nterms = \"a + c + a:b\"\n\n[[responses]]",
    );
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "terms = "), "{e}");
    // Column of `c` inside the quoted formula: `terms = "a + c` → 14.
    assert_eq!(e.column, 14, "{e}");
    assert!(e.message.contains("unknown factor `c`"), "{e}");
}

#[test]
fn inline_run_with_the_wrong_number_of_values() {
    let text = GOOD.replace("[1.0, 1e9]]", "[1.0]]");
    let e = err(&text);
    assert!(e.message.contains("1 values for 2 factors"), "{e}");
}

fn study_with_table(csv: &str, design_points: &str) -> (tempfile::TempDir, Study) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("runs.csv"), csv).unwrap();
    let text = GOOD.replace("points = [[0.0, 1e7], [1.0, 1e9]]", design_points);
    let path = dir.path().join("study.toml");
    std::fs::write(&path, &text).unwrap();
    let s = Study::load(&path).unwrap();
    (dir, s)
}

#[test]
fn replay_table_missing_a_column() {
    let (_d, s) = study_with_table(
        "run,a,b\n1,0,1e7\n2,1,1e9\n",
        "points = [[0.0, 1e7], [1.0, 1e9]]",
    );
    let e = pipeline::build_simulator(&s)
        .err()
        .expect("missing column refused")
        .to_string();
    assert!(e.contains("no column `y`"), "{e}");
    assert!(e.contains("run, a, b"), "lists the columns it has: {e}");
}

#[test]
fn a_design_point_the_table_does_not_hold_is_a_failed_run_with_its_reason() {
    let (d, s) = study_with_table(
        "run,a,b,y\n1,0,1e7,3.5\n2,1,1e9,4.5\n",
        "points = [[0.0, 1e7], [0.5, 1e9]]",
    );
    let sim = pipeline::build_simulator(&s).unwrap();
    let store = repose::store::Store::open(&d.path().join("out")).unwrap();
    let points = pipeline::design_points(&s).unwrap();
    let opts = pipeline::SimulateOptions {
        retry_failed: false,
    };
    let recs = pipeline::simulate(
        &s,
        sim.as_ref(),
        &points,
        &store,
        &opts,
        &repose::observe::Silent,
    )
    .unwrap();
    assert_eq!(recs[0].as_ref().unwrap().result.responses["y"], 3.5);
    let failed = &recs[1].as_ref().unwrap().result;
    let why = failed.failure.as_deref().unwrap();
    assert!(why.contains("holds no run at a=0.5"), "{why}");
    assert!(
        failed.responses.is_empty(),
        "never a number for a missing run"
    );
}

#[test]
fn design_table_file_that_does_not_exist() {
    let text = GOOD.replace(
        "points = [[0.0, 1e7], [1.0, 1e9]]",
        "table = \"nowhere.csv\"",
    );
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "table = \"nowhere.csv\""), "{e}");
    assert!(e.message.contains("nowhere.csv"), "{e}");
}

#[test]
fn calibration_names_checked() {
    let text = format!(
        "{GOOD}\n[calibration]\nfixed = {{ q = 1.0 }}\ntargets = [{{ response = \"y\", value = 1.0 }}]\n"
    );
    let e = err(&text);
    assert!(e.message.contains("`q`"), "{e}");
    assert_eq!(e.line, line_of(&text, "fixed = "), "{e}");
    let text = format!("{GOOD}\n[calibration]\ntargets = [{{ response = \"z\", value = 1.0 }}]\n");
    let e = err(&text);
    assert!(e.message.contains("`z`"), "{e}");
}

#[test]
fn a_dem_study_asking_for_a_response_the_scene_does_not_measure() {
    let text = r#"
[study]
name = "dem-typo"

[simulator]
kind = "dem"

[scene.powder]
grains = 300

[[factors]]
name = "mu_s"
low = 0.2
high = 0.8
levels = 5

[design]
kind = "full_factorial"

[[responses]]
name = "aor_deg"

[[responses]]
name = "flow_g_per_25ms"
"#;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dem.toml");
    std::fs::write(&path, text).unwrap();
    let s = Study::load(&path).unwrap();
    let e = pipeline::build_simulator(&s)
        .err()
        .expect("an unknown DEM response is refused before any run")
        .to_string();
    assert!(
        e.contains(&format!(":{}:", line_of(text, "name = \"flow_g"))),
        "names the line: {e}"
    );
    assert!(e.contains("mdot_g_per_25ms"), "lists what it measures: {e}");
    // A located message names the file once, at its start.
    assert_eq!(e.matches("dem.toml").count(), 1, "{e}");
    assert!(e.starts_with(&path.display().to_string()), "{e}");
}

#[test]
fn calibration_numbers_must_be_finite_and_counts_bounded() {
    let with = |cal: &str| format!("{GOOD}\n[calibration]\n{cal}\n");
    let base = "targets = [{ response = \"y\", value = 1.0 }]";
    // A NaN fixed value, a NaN or infinite target.
    for (cal, needle, says) in [
        (
            format!("fixed = {{ a = nan }}\n{base}"),
            "fixed",
            "fixed value of `a`",
        ),
        (
            "targets = [{ response = \"y\", value = nan }]".to_string(),
            "targets",
            "not a finite",
        ),
        (
            "targets = [{ response = \"y\", value = inf }]".to_string(),
            "targets",
            "not a finite",
        ),
        (
            format!("{base}\nconfirm_runs = 1000000000"),
            "confirm_runs",
            "outside 1 to",
        ),
        (format!("{base}\nstarts = 0"), "starts", "outside 1 to"),
        (
            format!("{base}\nrefine = {{ budget = 10000000 }}"),
            "refine",
            "bounded",
        ),
        (
            format!("{base}\nrefine = {{ tolerance = {{ a = nan }} }}"),
            "refine",
            "positive finite",
        ),
        (
            format!("{base}\nrefine = {{ tolerance = {{ zz = 0.1 }} }}"),
            "refine",
            "`zz`",
        ),
        (
            format!("{base}\nrefine = {{ budjet = 3 }}"),
            "refine",
            "budjet",
        ),
    ] {
        let text = with(&cal);
        let e = err(&text);
        assert!(e.message.contains(says), "{cal}: {e}");
        assert!(e.line >= line_of(&text, needle), "{cal}: {e}");
        assert!(!e.fix.is_empty(), "{cal}: {e}");
    }
    // And a good refine table is accepted.
    let ok = with(&format!(
        "{base}\nrefine = {{ budget = 30, tolerance = {{ a = 0.05 }} }}"
    ));
    let s = load(&ok).unwrap();
    let r = s.calibration.unwrap().refine.unwrap();
    assert_eq!(r.budget, 30);
    assert_eq!(r.tolerance["a"], 0.05);
}

/// Output into a pipe closed by its reader (`repose ... | head -1`) ends
/// the process quietly, never with a panic.
#[cfg(unix)]
#[test]
fn a_closed_pipe_is_not_a_panic() {
    use std::io::Read;
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["check", "--help"])
        .arg("--help")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    child.wait().unwrap();
    assert!(!err.contains("panicked"), "{err}");
    // A long output (the reference study's check) into a pipe read for one
    // line only.
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "{} run studies/spherolac100-paper.toml --out \"$0\" | head -c 1 > /dev/null",
            env!("CARGO_BIN_EXE_repose")
        ))
        .arg(tempfile::tempdir().unwrap().keep())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    child.wait().unwrap();
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_sampled_design_too_small_for_the_model_is_refused() {
    let text = GOOD.replace(
        "kind = \"table\"\npoints = [[0.0, 1e7], [1.0, 1e9]]",
        "kind = \"latin_hypercube\"\nn = 6",
    );
    let e = err(&text);
    assert_eq!(e.line, line_of(&text, "n = 6"), "{e}");
    assert!(e.message.contains("6 terms"), "{e}");
    assert!(e.fix.contains("n ≥ 9"), "{e}");
    // Seven runs for six terms is accepted.
    assert!(load(&text.replace("n = 6", "n = 7")).is_ok());
}

#[test]
fn inline_runs_outside_the_range_or_not_finite_are_refused_at_their_line() {
    for (bad, why) in [
        (
            "[[0.0, 1e7],\n  [1.5, 1e9]]",
            "a = 1.5 lies outside the factor's range 0–1",
        ),
        (
            "[[0.0, 1e7],\n  [nan, 1e9]]",
            "a = NaN is not a finite number",
        ),
        (
            "[[0.0, 1e7],\n  [1.0, 1e10]]",
            "b = 10000000000 lies outside",
        ),
    ] {
        let text = GOOD.replace("[[0.0, 1e7], [1.0, 1e9]]", bad);
        let e = err(&text);
        assert!(e.message.contains(why), "{bad}: {e}");
        assert_eq!(e.line, line_of(&text, "\n  [") + 1, "{bad}: {e}");
        assert!(!e.fix.is_empty(), "{e}");
    }
}

#[test]
fn design_tables_with_bad_cells_or_repeated_labels_are_refused_with_the_csv_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = GOOD.replace(
        "points = [[0.0, 1e7], [1.0, 1e9]]",
        "table = \"design.csv\"",
    );
    let path = dir.path().join("study.toml");
    std::fs::write(&path, &text).unwrap();
    for (csv, why) in [
        (
            "run,a,b\nr1,0,1e7\nr2,inf,1e9\n",
            "line 3, column `a`: `inf` is not a finite number",
        ),
        (
            "run,a,b\nr1,0,1e7\nr2,2,1e9\n",
            "design.csv, line 3: run `r2`: a = 2 lies outside",
        ),
        (
            "run,a,b\nr1,0,1e7\nr1,1,1e9\n",
            "run label `r1` is used twice (rows 1 and 2)",
        ),
        (
            "run,a,b\nr1,0,1e7\n\"r\u{7}2\",1,1e9\n",
            "control character",
        ),
    ] {
        std::fs::write(dir.path().join("design.csv"), csv).unwrap();
        let e = match Study::load(&path) {
            Ok(_) => panic!("accepted {csv:?}"),
            Err(e) => e,
        };
        assert!(e.to_string().contains(why), "{csv:?}: {e}");
        assert_eq!(e.line, line_of(&text, "table = \"design.csv\""), "{e}");
    }
}

#[test]
fn an_exclusion_of_a_run_the_design_does_not_have_is_an_error_at_its_line() {
    let text = format!(
        "{GOOD}\n[fit]\nexclude = [\n  {{ response = \"y\", run = \"7\", reason = \"funnel blocked\" }},\n]\n"
    );
    let s = load(&text).unwrap();
    let e = pipeline::design_points(&s)
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("exclusion names run `7`, which the design does not have")
            && e.contains("use a run label of the design (1, 2)"),
        "{e}"
    );
    assert!(
        e.contains(&format!("bad.toml:{}:", line_of(&text, "{ response"))),
        "{e}"
    );
    let ok = text.replace("run = \"7\"", "run = \"2\"");
    assert_eq!(
        pipeline::design_points(&load(&ok).unwrap()).unwrap().len(),
        2
    );
}

#[test]
fn control_characters_and_uncodable_ranges_are_refused() {
    let text = GOOD.replace(
        "name = \"a\"\n",
        "name = \"a\"\nlabel = \"fr\\u0007iction\"\n",
    );
    let e = err(&text);
    assert!(e.message.contains("control character"), "{e}");
    assert_eq!(e.line, line_of(&text, "label = "), "{e}");
    let text = GOOD.replace("low = 0.0\nhigh = 1.0", "low = -1.7e308\nhigh = 1.7e308");
    let e = err(&text);
    assert!(e.message.contains("too wide to code"), "{e}");
}

#[test]
fn a_calibration_reference_names_factors_of_the_study_and_positive_counts() {
    let with = |reference: &str| {
        format!(
            "{GOOD}\n[calibration]\ntargets = [{{ response = \"y\", value = 1.0 }}]\n\n[calibration.reference]\n{reference}\n"
        )
    };
    let good =
        with("source = \"a paper\"\nvalues = { a = 0.5 }\nruns = 40\nwall_hours = 320\ncpus = 32");
    let s = load(&good).unwrap();
    let r = s.calibration.unwrap().reference.unwrap();
    assert_eq!(r.values, vec![("a".to_string(), 0.5)]);
    assert_eq!(
        (r.runs, r.wall_hours, r.cpus),
        (Some(40), Some(320.0), Some(32))
    );
    for (reference, needle, says) in [
        ("source = \"p\"\nvalues = { q = 0.5 }", "values", "`q`"),
        (
            "source = \"p\"\nvalues = { a = \"0.5\" }",
            "values",
            "finite number",
        ),
        (
            "source = \"p\"\nvalues = { a = nan }",
            "values",
            "finite number",
        ),
        ("source = \"p\"\nwall_hours = -3", "wall_hours", "positive"),
        ("source = \"p\"\ncpus = 0", "cpus", "at least 1"),
        ("source = \" \"", "source", "no source"),
        ("source = \"p\"\nhours = 3", "hours", "unknown field"),
    ] {
        let text = with(reference);
        let e = err(&text);
        let shown = e.to_string();
        assert!(shown.contains(says), "{reference}: {shown}");
        assert_eq!(e.line, line_of(&text, needle), "{reference}: {shown}");
    }
}

#[test]
fn a_time_series_every_zero_or_negative_ms_is_refused_at_its_line() {
    let study = |output: &str| {
        format!(
            r#"
[study]
name = "frames-typo"

[simulator]
kind = "dem"

[scene.powder]
grains = 300

[scene.output]
{output}

[[factors]]
name = "mu_s"
low = 0.2
high = 0.8
levels = 5

[design]
kind = "full_factorial"

[[responses]]
name = "aor_deg"
"#
        )
    };
    let dir = tempfile::tempdir().unwrap();
    let refused = |output: &str, needle: &str, says: &str| {
        let text = study(output);
        let path = dir.path().join("frames.toml");
        std::fs::write(&path, &text).unwrap();
        let s = Study::load(&path).unwrap();
        let e = pipeline::build_simulator(&s)
            .err()
            .unwrap_or_else(|| panic!("`{output}` is refused before any run"))
            .to_string();
        assert!(
            e.contains(&format!("frames.toml:{}:", line_of(&text, needle))),
            "`{output}` names its line: {e}"
        );
        assert!(e.contains(says), "`{output}`: {e}");
    };
    refused("frames_every_ms = 0", "frames_every_ms", "from 1 up");
    refused(
        "frames_every_ms = -5",
        "frames_every_ms",
        "= -5 must be a whole number",
    );
    refused(
        "frames_every_ms = 2.5",
        "frames_every_ms",
        "= 2.5 must be a whole number",
    );
    refused("frames_dir = \"f\"", "frames_dir", "frames_every_ms is not");
    // A good one is taken, and changes no stored run's fingerprint.
    let fingerprint = |output: &str| {
        let path = dir.path().join("good.toml");
        std::fs::write(&path, study(output)).unwrap();
        pipeline::setup_fingerprint(&Study::load(&path).unwrap()).unwrap()
    };
    assert_eq!(
        fingerprint("frames_every_ms = 10\nframes_zlib = true"),
        fingerprint("")
    );
}

//! The external simulator against small shell-script "simulators": each
//! path of a run (success through a key = value file, a CSV, log patterns
//! with `-var` arguments; non-zero exit; time-out; missing output) and the
//! errors found when the study is loaded. The expected values are the
//! scripts' own arithmetic (awk) on the factor values repose passes, so a
//! wrong value, a wrong placeholder or a wrong argument order shows.

use std::path::Path;

use repose::pipeline::{self, SimulateOptions};
use repose::sim::Status;
use repose::store::Store;
use repose::study::Study;

/// A study with one factor `mu_s` at 0.2 and 0.6, the given [simulator]
/// body, and responses `aor_deg` and `extra`.
fn study(dir: &Path, simulator: &str, script: &str) -> Study {
    let sh = dir.join("sim.sh");
    std::fs::write(&sh, script).unwrap();
    let text = format!(
        r#"[study]
name = "ext-test"
seed = 7

[simulator]
kind = "external"
{simulator}

[[factors]]
name = "mu_s"
low = 0.1
high = 0.9

[design]
kind = "table"
points = [[0.2], [0.6]]

[[responses]]
name = "aor_deg"

[[responses]]
name = "extra"
"#
    );
    let path = dir.join("study.toml");
    std::fs::write(&path, text).unwrap();
    Study::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn run_all(st: &Study, out: &Path) -> Vec<repose::store::RunRecord> {
    let sim = pipeline::build_simulator(st).unwrap_or_else(|e| panic!("{e:#}"));
    let points = pipeline::design_points(st).unwrap();
    let store = Store::open(out).unwrap();
    let opts = SimulateOptions {
        retry_failed: false,
    };
    pipeline::simulate(
        st,
        sim.as_ref(),
        &points,
        &store,
        &opts,
        &repose::observe::Silent,
    )
    .unwrap()
    .into_iter()
    .map(|r| r.expect("every point ran"))
    .collect()
}

#[test]
fn key_value_file_from_command_arguments() {
    let d = tempfile::tempdir().unwrap();
    let st = study(
        d.path(),
        r#"command = ["sh", "../../../sim.sh", "{{mu_s}}", "{{index}}"]
[simulator.output]
kind = "key_value"
file = "responses.txt""#,
        "awk -v m=\"$1\" -v i=\"$2\" 'BEGIN { print \"aor_deg = \" 20 + 10*m; print \"extra: \" i }' > responses.txt\n",
    );
    let recs = run_all(&st, &d.path().join("out"));
    for (r, (mu, idx)) in recs.iter().zip([(0.2, 1.0), (0.6, 2.0)]) {
        assert_eq!(r.result.status, Status::Done, "{:?}", r.result.failure);
        approx::assert_abs_diff_eq!(
            r.result.responses["aor_deg"],
            20.0 + 10.0 * mu,
            epsilon = 1e-9
        );
        assert_eq!(r.result.responses["extra"], idx);
        assert!(r.result.wall_s >= 0.0);
    }
    // Each run has its own folder with the captured output.
    assert!(d.path().join("out/runs/point-0002/output.log").exists());
}

#[test]
fn csv_from_a_filled_template() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("in.tmpl"),
        "mu {{mu_s}}\nseed {{seed}}\ndir {{run_dir}}\nscale {{scale}}\n",
    )
    .unwrap();
    let st = study(
        d.path(),
        &format!(
            r#"command = ["sh", "{}", "{{{{input}}}}"]
template = "in.tmpl"
input = "in.run"
[simulator.constants]
scale = 3
[simulator.output]
kind = "csv"
file = "out.csv""#,
            d.path().join("sim.sh").display()
        ),
        // Reads the filled template; the run folder must be the cwd.
        "set -e\nmu=$(awk '$1==\"mu\"{print $2}' \"$1\")\nsc=$(awk '$1==\"scale\"{print $2}' \"$1\")\n\
         dir=$(awk '$1==\"dir\"{print $2}' \"$1\")\n[ \"$dir\" = \"$(pwd -P)\" ] || { echo \"run_dir $dir is not the cwd $(pwd -P)\"; exit 9; }\n\
         echo 'aor_deg,extra' > out.csv\necho \"0,0\" >> out.csv\nawk -v m=$mu -v s=$sc 'BEGIN{print m*s \",blocked\"}' >> out.csv\n",
    );
    let recs = run_all(&st, &d.path().join("out"));
    for (r, mu) in recs.iter().zip([0.2, 0.6]) {
        assert_eq!(r.result.status, Status::Done, "{:?}", r.result.failure);
        approx::assert_abs_diff_eq!(r.result.responses["aor_deg"], 3.0 * mu, epsilon = 1e-9);
        // A non-number is a missing response with its reason, never a zero.
        assert!(
            r.result.missing["extra"].contains("`blocked`"),
            "{:?}",
            r.result.missing
        );
    }
    let filled = std::fs::read_to_string(d.path().join("out/runs/point-0001/in.run")).unwrap();
    assert!(filled.starts_with("mu 0.2\nseed "), "{filled}");
    assert_eq!(recs[0].seed, pipeline::run_seed(7, 0));
    assert!(filled.contains(&format!("seed {}\n", recs[0].seed)));
}

#[test]
fn log_patterns_with_var_arguments() {
    let d = tempfile::tempdir().unwrap();
    let st = study(
        d.path(),
        &format!(
            r#"command = ["sh", "{}"]
var_args = true
[simulator.output]
kind = "log_patterns"
patterns = {{ aor_deg = "angle of repose = {{}} deg", extra = "not printed {{}}" }}"#,
            d.path().join("sim.sh").display()
        ),
        // `-var NAME VALUE` triples, as LIGGGHTS takes them.
        "while [ $# -gt 0 ]; do [ \"$1\" = -var ] && eval \"v_$2=$3\"; shift 3; done\n\
         echo 'angle of repose = 1 deg (first estimate)'\n\
         awk -v m=$v_mu_s -v s=$v_seed 'BEGIN{printf \"angle of repose = %.6f deg\\n\", 30*m + (s > 0)}'\n",
    );
    let recs = run_all(&st, &d.path().join("out"));
    for (r, mu) in recs.iter().zip([0.2, 0.6]) {
        assert_eq!(r.result.status, Status::Done, "{:?}", r.result.failure);
        // The last matching line counts; seed > 0 adds 1.
        approx::assert_abs_diff_eq!(
            r.result.responses["aor_deg"],
            30.0 * mu + 1.0,
            epsilon = 1e-6
        );
        assert!(
            r.result.missing["extra"].contains("no line"),
            "{:?}",
            r.result.missing
        );
    }
}

#[test]
fn non_zero_exit_fails_with_the_log_tail() {
    let d = tempfile::tempdir().unwrap();
    let st = study(
        d.path(),
        &format!(
            r#"command = ["sh", "{}"]
[simulator.output]
kind = "key_value"
file = "r.txt""#,
            d.path().join("sim.sh").display()
        ),
        "echo 'aor_deg = 5' > r.txt\necho 'ERROR: particle lost at step 1234' >&2\nexit 3\n",
    );
    let recs = run_all(&st, &d.path().join("out"));
    let why = recs[0].result.failure.as_deref().unwrap();
    assert_eq!(recs[0].result.status, Status::Failed);
    assert!(why.contains("exited with code 3"), "{why}");
    assert!(why.contains("particle lost at step 1234"), "{why}");
    // A failed run has no responses, even if the program wrote some.
    assert!(recs[0].result.responses.is_empty());
    assert!(recs[0].result.missing["aor_deg"].starts_with("run failed"));
}

#[test]
fn time_out_kills_the_process_group() {
    let d = tempfile::tempdir().unwrap();
    let st = study(
        d.path(),
        &format!(
            r#"command = ["sh", "{}"]
time_limit_s = 1.0
parallel_runs = false
[simulator.output]
kind = "key_value"
file = "r.txt""#,
            d.path().join("sim.sh").display()
        ),
        // A child in the background must die with the script.
        "sleep 60 &\necho $! > child.pid\necho 'still working'\nsleep 60\necho 'aor_deg = 1' > r.txt\n",
    );
    let t0 = std::time::Instant::now();
    let recs = run_all(&st, &d.path().join("out"));
    assert!(
        t0.elapsed().as_secs_f64() < 15.0,
        "two 1 s time-outs took {:?}",
        t0.elapsed()
    );
    for r in &recs {
        let why = r.result.failure.as_deref().unwrap();
        assert!(why.contains("timed out after 1 s"), "{why}");
        assert!(why.contains("still working"), "{why}");
        assert!(
            r.result.wall_s >= 1.0 && r.result.wall_s < 5.0,
            "{}",
            r.result.wall_s
        );
    }
    let pid = std::fs::read_to_string(d.path().join("out/runs/point-0001/child.pid")).unwrap();
    // Killed children become zombies until reaped by init; either way they
    // are not running.
    let stat = std::fs::read_to_string(format!("/proc/{}/stat", pid.trim())).unwrap_or_default();
    let state = stat
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .next();
    assert!(
        state.is_none() || state == Some("Z"),
        "background child still alive: {stat}"
    );
}

#[test]
fn missing_output_fails() {
    let d = tempfile::tempdir().unwrap();
    let st = study(
        d.path(),
        &format!(
            r#"command = ["sh", "{}"]
[simulator.output]
kind = "csv"
file = "out.csv""#,
            d.path().join("sim.sh").display()
        ),
        "echo 'finished, but wrote nothing'\n",
    );
    let recs = run_all(&st, &d.path().join("out"));
    let why = recs[1].result.failure.as_deref().unwrap();
    assert!(why.contains("wrote no output file"), "{why}");
    assert!(why.contains("finished, but wrote nothing"), "{why}");
}

#[test]
fn stale_output_of_an_earlier_run_is_not_read() {
    let d = tempfile::tempdir().unwrap();
    let st = study(
        d.path(),
        &format!(
            r#"command = ["sh", "{}"]
[simulator.output]
kind = "key_value"
file = "r.txt""#,
            d.path().join("sim.sh").display()
        ),
        "exit 0\n",
    );
    let out = d.path().join("out");
    std::fs::create_dir_all(out.join("runs/point-0001")).unwrap();
    std::fs::write(out.join("runs/point-0001/r.txt"), "aor_deg = 99\n").unwrap();
    let recs = run_all(&st, &out);
    assert_eq!(recs[0].result.status, Status::Failed);
}

#[test]
fn configuration_errors_are_located() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("in.tmpl"), "a {{mu_s}} b {{nu}}\n").unwrap();
    let st = study(
        d.path(),
        r#"command = ["sh", "x"]
template = "in.tmpl"
[simulator.output]
kind = "csv"
file = "o.csv""#,
        "",
    );
    let e = format!("{:#}", pipeline::build_simulator(&st).err().unwrap());
    assert!(e.contains("{{nu}}") && e.contains("study.toml:"), "{e}");
    let st = study(
        d.path(),
        r#"command = ["sh"]
colour = 1
[simulator.output]
kind = "csv"
file = "o.csv""#,
        "",
    );
    let e = format!("{:#}", pipeline::build_simulator(&st).err().unwrap());
    assert!(e.contains("colour"), "{e}");
    let st = study(
        d.path(),
        r#"command = ["sh"]
[simulator.output]
kind = "log_patterns"
patterns = { aor_deg = "no place" }"#,
        "",
    );
    let e = format!("{:#}", pipeline::build_simulator(&st).err().unwrap());
    assert!(e.contains("exactly one `{}`"), "{e}");
}

/// `repose check` on the study in `dir`: its exit code and what it said.
fn check(dir: &Path) -> (Option<i32>, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_repose"))
        .arg("check")
        .arg(dir.join("study.toml"))
        .output()
        .unwrap();
    (
        o.status.code(),
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
    )
}

/// The program's input, output and log are files of its run folder: a name
/// that leaves it (`../x`, an absolute path, a folder) would have every
/// parallel run write one outside file or read an old output as each run's
/// result. `repose check` refuses it at the key, by line and column; and a
/// time limit past what a `Duration` holds (1e20 s) is refused, not a
/// panic.
#[test]
fn names_outside_the_run_folder_and_huge_time_limits_are_refused_at_check() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("in.tmpl"), "a {{mu_s}}\n").unwrap();
    let cases = [
        (
            "command = [\"sh\", \"x\"]\n[simulator.output]\nkind = \"csv\"\nfile = \"../o.csv\"",
            "output.file = \"../o.csv\"",
        ),
        (
            "command = [\"sh\", \"x\"]\nlog = \"/tmp/run.log\"\n[simulator.output]\nkind = \"csv\"\nfile = \"o.csv\"",
            "log = \"/tmp/run.log\"",
        ),
        (
            "command = [\"sh\", \"x\"]\ntemplate = \"in.tmpl\"\ninput = \"..\"\n[simulator.output]\nkind = \"csv\"\nfile = \"o.csv\"",
            "input = \"..\"",
        ),
        (
            "command = [\"sh\", \"x\"]\n[simulator.output]\nkind = \"key_value\"\nfile = \"\"",
            "output.file = \"\"",
        ),
        (
            "command = [\"sh\", \"x\"]\ntime_limit_s = 1e20\n[simulator.output]\nkind = \"csv\"\nfile = \"o.csv\"",
            "time_limit_s = 100000000000000000000",
        ),
    ];
    for (simulator, said) in cases {
        let _ = study(d.path(), simulator, "");
        let (code, t) = check(d.path());
        assert_eq!(code, Some(1), "{simulator}: {t}");
        assert!(t.contains(said), "{simulator}: {t}");
        assert!(!t.contains("panicked"), "{t}");
        // study.toml:LINE:COL
        // (the last location: the simulator's message is itself prefixed
        // by the file's name)
        let at = t.rsplit("study.toml:").next().unwrap_or("");
        let mut n = at.split(':');
        assert!(
            n.next().is_some_and(|l| l.parse::<usize>().is_ok())
                && n.next().is_some_and(|c| c
                    .split(|ch: char| !ch.is_ascii_digit())
                    .next()
                    .is_some_and(|c| c.parse::<usize>().is_ok())),
            "located by line and column: {t}"
        );
    }
    // A plain name passes.
    let _ = study(
        d.path(),
        "command = [\"sh\", \"x\"]\ntime_limit_s = 60\n[simulator.output]\nkind = \"csv\"\nfile = \"o.csv\"",
        "",
    );
    let (code, t) = check(d.path());
    assert_eq!(code, Some(0), "{t}");
}

/// A value past any physical bound (1e300: an uninitialised variable, a
/// unit slip) makes the run a failed one with its reason, never a value a
/// model is fitted to.
#[test]
fn a_value_beyond_any_physical_bound_fails_the_run() {
    let d = tempfile::tempdir().unwrap();
    let st = study(
        d.path(),
        r#"command = ["sh", "../../../sim.sh", "{{index}}"]
[simulator.output]
kind = "key_value"
file = "responses.txt""#,
        "if [ \"$1\" = 1 ]; then v=1e300; else v=-2e12; fi\nprintf 'aor_deg = 30\\nextra = %s\\n' \"$v\" > responses.txt\n",
    );
    let recs = run_all(&st, &d.path().join("out"));
    for r in &recs {
        assert_eq!(r.result.status, Status::Failed, "{:?}", r.result);
        let why = r.result.failure.as_deref().unwrap();
        assert!(
            why.contains("extra") && why.contains("beyond any physical value"),
            "{why}"
        );
        assert!(
            r.result.value("aor_deg").is_err(),
            "no value of a failed run"
        );
    }
}

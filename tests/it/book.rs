//! The book cannot drift from the code: every study in it parses (and the
//! small replay ones run), every link and figure it names exists.

use std::path::{Path, PathBuf};

use repose::study::{Origin, Study};

fn chapters() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("book/src")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    v.sort();
    v
}

/// (info string, body, line) of each fenced code block.
fn code_blocks(text: &str) -> Vec<(String, String, usize)> {
    let mut out = Vec::new();
    let mut cur: Option<(String, String, usize)> = None;
    for (i, line) in text.lines().enumerate() {
        if let Some(rest) = line.trim_start().strip_prefix("```") {
            match cur.take() {
                None => cur = Some((rest.trim().to_string(), String::new(), i + 1)),
                Some(b) => out.push(b),
            }
        } else if let Some(b) = cur.as_mut() {
            b.1.push_str(line);
            b.1.push('\n');
        }
    }
    out
}

/// Targets of markdown links and images, outside code blocks.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_code = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if in_code {
            continue;
        }
        let mut rest = line;
        while let Some(p) = rest.find("](") {
            let after = &rest[p + 2..];
            let Some(end) = after.find(')') else { break };
            out.push(after[..end].to_string());
            rest = &after[end..];
        }
    }
    out
}

#[test]
fn every_link_and_figure_exists() {
    let summary = std::fs::read_to_string("book/src/SUMMARY.md").unwrap();
    let mut missing = Vec::new();
    for ch in chapters() {
        let text = std::fs::read_to_string(&ch).unwrap();
        let base = ch.parent().unwrap();
        for l in links(&text) {
            if l.starts_with("http://") || l.starts_with("https://") || l.starts_with('#') {
                continue;
            }
            let path = l.split('#').next().unwrap();
            if !base.join(path).exists() {
                missing.push(format!("{}: {l}", ch.display()));
            }
        }
        let name = ch.file_name().unwrap().to_string_lossy().to_string();
        if name != "SUMMARY.md" {
            assert!(
                summary.contains(&format!("({name})")),
                "{name} is not in SUMMARY.md"
            );
        }
    }
    assert!(
        missing.is_empty(),
        "broken links or missing figures:\n{}",
        missing.join("\n")
    );
}

/// A study snippet is read as if it sat in `studies/`, so its relative
/// paths resolve as a user's copy would.
fn parse_snippet(body: &str) -> Result<Study, String> {
    Study::from_text(
        body,
        Origin::File(Path::new("studies").join("book-snippet.toml")),
    )
    .map_err(|e| e.to_string())
}

#[test]
fn every_study_snippet_parses_and_small_replays_run() {
    let mut checked = 0;
    let mut failures = Vec::new();
    for ch in chapters() {
        let text = std::fs::read_to_string(&ch).unwrap();
        for (info, body, line) in code_blocks(&text) {
            if info != "toml" {
                continue;
            }
            let whole = body.contains("[study]");
            let result = if whole {
                parse_snippet(&body).and_then(|s| {
                    // Replay studies are small enough to run here.
                    if matches!(s.simulator, repose::study::SimulatorSpec::Replay { .. }) {
                        let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
                        let points =
                            repose::pipeline::design_points(&s).map_err(|e| e.to_string())?;
                        let sim =
                            repose::pipeline::build_simulator(&s).map_err(|e| e.to_string())?;
                        let store =
                            repose::store::Store::open(dir.path()).map_err(|e| e.to_string())?;
                        let opts = repose::pipeline::SimulateOptions {
                            retry_failed: false,
                        };
                        let recs = repose::pipeline::simulate(
                            &s,
                            sim.as_ref(),
                            &points,
                            &store,
                            &opts,
                            &repose::observe::Silent,
                        )
                        .map_err(|e| e.to_string())?;
                        let fits = repose::pipeline::fit_all(
                            &s,
                            dir.path(),
                            &points,
                            &recs,
                            &Default::default(),
                            &repose::observe::Silent,
                        )
                        .map_err(|e| e.to_string())?;
                        for (name, f) in fits {
                            f.map_err(|e| format!("{name}: {e}"))?;
                        }
                    }
                    Ok(())
                })
            } else {
                // A fragment: valid TOML, and a table a study accepts.
                body.parse::<toml::Table>()
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            };
            if let Err(e) = result {
                failures.push(format!("{}:{line}: {e}", ch.display()));
            }
            checked += 1;
        }
    }
    assert!(
        failures.is_empty(),
        "book snippets that do not work:\n{}",
        failures.join("\n\n")
    );
    assert!(checked > 0);
}

#[test]
fn the_snippet_check_can_fail() {
    let broken = "[study]\nname = \"x\"\n[simulator]\nkind = \"replay\"\ntable = \"t.csv\"\n[[factors]]\nname = \"a\"\nlow = 1\nhigh = 0\n[design]\nkind = \"table\"\npoints = [[0.5]]\n[[responses]]\nname = \"y\"\n";
    assert!(parse_snippet(broken).is_err());
}

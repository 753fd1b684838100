//! `report.html` in a real browser: Debian's headless Chromium loads the
//! report of the published SpheroLac campaign replayed (a calibration with
//! every kind of chart), and the page must show itself: every image
//! rendered, no console error, the calibrated values and the confirmation
//! in its text, and a screenshot that is not blank.
//!
//! The checks run in the page: a copy of the report gets a script that
//! waits for the images and writes what it finds into the document, which
//! Chromium's `--dump-dom` prints. The report itself carries no script.
//! Chromium comes from `.ci/install.sh`; without it the test fails and says
//! so.

use std::path::{Path, PathBuf};
use std::process::Command;

fn chromium() -> PathBuf {
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        if let Ok(o) = Command::new("sh")
            .arg("-c")
            .arg(format!("command -v {name}"))
            .output()
            && o.status.success()
        {
            let p = String::from_utf8_lossy(&o.stdout).trim().to_string();
            if !p.is_empty() {
                return PathBuf::from(p);
            }
        }
    }
    panic!(
        "no Chromium on PATH: the browser test needs Debian's chromium (run .ci/install.sh, which CI runs)"
    );
}

/// Chromium, headless, as root in a container may run it.
fn browser(args: &[&str]) -> std::process::Output {
    let profile = tempfile::tempdir().unwrap();
    Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--no-first-run",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(args)
        .output()
        .expect("Chromium starts")
}

fn url(path: &Path) -> String {
    format!("file://{}", path.canonicalize().unwrap().display())
}

/// The checks, run once every image has loaded or failed.
const PROBE: &str = r#"<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message || e.type)), true);
const origError = console.error;
console.error = function() { window.__errors.push(Array.from(arguments).join(' ')); origError.apply(console, arguments); };
window.addEventListener('load', () => {
  const imgs = Array.from(document.images);
  const broken = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt);
  const out = { images: imgs.length, broken: broken, errors: window.__errors,
                figures: document.querySelectorAll('figure').length,
                contents: document.querySelectorAll('nav.contents a').length,
                text: document.body.innerText };
  const pre = document.createElement('pre');
  pre.id = 'probe-result';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"#;

#[test]
fn the_report_shows_itself_in_a_browser() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let study = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/spherolac100-paper.toml");
    crate::common::repose_ok(&[
        "run".as_ref(),
        study.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--quiet".as_ref(),
    ]);
    let report = out.join("report.html");
    let html = std::fs::read_to_string(&report).expect("report.html written beside report.md");
    assert!(
        !html.to_lowercase().contains("<script"),
        "the report has no script"
    );
    let charts = std::fs::read_dir(out.join("charts")).unwrap().count();
    assert!(charts > 5, "{charts} charts");

    // The probe: the report with the checking script, in the same folder so
    // its links resolve as the report's do.
    let probe = out.join("probe.html");
    std::fs::write(
        &probe,
        html.replacen("<head>", &format!("<head>\n{PROBE}"), 1),
    )
    .unwrap();
    let o = browser(&["--virtual-time-budget=20000", "--dump-dom", &url(&probe)]);
    let dom = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let start = dom
        .find("<pre id=\"probe-result\">")
        .unwrap_or_else(|| panic!("the probe wrote no result; Chromium said:\n{stderr}"));
    let json = &dom[start + "<pre id=\"probe-result\">".len()..];
    let json = &json[..json.find("</pre>").unwrap()];
    let json = json
        .replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    let r: serde_json::Value = serde_json::from_str(&json).unwrap();
    println!(
        "browser: {} images, {} figures, {} contents entries, broken {}, errors {}",
        r["images"], r["figures"], r["contents"], r["broken"], r["errors"]
    );
    assert!(r["images"].as_u64().unwrap() >= 6, "{}", r["images"]);
    assert_eq!(r["broken"].as_array().unwrap().len(), 0, "{}", r["broken"]);
    assert_eq!(r["errors"].as_array().unwrap().len(), 0, "{}", r["errors"]);
    assert!(r["contents"].as_u64().unwrap() >= 5);
    let console: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains(":CONSOLE") && l.contains("probe.html"))
        .collect();
    assert!(console.is_empty(), "console messages: {console:?}");

    // The key numbers: each calibrated value as the report prints it, and
    // the confirmation's grade.
    let text = r["text"].as_str().unwrap();
    let cal: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("calibration/calibration.json")).unwrap(),
    )
    .unwrap();
    let chosen = cal["solutions"][0]["point"].as_array().unwrap();
    let free = cal["free"].as_array().unwrap();
    assert!(!free.is_empty());
    for f in free {
        let name = f["name"].as_str().unwrap();
        let v = chosen
            .iter()
            .find(|p| p["name"] == name)
            .and_then(|p| p["value"].as_f64())
            .unwrap_or_else(|| panic!("{name} not in the chosen point"));
        let shown = format!("{v:.4}");
        assert!(text.contains(&shown), "{name} = {shown} not in the page");
    }
    assert!(
        text.contains("Calibrated factors"),
        "no calibration in the page"
    );
    assert!(text.contains("Confirmation"), "no confirmation in the page");

    // A screenshot that is not blank.
    let shot = dir.path().join("report.png");
    let o = browser(&[
        "--window-size=1200,1600",
        &format!("--screenshot={}", shot.display()),
        &url(&report),
    ]);
    assert!(
        shot.exists(),
        "no screenshot: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let (w, h, ink) = ink_fraction(&shot);
    println!(
        "screenshot {w}×{h}, {:.1} % of the pixels not white",
        100.0 * ink
    );
    assert!(w == 1200 && h == 1600, "{w}×{h}");
    assert!(ink > 0.01, "a blank screenshot ({:.3} % ink)", 100.0 * ink);
}

/// Width, height and the fraction of pixels that are not near-white.
fn ink_fraction(png_path: &Path) -> (u32, u32, f64) {
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(png_path).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let px = &buf[..info.buffer_size()];
    let total = (info.width * info.height) as usize;
    let ink = px
        .chunks(channels)
        .filter(|p| p.iter().take(3).any(|&c| c < 235))
        .count();
    (info.width, info.height, ink as f64 / total as f64)
}

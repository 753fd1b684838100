//! Set-ups the tests share.

use repose::dem::*;

/// One material, one pair law for it and its walls: the world of the
/// solver's physics tests. `dt_fraction` is the step as a fraction of the
/// Rayleigh time of a grain of `radius`; the skin is half a radius.
pub struct OneMaterial {
    pub young: f64,
    pub poisson: f64,
    pub density: f64,
    pub coeffs: PairCoeffs,
    pub gravity: Vec3,
    pub radius: f64,
    pub dt_fraction: f64,
}

impl OneMaterial {
    /// The published softest powder (Y 2.6e7 Pa, nu 0.3, rho 1536 kg/m³)
    /// with the given pair law, no gravity, at 20 % of the Rayleigh time.
    pub fn powder(radius: f64, coeffs: PairCoeffs) -> Self {
        OneMaterial {
            young: 2.6e7,
            poisson: 0.3,
            density: 1536.0,
            coeffs,
            gravity: Vec3::zeros(),
            radius,
            dt_fraction: 0.2,
        }
    }

    pub fn material(&self) -> Material {
        Material {
            young: self.young,
            poisson: self.poisson,
            density: self.density,
        }
    }

    pub fn dt(&self) -> f64 {
        self.dt_fraction * rayleigh_time(self.radius, self.density, self.young, self.poisson)
    }

    pub fn config(&self) -> SimConfig {
        SimConfig {
            materials: vec![self.material()],
            pairs: vec![(0, 0, self.coeffs)],
            gravity: self.gravity,
            dt: self.dt(),
            skin: 0.5 * self.radius,
            guards: Guards::default(),
        }
    }

    /// The simulation, with a floor (the plane z = 0) if asked.
    pub fn simulation(&self, floor: bool) -> Simulation {
        let s = Simulation::new(self.config()).expect("a valid one-material set-up");
        if floor { with_floor(s) } else { s }
    }
}

/// Add the plane z = 0 as a wall of material 0.
pub fn with_floor(mut s: Simulation) -> Simulation {
    s.add_wall(Wall::plane(Vec3::zeros(), Vec3::z()).unwrap(), 0)
        .unwrap();
    s
}

/// A pair law.
pub fn coeffs(restitution: f64, sliding: f64, rolling: f64, cohesion: f64) -> PairCoeffs {
    PairCoeffs {
        restitution,
        sliding_friction: sliding,
        rolling_friction: rolling,
        cohesion,
    }
}

/// `repose run STUDY --out OUT --simulate-only` started in the background on
/// two threads, its output captured.
pub fn start_campaign(study: &str, out: &std::path::Path) -> std::process::Child {
    use std::process::{Command, Stdio};
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["run", study, "--out", &out.display().to_string()])
        .arg("--simulate-only")
        .env("RAYON_NUM_THREADS", "2")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Wait for a campaign: whether it succeeded, and its stdout and stderr.
pub fn finish_campaign(c: std::process::Child) -> (bool, String) {
    let o = c.wait_with_output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    (o.status.success(), text)
}

/// The stored records under `OUT/runs/` (path and text), in path order.
pub fn stored_records(out: &std::path::Path) -> Vec<(std::path::PathBuf, String)> {
    let Ok(dir) = std::fs::read_dir(out.join("runs")) else {
        return Vec::new();
    };
    let mut v: Vec<_> = dir
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| {
            let t = std::fs::read_to_string(&p).unwrap();
            (p, t)
        })
        .collect();
    v.sort();
    v
}

/// `OUT/results.csv` without its wall-time column: what two runs of the
/// same campaign must agree on.
pub fn table_without_wall(out: &std::path::Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let wall = header.iter().position(|h| *h == "wall_s").unwrap();
    std::iter::once(header.join(","))
        .chain(lines.map(|l| {
            let mut cells: Vec<&str> = l.split(',').collect();
            cells.remove(wall);
            cells.join(",")
        }))
        .collect()
}

/// SIGKILL a campaign, and return the records it had finished, which must
/// be some but not all of its `points` (the kill came mid-campaign).
pub fn kill_mid_campaign(
    mut c: std::process::Child,
    out: &std::path::Path,
    points: usize,
) -> Vec<(std::path::PathBuf, String)> {
    c.kill().unwrap(); // SIGKILL
    c.wait().unwrap();
    let finished = stored_records(out);
    assert!(
        !finished.is_empty() && finished.len() < points,
        "the kill came mid-campaign: {} records",
        finished.len()
    );
    finished
}

/// Every record is still as it was.
pub fn assert_unchanged(records: &[(std::path::PathBuf, String)]) {
    for (p, text) in records {
        assert_eq!(
            &std::fs::read_to_string(p).unwrap(),
            text,
            "{} changed",
            p.display()
        );
    }
}

/// A replay study named `name` of y = 20 + 10 a (with a little noise) over
/// a in [0, 1], six points, a linear fit, `extra` appended; its table is
/// written into `dir` (`y = "blocked"` records every run blocked).
pub fn replay_line_study(dir: &std::path::Path, name: &str, y: &str, extra: &str) -> String {
    let mut csv = String::from("a,y\n");
    for i in 0..6 {
        let a = i as f64 / 5.0;
        let v = if y == "blocked" {
            "blocked".to_string()
        } else {
            format!(
                "{}",
                20.0 + 10.0 * a + [0.02, -0.01, 0.03, -0.02, 0.0, 0.01][i]
            )
        };
        csv.push_str(&format!("{a},{v}\n"));
    }
    std::fs::write(dir.join("runs.csv"), csv).unwrap();
    format!(
        r#"[study]
name = "{name}"
[simulator]
kind = "replay"
table = "runs.csv"
[[factors]]
name = "a"
low = 0.0
high = 1.0
[design]
kind = "table"
points = [[0.0], [0.2], [0.4], [0.6], [0.8], [1.0]]
[[responses]]
name = "y"
[fit]
model = "linear"
bootstrap = false
{extra}"#
    )
}

/// `repose` with `args`, run to its end: its output, once it has
/// succeeded (its standard error is the message when it has not).
pub fn repose_ok<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> std::process::Output {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "repose {:?}: {}",
        args.iter()
            .map(|a| a.as_ref().to_string_lossy())
            .collect::<Vec<_>>(),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

//! The ParaView time series (`[scene.output] frames_every_ms`, `repose sim
//! --frames-every-ms`) read back by VTK itself: Debian's python3-vtk9 runs
//! tests/fixtures/vtk/read_series.py, which reads the `series.pvd` with
//! Python's xml module and every `.vtp` it names with
//! `vtkXMLPolyDataReader`, and prints what it found as JSON; the test
//! compares that with what repose knows (frame times, grains per frame, a
//! grain's position by id). Without python3-vtk9 the test fails and says
//! how to install it: `.ci/install.sh` does, as CI does.

use repose::scene::{SceneParams, run_scene};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

const READER: &str = "tests/fixtures/vtk/read_series.py";

/// An interpreter whose VTK imports: `REPOSE_VTK_PYTHON` if set, else
/// `python3` on the path, else Debian's own (python3-vtk9 installs into
/// the system interpreter, which a pyenv or venv `python3` shadows).
fn vtk_python() -> String {
    let candidates: Vec<String> = std::env::var("REPOSE_VTK_PYTHON")
        .into_iter()
        .chain(["python3".to_string(), "/usr/bin/python3".to_string()])
        .collect();
    for py in &candidates {
        let ok = Command::new(py)
            .args(["-c", "import vtkmodules.vtkIOXML"])
            .output()
            .is_ok_and(|o| o.status.success());
        if ok {
            return py.clone();
        }
    }
    panic!(
        "no Python with VTK (tried {}): install Debian's python3-vtk9 with .ci/install.sh (CI installs it), or point REPOSE_VTK_PYTHON at an interpreter that imports vtkmodules",
        candidates.join(", ")
    );
}

/// What VTK read from the series in `dir`, with the grain `id` followed.
fn read_series(dir: &Path, id: u64) -> Value {
    let out = Command::new(vtk_python())
        .arg(READER)
        .arg(dir.join("series.pvd"))
        .arg(id.to_string())
        .output()
        .expect("run the reader");
    assert!(
        out.status.success(),
        "{READER} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the reader prints JSON")
}

/// The first grain of a dump: its id and centre, as written.
fn first_dump_grain(path: &Path) -> (u64, [f64; 3]) {
    let text = std::fs::read_to_string(path).unwrap();
    let row = text
        .lines()
        .skip_while(|l| !l.starts_with("ITEM: ATOMS"))
        .nth(1)
        .unwrap();
    let f: Vec<&str> = row.split_whitespace().collect();
    let x = |k: usize| f[k].parse::<f64>().unwrap();
    (f[0].parse().unwrap(), [x(1), x(2), x(3)])
}

fn arrays_of(frame: &Value) -> Vec<(String, u64)> {
    frame["arrays"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), v.as_u64().unwrap()))
        .collect()
}

#[test]
fn a_scene_runs_fill_reads_back_frame_by_frame() {
    // The tiny scene of scene_run.rs, its fill only (porosity alone).
    let mut s = crate::scene_run::tiny();
    s.output.frames_every_ms = Some(25.0);
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    s.output.frames_dir = Some(frames.to_string_lossy().into_owned());
    s.output.dump_dir = Some(dir.path().to_string_lossy().into_owned());
    let o = run_scene(
        &s,
        &SceneParams::new(),
        &["porosity_pct".to_string()],
        5,
        None,
    )
    .unwrap();
    assert_eq!(o.stages.len(), 1, "{:?}", o.stages);
    let end = o.stages[0].end_time_s;
    // Every 25 ms from the start, and the fill's end.
    let mut want: Vec<f64> = (0..)
        .map(|k| k as f64 * 0.025)
        .take_while(|t| *t <= end + 1e-9)
        .collect();
    if (want.last().unwrap() - end).abs() > 1e-9 {
        want.push(end);
    }
    let (id, centre) = first_dump_grain(&dir.path().join("fill.dump"));
    let got = read_series(&frames, id);
    let seen = got["frames"].as_array().unwrap();
    let times: Vec<f64> = seen.iter().map(|f| f["time"].as_f64().unwrap()).collect();
    assert_eq!(times.len(), want.len(), "{times:?} against {want:?}");
    for (t, w) in times.iter().zip(&want) {
        assert!((t - w).abs() < 1e-9, "{times:?} against {want:?}");
    }
    for f in seen {
        // The poured fill inserts every grain before the first step.
        assert_eq!(f["points"], 300, "{f}");
        assert_eq!(f["verts"], 300, "{f}");
        assert_eq!(f["walls"], "walls_000.vtp", "{f}");
        assert_eq!(
            arrays_of(f),
            [
                ("angular_velocity".to_string(), 3),
                ("contacts".to_string(), 1),
                ("id".to_string(), 1),
                ("radius".to_string(), 1),
                ("velocity".to_string(), 3),
                ("wall_contacts".to_string(), 1)
            ]
        );
    }
    // The last frame is the fill's end state, which fill.dump holds: the
    // same grain at the same place, bit for bit.
    let last = seen.last().unwrap();
    let p: Vec<f64> = last["position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(p, centre, "grain {id}");
    assert_eq!(last["radius"], 0.001);
    // A settled bed touches: contacts counted once per grain of each pair.
    let contacts = last["contacts_total"].as_u64().unwrap();
    assert!(contacts > 300 && contacts.is_multiple_of(2), "{contacts}");
    assert_eq!(seen[0]["contacts_total"], 0, "grains inserted apart");
    let walls = &got["walls"]["walls_000.vtp"];
    assert!(walls["triangles"].as_u64().unwrap() > 100, "{walls}");
    assert_eq!(walls["cell_arrays"], serde_json::json!(["wall"]));
    // The run says what its series holds and cost: the frames VTK read,
    // every file of the folder, a writing time within the run's.
    let written = o.frames.as_ref().expect("the run reports its series");
    assert_eq!(written.frames, seen.len());
    let on_disk: u64 = std::fs::read_dir(&frames)
        .unwrap()
        .map(|e| e.unwrap().metadata().unwrap().len())
        .sum();
    assert_eq!(written.bytes, on_disk);
    assert!(
        written.seconds > 0.0 && written.seconds < o.wall_seconds,
        "{written:?}"
    );
    assert!(
        written
            .note(o.wall_seconds)
            .starts_with(&format!("time series: {} frames, ", seen.len())),
        "{}",
        written.note(o.wall_seconds)
    );

    // The frames change nothing of the run: without them the same fill
    // ends in the same state, bit for bit, with the same porosity.
    let plain = tempfile::tempdir().unwrap();
    s.output.frames_every_ms = None;
    s.output.frames_dir = None;
    s.output.dump_dir = Some(plain.path().to_string_lossy().into_owned());
    let q = run_scene(
        &s,
        &SceneParams::new(),
        &["porosity_pct".to_string()],
        5,
        None,
    )
    .unwrap();
    assert!(q.frames.is_none(), "no series asked, none reported");
    assert_eq!(q.responses["porosity_pct"], o.responses["porosity_pct"]);
    assert_eq!(
        std::fs::read_to_string(plain.path().join("fill.dump")).unwrap(),
        std::fs::read_to_string(dir.path().join("fill.dump")).unwrap()
    );
}

#[test]
fn repose_sim_writes_a_deflated_series_and_new_walls_when_the_stopper_goes() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    crate::common::repose_ok(&[
        "sim".as_ref(),
        "tests/fixtures/dem/funnel_small.toml".as_ref(),
        "--quiet".as_ref(),
        "--frames-every-ms".as_ref(),
        "20".as_ref(),
        "--frames-zlib".as_ref(),
        "--frames-dir".as_ref(),
        frames.as_os_str(),
    ]);
    let head = std::fs::read(frames.join("particles_000000.vtp")).unwrap();
    assert!(String::from_utf8_lossy(&head[..400]).contains("compressor=\"vtkZLibDataCompressor\""));
    // The grain with id 0 is the first inserted.
    let got = read_series(&frames, 0);
    let seen = got["frames"].as_array().unwrap();
    // 0.12 s of simulation: a frame at the step nearest each 20 ms, and
    // the end's own frame unless the last of those is the end (within the
    // step, about 5 µs here).
    let times: Vec<f64> = seen.iter().map(|f| f["time"].as_f64().unwrap()).collect();
    assert!(times.len() == 7 || times.len() == 8, "{times:?}");
    for (k, t) in times.iter().enumerate() {
        let want = 0.02 * k.min(6) as f64;
        assert!((t - want).abs() < 1e-5, "frame {k}: {times:?}");
        assert_eq!(seen[k]["points"], 300);
        assert!(seen[k]["position"].is_array(), "grain 0 in frame {k}");
        // The disk stopper is removed at 0.05 s: the walls change once.
        let walls = if *t < 0.05 {
            "walls_000.vtp"
        } else {
            "walls_001.vtp"
        };
        assert_eq!(seen[k]["walls"], walls, "{t}");
    }
    let tri = |f: &str| got["walls"][f]["triangles"].as_u64().unwrap();
    assert!(tri("walls_001.vtp") < tri("walls_000.vtp"));
    // Grain 0 fell: lower at the end than at the start.
    let z = |f: &Value| f["position"][2].as_f64().unwrap();
    assert!(z(seen.last().unwrap()) < z(&seen[0]));
}

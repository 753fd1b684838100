//! End-state snapshots in LIGGGHTS' `custom` dump format (`ITEM: ATOMS id
//! x y z radius`): LIGGGHTS writes them from the template, repose's scene
//! writes the same files for its own runs (`output.dump_dir`), and one
//! reader feeds both to the end-state measurement, so a stored run can be
//! measured again, by the same code, without simulating it again.

use std::fmt::Write as _;
use std::path::Path;

/// Write one snapshot (ids, centres and radii in m) at `step`.
pub fn write_dump(
    path: &Path,
    step: u64,
    ids: &[u64],
    positions: &[[f64; 3]],
    radii: &[f64],
) -> Result<(), String> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (p, r) in positions.iter().zip(radii) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k] - r);
            hi[k] = hi[k].max(p[k] + r);
        }
    }
    if positions.is_empty() {
        (lo, hi) = ([0.0; 3], [0.0; 3]);
    }
    let mut out = String::with_capacity(64 * positions.len() + 200);
    let _ = write!(
        out,
        "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n",
        positions.len()
    );
    for k in 0..3 {
        let _ = writeln!(out, "{:e} {:e}", lo[k], hi[k]);
    }
    out.push_str("ITEM: ATOMS id x y z radius\n");
    for ((id, p), r) in ids.iter().zip(positions).zip(radii) {
        // Shortest round-trip form: the reader gets the same bits back.
        let _ = writeln!(out, "{id} {:?} {:?} {:?} {:?}", p[0], p[1], p[2], r);
    }
    crate::util::atomic::write_atomic(path, out.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Centres and radii of the last snapshot of a LIGGGHTS `custom` dump with
/// columns x y z radius.
pub fn read_dump(path: &Path) -> Result<(Vec<[f64; 3]>, Vec<f64>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            format!("LIGGGHTS wrote no dump {}", path.display())
        } else {
            format!("cannot read {}: {e}", path.display())
        }
    })?;
    let mut last: Option<(Vec<[f64; 3]>, Vec<f64>)> = None;
    let mut lines = text.lines().enumerate();
    while let Some((_, line)) = lines.next() {
        let Some(cols) = line.strip_prefix("ITEM: ATOMS") else {
            continue;
        };
        let cols: Vec<&str> = cols.split_whitespace().collect();
        let col = |n: &str| {
            cols.iter().position(|c| *c == n).ok_or_else(|| {
                format!(
                    "{}: the dump has no column `{n}` (columns: {})",
                    path.display(),
                    cols.join(" ")
                )
            })
        };
        let (ix, iy, iz, ir) = (col("x")?, col("y")?, col("z")?, col("radius")?);
        let (mut pos, mut rad) = (Vec::new(), Vec::new());
        for (n, row) in lines.by_ref() {
            if row.starts_with("ITEM:") {
                break;
            }
            let f: Vec<&str> = row.split_whitespace().collect();
            let get = |i: usize| -> Result<f64, String> {
                f.get(i).and_then(|t| t.parse().ok()).ok_or_else(|| {
                    format!(
                        "{} line {}: not a particle row: `{row}`",
                        path.display(),
                        n + 1
                    )
                })
            };
            pos.push([get(ix)?, get(iy)?, get(iz)?]);
            rad.push(get(ir)?);
        }
        last = Some((pos, rad));
    }
    last.ok_or_else(|| format!("{}: no `ITEM: ATOMS` snapshot", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dump_reader_takes_the_last_snapshot() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("a.dump");
        std::fs::write(
            &f,
            "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS mm mm mm\n0 1\n0 1\n0 1\nITEM: ATOMS id x y z radius\n1 0 0 0 0.1\n\
             ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS mm mm mm\n0 1\n0 1\n0 1\nITEM: ATOMS id x y z radius\n1 1 2 3 0.5\n2 4 5 6 0.25\n",
        )
        .unwrap();
        let (p, r) = read_dump(&f).unwrap();
        assert_eq!(p, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        assert_eq!(r, vec![0.5, 0.25]);
    }

    #[test]
    fn written_dumps_read_back_bit_for_bit() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("fill.dump");
        let pos = [[0.1, -2.5e-3, 1.0 / 3.0], [1e-7, 0.0, -0.0]];
        let rad = [3.45e-4, 0.1 + 0.2];
        write_dump(&f, 17, &[4, 9], &pos, &rad).unwrap();
        let (p, r) = read_dump(&f).unwrap();
        assert_eq!(p, pos.to_vec());
        assert_eq!(r, rad.to_vec());
    }
}

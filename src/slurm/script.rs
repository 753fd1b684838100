//! The job-array script and its submission.
//!
//! Retries: each array task loops `repose run-point` up to `1 + retries`
//! times (with `--retry-failed`, so a recorded failure is run again) and
//! exits non-zero only when every attempt failed. A loop inside the task
//! (rather than `scontrol requeue`) keeps the retry count in the script,
//! works without accounting or requeue permissions, and keeps the task's
//! allocation between attempts.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Resources and limits of a submission.
#[derive(Clone, Debug, Default)]
pub struct ArrayOptions {
    pub max_parallel: Option<usize>,
    pub partition: Option<String>,
    /// Slurm time limit per task (`--time`), e.g. `30:00`.
    pub time: Option<String>,
    pub cpus: Option<usize>,
    /// Attempts after the first.
    pub retries: u32,
}

/// `1,3,5%N`: the array ids (1-based point numbers) and the cap.
pub fn array_spec(indices: &[usize], max_parallel: Option<usize>) -> String {
    let mut s: Vec<String> = Vec::new();
    // Runs of consecutive ids as ranges keep the line short for big designs.
    let mut i = 0;
    while i < indices.len() {
        let start = indices[i] + 1;
        let mut end = start;
        while i + 1 < indices.len() && indices[i + 1] + 1 == end + 1 {
            end += 1;
            i += 1;
        }
        s.push(if end > start {
            format!("{start}-{end}")
        } else {
            start.to_string()
        });
        i += 1;
    }
    let mut spec = s.join(",");
    if let Some(n) = max_parallel {
        spec.push_str(&format!("%{n}"));
    }
    spec
}

/// Quote a word for a POSIX shell.
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The text of `array.sh`. Paths must be absolute (tasks start elsewhere).
pub fn array_script(
    repose: &Path,
    study: &Path,
    out: &Path,
    job_name: &str,
    indices: &[usize],
    opts: &ArrayOptions,
) -> String {
    let logs = super::slurm_dir(out).join("logs");
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!("#SBATCH --job-name={}\n", sh_quote(job_name)));
    s.push_str(&format!(
        "#SBATCH --array={}\n",
        array_spec(indices, opts.max_parallel)
    ));
    s.push_str(&format!(
        "#SBATCH --output={}\n",
        logs.join("%A_%a.out").display()
    ));
    s.push_str("#SBATCH --ntasks=1\n");
    if let Some(c) = opts.cpus {
        s.push_str(&format!("#SBATCH --cpus-per-task={c}\n"));
    }
    if let Some(p) = &opts.partition {
        s.push_str(&format!("#SBATCH --partition={}\n", sh_quote(p)));
    }
    if let Some(t) = &opts.time {
        s.push_str(&format!("#SBATCH --time={}\n", sh_quote(t)));
    }
    s.push_str(&format!(
        "# Written by `repose submit`: one task per pending design point (the\n\
         # task id is the point's number); each task tries up to {} time(s).\n",
        opts.retries + 1
    ));
    s.push_str(&format!(
        "REPOSE={}\nSTUDY={}\nOUT={}\nATTEMPTS={}\n",
        sh_quote(&repose.display().to_string()),
        sh_quote(&study.display().to_string()),
        sh_quote(&out.display().to_string()),
        opts.retries + 1
    ));
    s.push_str(
        r#"I="${SLURM_ARRAY_TASK_ID:?not a Slurm array task}"
for attempt in $(seq 1 "$ATTEMPTS"); do
    echo "repose run-point: point $I, attempt $attempt of $ATTEMPTS on $(hostname)"
    if "$REPOSE" run-point "$STUDY" --out "$OUT" --index "$I" --attempt "$attempt" --retry-failed; then
        exit 0
    fi
    echo "attempt $attempt of point $I failed" >&2
done
exit 1
"#,
    );
    s
}

/// Write the script; returns its path.
pub fn write_script(out: &Path, text: &str) -> Result<PathBuf, String> {
    let dir = super::slurm_dir(out);
    std::fs::create_dir_all(dir.join("logs"))
        .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let path = dir.join("array.sh");
    crate::util::atomic::write_atomic(&path, text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(path)
}

/// Submit with `sbatch --parsable`; returns the job id and records it in
/// `jobs.txt`.
pub fn submit(out: &Path, script: &Path) -> Result<String, String> {
    let o = Command::new("sbatch")
        .arg("--parsable")
        .arg(script)
        .output()
        .map_err(|e| format!("cannot run sbatch: {e} (is Slurm installed and on PATH?)"))?;
    if !o.status.success() {
        return Err(format!(
            "sbatch failed ({}): {}",
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    let text = String::from_utf8_lossy(&o.stdout);
    // `--parsable` prints `jobid` or `jobid;cluster`.
    let id = text
        .trim()
        .split(';')
        .next()
        .filter(|s| !s.is_empty() && s.chars().all(|c| c.is_ascii_digit()))
        .ok_or_else(|| format!("sbatch printed `{}`, not a job id", text.trim()))?
        .to_string();
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(super::jobs_file(out))
        .map_err(|e| format!("cannot record the job id: {e}"))?;
    writeln!(f, "{id}").map_err(|e| format!("cannot record the job id: {e}"))?;
    Ok(id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_ids_are_point_numbers_with_ranges() {
        assert_eq!(array_spec(&[0, 1, 2, 4, 6, 7], Some(3)), "1-3,5,7-8%3");
        assert_eq!(array_spec(&[9], None), "10");
    }

    #[test]
    fn quoting() {
        assert_eq!(sh_quote("/a/b.toml"), "/a/b.toml");
        assert_eq!(sh_quote("a b'c"), "'a b'\\''c'");
    }
}

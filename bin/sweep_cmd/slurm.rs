//! `--backend slurm`: `sweep.sbatch`, a job array over the manifest's indices, submitted with
//! `sbatch`.

use super::manifest::Manifest;
use crate::ExitCode;
use crate::cli::SweepArgs;
use skyrs_framework::output::write_atomic;
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

/// The sbatch script of a sweep: one array task per manifest entry.
pub fn sbatch_script(args: &SweepArgs, manifest: &Manifest, out: &Path, exe: &Path) -> String {
    let n = manifest.entries.len();
    let mut array = format!("0-{}", n.saturating_sub(1));
    if let Some(k) = args.max_parallel {
        let _ = write!(array, "%{k}");
    }
    let name = out
        .file_name()
        .map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    let mut s = String::from("#!/bin/bash\n");
    let _ = writeln!(
        s,
        "# skyrs sweep: {n} runs, one array task each; collect with"
    );
    let _ = writeln!(s, "#   {} sweep --collect {}", exe.display(), out.display());
    let _ = writeln!(s, "#SBATCH --job-name=skyrs-{name}");
    let _ = writeln!(s, "#SBATCH --array={array}");
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --cpus-per-task=1");
    let _ = writeln!(s, "#SBATCH --output={}/slurm/%A_%a.out", out.display());
    if let Some(p) = &args.partition {
        let _ = writeln!(s, "#SBATCH --partition={p}");
    }
    if let Some(t) = &args.time {
        let _ = writeln!(s, "#SBATCH --time={t}");
    }
    // A task that is requeued (preemption, node failure) resumes its run from its checkpoint.
    let _ = writeln!(s, "#SBATCH --requeue");
    s.push_str("set -euo pipefail\n");
    let _ = writeln!(
        s,
        "exec {} sweep --manifest {} --index \"$SLURM_ARRAY_TASK_ID\"",
        shell_quote(&exe.display().to_string()),
        shell_quote(&out.join("manifest.tsv").display().to_string())
    );
    s
}

fn shell_quote(s: &str) -> String {
    if s.chars()
        .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

pub(super) fn submit_slurm(args: &SweepArgs, manifest: &Manifest, out: &Path) -> ExitCode {
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: cannot find the skyrs executable: {e}");
            return ExitCode::BadInput;
        }
    };
    let script = sbatch_script(args, manifest, out, &exe);
    let path = out.join("sweep.sbatch");
    if let Err(e) = std::fs::create_dir_all(out.join("slurm"))
        .and_then(|_| write_atomic(&path, script.as_bytes()))
    {
        eprintln!("error: cannot write `{}`: {e}", path.display());
        return ExitCode::BadInput;
    }
    if args.dry_run {
        print!("{script}");
        eprintln!(
            "dry run: wrote {} and {}; submit with `sbatch {}`",
            out.join("manifest.tsv").display(),
            path.display(),
            path.display()
        );
        return ExitCode::Ok;
    }
    let output = match Command::new("sbatch").arg("--parsable").arg(&path).output() {
        Ok(o) => o,
        Err(e) => {
            eprintln!(
                "error: cannot run sbatch: {e} (is Slurm installed? --dry-run prints the script)"
            );
            return ExitCode::RunFailed;
        }
    };
    if !output.status.success() {
        eprintln!(
            "error: sbatch failed: {}",
            String::from_utf8_lossy(&output.stderr).trim()
        );
        return ExitCode::RunFailed;
    }
    // `--parsable` prints `JOBID` or `JOBID;CLUSTER`.
    let stdout = String::from_utf8_lossy(&output.stdout);
    let job = stdout.trim().split(';').next().unwrap_or("").to_string();
    let _ = write_atomic(&out.join("slurm-job"), format!("{job}\n").as_bytes());
    println!("{job}");
    eprintln!(
        "submitted job array {job} ({} tasks); when `squeue -j {job}` is empty: skyrs sweep --collect {}",
        manifest.entries.len(),
        out.display()
    );
    ExitCode::Ok
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_quoting() {
        assert_eq!(shell_quote("/a/b-c_d.tsv"), "/a/b-c_d.tsv");
        assert_eq!(shell_quote("/a b/it's"), "'/a b/it'\\''s'");
    }
}

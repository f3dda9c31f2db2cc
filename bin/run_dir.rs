//! A run directory belongs to one run. `skyrs run` holds an advisory lock on `run.lock` in it
//! for as long as it lives, so a second run (or resume) on the same directory is refused
//! instead of interleaving its files with the first's; and a fresh run refuses a directory
//! that holds another run's `run.json` (docs/reliability.md).

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::Path;
use std::sync::OnceLock;

/// The lock file's name in a run directory.
pub const LOCK_FILE: &str = "run.lock";

/// The lock, held until the process exits (the system releases it then, also after a crash
/// or `kill -9`, so a stale lock file never blocks a later run).
static HELD: OnceLock<File> = OnceLock::new();

/// Takes the lock of run directory `dir` for the rest of the process, or says which process
/// holds it.
pub fn lock(dir: &Path) -> Result<(), String> {
    let path = dir.join(LOCK_FILE);
    let mut file = OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(&path)
        .map_err(|e| format!("error: cannot open `{}`: {e}", path.display()))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            let holder = match holder.trim() {
                "" => String::new(),
                pid => format!(" (process {pid})"),
            };
            return Err(format!(
                "error: another run is using `{}`{holder}\n  = hint: wait for it to end, or choose another --out",
                dir.display()
            ));
        }
        Err(TryLockError::Error(e)) => {
            return Err(format!("error: cannot lock `{}`: {e}", path.display()));
        }
    }
    // Who holds it, for the message above; the lock itself is what counts.
    let _ = file
        .set_len(0)
        .and_then(|()| file.rewind())
        .and_then(|()| writeln!(file, "{}", std::process::id()));
    let _ = HELD.set(file);
    Ok(())
}

/// The options that make a run itself: two runs with the same ones are the same run (started
/// again), anything else is another run.
const IDENTITY: [&str; 7] = [
    "agent",
    "seed",
    "episodes",
    "overrides",
    "path",
    "greedy",
    "load",
];

/// Refuses to start a fresh run with settings `new` (as `run.json` records them) in `dir` if
/// `dir` holds the `run.json` of another run.
pub fn check_reuse(dir: &Path, new: &serde_json::Value) -> Result<(), String> {
    let path = dir.join("run.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let old: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    let differs: Vec<&str> = IDENTITY
        .into_iter()
        .filter(|k| old.get(k).unwrap_or(&serde_json::Value::Null) != &new[k])
        .collect();
    if differs.is_empty() {
        return Ok(());
    }
    Err(format!(
        "error: `{}` holds another run (its `run.json` differs in: {})\n  = hint: continue that run with `skyrs run --resume {}`, or choose another --out",
        dir.display(),
        differs.join(", "),
        dir.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn another_run_is_refused_the_same_one_is_not() {
        let dir = std::env::temp_dir().join(format!("skyrs-reuse-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let run = serde_json::json!({ "agent": "a.agent", "seed": 1, "episodes": 10,
            "overrides": [], "path": [], "greedy": false, "load": null, "checkpoint_every": null });
        check_reuse(&dir, &run).unwrap();
        std::fs::write(dir.join("run.json"), run.to_string()).unwrap();
        check_reuse(&dir, &run).unwrap();
        let mut other = run.clone();
        other["seed"] = 2.into();
        let e = check_reuse(&dir, &other).unwrap_err();
        assert!(
            e.contains("differs in: seed") && e.contains("--resume"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

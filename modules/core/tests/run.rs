//! The maze tutorial through the engine's `Run`, the lifecycle `skyrs run` uses: the files a run
//! leaves, refused directories, an interrupt at an episode boundary, and a resume that gives
//! the bytes of a straight run.

use skyrs_framework::run::{
    Host, LOCK_FILE, PARAMS_FILE, RESOLVED_FILE, RUN_FILE, ResumeOptions, Run, RunSettings,
    StartError,
};
use skyrs_framework::runtime::CHECKPOINT_FILE;
use skyrs_framework::{Outcome, RunReport};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

fn maze(episodes: u64) -> RunSettings {
    let agent = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../agents/tutorial/maze-ql.agent");
    RunSettings {
        episodes: Some(episodes),
        ..RunSettings::new(agent, 1)
    }
}

fn host() -> Host {
    let mut registry = skyrs_api::Registry::new();
    skyrs_modules_core::register(&mut registry);
    Host::new(registry)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skyrs-run-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn execute(settings: RunSettings, dir: &Path) -> RunReport {
    Run::fresh(settings, Some(dir), &mut host())
        .unwrap_or_else(|e| panic!("{}", e.render()))
        .execute()
}

#[test]
fn a_run_leaves_its_description_logs_checkpoint_and_parameters() {
    let dir = scratch("files");
    let report = execute(maze(5), &dir);
    assert_eq!(report.result.as_ref().unwrap(), &Outcome::Completed);
    assert!(report.flushed.is_ok() && report.params.is_ok());
    assert_eq!(
        report.checkpoint,
        Some(4),
        "the default cadence writes before the last"
    );
    assert!(report.last_return.is_some());
    for f in [
        RUN_FILE,
        RESOLVED_FILE,
        LOCK_FILE,
        PARAMS_FILE,
        CHECKPOINT_FILE,
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let episodes = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    assert_eq!(episodes.lines().count(), 1 + 5);
    assert_eq!(RunSettings::recorded_episodes(&dir), Some(5));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_locked_or_foreign_directory_is_refused() {
    let dir = scratch("refused");
    let first = Run::fresh(maze(3), Some(&dir), &mut host()).unwrap();
    let locked = Run::fresh(maze(3), Some(&dir), &mut host()).err().unwrap();
    assert!(matches!(locked, StartError::Locked { .. }), "{locked}");
    first.execute();
    let other = RunSettings { seed: 2, ..maze(3) };
    let e = Run::fresh(other, Some(&dir), &mut host()).err().unwrap();
    assert!(matches!(e, StartError::AnotherRun { .. }), "{e}");
    assert!(e.render().contains("differs in: seed"), "{}", e.render());
    // The same run again starts afresh.
    Run::fresh(maze(3), Some(&dir), &mut host()).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_interrupted_run_resumed_matches_a_straight_run() {
    let straight = scratch("straight");
    execute(maze(12), &straight).result.unwrap();

    let dir = scratch("interrupted");
    let mut run = Run::fresh(maze(12), Some(&dir), &mut host()).unwrap();
    let flag = run.interrupt_flag();
    run.on_progress(move |p| {
        if p.episodes_done == 5 {
            flag.store(true, Ordering::SeqCst);
        }
    });
    let report = run.execute();
    assert_eq!(report.result.as_ref().unwrap(), &Outcome::Interrupted);
    assert_eq!((report.episode, report.checkpoint), (5, Some(5)));
    drop(report);

    let e = Run::resume(
        &dir,
        ResumeOptions {
            episodes: Some(5),
            ..ResumeOptions::default()
        },
        &mut host(),
    )
    .err()
    .unwrap();
    assert!(matches!(e, StartError::EpisodesDone { done: 5, .. }), "{e}");
    let run = Run::resume(&dir, ResumeOptions::default(), &mut host()).unwrap();
    assert_eq!(run.first_episode(), 5);
    run.execute().result.unwrap();
    for f in ["episodes.csv", PARAMS_FILE] {
        assert_eq!(
            std::fs::read(straight.join(f)).unwrap(),
            std::fs::read(dir.join(f)).unwrap(),
            "{f}"
        );
    }
    std::fs::remove_dir_all(&straight).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_directory_without_a_checkpoint_is_not_resumed() {
    let dir = scratch("no-checkpoint");
    std::fs::create_dir_all(&dir).unwrap();
    let e = Run::resume(&dir, ResumeOptions::default(), &mut host())
        .err()
        .unwrap();
    assert!(matches!(e, StartError::ReadRunFile { .. }), "{e}");
    assert!(
        !dir.join(LOCK_FILE).exists(),
        "no lock in a directory that holds no run"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

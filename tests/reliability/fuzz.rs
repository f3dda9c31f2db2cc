//! No mutated or generated agent text crashes the loader, and no damaged checkpoint makes a
//! resume panic; and the long stable fuzz driver.

use crate::agent_fuzz::{Generator, Mutator, Verdict, check_agent_text, check_agent_text_with};
use crate::checkpoint_fuzz;
use crate::helpers::{repo, scratch};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Every agent file and bad-input case, read once.
fn corpus() -> Vec<(PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "agent" || e == "inc") {
                out.push(p);
            }
        }
    }
    let root = repo();
    let mut files = Vec::new();
    walk(&root.join("agents"), &mut files);
    walk(&root.join("tests/cases"), &mut files);
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect()
}

/// Mutates the corpus `rounds` times (or until `until`) from `seed`, checking every text.
/// Returns (mutations, loaded, rejected) and the failures, at most five texts per kind.
fn mutation_rounds(
    seed: u64,
    rounds: usize,
    until: Option<Instant>,
) -> (usize, usize, usize, Vec<String>) {
    let corpus = corpus();
    assert!(corpus.len() > 20, "corpus too small: {}", corpus.len());
    let search = repo().join("agents");
    let mut m = Mutator::new(seed);
    let (mut loaded, mut rejected, mut done) = (0, 0, 0);
    let mut kinds: HashMap<String, usize> = HashMap::new();
    let mut failures = Vec::new();
    while done < rounds && until.is_none_or(|t| Instant::now() < t) {
        let (path, text) = &corpus[m.below(corpus.len())];
        let donor = &corpus[m.below(corpus.len())].1;
        let mutated = m.mutate(text, donor);
        match check_agent_text(path, &mutated, &search) {
            Ok(Verdict::Loaded) => loaded += 1,
            Ok(Verdict::Rejected) => rejected += 1,
            Err(why) => {
                // The first 60 characters of the message stand for the bug.
                let kind: String = why.chars().take(60).collect();
                let seen = kinds.entry(kind).or_default();
                *seen += 1;
                if *seen <= 5 {
                    failures.push(format!(
                        "mutation {done} of {}: {why}\n--- text ---\n{mutated}\n------------",
                        path.display()
                    ));
                }
            }
        }
        done += 1;
    }
    (done, loaded, rejected, failures)
}

#[test]
fn the_unmutated_corpus_loads_or_is_rejected_with_a_span() {
    let search = repo().join("agents");
    for (path, text) in corpus() {
        if let Err(why) = check_agent_text(&path, &text, &search) {
            panic!("{}: {why}", path.display());
        }
    }
}

#[test]
fn thousands_of_mutated_agents_never_crash_the_loader() {
    let (done, loaded, rejected, failures) = mutation_rounds(0x5eed_0007, 5000, None);
    eprintln!("{done} mutations: {loaded} loaded, {rejected} rejected with a diagnostic");
    assert!(
        failures.is_empty(),
        "{} mutated agent(s) broke the loader:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
    assert!(
        rejected > done / 4,
        "mutations too tame: {rejected} of {done} rejected"
    );
}

/// Loads `rounds` generated agents (or until `until`) from `seed`; as `mutation_rounds`.
fn generated_rounds(
    seed: u64,
    rounds: usize,
    until: Option<Instant>,
) -> (usize, usize, usize, Vec<String>) {
    let search = repo().join("agents");
    let path = search.join("generated.agent");
    let mut g = Generator::new(seed);
    let (mut loaded, mut rejected, mut done) = (0, 0, 0);
    let mut failures = Vec::new();
    while done < rounds && until.is_none_or(|t| Instant::now() < t) {
        let (text, sets) = g.agent();
        match check_agent_text_with(&path, &text, &search, &sets) {
            Ok(Verdict::Loaded) => loaded += 1,
            Ok(Verdict::Rejected) => rejected += 1,
            Err(why) if failures.len() < 5 => {
                let shown: String = text.chars().take(4000).collect();
                failures.push(format!(
                    "generated agent {done} (seed {seed}): {why}\n--set {sets:?}\n--- text ---\n{shown}\n------------"
                ));
            }
            Err(_) => {}
        }
        done += 1;
    }
    (done, loaded, rejected, failures)
}

/// Resumes the maze from `rounds` damaged checkpoints (or until `until`) from `seed`.
/// Returns (rounds, accepted, refused) and the panics.
fn checkpoint_rounds(
    seed: u64,
    rounds: usize,
    until: Option<Instant>,
) -> (usize, usize, usize, Vec<String>) {
    let dir = scratch(&format!("checkpoint-fuzz-{seed}"));
    let base = checkpoint_fuzz::Seed::new(&dir.join("seed"));
    let mut m = Mutator::new(seed);
    let (mut accepted, mut refused, mut done) = (0, 0, 0);
    let mut failures = Vec::new();
    while done < rounds && until.is_none_or(|t| Instant::now() < t) {
        match checkpoint_fuzz::one_round(&base, &mut m, &dir.join("run")) {
            Ok(true) => accepted += 1,
            Ok(false) => refused += 1,
            Err(why) if failures.len() < 5 => failures.push(format!(
                "damaged checkpoint {done} (seed {seed}): panicked: {why}"
            )),
            Err(_) => {}
        }
        done += 1;
    }
    (done, accepted, refused, failures)
}

/// The structure-aware generator: agents with nesting, composite chains, sizes and `--set`
/// texts drawn on both sides of the loader's limits.
#[test]
fn generated_agents_never_crash_the_loader() {
    let (done, loaded, rejected, failures) = generated_rounds(0x6e4e_0001, 1500, None);
    eprintln!("{done} generated agents: {loaded} loaded, {rejected} rejected with a diagnostic");
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert!(
        rejected > done / 2,
        "generator too tame: {rejected} of {done} rejected"
    );
    assert!(
        loaded > done / 20,
        "generator too wild: {loaded} of {done} loaded"
    );
}

#[test]
fn damaged_checkpoints_are_refused_or_resumed_never_a_panic() {
    let (done, accepted, refused, failures) = checkpoint_rounds(0xc4e6_0001, 300, None);
    eprintln!("{done} damaged checkpoints: {accepted} resumed, {refused} refused");
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert!(
        refused > done / 3,
        "damage too tame: {refused} of {done} refused"
    );
}

/// The stable-Rust fuzz driver: the mutation test's body, the generator's and the damaged
/// checkpoints' in turn, in a loop, for long runs:
///
///     SKYRS_FUZZ_SECS=600 SKYRS_FUZZ_SEED=1 cargo test --release --test reliability -- --ignored --nocapture fuzz_for_a_while
#[test]
#[ignore = "long: run on purpose with SKYRS_FUZZ_SECS"]
fn fuzz_for_a_while() {
    let secs: u64 = std::env::var("SKYRS_FUZZ_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let seed: u64 = std::env::var("SKYRS_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let start = Instant::now();
    let end = start + Duration::from_secs(secs);
    let mut totals = [(0, 0, 0); 3];
    let mut failures = Vec::new();
    let mut batch = 0u64;
    while Instant::now() < end && failures.is_empty() {
        let s = seed.wrapping_mul(1_000_003).wrapping_add(batch);
        let kind = (batch % 3) as usize;
        let (done, a, b, f) = match kind {
            0 => mutation_rounds(s, 2000, Some(end)),
            1 => generated_rounds(s, 500, Some(end)),
            _ => checkpoint_rounds(s, 100, Some(end)),
        };
        totals[kind].0 += done;
        totals[kind].1 += a;
        totals[kind].2 += b;
        failures.extend(f);
        batch += 1;
    }
    let [m, g, c] = totals;
    eprintln!(
        "fuzz: {:.0} s (seed {seed}): {} mutated agents ({} loaded, {} rejected), {} generated agents ({} loaded, {} rejected), {} damaged checkpoints ({} resumed, {} refused); {} failing",
        start.elapsed().as_secs_f64(),
        m.0,
        m.1,
        m.2,
        g.0,
        g.1,
        g.2,
        c.0,
        c.1,
        c.2,
        failures.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

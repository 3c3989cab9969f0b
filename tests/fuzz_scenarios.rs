//! Every shipped scenario, mutated, goes through the loader and `--set`
//! without a panic, and every error it gives is located: the file with a
//! line and column, or the `--set` argument, or the whole file (the
//! registry's own errors), never a bare message.
//!
//! The mutations, drawn from a seeded generator (the same cases on every
//! machine): single bytes flipped, the text truncated, two tokens swapped,
//! a value replaced by a deep nesting, a number replaced by an extreme one,
//! and a `--set` of a mutated value. `cargo test` runs a few hundred cases;
//! `FUZZ_CASES=20000 cargo test --release --test fuzz_scenarios -- --ignored`
//! runs more.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use cellflow::error::{Location, ScenarioError};
use cellflow::prelude::*;
use cellflow::scenario::SplitMix;

fn scenarios() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Words and numbers of a text, as (start, end) byte ranges.
fn tokens(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_alphanumeric() || b[i] == b'.' || b[i] == b'-' {
            let s = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b"._-+".contains(&b[i])) {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

const EXTREMES: [&str; 8] = [
    "0",
    "-1",
    "1e308",
    "1e-308",
    "NaN",
    "inf",
    "99999999999999999999",
    "0.0",
];

/// One mutated case: (text, --set arguments).
fn mutate(text: &str, rng: &mut SplitMix) -> (String, Vec<String>) {
    let pick = |rng: &mut SplitMix, n: usize| (rng.next_u64() % n.max(1) as u64) as usize;
    let mut bytes = text.as_bytes().to_vec();
    let toks = tokens(text);
    let mut sets = Vec::new();
    match pick(rng, 6) {
        0 => {
            for _ in 0..1 + pick(rng, 3) {
                let k = pick(rng, bytes.len());
                bytes[k] ^= 1 << pick(rng, 8);
            }
        }
        1 => bytes.truncate(pick(rng, bytes.len())),
        2 if toks.len() > 1 => {
            let (a, b) = (toks[pick(rng, toks.len())], toks[pick(rng, toks.len())]);
            let (a, b) = if a.0 <= b.0 { (a, b) } else { (b, a) };
            if a.1 <= b.0 {
                let mut s = Vec::new();
                s.extend_from_slice(&bytes[..a.0]);
                s.extend_from_slice(&bytes[b.0..b.1]);
                s.extend_from_slice(&bytes[a.1..b.0]);
                s.extend_from_slice(&bytes[a.0..a.1]);
                s.extend_from_slice(&bytes[b.1..]);
                bytes = s;
            }
        }
        3 if !toks.is_empty() => {
            let (s, e) = toks[pick(rng, toks.len())];
            let depth = [10, 100, 30_000][pick(rng, 3)];
            let open = ["(", "[", "{"][pick(rng, 3)];
            let close = match open {
                "(" => ")",
                "[" => "]",
                _ => "}",
            };
            let deep = format!("{}{}", open.repeat(depth), close.repeat(depth));
            bytes.splice(s..e, deep.bytes());
        }
        4 if !toks.is_empty() => {
            let (s, e) = toks[pick(rng, toks.len())];
            bytes.splice(s..e, EXTREMES[pick(rng, EXTREMES.len())].bytes());
        }
        _ => {
            let paths = [
                "time.dt",
                "time.stop",
                "domain.h",
                "bodies[0].nodes",
                "bodies[0].radius",
                "name",
                "fluid",
                "outputs.png.width",
                "nope.x",
            ];
            let path = paths[pick(rng, paths.len())];
            let value = match pick(rng, 4) {
                0 => EXTREMES[pick(rng, EXTREMES.len())].to_string(),
                1 => "[[[[[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]]]]]".repeat(1 + pick(rng, 2)),
                2 => "5, stop: 1e-3".to_string(),
                _ => "\"..\"".to_string(),
            };
            sets.push(format!("{path}={value}"));
        }
    }
    (String::from_utf8_lossy(&bytes).into_owned(), sets)
}

/// Whether an error points somewhere a user can look.
fn located(e: &ScenarioError) -> bool {
    match e {
        ScenarioError::Invalid { location, .. } => match location {
            Location::File { line, col } => *line >= 1 && *col >= 1,
            Location::Set(arg) => !arg.is_empty(),
            Location::Whole => true,
        },
        ScenarioError::Read { .. } => true,
        _ => true,
    }
}

fn run_cases(n: usize) {
    let registry = Registry::builtin();
    let cases = scenarios();
    let mut rng = SplitMix(0x5eed);
    let mut errors = 0;
    for k in 0..n {
        let (name, text) = &cases[k % cases.len()];
        let (mutated, sets) = mutate(text, &mut rng);
        let file = Path::new(name);
        let got = catch_unwind(AssertUnwindSafe(|| {
            cellflow::scenario::load_str(file, &mutated, &sets, &registry)
        }));
        match got {
            Err(_) => panic!("case {k} ({name}, --set {sets:?}) panicked; the text:\n{mutated}"),
            Ok(Err(e)) => {
                errors += 1;
                assert!(
                    located(&e),
                    "case {k} ({name}): an error without a place: {e}"
                );
                let line = e.to_string();
                assert!(
                    line.contains(name),
                    "case {k}: the error does not name the file: {line}"
                );
            }
            Ok(Ok(_)) => {}
        }
    }
    // most mutations break the file: the cases reach the checks
    assert!(errors > n / 2, "only {errors} of {n} cases gave an error");
}

/// A few hundred cases in every `cargo test`.
#[test]
fn mutated_scenarios_load_or_fail_with_a_located_error() {
    run_cases(300);
}

/// The long run: `FUZZ_CASES` cases (default 20 000).
#[test]
#[ignore]
fn many_mutated_scenarios_load_or_fail_with_a_located_error() {
    let n = std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000);
    run_cases(n);
}

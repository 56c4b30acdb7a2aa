//! A fuzz harness of our own over everything the program reads from a user: sweep files,
//! configuration files, LCP files, measured files, a study's outcomes files and flags (issue 29).
//! Each input is a real file mutated a few times (numbers swapped for extremes, lines deleted,
//! duplicated or swapped, bytes flipped, the file cut short), given to the real binary with a
//! time limit of its own; the run must end within that limit with exit code 0, 1 (it ran and
//! something failed) or 2 (bad input) — never a panic, an abort, a signal or a hang.
//!
//! `TUFTSWEEP_FUZZ_CASES` sets the number of inputs (default 40, what `cargo test` runs) and
//! `TUFTSWEEP_FUZZ_SEED` the seed (default 29); every input is reproducible from the seed and its
//! index, and a failure prints the input. The tally goes to stderr:
//! `TUFTSWEEP_FUZZ_CASES=1000 cargo test --release fuzz -- --nocapture`.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{binary, temp_dir};

/// SplitMix64: the harness's own seeded generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// Values a hostile user types: extremes, non-numbers, the edges of integer types.
const HOSTILE: [&str; 24] = [
    "0",
    "-0",
    "-1",
    "1",
    "2",
    "0.5",
    "3",
    "1e308",
    "-1e308",
    "1e-308",
    "nan",
    "inf",
    "-inf",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "1e18",
    "1000000",
    "\"x\"",
    "[]",
    "true",
    "1e5",
    "100",
    "",
];

/// The sweep files the harness starts from.
const SWEEPS: [&str; 2] = [
    include_str!("../sweeps/paper.toml"),
    "[config.machine]\nlayers = 4\n[config.tuft]\nfibres = 24\ntufts = 2\n[config.fidelity]\nsubsteps = 1\n\
     [grid]\nspeed_rpm = [500, 900]\ngauge_thou = [8]\n",
];

/// A configuration file with every field: the default configuration as the program writes it.
const CONFIG: &str = include_str!("data/config.toml");

/// LCP files: Siconos dense and sparse-block, and Matrix Market with its q.
const SICONOS: [&str; 2] = [
    "2\n0\n2\n2\n2\t2\n2 1\n1 2\n-5 -6\n",
    "4\n1\n4\n4\n4\n2\n2\n2 4\n2 4\n3\n4\n0 2 4\n0 1 0 1\n0\n1 0 0 1\n1\n0 0 0 0\n2\n0 0 0 0\n3\n1 0 0 1\n-1 -1 -1 -1\n",
];
const MTX: &str = "%%MatrixMarket matrix coordinate real general\n3 3 4\n1 1 2.0\n2 2 2.0\n3 3 2.0\n1 2 -1.0\n";
const Q: &str = "-1\n-2\n0.5\n";
/// A measured file.
const MEASURED: &str = "speed_rpm,gauge_thou,w_percent,sd\n500,8,80,2\n700,8,70,3\n900,8,60,1\n700,16,85,2\n";

/// A study's outcomes file (the keys are not the paper sweep's: a file that parses is refused
/// there).
const OUTCOMES: &str =
    "evaluation,speed_rpm,gauge_thou,tuft,layer,key,status,reason,w_percent,carded,seconds,failure\n\
                        base,500,8,0,1,00000000000000ab,done,below_gauge,100,false,0,\n\
                        mu-low,500,8,0,2,00000000000000cd,done,all_columns,41.5,true,2.25,\n\
                        mu-high,500,8,0,3,00000000000000ef,failed,,,false,0,lease expired\n";

/// Applies one to three mutations to `text`.
fn mutate(rng: &mut Rng, text: &str) -> Vec<u8> {
    let mut bytes = text.as_bytes().to_vec();
    for _ in 0..1 + rng.below(2) {
        let s = String::from_utf8_lossy(&bytes).into_owned();
        let mut lines: Vec<String> = s.lines().map(str::to_owned).collect();
        match rng.below(12) {
            // A value replaced by a hostile one, or a number scaled (valid but extreme inputs, which
            // run): the most productive mutations.
            0..=5 => {
                let spans: Vec<(usize, usize)> = token_spans(&s);
                if let Some(&(a, b)) = spans.get(rng.below(spans.len())) {
                    let old = &s[a..b];
                    let new = match old.parse::<f64>() {
                        Ok(v) if rng.below(2) == 0 => format!("{}", v * rng.pick(&[0.1, 0.5, 2.0, 10.0, 100.0])),
                        _ => (*rng.pick(&HOSTILE)).to_owned(),
                    };
                    bytes = [&s.as_bytes()[..a], new.as_bytes(), &s.as_bytes()[b..]].concat();
                }
                continue;
            }
            6 | 7 if !lines.is_empty() => {
                let i = rng.below(lines.len());
                lines.remove(i);
            }
            8 if !lines.is_empty() => {
                let i = rng.below(lines.len());
                let l = lines[i].clone();
                lines.insert(rng.below(lines.len() + 1), l);
            }
            9 if lines.len() > 1 => {
                let (i, j) = (rng.below(lines.len()), rng.below(lines.len()));
                lines.swap(i, j);
            }
            10 if !bytes.is_empty() => {
                let i = rng.below(bytes.len());
                bytes[i] ^= 1 << rng.below(8);
                continue;
            }
            _ => {
                bytes.truncate(rng.below(bytes.len() + 1));
                continue;
            }
        }
        bytes = (lines.join("\n") + "\n").into_bytes();
    }
    bytes
}

/// The byte spans of the values in `s` (numbers, booleans, quoted strings: what a value mutation
/// replaces), outside comments.
fn token_spans(s: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut at = 0;
    for line in s.split_inclusive('\n') {
        let code = line.split('#').next().unwrap_or("");
        let b = code.as_bytes();
        let is_tok = |c: u8| c.is_ascii_alphanumeric() || matches!(c, b'.' | b'-' | b'+' | b'_' | b'"');
        let mut i = 0;
        while i < b.len() {
            if is_tok(b[i]) {
                let a = i;
                while i < b.len() && is_tok(b[i]) {
                    i += 1;
                }
                let t = &code[a..i];
                let value = t.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '+' || c == '"')
                    || ["true", "false", "nan", "inf"].contains(&t);
                // Values only, and only right of an `=` or inside a list (not table names).
                if value && (code[..a].contains('=') || code[..a].contains('[')) {
                    out.push((at + a, at + i));
                }
            } else {
                i += 1;
            }
        }
        at += line.len();
    }
    out
}

/// One fuzz input: the command's arguments (files already written) and its time limit.
struct Input {
    what: &'static str,
    args: Vec<String>,
    limit: Duration,
}

/// Makes input `i` in `dir`.
fn input(rng: &mut Rng, dir: &Path, i: usize) -> Input {
    let file = |name: &str, bytes: &[u8]| -> String {
        let p = dir.join(format!("{i}-{name}"));
        std::fs::write(&p, bytes).unwrap();
        p.to_string_lossy().into_owned()
    };
    let arg = |v: &[&str]| v.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
    let out = dir.join(format!("{i}-out")).to_string_lossy().into_owned();
    let slack = Duration::from_secs(20);
    match rng.below(20) {
        0..=6 => {
            let seed_file = *rng.pick(&SWEEPS);
            let f = file("sweep.toml", &mutate(rng, seed_file));
            Input { what: "sweep --dry-run", args: arg(&["run", &f, "--dry-run"]), limit: slack }
        }
        7..=8 => {
            // A real, small run of the mutated sweep: every case within 0.6 s.
            let f = file("sweep.toml", &mutate(rng, SWEEPS[1]));
            let args = ["run", &f, "--out", &out, "--tufts", "1", "--layers", "2", "--workers", "1"];
            let extra = ["--lease-minutes", "0.01", "--max-retries", "0"];
            Input { what: "sweep run", args: arg(&[&args[..], &extra[..]].concat()), limit: slack * 3 }
        }
        9..=13 => {
            let f = file("config.toml", &mutate(rng, CONFIG));
            let layer = (*rng.pick(&["1", "25", "50"])).to_owned();
            let args = arg(&["case", "--config", &f, "--layer", &layer, "--time-limit", "2"]);
            Input { what: "config case", args, limit: slack }
        }
        14..=15 => {
            let seed_file = *rng.pick(&SICONOS);
            let f = file("p.dat", &mutate(rng, seed_file));
            Input { what: "lcp .dat", args: arg(&["lcp", "solve", &f, "--time-limit", "2"]), limit: slack }
        }
        16 => {
            let (m, q) = if rng.below(2) == 0 {
                (mutate(rng, MTX), Q.as_bytes().to_vec())
            } else {
                (MTX.into(), mutate(rng, Q))
            };
            let (m, q) = (file("p.mtx", &m), file("q.txt", &q));
            Input { what: "lcp .mtx", args: arg(&["lcp", "solve", &m, "--q", &q, "--time-limit", "2"]), limit: slack }
        }
        17 if rng.below(2) == 0 => {
            let f = file("measured.csv", &mutate(rng, MEASURED));
            Input { what: "measured", args: arg(&["run", "--dry-run", "--measured", &f]), limit: slack }
        }
        17 => {
            let f = file("outcomes.csv", &mutate(rng, OUTCOMES));
            let args = ["study", "sensitivity", "--dry-run", "--params", "mu", "--outcomes", &f];
            Input { what: "study outcomes", args: arg(&args), limit: slack }
        }
        _ => {
            let v = |rng: &mut Rng| rng.pick(&HOSTILE).to_string();
            let (a, b) = (v(rng), v(rng));
            let templates: [Vec<String>; 8] = [
                arg(&["run", "--dry-run", "--workers", &a]),
                arg(&["run", "--dry-run", "--tufts", &a, "--layers", &b]),
                arg(&["run", "--dry-run", "--lease-minutes", &a, "--max-retries", &b]),
                arg(&["case", "--speed", &a, "--gauge", &b, "--layer", "1", "--time-limit", "2"]),
                arg(&["case", "--tuft", &a, "--layer", &b, "--time-limit", "2"]),
                arg(&["lcp", "solve", &file("p.dat", SICONOS[0].as_bytes()), "--tol", &a, "--time-limit", &b]),
                arg(&["trends", "--tufts", "1", "--layers", "1", "--layer-step", &a, "--threads", &b]),
                arg(&["status", &a]),
            ];
            Input { what: "flags", args: rng.pick(&templates).clone(), limit: slack }
        }
    }
}

/// How one run ended.
#[derive(Debug, PartialEq, Eq, PartialOrd, Ord, Clone, Copy)]
enum End {
    Code(i32),
    Signal,
    TimedOut,
}

/// Runs the binary on `input`, killing it past its limit.
fn run(input: &Input) -> (End, Duration, String) {
    let start = Instant::now();
    let mut child = Command::new(binary("tuftsweep"))
        .args(&input.args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start tuftsweep");
    let mut stderr = child.stderr.take().expect("stderr");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let end = loop {
        if let Some(st) = child.try_wait().expect("wait") {
            break st.code().map_or(End::Signal, End::Code);
        }
        if start.elapsed() > input.limit {
            let _ = child.kill();
            let _ = child.wait();
            break End::TimedOut;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let elapsed = start.elapsed();
    (end, elapsed, reader.join().unwrap_or_default())
}

fn env_number(name: &str, default: u64) -> u64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

#[test]
fn fuzzed_inputs_exit_0_1_or_2_in_time_never_panic_or_abort() {
    let cases = env_number("TUFTSWEEP_FUZZ_CASES", 40) as usize;
    let seed = env_number("TUFTSWEEP_FUZZ_SEED", 29);
    let dir = temp_dir("fuzz");
    let mut tally: BTreeMap<(&str, End), usize> = BTreeMap::new();
    let mut slowest = (Duration::ZERO, String::new());
    let mut bad = Vec::new();
    let start = Instant::now();
    for i in 0..cases {
        let mut rng = Rng(seed ^ (i as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93));
        let input = input(&mut rng, &dir, i);
        let (end, took, err) = run(&input);
        *tally.entry((input.what, end)).or_default() += 1;
        if took > slowest.0 {
            slowest = (took, input.args.join(" "));
        }
        if std::env::var_os("TUFTSWEEP_FUZZ_VERBOSE").is_some() {
            eprintln!("fuzz: input {i} ({}) {end:?} {took:?}: {}", input.what, err.lines().last().unwrap_or(""));
        }
        let panicked = err.contains("panicked");
        if !matches!(end, End::Code(0..=2)) || panicked {
            let files: Vec<String> = input
                .args
                .iter()
                .filter(|a| Path::new(a).is_file())
                .map(|a| format!("--- {a}\n{}", String::from_utf8_lossy(&std::fs::read(a).unwrap_or_default())))
                .collect();
            bad.push(format!(
                "input {i} ({}): {end:?} after {took:?}: {}\n{}\n{err}",
                input.what,
                input.args.join(" "),
                files.join("\n")
            ));
        }
        let _ = std::fs::remove_dir_all(dir.join(format!("{i}-out")));
    }
    eprintln!(
        "fuzz: {cases} inputs, seed {seed}, {:.1} s; slowest {:.2} s: {}",
        start.elapsed().as_secs_f64(),
        slowest.0.as_secs_f64(),
        slowest.1
    );
    for ((what, end), n) in &tally {
        eprintln!("fuzz:   {what:<16} {end:?}: {n}");
    }
    assert!(bad.is_empty(), "{} of {cases} inputs broke the rules:\n{}", bad.len(), bad.join("\n\n"));
}

//! Mutation fuzzing of every input reader (map, scenario, `.scen`, task list, LoRR problem): a
//! valid file is mutated a few thousand times — bytes flipped, replaced, inserted or deleted,
//! lines duplicated or dropped, numbers swapped for extreme ones, the text cut short — and every
//! reader must answer each mutant with a value or an error, never a panic. Seeded, so a failure
//! names a case that reproduces.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use scenario::import::lorr::Problem;
use scenario::import::scen::Scen;
use scenario::task_list::TaskList;
use scenario::{GridMap, Overrides, Scenario};

/// Cases per reader.
const CASES: u64 = 3000;

/// SplitMix64: a small deterministic stream for the mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const EXTREMES: &[&str] = &[
    "0",
    "-1",
    "4294967295",
    "4294967296",
    "18446744073709551616",
    "1e308",
    "-1e308",
    "NaN",
    "inf",
    "-0",
    "3000000000",
    "0.0000001",
    "",
    ",",
    "\u{0}",
    "é",
];

/// One mutant of `seed_text`.
fn mutate(seed_text: &str, rng: &mut Rng) -> String {
    let mut s: Vec<u8> = seed_text.as_bytes().to_vec();
    for _ in 0..1 + rng.below(4) {
        let n = s.len();
        match rng.below(8) {
            0 if n > 0 => {
                let i = rng.below(n);
                s[i] ^= 1 << rng.below(8);
            }
            1 if n > 0 => {
                let i = rng.below(n);
                const SET: &[u8] = b"0123456789.,-@ \n\t:=[]\"#x";
                s[i] = SET[rng.below(SET.len())];
            }
            2 => {
                let i = rng.below(n + 1);
                const SET: &[u8] = b"0123456789.,-@ \n";
                s.insert(i, SET[rng.below(SET.len())]);
            }
            3 if n > 0 => {
                let i = rng.below(n);
                s.remove(i);
            }
            4 => s.truncate(rng.below(n + 1)),
            5 => {
                // Duplicate or drop a line.
                let text = String::from_utf8_lossy(&s).into_owned();
                let mut lines: Vec<&str> = text.split('\n').collect();
                let i = rng.below(lines.len());
                if rng.below(2) == 0 {
                    lines.insert(i, lines[i]);
                } else {
                    lines.remove(i);
                }
                s = lines.join("\n").into_bytes();
            }
            _ => {
                // Replace a number with an extreme one.
                let text = String::from_utf8_lossy(&s).into_owned();
                let digits: Vec<usize> = text
                    .char_indices()
                    .filter(|(_, c)| c.is_ascii_digit())
                    .map(|(i, _)| i)
                    .collect();
                if digits.is_empty() {
                    continue;
                }
                let start = digits[rng.below(digits.len())];
                let end = text[start..]
                    .find(|c: char| !c.is_ascii_digit() && c != '.')
                    .map_or(text.len(), |k| start + k);
                let with = EXTREMES[rng.below(EXTREMES.len())];
                s = format!("{}{}{}", &text[..start], with, &text[end..]).into_bytes();
            }
        }
    }
    String::from_utf8_lossy(&s).into_owned()
}

/// Runs `read` (true: the mutant was accepted) on `CASES` mutants of `seed_text`; fails naming
/// the first case that panics, and if the mutants were all accepted or all refused (then they
/// would not reach past the first check, and the run would prove little).
fn fuzz(name: &str, seed_text: &str, seed: u64, read: impl Fn(&str) -> bool) {
    let mut rng = Rng(seed);
    let mut accepted = 0;
    for case in 0..CASES {
        let text = mutate(seed_text, &mut rng);
        match catch_unwind(AssertUnwindSafe(|| read(&text))) {
            Ok(ok) => accepted += u64::from(ok),
            Err(_) => panic!("{name}: case {case} (seed {seed}) panicked on input {text:?}"),
        }
    }
    assert!(
        accepted > 0 && accepted < CASES,
        "{name}: {accepted} of {CASES} mutants accepted"
    );
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dcmrta-fuzz-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const MAP: &str = "type octile\nheight 4\nwidth 6\nmap\n......\n.@@...\n......\n...@..\n";

#[test]
fn the_map_reader_never_panics() {
    fuzz("map", MAP, 1, |text| {
        GridMap::parse(text, Path::new("fuzz.map"), 0.5).is_ok()
    });
}

#[test]
fn the_scenario_reader_never_panics() {
    let dir = scratch("scenario");
    std::fs::write(dir.join("m.map"), MAP).unwrap();
    let seed_text = std::fs::read_to_string(repo("tests/data/grid/door.toml"))
        .unwrap()
        .replace("door.map", "m.map")
        .replace("scen = \"door.scen\"\n", "")
        .replace("file = \"door.tasks.csv\"\n", "generator = \"uniform\"\n")
        + "[orca]\ntime_horizon_s = 5.0\n[failure]\ndead_body = \"obstacle\"\n";
    let path = dir.join("s.toml");
    if let Err(e) = Scenario::from_toml(&seed_text, &path, &Overrides::default()) {
        panic!("the seed scenario must load: {e}\n{seed_text}");
    }
    fuzz("scenario", &seed_text, 2, |text| {
        Scenario::from_toml(text, &path, &Overrides::default())
            .map(|s| s.digest())
            .is_ok()
    });
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_scen_reader_never_panics() {
    let map = GridMap::parse(MAP, Path::new("m.map"), 0.5).unwrap();
    let seed_text = "version 1\n0\tm.map\t6\t4\t0\t0\t5\t3\t8.0\n0\tm.map\t6\t4\t5\t0\t0\t2\t5.0\n";
    assert!(Scen::parse(seed_text, Path::new("s.scen")).is_ok());
    fuzz("scen", seed_text, 3, |text| {
        Scen::parse(text, Path::new("s.scen")).is_ok_and(|s| s.starts_on(&map, 2, 0.125).is_ok())
    });
}

#[test]
fn the_task_list_reader_never_panics() {
    let map = GridMap::parse(MAP, Path::new("m.map"), 0.5).unwrap();
    let seed_text = "# tasks\norigin_col,origin_row,destination_col,destination_row,release_s\n0,0,5,3,0\n5,0,0,2,1.5\n";
    assert!(TaskList::parse(seed_text, Path::new("t.csv")).is_ok());
    fuzz("task list", seed_text, 4, |text| {
        TaskList::parse(text, Path::new("t.csv")).is_ok_and(|t| t.specs_on(&map, 2).is_ok())
    });
}

#[test]
fn the_lorr_reader_never_panics() {
    let dir = scratch("lorr");
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    std::fs::write(dir.join("maps/m.map"), MAP).unwrap();
    let json = "{\"mapFile\": \"maps/m.map\", \"agentFile\": \"a.agents\", \"teamSize\": 2,\n \
                \"taskFile\": \"t.tasks\", \"numTasksReveal\": 1.5, \"version\": \"2024 LoRR\"}\n";
    let agents = "2\n0\n5\n";
    let tasks = "# 2024\n3\n1,13\n10,11,4\n6\n";
    let write = |j: &str, a: &str, t: &str| {
        std::fs::write(dir.join("p.json"), j).unwrap();
        std::fs::write(dir.join("a.agents"), a).unwrap();
        std::fs::write(dir.join("t.tasks"), t).unwrap();
    };
    write(json, agents, tasks);
    assert!(Problem::load(&dir.join("p.json"), 0.5, None).is_ok());
    // Each of the three files mutated in turn (fewer cases: every case writes files).
    let mut rng = Rng(5);
    for case in 0..CASES / 3 {
        let (j, a, t) = match case % 3 {
            0 => (mutate(json, &mut rng), agents.to_owned(), tasks.to_owned()),
            1 => (json.to_owned(), mutate(agents, &mut rng), tasks.to_owned()),
            _ => (json.to_owned(), agents.to_owned(), mutate(tasks, &mut rng)),
        };
        write(&j, &a, &t);
        let r = catch_unwind(AssertUnwindSafe(|| {
            if let Ok(p) = Problem::load(&dir.join("p.json"), 0.5, None) {
                let _ = p.pickup_delivery(scenario::import::lorr::SingleLocation::Pair);
                let _ = p.revealed_tasks();
            }
        }));
        assert!(r.is_ok(), "lorr: case {case} panicked on {j:?} {a:?} {t:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

//! Records the git revision of the build for result files (`git_rev`): the commit, with
//! `-dirty` when the code, the weights or the scenarios differ from it (edits to docs alone do
//! not count, so rows measured while docs are being written still name their code exactly).
use std::process::Command;

/// What a result depends on, relative to the workspace root.
const CODE: [&str; 12] = [
    "src",
    "agent",
    "allocator",
    "attention",
    "ipc-schema",
    "ipc-transport",
    "scenario",
    "world",
    "models",
    "scenarios",
    "Cargo.toml",
    "Cargo.lock",
];

fn git(args: &[&str]) -> Option<String> {
    Command::new("git")
        .current_dir("..")
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    let rev = match git(&["describe", "--always", "--abbrev=12"]) {
        Some(rev) => {
            let mut args = vec!["status", "--porcelain", "--untracked-files=no", "--"];
            args.extend(CODE);
            match git(&args) {
                Some(s) if s.is_empty() => rev,
                _ => format!("{rev}-dirty"),
            }
        }
        None => "unknown".into(),
    };
    println!("cargo:rustc-env=DCMRTA_GIT_REV={rev}");
    // HEAD and the index change with commits and staging; the folders with edits (cargo scans
    // folders recursively).
    for p in ["../.git/HEAD", "../.git/index"] {
        if std::path::Path::new(p).exists() {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    for p in CODE {
        if p != "world" {
            println!("cargo:rerun-if-changed=../{p}");
        }
    }
    println!("cargo:rerun-if-changed=src");
}

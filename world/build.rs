//! Records the git revision of the build for result files (`git_rev`).
fn main() {
    let rev = std::process::Command::new("git")
        .args(["describe", "--always", "--dirty", "--abbrev=12"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=DCMRTA_GIT_REV={rev}");
    // HEAD and the index change with commits and staging; the source folders with edits, so
    // that a binary built from an edited tree says `-dirty` (cargo scans folders recursively).
    for p in [
        "../.git/HEAD",
        "../.git/index",
        "src",
        "../src",
        "../agent/src",
        "../allocator/src",
        "../ipc-schema/src",
        "../ipc-transport/src",
    ] {
        if std::path::Path::new(p).exists() {
            println!("cargo:rerun-if-changed={p}");
        }
    }
}

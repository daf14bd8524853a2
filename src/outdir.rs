//! Where results go when `--out` is not given: a fresh folder `results/<scenario>-<seed>-<time>`.

use std::path::PathBuf;

/// A fresh results folder name for `scenario` and `seed` under `results/`.
pub fn default_out(scenario: &str, seed: u64) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let safe: String = scenario
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let base = PathBuf::from("results").join(format!("{safe}-seed{seed}-{secs}"));
    let mut out = base.clone();
    let mut k = 1;
    while out.exists() {
        out = PathBuf::from(format!("{}-{k}", base.display()));
        k += 1;
    }
    out
}

//! `dcmrta plot` draws each plot from a small CSV as a valid SVG and a valid PNG; `train` and
//! `eval` draw theirs next to their CSVs.

mod common;

use std::path::Path;
use std::time::Duration;

use common::*;

const WATCHDOG: Duration = Duration::from_secs(120);

const CURVE: &str = "step,wall_s,cost_sample,cost_greedy,ttd_greedy_s,makespan_greedy_s,advantage,loss,grad_norm,decisions,distance_prior,val_ttd_s,val_nearest_ttd_s,val_makespan_s,val_nearest_makespan_s,val_delivered,val_nearest_delivered,val_score
0,0.00,0.000,0.000,0.000,0.000,0.00000,0.000000,0.00000,0,0.00000,900.0,600.0,300.0,250.0,30.0,40.0,1.5
1,0.90,1000.0,950.0,950.0,350.0,-0.06,-0.12,0.07,841,-0.001,,,,,,,
2,1.80,900.0,850.0,850.0,340.0,-0.03,-0.06,0.08,835,-0.002,700.0,600.0,290.0,250.0,33.0,40.0,1.17
3,2.70,800.0,750.0,750.0,330.0,-0.03,-0.05,0.06,835,-0.003,,,,,,,
";

const SUMMARY: &str = "scenario,agents,policy,runs,completed,makespan_mean_s,makespan_ci95_s,ttd_mean_s,ttd_ci95_s,collisions_mean,collisions_ci95,makespan_vs_nearest_pct,ttd_vs_nearest_pct,ttd_wins,decision_us_mean
quick,10,nearest,3,3,138.2,5.7,346.0,119.0,0.0,0.0,0.0,0.0,0,6.0
quick,10,regret,3,3,124.2,55.6,311.0,50.0,1.0,2.5,-10.1,-10.2,2,4.0
quick,20,nearest,1,1,100.0,NaN,200.0,NaN,2.0,NaN,0.0,0.0,0,6.0
";

const THROUGHPUT: &str = "scenario,agents,policy,seed,time_s,delivered
quick,10,nearest,1,0.000,0
quick,10,nearest,1,4.250,1
quick,10,nearest,1,9.500,2
quick,10,regret,1,0.000,0
quick,10,regret,1,3.000,1
quick,10,regret,1,12.750,2
";

/// Asserts `path` is an SVG document of non-trivial size, with every one of `texts` in it.
fn assert_svg(path: &Path, texts: &[&str]) {
    let svg = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        svg.len() > 2_000,
        "{}: only {} bytes",
        path.display(),
        svg.len()
    );
    let body = svg.trim_start();
    assert!(
        body.starts_with("<svg") || body.starts_with("<?xml"),
        "{} does not start like SVG: {:?}",
        path.display(),
        &body[..body.len().min(60)]
    );
    assert!(
        svg.contains("<svg") && svg.trim_end().ends_with("</svg>"),
        "{} is not closed",
        path.display()
    );
    assert_eq!(
        svg.matches("<text").count(),
        svg.matches("</text>").count(),
        "{}: unbalanced <text>",
        path.display()
    );
    for t in texts {
        assert!(svg.contains(t), "{}: no text {t:?}", path.display());
    }
}

/// Asserts `path` is a PNG that decodes, of the expected size and not a blank canvas.
fn assert_png(path: &Path, width: u32, height: u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{}: PNG signature",
        path.display()
    );
    let decoder = png::Decoder::new(std::io::Cursor::new(&bytes));
    let mut reader = decoder.read_info().expect("PNG header");
    let info = reader.info();
    assert_eq!(
        (info.width, info.height),
        (width, height),
        "{}",
        path.display()
    );
    let mut pixels = vec![0; reader.output_buffer_size()];
    reader.next_frame(&mut pixels).expect("PNG pixels");
    let dark = pixels
        .chunks(3)
        .filter(|p| p.iter().all(|&c| c < 96))
        .count();
    // Axes, ticks and labels are black: a drawn plot has thousands of dark pixels, and bytes
    // well beyond an empty image's.
    assert!(dark > 1_000, "{}: only {dark} dark pixels", path.display());
    assert!(
        bytes.len() > 10_000,
        "{}: only {} bytes",
        path.display(),
        bytes.len()
    );
}

#[test]
fn plot_draws_every_kind_as_svg_and_png() {
    let dir = scratch("plot");
    let out = dir.join("pictures");
    for (name, text) in [
        ("curve.csv", CURVE),
        ("summary.csv", SUMMARY),
        ("throughput-quick-10robots.csv", THROUGHPUT),
    ] {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let mut c = dcmrta();
    c.arg("plot")
        .arg(dir.join("curve.csv"))
        .arg(dir.join("summary.csv"))
        .arg(dir.join("throughput-quick-10robots.csv"))
        .arg("--out")
        .arg(&out);
    let o = run_watched(c, WATCHDOG);
    assert_ok(&o, "dcmrta plot");
    let listed = String::from_utf8_lossy(&o.stdout);
    assert_eq!(listed.lines().count(), 6, "{listed}");

    assert_svg(
        &out.join("curve.svg"),
        &[
            "learning curve",
            "step",
            "TTD (s)",
            "validation TTD (s)",
            "nearest",
        ],
    );
    assert_png(&out.join("curve.png"), 1000, 720);
    // Two groups (10 and 20 robots): two rows of three panels.
    assert_svg(
        &out.join("summary.svg"),
        &[
            "makespan (s)",
            "TTD (s)",
            "collisions per run",
            "policy",
            "regret",
            "quick, 20 robots",
        ],
    );
    assert_png(&out.join("summary.png"), 1200, 60 + 2 * 330);
    // Every panel names its policies, also one with a single policy.
    let summary = std::fs::read_to_string(out.join("summary.svg")).unwrap();
    let labels = summary.lines().filter(|l| l.trim() == "nearest").count();
    assert_eq!(labels, 6, "{summary}");
    assert_svg(
        &out.join("throughput-quick-10robots.svg"),
        &["simulated time (s)", "tasks delivered", "nearest", "regret"],
    );
    assert_png(&out.join("throughput-quick-10robots.png"), 1000, 600);

    // Next to the CSV by default, one format on request.
    let mut c = dcmrta();
    c.arg("plot")
        .arg(dir.join("curve.csv"))
        .args(["--format", "png"]);
    assert_ok(&run_watched(c, WATCHDOG), "dcmrta plot --format png");
    assert!(dir.join("curve.png").exists() && !dir.join("curve.svg").exists());
}

#[test]
fn plot_refuses_csvs_it_cannot_draw_naming_them() {
    let dir = scratch("plot-bad");
    std::fs::write(dir.join("other.csv"), "a,b\n1,2\n").unwrap();
    std::fs::write(
        dir.join("curve.csv"),
        "step,ttd_greedy_s,decisions,val_ttd_s,val_nearest_ttd_s\n1,x,3,,\n",
    )
    .unwrap();
    for (file, expect) in [
        ("other.csv", "a,b"),
        ("curve.csv", "curve.csv:2"),
        ("missing.csv", "missing.csv"),
    ] {
        let mut c = dcmrta();
        c.arg("plot").arg(dir.join(file));
        let o = run_watched(c, WATCHDOG);
        assert_eq!(o.status.code(), Some(2), "{file}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expect), "{file}: {err}");
    }
}

#[test]
fn eval_draws_its_plots_next_to_their_csvs() {
    let out = scratch("plot-eval");
    let mut c = dcmrta();
    c.args([
        "eval",
        "scenarios/quick.toml",
        "--policies",
        "nearest,regret",
        "--seeds",
        "1,2",
        "--tasks",
        "12",
        "--quiet",
        "--out",
    ])
    .arg(&out);
    assert_ok(&run_watched(c, WATCHDOG), "eval");
    for f in [
        "summary.svg",
        "summary.png",
        "throughput-quick-10robots.csv",
        "throughput-quick-10robots.svg",
        "throughput-quick-10robots.png",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    // One series per run: a row at 0 and one per delivered task.
    let csv = std::fs::read_to_string(out.join("throughput-quick-10robots.csv")).unwrap();
    assert_eq!(
        csv.lines().filter(|l| l.ends_with(",0.000,0")).count(),
        4,
        "{csv}"
    );
    assert_eq!(csv.lines().count(), 1 + 4 * (1 + 12), "{csv}");
    assert_svg(
        &out.join("summary.svg"),
        &["quick, 10 robots", "nearest", "regret"],
    );
}

//! The checks of a scenario file: every value in range, and what needs the map.

use std::path::Path;

use super::{Generator, ScenarioError, ScenarioFile};
use crate::map::GridMap;

pub(super) fn invalid(path: &Path, key: &'static str, message: String) -> ScenarioError {
    ScenarioError::Invalid {
        path: path.to_path_buf(),
        key,
        message,
    }
}

/// Checks that need the map: hotspots inside it, cell size consistent.
pub(super) fn check_against_map(
    f: &ScenarioFile,
    map: &GridMap,
    path: &Path,
) -> Result<(), ScenarioError> {
    if f.tasks.generator == Generator::Hotspots && f.tasks.file.as_os_str().is_empty() {
        for (i, h) in f.tasks.hotspots.iter().enumerate() {
            let inside =
                h[0] >= 0.0 && h[1] >= 0.0 && h[0] < map.width as f32 && h[1] < map.height as f32;
            if !inside {
                return Err(invalid(
                    path,
                    "tasks.hotspots",
                    format!(
                        "hotspot {i} at cell [{}, {}] is outside the {}x{} map",
                        h[0], h[1], map.width, map.height
                    ),
                ));
            }
        }
    }
    if map.largest_component().len() < 2 {
        return Err(invalid(
            path,
            "map.path",
            "the map has fewer than two connected free cells".into(),
        ));
    }
    Ok(())
}

pub(super) fn check(f: &ScenarioFile, path: &Path) -> Result<(), ScenarioError> {
    let positive = |key: &'static str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(invalid(path, key, format!("must be a number > 0, got {v}")))
        }
    };
    positive("map.cell_size_m", f.map.cell_size_m as f64)?;
    positive("robots.radius_m", f.robots.radius_m as f64)?;
    positive("robots.max_speed_mps", f.robots.max_speed_mps as f64)?;
    positive("robots.sensing_radius_m", f.robots.sensing_radius_m as f64)?;
    positive("orca.time_horizon_s", f.orca.time_horizon_s as f64)?;
    positive(
        "orca.time_horizon_obst_s",
        f.orca.time_horizon_obst_s as f64,
    )?;
    // Times become `Duration`s and tick counts: bounded, so that none overflows or never ends.
    let within = |key: &'static str, v: f64, lo: f64, hi: f64, unit: &str| {
        if v.is_finite() && (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(invalid(
                path,
                key,
                format!("must be a number in {lo}..={hi}{unit}, got {v}"),
            ))
        }
    };
    within("sim.dt_s", f.sim.dt_s as f64, 1e-3, 10.0, " s")?;
    within(
        "sim.deadline_ms",
        f.sim.deadline_ms as f64,
        1e-3,
        3.6e6,
        " ms",
    )?;
    within("sim.max_time_s", f.sim.max_time_s, 1e-3, 1e8, " s")?;
    within(
        "sim.join_timeout_s",
        f.sim.join_timeout_s,
        1e-3,
        86_400.0,
        " s",
    )?;
    within("sim.realtime_factor", f.sim.realtime_factor, 1e-3, 1e3, "")?;
    within(
        "robots.max_decel_mps2",
        f.robots.max_decel_mps2 as f64,
        1e-3,
        1e3,
        " m/s²",
    )?;
    within(
        "sim.command_timeout_s",
        f.sim.command_timeout_s,
        0.0,
        60.0,
        " s",
    )?;
    if f.sim.min_agents > f.robots.count {
        return Err(invalid(
            path,
            "sim.min_agents",
            format!(
                "must be <= robots.count ({}), got {}",
                f.robots.count, f.sim.min_agents
            ),
        ));
    }
    positive("tasks.sigma_cells", f.tasks.sigma_cells as f64)?;
    positive(
        "tasks.arrival_tolerance_m",
        f.tasks.arrival_tolerance_m as f64,
    )?;
    let range = |key: &'static str, v: usize, lo: usize, hi: usize| {
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(invalid(
                path,
                key,
                format!("must be in {lo}..={hi}, got {v}"),
            ))
        }
    };
    if !(f.orca.safety_margin_m >= 0.0 && f.orca.safety_margin_m < f.robots.radius_m) {
        return Err(invalid(
            path,
            "orca.safety_margin_m",
            format!(
                "must be >= 0 and < robots.radius_m ({}), got {}",
                f.robots.radius_m, f.orca.safety_margin_m
            ),
        ));
    }
    if f.navigation.mode == super::NavMode::Grid
        && f.map.cell_size_m * std::f32::consts::FRAC_1_SQRT_2 <= 2.0 * f.robots.radius_m
    {
        return Err(invalid(
            path,
            "navigation.mode",
            format!(
                "grid navigation needs map.cell_size_m / sqrt(2) > 2 * robots.radius_m \
                 (diagonal neighbours must keep clear), got cell {} m, radius {} m",
                f.map.cell_size_m, f.robots.radius_m
            ),
        ));
    }
    range("robots.count", f.robots.count, 1, ipc_schema::MAX_ROBOTS)?;
    range("orca.max_neighbors", f.orca.max_neighbors, 1, 64)?;
    range("tasks.count", f.tasks.count, 1, 100_000)?;
    range(
        "tasks.window",
        f.tasks.window,
        1,
        ipc_schema::MAX_OPEN_TASKS,
    )?;
    if f.robots.radius_m >= 2.0 * f.map.cell_size_m {
        return Err(invalid(
            path,
            "robots.radius_m",
            format!(
                "must be < 2 cells ({} m), got {}",
                2.0 * f.map.cell_size_m,
                f.robots.radius_m
            ),
        ));
    }
    within(
        "delays.rate_per_s",
        f.delays.rate_per_s,
        0.0,
        1000.0,
        " per s",
    )?;
    within("delays.min_s", f.delays.min_s, 0.0, 3600.0, " s")?;
    within(
        "delays.max_s",
        f.delays.max_s,
        f.delays.min_s,
        3600.0,
        " s (and >= delays.min_s)",
    )?;
    within("delays.mean_ratio", f.delays.mean_ratio, 0.0, 1.0, "")?;
    within("delays.std_ratio", f.delays.std_ratio, 0.0, 100.0, "")?;
    if f.delays.enabled() && f.delays.max_s <= 0.0 {
        return Err(invalid(
            path,
            "delays.max_s",
            format!(
                "must be > 0 when delays.rate_per_s is {} (pauses of no length)",
                f.delays.rate_per_s
            ),
        ));
    }
    if f.tasks.generator == Generator::Hotspots
        && f.tasks.hotspots.is_empty()
        && f.tasks.file.as_os_str().is_empty()
    {
        return Err(invalid(
            path,
            "tasks.hotspots",
            "the hotspots generator needs at least one hotspot".into(),
        ));
    }
    Ok(())
}

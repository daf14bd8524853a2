use super::*;

fn load(text: &str) -> Result<Scenario, ScenarioError> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/x.toml");
    Scenario::from_toml(text, &path, &Overrides::default())
}

#[test]
fn the_digest_follows_what_decides_the_episode_and_not_the_folder() {
    let text = "[map]\npath = \"../maps/tight_64.map\"\n";
    let a = load(text).unwrap();
    assert_eq!(a.digest(), load(text).unwrap().digest());
    // The same files reached from another folder: the same digest.
    let other = Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps/y.toml");
    let b = Scenario::from_toml(
        "[map]\npath = \"tight_64.map\"\n",
        &other,
        &Overrides::default(),
    )
    .unwrap();
    assert_eq!(a.digest(), b.digest());
    // Another seed, another robot count or another map: another digest.
    let seed = Overrides {
        seed: Some(9),
        ..Overrides::default()
    };
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/x.toml");
    let c = Scenario::from_toml(text, &path, &seed).unwrap();
    assert_ne!(a.digest(), c.digest());
    let d = load("[map]\npath = \"../maps/tight_64.map\"\n[robots]\ncount = 11\n").unwrap();
    assert_ne!(a.digest(), d.digest());
    let e = load("[map]\npath = \"../maps/open_64.map\"\n").unwrap();
    assert_ne!(a.digest(), e.digest());
}

#[test]
fn partial_file_takes_the_paper_defaults() {
    let s = load("[map]\npath = \"../maps/tight_64.map\"\n").unwrap();
    assert_eq!(s.file.robots.radius_m, 0.125);
    assert_eq!(s.file.tasks.count, 500);
    assert_eq!(s.file.tasks.window, 10);
    assert_eq!(s.file.sim.dt_s, 0.25);
    assert_eq!(s.map.width, 64);
}

#[test]
fn misspelt_key_is_named_with_its_line() {
    let e = load("[map]\npath = \"../maps/tight_64.map\"\n[robots]\ncount = 3\nradius = 0.2\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("x.toml") && e.contains("line 5") && e.contains("radius"),
        "{e}"
    );
}

#[test]
fn times_out_of_their_range_are_refused_by_name() {
    for (key, text) in [
        ("sim.dt_s", "[sim]\ndt_s = 1e30\n"),
        ("sim.dt_s", "[sim]\ndt_s = 1e-30\n"),
        ("sim.join_timeout_s", "[sim]\njoin_timeout_s = 1e300\n"),
        ("sim.realtime_factor", "[sim]\nrealtime_factor = 1e-300\n"),
        ("sim.max_time_s", "[sim]\nmax_time_s = inf\n"),
    ] {
        let e = load(&format!("[map]\npath = \"../maps/tight_64.map\"\n{text}"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(key) && e.contains("must be a number in"),
            "{text}: {e}"
        );
    }
}

#[test]
fn out_of_range_value_names_the_key() {
    let e = load("[map]\npath = \"../maps/tight_64.map\"\n[robots]\nradius_m = -1.0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("robots.radius_m") && e.contains("> 0"), "{e}");
    let e = load("[map]\npath = \"../maps/tight_64.map\"\n[tasks]\nwindow = 65\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("tasks.window"), "{e}");
    let magic =
        load("[map]\npath = \"../maps/tight_64.map\"\n[policy]\nname = \"magic\"\n").unwrap();
    let e = magic
        .check_policy(|name, _| Err(PolicyProblem::Name(format!("unknown policy {name:?}"))))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("policy.name") && e.contains("magic") && e.contains("x.toml"),
        "{e}"
    );
}

#[test]
fn missing_map_names_the_map_file() {
    let e = load("[map]\npath = \"nope.map\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("nope.map"), "{e}");
    let e = load("seed = 3\n").unwrap_err().to_string();
    assert!(e.contains("map.path"), "{e}");
}

#[test]
fn hotspot_outside_the_map_is_named() {
    let e = load("[map]\npath = \"../maps/empty-32-32.map\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("tasks.hotspots") && e.contains("32x32"), "{e}");
}

#[test]
fn overrides_win_over_the_file() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/x.toml");
    let o = Overrides {
        agents: Some(7),
        seed: Some(42),
        policy: Some("regret".into()),
        mode: Some(Mode::Realtime),
        navigation: Some(NavMode::Grid),
        weights: None,
    };
    let s = Scenario::from_toml("[map]\npath = \"../maps/open_64.map\"\n", &path, &o).unwrap();
    assert_eq!(s.file.robots.count, 7);
    assert_eq!(s.file.seed, 42);
    assert_eq!(s.file.policy.name, "regret");
    assert_eq!(s.file.sim.mode, Mode::Realtime);
    assert_eq!(s.file.navigation.mode, NavMode::Grid);
}

#[test]
fn grid_navigation_is_refused_on_cells_too_small_for_diagonal_neighbours() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/x.toml");
    let toml = |cell: f32| {
        format!(
            "[map]\npath = \"../maps/open_64.map\"\ncell_size_m = {cell}\n[navigation]\nmode = \"grid\"\n"
        )
    };
    // 0.125 m robots: diagonal neighbours are cell/sqrt(2) apart and need more than 0.25 m.
    assert!(Scenario::from_toml(&toml(0.5), &path, &Overrides::default()).is_ok());
    let e = Scenario::from_toml(&toml(0.35), &path, &Overrides::default()).unwrap_err();
    assert!(e.to_string().contains("navigation.mode"), "{e}");
    let free = "[map]\npath = \"../maps/open_64.map\"\ncell_size_m = 0.35\n";
    assert!(Scenario::from_toml(free, &path, &Overrides::default()).is_ok());
}

#[test]
fn a_weights_override_is_what_the_policy_check_sees() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/x.toml");
    let text = "[map]\npath = \"../maps/open_64.map\"\n\
                [policy]\nname = \"attention\"\nweights = \"missing.safetensors\"\n";
    let s = Scenario::from_toml(text, &path, &Overrides::default()).unwrap();
    assert_eq!(
        s.file.policy.weights,
        path.parent().unwrap().join("missing.safetensors")
    );
    let other = Overrides {
        weights: Some("/nonexistent/w.safetensors".into()),
        ..Overrides::default()
    };
    let s = Scenario::from_toml(text, &path, &other).unwrap();
    let e = s
        .check_policy(|_, w| {
            Err(PolicyProblem::Weights(format!(
                "{}: missing",
                w.unwrap().display()
            )))
        })
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("/nonexistent/w.safetensors") && e.contains("policy.weights"),
        "{e}"
    );
}

#[test]
fn delays_out_of_range_are_refused_by_name() {
    for (key, text) in [
        (
            "delays.rate_per_s",
            "[delays]\nrate_per_s = -1.0\nmax_s = 1.0\n",
        ),
        (
            "delays.max_s",
            "[delays]\nrate_per_s = 0.1\nmin_s = 2.0\nmax_s = 1.0\n",
        ),
        ("delays.max_s", "[delays]\nrate_per_s = 0.1\n"),
        ("delays.min_s", "[delays]\nmin_s = nan\n"),
    ] {
        let e = load(&format!("[map]\npath = \"../maps/tight_64.map\"\n{text}"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{text}: {e}");
    }
    let on = load("[map]\npath = \"../maps/tight_64.map\"\n[delays]\nrate_per_s = 0.1\nmin_s = 1.0\nmax_s = 5.0\n")
        .unwrap();
    assert!(on.file.delays.enabled());
    assert!(
        !load("[map]\npath = \"../maps/tight_64.map\"\n")
            .unwrap()
            .file
            .delays
            .enabled()
    );
}

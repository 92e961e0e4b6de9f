//! Every scenario key that a preset resolves to is documented in docs/scenario.md.

use tdadp::scenario::presets;

fn leaf_keys(table: &toml::Table, out: &mut Vec<String>) {
    for (k, v) in table {
        match v {
            toml::Value::Table(t) => leaf_keys(t, out),
            _ => out.push(k.clone()),
        }
    }
}

#[test]
fn every_resolved_key_is_documented() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/scenario.md"
    ))
    .unwrap();
    for p in presets::PRESETS {
        let table: toml::Table = presets::load(p.name).unwrap().to_toml().parse().unwrap();
        let mut keys = Vec::new();
        leaf_keys(&table, &mut keys);
        for k in keys {
            assert!(
                doc.contains(&format!("`{k}`")),
                "{}: key `{k}` is not documented in docs/scenario.md",
                p.name
            );
        }
    }
}

#[test]
fn every_key_of_the_wmr_baselines_is_documented() {
    // The baselines are not presets of their own: resolve each on `paper-pid`'s plant with its
    // optional keys given, and look for every key in its own section of docs/scenario.md.
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/scenario.md"
    ))
    .unwrap();
    for (kind, controller) in [
        ("pid", "{ kind = \"pid\" }"),
        ("smith-pi", "{ kind = \"smith-pi\" }"),
        ("lqi", "{ kind = \"lqi\", operating_point = [1.2, 0.0] }"),
        // The servo with every optional key given and each kinded section's other kind.
        (
            "adp-servo",
            "{ kind = \"adp-servo\", saturation_holdoff = 34, identifier_delay_uncertainty = 2, initial_weights = \"w.json\", probing = { kind = \"gaussian\", hold_steps = 13 } }",
        ),
        (
            "adp-servo",
            "{ kind = \"adp-servo\", critic_law = { kind = \"lstd\" }, initial_policy = { kind = \"lqi\" } }",
        ),
        // The resistance network's other basis (its keys resolve only when it is chosen).
        (
            "adp-servo",
            "{ kind = \"adp-servo\", ripple_basis = { kind = \"wheel-fourier\" } }",
        ),
    ] {
        let heading = format!("## `[controller]`, `kind = \"{kind}\"`");
        let start = doc
            .find(&heading)
            .unwrap_or_else(|| panic!("no section {heading} in docs/scenario.md"));
        let section = &doc[start..];
        let section = &section[..section[3..].find("\n## ").map_or(section.len(), |e| e + 3)];
        let s = presets::find("paper-pid")
            .unwrap()
            .load_with(&[(
                "controller".to_string(),
                tdadp::scenario::parse_override_value(controller),
            )])
            .unwrap();
        let table: toml::Table = s.to_toml().parse().unwrap();
        let mut resolved = table["controller"].as_table().unwrap().clone();
        resolved.remove("kind");
        resolved.remove("model");
        let mut keys = Vec::new();
        leaf_keys(&resolved, &mut keys);
        assert!(keys.len() > 4, "{kind}: {keys:?}");
        for k in keys.iter().filter(|k| k.as_str() != "kind") {
            assert!(
                section.contains(&format!("| `{k}` |")),
                "{kind}: key `{k}` is not in its section of docs/scenario.md"
            );
        }
    }
}

#[test]
fn every_key_of_the_disturbance_observer_is_documented() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/scenario.md"
    ))
    .unwrap();
    let heading = "## `[controller.disturbance_observer]`";
    let start = doc.find(heading).expect("the observer's section");
    let section = &doc[start..];
    let section = &section[..section[3..].find("\n## ").map_or(section.len(), |e| e + 3)];
    for (kind, basis) in [
        ("pid", ""),
        ("smith-pi", ""),
        ("lqi", ""),
        ("lqi", ", ripple_basis = { kind = \"wheel-fourier\" }"),
    ] {
        let controller = format!(
            "{{ kind = \"{kind}\", disturbance_observer = {{ identifier_delay_uncertainty = 2, saturation_holdoff = 34{basis} }} }}"
        );
        let s = presets::find("paper-pid")
            .unwrap()
            .load_with(&[(
                "controller".to_string(),
                tdadp::scenario::parse_override_value(&controller),
            )])
            .unwrap();
        let table: toml::Table = s.to_toml().parse().unwrap();
        let observer = table["controller"]["disturbance_observer"]
            .as_table()
            .unwrap();
        let mut keys = Vec::new();
        leaf_keys(observer, &mut keys);
        assert!(keys.len() > 10, "{kind}: {keys:?}");
        for k in keys.iter().filter(|k| k.as_str() != "kind") {
            assert!(
                section.contains(&format!("| `{k}` |")),
                "{kind}: observer key `{k}` is not in docs/scenario.md's observer section"
            );
        }
    }
}

/// The key tables of docs/scenario.md that the settings declarations write (between
/// `<!-- keys: NAME … -->` and `<!-- end keys: NAME -->`): stale tables fail this test;
/// `TDADP_BLESS=1` rewrites them.
#[test]
fn the_generated_key_tables_are_those_of_the_declarations() {
    use tdadp::config::{Setting, key_table};
    use tdadp::control::adp_regulator::AdpRegulatorConfig;
    use tdadp::control::adp_tracker::TrackerConfig;
    use tdadp::control::disturbance::ObserverConfig;
    use tdadp::control::servo::ServoConfig;
    use tdadp::control::{lqi::LqiConfig, pid::PidConfig, smith_pi::SmithPiConfig};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/scenario.md");
    let doc = std::fs::read_to_string(path).unwrap();
    let tables = [
        ("pid", PidConfig::key_rows("")),
        ("smith-pi", SmithPiConfig::key_rows("")),
        ("lqi", LqiConfig::key_rows("")),
        ("adp-tracker", TrackerConfig::key_rows("")),
        ("wmr", tdadp::plant::wmr::WmrParams::key_rows("")),
        (
            "wmr-terra",
            tdadp::plant::wmr_terra::WmrTerraParams::key_rows(""),
        ),
        ("adp-regulator", AdpRegulatorConfig::key_rows("")),
        ("reward", tdadp::scenario::RewardConfig::key_rows("")),
        ("adp-servo", ServoConfig::key_rows("")),
        ("disturbance-observer", ObserverConfig::key_rows("")),
    ];
    let mut fresh = doc.clone();
    for (name, rows) in &tables {
        let open = format!("<!-- keys: {name} ");
        let close = format!("<!-- end keys: {name} -->");
        let start = fresh
            .find(&open)
            .unwrap_or_else(|| panic!("docs/scenario.md has no block {open}…-->"));
        let body = start + fresh[start..].find("-->\n").unwrap() + 4;
        let end = body
            + fresh[body..]
                .find(&close)
                .unwrap_or_else(|| panic!("docs/scenario.md: {open} is not closed"));
        fresh.replace_range(body..end, &key_table(rows));
    }
    if fresh != doc {
        if std::env::var_os("TDADP_BLESS").is_some() {
            std::fs::write(path, &fresh).unwrap();
        } else {
            panic!(
                "docs/scenario.md's key tables are stale: `TDADP_BLESS=1 cargo test -p tdadp --test docs_keys` rewrites them"
            );
        }
    }
}

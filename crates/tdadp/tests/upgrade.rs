//! Scenario files of version 1 keep working: `tdadp scenario upgrade` turns each preset as
//! version 1 shipped it (tests/fixtures/v1) into exactly the version-2 preset, and loading a
//! version-1 file names the upgrade command.

use tdadp::scenario::{Scenario, presets, upgrade};

#[test]
fn every_version_1_preset_upgrades_to_the_version_2_preset() {
    for name in [
        "paper",
        "paper-literal",
        "paper-pid",
        "lq-check",
        "open-loop",
        "figure-eight",
    ] {
        let path = format!(
            "{}/tests/fixtures/v1/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let text = std::fs::read_to_string(&path).unwrap();
        let v1 = tdadp::config::parse_table(&text, &path).unwrap();
        let upgraded =
            Scenario::from_table(upgrade(v1).unwrap()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let preset = presets::load(name).unwrap();
        assert!(
            upgraded == preset,
            "{name}: the upgraded file differs from the preset:\n{}\n---\n{}",
            upgraded.to_toml(),
            preset.to_toml()
        );
    }
}

#[test]
fn a_version_1_file_names_the_upgrade_command() {
    let path = format!(
        "{}/tests/fixtures/v1/paper.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap();
    let err = Scenario::from_toml(&text, "old.toml", &[])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("version-1") && err.contains("tdadp scenario upgrade old.toml"),
        "{err}"
    );
}

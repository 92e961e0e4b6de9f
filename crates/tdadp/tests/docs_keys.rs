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

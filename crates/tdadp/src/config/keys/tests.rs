//! The rules and the `settings!` macro on small sections.
use super::*;

#[test]
fn a_default_is_shown_without_the_trailing_zero_of_whole_numbers() {
    assert_eq!(shown_default("[40.0, 400.0]"), "[40, 400]");
    assert_eq!(shown_default("0.005"), "0.005");
    assert_eq!(shown_default("1.0e-3"), "1.0e-3");
    assert_eq!(shown_default("12"), "12");
    assert_eq!(shown_default("2.05"), "2.05");
    assert_eq!(shown_default("vec![2.0, 1.5]"), "[2, 1.5]");
    assert_eq!(shown_default("None"), "none");
}

#[test]
fn a_table_cell_starts_a_word_in_lower_case_and_a_symbol_as_it_is() {
    assert_eq!(lower_first("Proportional gain"), "proportional gain");
    assert_eq!(lower_first("P(0) = p·I"), "P(0) = p·I");
    assert_eq!(
        lower_first("K_d of the identifier"),
        "K_d of the identifier"
    );
    assert_eq!(lower_first("T̂1"), "T̂1");
}

#[test]
fn each_rule_refuses_what_it_names_and_says_so() {
    assert!(Rule::POSITIVE.real("k", 0.0).is_err());
    assert!(Rule::POSITIVE.real("k", 1e-300).is_ok());
    assert!(Rule::NON_NEGATIVE.real("k", 0.0).is_ok());
    assert!(Rule::NON_NEGATIVE.real("k", Real::NAN).is_err());
    assert!(Rule::RATE.real("k", 1.0).is_err());
    assert!(Rule::RATE.real("k", Real::NAN).is_err());
    assert!(Rule::open_closed(0.0, 1.0).real("k", 1.0).is_ok());
    assert!(Rule::open_closed(0.0, 1.0).real("k", 0.0).is_err());
    assert!(Rule::closed(0.0, 1.0).real("k", 0.0).is_ok());
    assert!(Rule::closed_open(0.0, 1.0).real("k", 0.0).is_ok());
    assert!(Rule::closed_open(0.0, 1.0).real("k", 1.0).is_err());
    assert!(Rule::count(5).integer("k", 0).is_err());
    assert!(Rule::count(5).integer("k", 5).is_ok());
    assert!(Rule::samples(5).integer("k", 0).is_ok());
    let err = Rule::samples(5).integer("controller.d", 6).unwrap_err();
    assert_eq!(
        err.to_string(),
        ConfigError::invalid("controller.d", 6, "≤ 5 samples").to_string()
    );
    let err = Rule::open(0.0, 1.0).says("K_d in (0, 1)").real("c.k", 2.0);
    assert!(err.unwrap_err().to_string().contains("K_d in (0, 1)"));
}

settings! {
    /// A section whose keys must all be given.
    struct Change required {
        /// When.
        time_s: Real; "s"; Rule::NON_NEGATIVE,
    }
}

/// A required section refuses a missing key, checks its rule and shows `required`.
#[test]
fn a_required_section_has_no_default_and_says_so() {
    let missing = toml::from_str::<Change>("").unwrap_err().to_string();
    assert!(missing.contains("missing field `time_s`"), "{missing}");
    let late: Change = toml::from_str("time_s = -1.0").unwrap();
    let err = late.check_value("plant.change", Rule::ANY).unwrap_err();
    assert_eq!(err.key(), Some("plant.change.time_s"));
    assert_eq!(Change::key_rows("")[0].default, "required");
}

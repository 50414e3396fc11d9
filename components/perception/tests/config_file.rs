//! config/perception.toml holds every key with the Default values.

use serde::Deserialize;
use th_perception::PerceptionConfig;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    perception: PerceptionConfig,
}

const TEXT: &str = include_str!("../../../config/perception.toml");

#[test]
fn file_equals_defaults() {
    let f: File = toml::from_str(TEXT).expect("config/perception.toml parses");
    assert_eq!(f.perception, PerceptionConfig::default());
    f.perception.validate().unwrap();
}

#[test]
fn every_key_is_present_in_the_file() {
    // Every key of the serialised defaults must be written out in the file (serde(default)
    // would silently fill a missing one).
    let defaults = toml::Value::try_from(PerceptionConfig::default()).unwrap();
    let file: toml::Value = toml::from_str(TEXT).unwrap();
    fn check(want: &toml::Value, got: Option<&toml::Value>, path: &str) {
        let Some(got) = got else {
            panic!("key {path} missing from config/perception.toml")
        };
        if let toml::Value::Table(t) = want {
            for (k, v) in t {
                check(v, got.get(k), &format!("{path}.{k}"));
            }
        }
    }
    check(&defaults, file.get("perception"), "perception");
}

#[test]
fn unknown_keys_and_bad_names_are_rejected() {
    let bad = "[perception]\nbakend = \"simulated\"\n";
    assert!(toml::from_str::<File>(bad).is_err());
    let bad = "[perception.simulated.confusion.chiar]\nsofa = 0.1\n";
    assert!(toml::from_str::<File>(bad).is_err());
    let partial = "[perception.simulated]\nspurious_rate = 0.2\n";
    let f: File = toml::from_str(partial).unwrap();
    assert_eq!(f.perception.simulated.spurious_rate, 0.2);
    assert_eq!(f.perception.simulated.d50_m, 4.0);
}

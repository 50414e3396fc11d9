//! The method files (`config/methods/<method>.toml`): what `--method` changes over the
//! defaults, compiled into the binary so that a method behaves the same from any working
//! directory (docs/install.md).

use super::{parse_layer, read_layer, ConfigError};
use std::path::Path;

/// The method override files of `config/methods`, compiled in, by method name: the layer
/// `--method` applies when no methods folder is given, so that the binary behaves the same from
/// any working directory.
pub const BUILTIN_METHODS: [(&str, &str); 7] = [
    ("random", include_str!("../../../config/methods/random.toml")),
    ("fbe", include_str!("../../../config/methods/fbe.toml")),
    ("l3mvn", include_str!("../../../config/methods/l3mvn.toml")),
    (
        "collision",
        include_str!("../../../config/methods/collision.toml"),
    ),
    (
        "exploration",
        include_str!("../../../config/methods/exploration.toml"),
    ),
    (
        "detection",
        include_str!("../../../config/methods/detection.toml"),
    ),
    (
        "trihelper",
        include_str!("../../../config/methods/trihelper.toml"),
    ),
];

/// The method layer of `name`: `<dir>/<name>.toml` when a folder is given and holds it, else the
/// built-in file. `None` when neither exists.
pub(crate) fn method_layer(dir: Option<&Path>, name: &str) -> Result<Option<toml::Table>, ConfigError> {
    if let Some(dir) = dir {
        let path = dir.join(format!("{name}.toml"));
        return if path.is_file() {
            read_layer(&path).map(Some)
        } else {
            Ok(None)
        };
    }
    let Some((_, text)) = BUILTIN_METHODS.iter().find(|(n, _)| *n == name) else {
        return Ok(None);
    };
    let origin = format!("config/methods/{name}.toml (built in)");
    parse_layer(text, &origin).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{parse_method, AppConfig, ConfigSources};
    use th_policy::config::RandomMode;
    use th_policy::Method;

    #[test]
    fn method_files_are_built_in() {
        // Every file of config/methods is compiled in, under its method's name.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/methods");
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        let mut names: Vec<String> = BUILTIN_METHODS.iter().map(|(n, _)| format!("{n}.toml")).collect();
        names.sort();
        assert_eq!(files, names);
        for (name, text) in BUILTIN_METHODS {
            assert_eq!(
                std::fs::read_to_string(dir.join(format!("{name}.toml"))).unwrap(),
                text
            );
            let m = parse_method(name).unwrap_or_else(|| panic!("{name} is not a method"));
            let cfg = AppConfig::load(&ConfigSources {
                method: Some(m),
                ..Default::default()
            })
            .unwrap();
            assert_eq!(cfg.policy.method, m);
        }
        // The random walk's own setting comes from its method file alone, whatever the working
        // directory (the tests of this crate run in runtime/, which has no config/methods).
        let cfg = AppConfig::load(&ConfigSources {
            method: Some(Method::Random),
            ..Default::default()
        })
        .unwrap();
        assert_eq!(cfg.policy.random_mode, RandomMode::Actions);
        // A methods folder given without the method's file applies no method layer.
        let cfg = AppConfig::load(&ConfigSources {
            method: Some(Method::Random),
            methods_dir: Some(std::env::temp_dir().join("th-no-methods-here")),
            ..Default::default()
        })
        .unwrap();
        assert_eq!(cfg.policy.random_mode, RandomMode::GoalPoints);
    }
}

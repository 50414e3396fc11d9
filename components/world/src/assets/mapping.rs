//! Node-name patterns → [`ObjectClass`]: the TOML mapping file of glTF scenes, and the built-in
//! name rules for furniture catalogs.
//!
//! File format (first matching rule wins; names are compared case-insensitively):
//! ```toml
//! [[rule]]
//! pattern = "chair*"      # glob: `*` any run, `?` one character; no wildcard = substring
//! class = "chair"         # ObjectClass in snake_case
//! ```

use super::AssetError;
use serde::Deserialize;
use th_types::ObjectClass;

/// One pattern → class rule.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MappingRule {
    pub pattern: String,
    pub class: ObjectClass,
}

/// Ordered rules; the first rule whose pattern matches a node name gives its class.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CategoryMapping {
    #[serde(default, rename = "rule")]
    pub rules: Vec<MappingRule>,
}

impl CategoryMapping {
    /// Parses the TOML mapping; an unknown key, class name or an empty pattern is an error.
    pub fn from_toml_str(s: &str) -> Result<CategoryMapping, AssetError> {
        let m: CategoryMapping = toml::from_str(s).map_err(|e| AssetError::Mapping {
            reason: e.to_string(),
        })?;
        if let Some(i) = m.rules.iter().position(|r| r.pattern.trim().is_empty()) {
            return Err(AssetError::Mapping {
                reason: format!("rule {} has an empty pattern", i + 1),
            });
        }
        Ok(m)
    }

    /// The class of the first matching rule, or `None`.
    pub fn classify(&self, name: &str) -> Option<ObjectClass> {
        let name = name.to_lowercase();
        self.rules
            .iter()
            .find(|r| pattern_matches(&r.pattern.to_lowercase(), &name))
            .map(|r| r.class)
    }
}

/// Glob match (`*`, `?`) of the whole name, or a substring match when the pattern has no wildcard.
pub(crate) fn pattern_matches(pattern: &str, name: &str) -> bool {
    if !pattern.contains(['*', '?']) {
        return name.contains(pattern);
    }
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    // Iterative glob with single-star backtracking.
    let (mut i, mut j, mut star, mut mark) = (0usize, 0usize, None::<usize>, 0usize);
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || p[i] == n[j]) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some(i);
            mark = j;
            i += 1;
        } else if let Some(s) = star {
            i = s + 1;
            mark += 1;
            j = mark;
        } else {
            return false;
        }
    }
    p[i..].iter().all(|&c| c == '*')
}

/// Built-in name rules for furniture catalogs (English names, case-insensitive):
/// `(class, any of these words, none of these words)`; the first rule that fits wins.
const FURNITURE_RULES: &[(ObjectClass, &[&str], &[&str])] = &[
    (ObjectClass::Toilet, &["toilet"], &["paper", "brush", "roll"]),
    (
        ObjectClass::Tv,
        &["tv", "television"],
        &["stand", "remote", "cabinet", "table"],
    ),
    (ObjectClass::Armchair, &["armchair"], &[]),
    (ObjectClass::Chair, &["chair"], &["wheel", "high chair", "lounge"]),
    (ObjectClass::Sofa, &["sofa", "couch"], &["table"]),
    (ObjectClass::Bed, &["bed"], &["side", "bedroom", "bunk ladder"]),
    (
        ObjectClass::PottedPlant,
        &[
            "plant",
            "ficus",
            "yucca",
            "orchid",
            "spathiphyllum",
            "tulip",
            "lily",
        ],
        &["box", "pot holder", "tree"],
    ),
    (ObjectClass::Bathtub, &["bathtub", "bath tub"], &[]),
    (ObjectClass::Sink, &["sink", "washbasin"], &["cabinet"]),
    (ObjectClass::LowTable, &["coffee table", "low table"], &[]),
    (
        ObjectClass::Table,
        &["table", "desk"],
        &["tennis", "bat", "lamp", "cloth"],
    ),
    (ObjectClass::ChestOfDrawers, &["drawer", "dresser"], &[]),
    (ObjectClass::Shelf, &["shel", "bookcase"], &[]),
    (ObjectClass::Cabinet, &["cabinet", "wardrobe", "cupboard"], &[]),
    (ObjectClass::Vase, &["vase"], &["lamp"]),
    (ObjectClass::Rug, &["rug", "carpet", "bathmat"], &[]),
];

/// Class of a furniture item from its English name by [`FURNITURE_RULES`], or `None`.
pub fn default_furniture_class(name: &str) -> Option<ObjectClass> {
    let n = format!(" {} ", name.to_lowercase().replace(['_', '-'], " "));
    FURNITURE_RULES
        .iter()
        .find(|(_, any, none)| any.iter().any(|w| word_in(&n, w)) && !none.iter().any(|w| n.contains(w)))
        .map(|(c, _, _)| *c)
}

/// `w` occurs in `n` starting at a word boundary (so "tv" does not match "ptv", "bed" matches "beds").
fn word_in(n: &str, w: &str) -> bool {
    n.match_indices(w)
        .any(|(i, _)| i > 0 && !n.as_bytes()[i - 1].is_ascii_alphanumeric())
}

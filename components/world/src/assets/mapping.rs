//! Node-name patterns → [`ObjectClass`]: the TOML mapping file of glTF scenes, and the built-in
//! name rules for furniture catalogs.
//!
//! File format (see `config/scene_mapping.toml`, [`CategoryMapping::builtin`]):
//! ```toml
//! [[ignore]]                   # checked first: the node and its descendants contribute nothing
//! pattern = "door"
//! except = ["frame", "jamb"]   # optional: names also matching one of these are not ignored
//!
//! [[rule]]                     # first matching rule wins
//! pattern = "coffee table"
//! class = "low_table"          # ObjectClass in snake_case; "none" = explicitly no class
//! except = []                  # optional, as for [[ignore]]
//! ```
//!
//! # Matching
//!
//! Names compare case-insensitively. A pattern with `*` (any run) or `?` (one character) is a
//! glob that must match the whole name: `chair*` matches "Chair_01" but not "Armchair". Any other
//! pattern is a sequence of words that must equal a run of consecutive *words* of the name. Words
//! are split at every character that is not a letter or digit, between a letter and a digit,
//! between a lowercase and an uppercase letter (camelCase, judged on the original case), and
//! before the last capital of a capital run followed by a lowercase letter ("TVStand" → tv,
//! stand). Patterns are split the same way, so `coffee table`, `coffee_table` and `CoffeeTable`
//! are one pattern. Examples for `chair`: "Chair_01", "OfficeChair", "chair.003", "Chair12" and
//! "desk chair" match; "armchair", "Wheelchair", "a3chairf" do not. `bed` does not match the
//! machine id "a3bEd9f0" (words a, 3, b, ed, 9, f, 0). `coffee table` matches "Coffee_Table_02"
//! and "CoffeeTable" but not "coffee_side_table".
//!
//! How the verdicts combine over a node tree (ignores are skipped inside an object, a node inside
//! an object of its own class is a part of it, ...) is described in the `nodes` module.

use super::AssetError;
use serde::Deserialize;
use std::path::Path;
use th_types::ObjectClass;

/// One pattern → class rule.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MappingRule {
    pub pattern: String,
    pub class: ObjectClass,
    /// Names that also match one of these patterns are not matched by this rule.
    #[serde(default)]
    pub except: Vec<String>,
}

/// One ignore pattern: matching nodes (and their descendants) contribute no geometry.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IgnoreRule {
    pub pattern: String,
    /// Names that also match one of these patterns are not ignored by this entry.
    #[serde(default)]
    pub except: Vec<String>,
}

/// Ordered rules; the first rule whose pattern matches a node name gives its class.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CategoryMapping {
    #[serde(default, rename = "rule")]
    pub rules: Vec<MappingRule>,
    #[serde(default, rename = "ignore")]
    pub ignore: Vec<IgnoreRule>,
}

/// What the mapping says about one name.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Decision<'a> {
    /// An ignore entry matched (its pattern).
    Ignore(&'a str),
    /// A rule matched.
    Rule(&'a MappingRule),
    /// Nothing matched.
    None,
}

/// The default glTF mapping file, embedded.
const BUILTIN: &str = include_str!("../../../../config/scene_mapping.toml");

impl CategoryMapping {
    /// Parses the TOML mapping; an unknown key, class name or an empty pattern is an error.
    pub fn from_toml_str(s: &str) -> Result<CategoryMapping, AssetError> {
        let m: CategoryMapping = toml::from_str(s).map_err(|e| AssetError::Mapping {
            reason: e.to_string(),
        })?;
        let patterns = m
            .rules
            .iter()
            .enumerate()
            .flat_map(|(i, r)| {
                std::iter::once(&r.pattern)
                    .chain(&r.except)
                    .map(move |p| (format!("rule {}", i + 1), p))
            })
            .chain(m.ignore.iter().enumerate().flat_map(|(i, r)| {
                std::iter::once(&r.pattern)
                    .chain(&r.except)
                    .map(move |p| (format!("ignore {}", i + 1), p))
            }));
        for (at, p) in patterns {
            let glob = p.contains(['*', '?']);
            if p.trim().is_empty() || (!glob && words(p).is_empty()) {
                return Err(AssetError::Mapping {
                    reason: format!("{at} has an empty pattern {p:?} (no letters or digits)"),
                });
            }
        }
        Ok(m)
    }

    /// Reads and parses a mapping file.
    pub fn from_file(path: &Path) -> Result<CategoryMapping, AssetError> {
        let s = std::fs::read_to_string(path).map_err(|source| AssetError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        CategoryMapping::from_toml_str(&s).map_err(|e| match e {
            AssetError::Mapping { reason } => AssetError::Mapping {
                reason: format!("{}: {reason}", path.display()),
            },
            other => other,
        })
    }

    /// The default mapping of glTF scenes: `config/scene_mapping.toml`, embedded at build time
    /// (a unit test keeps it valid, so this does not fail in a tested build).
    pub fn builtin() -> Result<CategoryMapping, AssetError> {
        CategoryMapping::from_toml_str(BUILTIN)
    }

    /// The class of the first matching rule (ignore entries are not consulted), or `None`.
    pub fn classify(&self, name: &str) -> Option<ObjectClass> {
        let name = Name::new(name);
        self.rules
            .iter()
            .find(|r| name.matches_except(&r.pattern, &r.except))
            .map(|r| r.class)
    }

    /// Ignore entries first (unless `check_ignore` is false), then rules.
    pub(crate) fn decide(&self, name: &str, check_ignore: bool) -> Decision<'_> {
        let n = Name::new(name);
        if check_ignore {
            if let Some(i) = self
                .ignore
                .iter()
                .find(|i| n.matches_except(&i.pattern, &i.except))
            {
                return Decision::Ignore(&i.pattern);
            }
        }
        match self
            .rules
            .iter()
            .find(|r| n.matches_except(&r.pattern, &r.except))
        {
            Some(r) => Decision::Rule(r),
            None => Decision::None,
        }
    }
}

/// A name prepared for matching: lowercased, and split into words.
struct Name {
    lower: String,
    words: Vec<String>,
}

impl Name {
    fn new(name: &str) -> Name {
        Name {
            lower: name.to_lowercase(),
            words: words(name),
        }
    }

    fn matches_except(&self, pattern: &str, except: &[String]) -> bool {
        self.matches(pattern) && !except.iter().any(|e| self.matches(e))
    }

    fn matches(&self, pattern: &str) -> bool {
        if pattern.contains(['*', '?']) {
            return glob_matches(&pattern.to_lowercase(), &self.lower);
        }
        let p = words(pattern);
        !p.is_empty() && self.words.windows(p.len()).any(|w| w == p.as_slice())
    }
}

/// Whether `pattern` matches `name` by the rule of the module documentation.
#[cfg(test)]
pub(crate) fn pattern_matches(pattern: &str, name: &str) -> bool {
    Name::new(name).matches(pattern)
}

/// Splits `s` into lowercase words (see the module documentation).
pub(crate) fn words(s: &str) -> Vec<String> {
    let chars: Vec<char> = s.chars().collect();
    let mut out = Vec::new();
    let mut cur = String::new();
    for (i, &c) in chars.iter().enumerate() {
        if !c.is_alphanumeric() {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            continue;
        }
        if let Some(&p) = i.checked_sub(1).and_then(|j| chars.get(j)) {
            let next_lower = chars.get(i + 1).is_some_and(|n| n.is_lowercase());
            let boundary = p.is_alphanumeric()
                && (p.is_alphabetic() != c.is_alphabetic()
                    || (p.is_lowercase() && c.is_uppercase())
                    || (p.is_uppercase() && c.is_uppercase() && next_lower));
            if boundary && !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
        }
        cur.extend(c.to_lowercase());
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Glob match (`*`, `?`) of the whole (already lowercased) name.
fn glob_matches(pattern: &str, name: &str) -> bool {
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

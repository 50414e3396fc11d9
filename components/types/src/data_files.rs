//! Where a built or installed binary finds the data it does not carry inside it: the detector
//! models, the ONNX Runtime library, the MiniLM model and the Sweet Home 3D furniture catalog.
//! (The default configs and the small tables are compiled in; only these larger files are
//! looked up at run time.)
//!
//! [`locate`] is the one search, in this order (docs/install.md, "Running from any folder"):
//!
//! 1. the path in the item's config key or flag, when one is given: that path only, relative to
//!    the working directory, no further search (a typo must not silently pick other files);
//! 2. `$TRIHELPER_DATA_DIR/<rel>`;
//! 3. `<prefix>/share/trihelper/<rel>`, where the executable is `<prefix>/bin/trihelper`
//!    (`cargo install --root <prefix>`, or a package);
//! 4. `<source>/<rel>`, the repository the binary was built from, while it is still there;
//! 5. `./<rel>`, the working directory;
//! 6. the item's system location, when it has one (where a distribution package installs it).
//!
//! `<rel>` is the item's path under a data folder, the layout of the repository
//! (`models/detector`, `models/onnxruntime/...`). A place counts when the item's probe (a file
//! inside the item, or the item itself) exists there. When none does, [`NotFound`] lists every
//! place looked in, in order, with why it was looked in.

use std::fmt;
use std::path::{Path, PathBuf};

/// The environment variable naming a data folder (step 2 of the search).
pub const DATA_DIR_ENV: &str = "TRIHELPER_DATA_DIR";

/// The data folder under an install prefix (step 3): `<prefix>/share/trihelper`.
pub const PREFIX_DATA_DIR: &str = "share/trihelper";

/// One piece of data the binary looks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DataItem {
    /// What it is, as error messages name it ("detector model folder").
    pub what: &'static str,
    /// Its path under a data folder (`models/detector`).
    pub rel: &'static str,
    /// The config key (or flag) that names it explicitly (`[perception.coco] model_dir`).
    pub key: &'static str,
    /// How to get it, for the error message ("run `bash scripts/fetch_models.sh --detector` once").
    pub get: &'static str,
    /// Where a system package installs it, searched last (absolute), if anywhere.
    pub system: Option<&'static str>,
}

/// Why a place was looked in: the step of the search it belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// The config key or flag (step 1).
    Explicit(&'static str),
    /// `$TRIHELPER_DATA_DIR` (step 2).
    Env,
    /// `<prefix>/share/trihelper` (step 3).
    InstallPrefix,
    /// The repository the binary was built from (step 4).
    SourceTree,
    /// The working directory (step 5).
    WorkingDir,
    /// The item's system location (step 6).
    System,
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Origin::Explicit(key) => write!(f, "{key}"),
            Origin::Env => write!(f, "{DATA_DIR_ENV}"),
            Origin::InstallPrefix => write!(f, "install prefix"),
            Origin::SourceTree => write!(f, "source tree"),
            Origin::WorkingDir => write!(f, "working directory"),
            Origin::System => write!(f, "system package"),
        }
    }
}

/// One place of the search: the item's path there and the step it belongs to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Candidate {
    pub path: PathBuf,
    pub origin: Origin,
}

/// The item was in none of the places of the search.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what} not found; looked in {}; {hint}", places(.looked))]
pub struct NotFound {
    /// The item and its probe ("detector model folder models/detector (nanodet.onnx)").
    pub what: String,
    /// Every place looked in, in search order; each path is the probe's.
    pub looked: Vec<Candidate>,
    /// What to do next.
    pub hint: String,
}

fn places(looked: &[Candidate]) -> String {
    let list: Vec<String> = looked
        .iter()
        .map(|c| format!("{} ({})", c.path.display(), c.origin))
        .collect();
    list.join(", ")
}

/// The folders of steps 2-5, as found in this process (or set by a test).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Roots {
    /// `$TRIHELPER_DATA_DIR` (unset or empty: none).
    pub env: Option<PathBuf>,
    /// The running executable (its `../share/trihelper` is the install prefix's data folder).
    pub exe: Option<PathBuf>,
    /// The repository the binary was built from.
    pub source: Option<PathBuf>,
    /// The working directory.
    pub cwd: Option<PathBuf>,
}

impl Roots {
    /// The roots of the running process.
    pub fn current() -> Roots {
        Roots {
            env: std::env::var_os(DATA_DIR_ENV)
                .filter(|v| !v.is_empty())
                .map(PathBuf::from),
            exe: std::env::current_exe().ok(),
            source: Some(source_tree()),
            cwd: std::env::current_dir().ok(),
        }
    }

    /// The places of the search for `item`, in order, each without the probe; `explicit` is the
    /// config key's value ("" = not given). A path that an earlier step already gave is left out.
    pub fn candidates(&self, item: &DataItem, explicit: &str) -> Vec<Candidate> {
        if !explicit.is_empty() {
            let p = Path::new(explicit);
            let path = match &self.cwd {
                Some(cwd) if p.is_relative() => cwd.join(p),
                _ => p.to_path_buf(),
            };
            return vec![Candidate {
                path,
                origin: Origin::Explicit(item.key),
            }];
        }
        let prefix = self
            .exe
            .as_deref()
            .and_then(Path::parent)
            .and_then(Path::parent)
            .map(|p| p.join(PREFIX_DATA_DIR));
        let roots = [
            (self.env.clone(), Origin::Env),
            (prefix, Origin::InstallPrefix),
            (self.source.clone(), Origin::SourceTree),
            (self.cwd.clone(), Origin::WorkingDir),
        ];
        let mut out: Vec<Candidate> = Vec::new();
        let mut push = |path: PathBuf, origin| {
            if !out.iter().any(|c| c.path == path) {
                out.push(Candidate { path, origin });
            }
        };
        for (root, origin) in roots {
            if let Some(r) = root {
                push(r.join(item.rel), origin);
            }
        }
        if let Some(s) = item.system {
            push(PathBuf::from(s), Origin::System);
        }
        out
    }

    /// [`locate`] over these roots.
    pub fn locate(&self, item: &DataItem, explicit: &str, probe: &str) -> Result<PathBuf, NotFound> {
        let cands = self.candidates(item, explicit);
        let probed = |c: &Candidate| {
            if probe.is_empty() {
                c.path.clone()
            } else {
                c.path.join(probe)
            }
        };
        if let Some(hit) = cands.iter().find(|c| probed(c).exists()) {
            return Ok(hit.path.clone());
        }
        let what = if probe.is_empty() {
            format!("{} {}", item.what, item.rel)
        } else {
            format!("{} {} ({probe})", item.what, item.rel)
        };
        let hint = if explicit.is_empty() {
            format!(
                "{}, or set {DATA_DIR_ENV} to a folder that holds {}, or set {} \
                 (docs/install.md, \"Running from any folder\")",
                item.get, item.rel, item.key
            )
        } else {
            format!(
                "fix {} or leave it empty to search the data folders (docs/install.md, \"Running \
                 from any folder\"); {}",
                item.key, item.get
            )
        };
        Err(NotFound {
            what,
            looked: cands
                .iter()
                .map(|c| Candidate {
                    path: probed(c),
                    origin: c.origin,
                })
                .collect(),
            hint,
        })
    }
}

/// The repository this crate was built from (two folders above its manifest).
pub fn source_tree() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest
        .parent()
        .and_then(Path::parent)
        .unwrap_or(manifest)
        .to_path_buf()
}

/// Finds `item`: the path of the item (not of the probe) in the first place of the search where
/// `probe` exists inside it (`probe` = "": where the item itself exists). `explicit` is the
/// config key's value; when non-empty it is the only place looked in. See the module docs for
/// the order.
pub fn locate(item: &DataItem, explicit: &str, probe: &str) -> Result<PathBuf, NotFound> {
    Roots::current().locate(item, explicit, probe)
}

#[cfg(test)]
mod tests {
    use super::*;

    const ITEM: DataItem = DataItem {
        what: "test model folder",
        rel: "models/thing",
        key: "[test] thing_dir",
        get: "run the fetch script",
        system: Some("/nonexistent-system/thing"),
    };

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("th_data_files_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("create test folder");
        d
    }

    fn with_probe(root: &Path) {
        std::fs::create_dir_all(root.join("models/thing")).expect("mkdir");
        std::fs::write(root.join("models/thing/weights.bin"), b"x").expect("write");
    }

    fn roots(base: &Path) -> Roots {
        Roots {
            env: Some(base.join("env")),
            exe: Some(base.join("prefix/bin/trihelper")),
            source: Some(base.join("src")),
            cwd: Some(base.join("cwd")),
        }
    }

    #[test]
    fn the_search_order_is_env_prefix_source_cwd_system() {
        let base = tmp("order");
        let r = roots(&base);
        let got: Vec<(PathBuf, Origin)> = r
            .candidates(&ITEM, "")
            .into_iter()
            .map(|c| (c.path, c.origin))
            .collect();
        let want = vec![
            (base.join("env/models/thing"), Origin::Env),
            (
                base.join("prefix/share/trihelper/models/thing"),
                Origin::InstallPrefix,
            ),
            (base.join("src/models/thing"), Origin::SourceTree),
            (base.join("cwd/models/thing"), Origin::WorkingDir),
            (PathBuf::from("/nonexistent-system/thing"), Origin::System),
        ];
        assert_eq!(got, want);
        // The first place that holds the probe wins; later ones are not needed.
        with_probe(&base.join("cwd"));
        assert_eq!(
            r.locate(&ITEM, "", "weights.bin"),
            Ok(base.join("cwd/models/thing"))
        );
        with_probe(&base.join("src"));
        assert_eq!(
            r.locate(&ITEM, "", "weights.bin"),
            Ok(base.join("src/models/thing"))
        );
        with_probe(&base.join("prefix/share/trihelper"));
        assert_eq!(
            r.locate(&ITEM, "", "weights.bin"),
            Ok(base.join("prefix/share/trihelper/models/thing"))
        );
        with_probe(&base.join("env"));
        assert_eq!(
            r.locate(&ITEM, "", "weights.bin"),
            Ok(base.join("env/models/thing"))
        );
        // A folder without the probe does not count.
        assert!(r.locate(&ITEM, "", "other.bin").is_err());
        let _ = std::fs::remove_dir_all(base);
    }

    #[test]
    fn an_explicit_path_is_the_only_place_and_is_relative_to_the_working_directory() {
        let base = tmp("explicit");
        let r = roots(&base);
        with_probe(&base.join("env"));
        let e = r
            .locate(&ITEM, "mine", "weights.bin")
            .expect_err("not searched elsewhere");
        assert_eq!(
            e.looked,
            vec![Candidate {
                path: base.join("cwd/mine/weights.bin"),
                origin: Origin::Explicit("[test] thing_dir"),
            }]
        );
        let msg = e.to_string();
        assert!(msg.contains("fix [test] thing_dir"), "{msg}");
        let abs = base.join("env/models/thing");
        assert_eq!(
            r.locate(&ITEM, &abs.display().to_string(), "weights.bin"),
            Ok(abs)
        );
        let _ = std::fs::remove_dir_all(base);
    }

    #[test]
    fn not_found_names_every_place_and_what_to_do() {
        let base = tmp("missing");
        let mut r = roots(&base);
        // The working directory is the source tree: listed once.
        r.cwd = r.source.clone();
        let e = r.locate(&ITEM, "", "weights.bin").expect_err("nothing there");
        assert_eq!(e.looked.len(), 4, "{e:?}");
        let msg = e.to_string();
        for place in [
            format!(
                "{} ({DATA_DIR_ENV})",
                base.join("env/models/thing/weights.bin").display()
            ),
            format!(
                "{} (install prefix)",
                base.join("prefix/share/trihelper/models/thing/weights.bin")
                    .display()
            ),
            format!(
                "{} (source tree)",
                base.join("src/models/thing/weights.bin").display()
            ),
            "/nonexistent-system/thing/weights.bin (system package)".to_string(),
        ] {
            assert!(msg.contains(&place), "{place} missing from: {msg}");
        }
        assert!(
            msg.starts_with("test model folder models/thing (weights.bin) not found"),
            "{msg}"
        );
        assert!(
            msg.contains("run the fetch script") && msg.contains(DATA_DIR_ENV),
            "{msg}"
        );
        // With no roots at all only the system place is left.
        let e = Roots::default().locate(&ITEM, "", "").expect_err("nothing");
        assert_eq!(e.looked.len(), 1);
        let _ = std::fs::remove_dir_all(base);
    }

    #[test]
    fn the_source_tree_is_this_repository() {
        assert!(source_tree().join("components/types/Cargo.toml").is_file());
    }
}

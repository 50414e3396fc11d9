//! Sweet Home 3D furniture catalogs (`.sh3f`: a zip with `PluginFurnitureCatalog.properties`
//! and OBJ models), as the Debian package `sweethome3d-furniture` installs them.

use super::furniture::{FurnitureCatalog, FurnitureMesh};
use super::mapping::default_furniture_class;
use super::{obj, AssetError};
use std::collections::{BTreeMap, HashMap};
use std::io::Read;
use std::path::{Path, PathBuf};
use th_types::data_files::{DataItem, NotFound};

/// Where the Debian package puts the catalogs.
pub const DEFAULT_SH3D_DIR: &str = "/usr/share/sweethome3d/furniture";

/// The Sweet Home 3D catalog folder as the data search finds it (`th_types::data_files`): a data
/// folder's `sweethome3d/furniture`, then the Debian package's [`DEFAULT_SH3D_DIR`].
pub const SH3D_CATALOG: DataItem = DataItem {
    what: "Sweet Home 3D furniture catalog",
    rel: "sweethome3d/furniture",
    key: "[world] furniture_dir",
    get: "apt-get install sweethome3d-furniture (or use furniture = \"procedural\", --furniture procedural)",
    system: Some(DEFAULT_SH3D_DIR),
};

/// The catalog folder: `explicit` when non-empty, else the first data folder that holds one.
pub fn locate_sh3d_catalog(explicit: &str) -> Result<PathBuf, NotFound> {
    th_types::data_files::locate(&SH3D_CATALOG, explicit, "")
}

/// Items larger than this (metres) are not indoor furniture and are skipped.
const MAX_HEIGHT_M: f32 = 2.6;
const MAX_SIDE_M: f32 = 3.5;
const PROPERTIES: &str = "PluginFurnitureCatalog.properties";

impl FurnitureCatalog {
    /// Reads every `*.sh3f` in `dir`: items whose English name maps to a class
    /// ([`default_furniture_class`]) and whose model is an OBJ are decoded, with their
    /// catalog size (cm → m) and MTL colours. Unreadable items are skipped; a folder with no
    /// catalog, or catalogs without a properties file, is an error.
    pub fn load_sweethome3d(dir: &Path) -> Result<FurnitureCatalog, AssetError> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|source| AssetError::Io {
                path: dir.to_path_buf(),
                source,
            })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("sh3f")))
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(AssetError::Catalog {
                path: dir.to_path_buf(),
                reason: "no .sh3f files; install the Debian package sweethome3d-furniture".into(),
            });
        }
        let mut cat = FurnitureCatalog::default();
        for f in files {
            load_one(&f, &mut cat)?;
        }
        Ok(cat)
    }
}

fn load_one(path: &Path, cat: &mut FurnitureCatalog) -> Result<(), AssetError> {
    let bad = |reason: String| AssetError::Catalog {
        path: path.to_path_buf(),
        reason,
    };
    let file = std::fs::File::open(path).map_err(|source| AssetError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| bad(format!("not a zip: {e}")))?;
    let props = read_entry(&mut zip, PROPERTIES).ok_or_else(|| bad(format!("no {PROPERTIES}")))?;
    let items = parse_properties(&String::from_utf8_lossy(&props));
    for item in items.values() {
        let (Some(name), Some(model)) = (item.get("name"), item.get("model")) else {
            continue;
        };
        let Some(class) = default_furniture_class(name) else {
            continue;
        };
        if !cat.wants(class) || !model.to_lowercase().ends_with(".obj") {
            continue;
        }
        let model = model.trim_start_matches('/');
        let Some(bytes) = read_entry(&mut zip, model) else {
            continue;
        };
        let folder = model
            .rsplit_once('/')
            .map(|(d, _)| d.to_string())
            .unwrap_or_default();
        // MTL files are small: read them eagerly for the loader closure.
        let mut mtls = HashMap::new();
        for line in String::from_utf8_lossy(&bytes)
            .lines()
            .filter(|l| l.starts_with("mtllib"))
        {
            for m in line.split_whitespace().skip(1) {
                let entry = if folder.is_empty() {
                    m.to_string()
                } else {
                    format!("{folder}/{m}")
                };
                if let Some(b) = read_entry(&mut zip, &entry) {
                    mtls.insert(m.to_string(), b);
                }
            }
        }
        let Ok(raw) = obj::parse(&bytes, |p| mtls.get(p.to_string_lossy().as_ref()).cloned()) else {
            continue;
        };
        let cm = |k: &str| {
            item.get(k)
                .and_then(|v| v.trim().parse::<f32>().ok())
                .filter(|v| *v > 0.0)
        };
        let size = match (cm("width"), cm("depth"), cm("height")) {
            (Some(w), Some(d), Some(h)) => Some([w / 100.0, d / 100.0, h / 100.0]),
            _ => None,
        };
        // Indoor furniture only: nothing taller than a room or wider than a large bed.
        if size.is_some_and(|s| s[2] > MAX_HEIGHT_M || s[0] > MAX_SIDE_M || s[1] > MAX_SIDE_M) {
            continue;
        }
        if let Some(m) = FurnitureMesh::from_raw(name, class, raw, size) {
            cat.insert(m);
        }
    }
    Ok(())
}

fn read_entry<R: Read + std::io::Seek>(zip: &mut zip::ZipArchive<R>, name: &str) -> Option<Vec<u8>> {
    let mut e = zip.by_name(name).ok()?;
    let mut v = Vec::with_capacity(e.size().min(1 << 26) as usize);
    e.read_to_end(&mut v).ok()?;
    Some(v)
}

/// Java properties with `key#N=value` items → N → key → value (escapes `\uXXXX`, `\:` etc.,
/// and trailing-backslash continuations handled).
pub(crate) fn parse_properties(text: &str) -> BTreeMap<u32, HashMap<String, String>> {
    let mut out: BTreeMap<u32, HashMap<String, String>> = BTreeMap::new();
    let mut logical = String::new();
    for line in text.lines() {
        let l = line.trim_start();
        if logical.is_empty() && (l.starts_with('#') || l.starts_with('!') || l.is_empty()) {
            continue;
        }
        if let Some(stripped) = l.strip_suffix('\\').filter(|s| !s.ends_with('\\')) {
            logical.push_str(stripped);
            continue;
        }
        logical.push_str(l);
        let entry = std::mem::take(&mut logical);
        let Some((k, v)) = entry.split_once(['=', ':']) else {
            continue;
        };
        let Some((key, n)) = k.trim().rsplit_once('#') else {
            continue;
        };
        let Ok(n) = n.parse::<u32>() else { continue };
        out.entry(n)
            .or_default()
            .insert(key.to_string(), unescape(v.trim()));
    }
    out
}

fn unescape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut it = s.chars();
    while let Some(c) = it.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match it.next() {
            Some('u') => {
                let hex: String = it.by_ref().take(4).collect();
                if let Some(ch) = u32::from_str_radix(&hex, 16).ok().and_then(char::from_u32) {
                    out.push(ch);
                }
            }
            Some('n') => out.push('\n'),
            Some('t') => out.push('\t'),
            Some(o) => out.push(o),
            None => {}
        }
    }
    out
}

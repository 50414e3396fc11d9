//! HM3D semantic annotation tables (`<scene>.semantic.txt`).
//!
//! The file starts with the line `HM3D Semantic Annotations`; each further line describes one
//! annotated object instance as `id,HEXCOLOR,"name",region`: the instance id, the colour its
//! faces carry in the semantic mesh (six hex digits, RGB), the raw category name in double quotes
//! and the region (room) index. This is the layout habitat-sim reads in
//! `SemanticScene::loadHM3DHouse` / `buildHM3DHouse` (habitat-sim/src/esp/scene/HM3DSemanticScene.cpp).
//! Names may contain commas inside the quotes; unlike habitat-sim (which splits on every comma)
//! we keep them whole, and a doubled quote `""` inside a name stands for one `"`.

use super::DatasetError;

/// The header line habitat-sim requires.
pub const SEMANTIC_HEADER: &str = "HM3D Semantic Annotations";

/// One annotated object instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SemanticObject {
    pub id: u32,
    pub color: [u8; 3],
    pub name: String,
    pub region: i32,
}

/// Parses a `*.semantic.txt` table; `what` names it in errors. Blank lines are skipped; any other
/// line that is not `id,HEXCOLOR,"name",region` is an error naming its (1-based) line number.
pub fn parse_semantic_txt(text: &str, what: &str) -> Result<Vec<SemanticObject>, DatasetError> {
    let err = |line: usize, reason: String| DatasetError::Semantic {
        what: what.to_string(),
        line,
        reason,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines();
    let header = lines.next().unwrap_or("").trim();
    if !header.contains(SEMANTIC_HEADER) {
        return Err(err(1, format!("the header is {header:?}")));
    }
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        let number = i + 2;
        if line.trim().is_empty() {
            continue;
        }
        out.push(record(line).map_err(|reason| err(number, reason))?);
    }
    Ok(out)
}

fn record(line: &str) -> Result<SemanticObject, String> {
    let fields = split_fields(line)?;
    let [id, color, name, region] = fields.as_slice() else {
        return Err(format!(
            "{} fields instead of 4 (quote a name that has commas)",
            fields.len()
        ));
    };
    let id = id
        .parse::<u32>()
        .map_err(|_| format!("id {id:?} is not a non-negative integer"))?;
    let color = hex_color(color).ok_or_else(|| format!("colour {color:?} is not six hex digits"))?;
    let region = region
        .parse::<i32>()
        .map_err(|_| format!("region {region:?} is not an integer"))?;
    Ok(SemanticObject {
        id,
        color,
        name: name.clone(),
        region,
    })
}

fn hex_color(s: &str) -> Option<[u8; 3]> {
    let digits = s
        .strip_prefix("0x")
        .or_else(|| s.strip_prefix("0X"))
        .or_else(|| s.strip_prefix('#'))
        .unwrap_or(s);
    if digits.len() != 6 || !digits.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let v = u32::from_str_radix(digits, 16).ok()?;
    Some([(v >> 16) as u8, (v >> 8) as u8, v as u8])
}

/// Comma-separated fields, each trimmed; a field may be double-quoted (then it may hold commas,
/// and `""` is a literal quote).
fn split_fields(line: &str) -> Result<Vec<String>, String> {
    let mut fields = Vec::new();
    let mut chars = line.trim().chars().peekable();
    loop {
        while chars.next_if(|c| c.is_whitespace()).is_some() {}
        let mut field = String::new();
        if chars.next_if_eq(&'"').is_some() {
            loop {
                match chars.next() {
                    None => return Err("a quoted name is not closed".into()),
                    Some('"') if chars.next_if_eq(&'"').is_some() => field.push('"'),
                    Some('"') => break,
                    Some(c) => field.push(c),
                }
            }
            while chars.next_if(|c| c.is_whitespace()).is_some() {}
            match chars.next() {
                None => {
                    fields.push(field);
                    return Ok(fields);
                }
                Some(',') => fields.push(field),
                Some(c) => return Err(format!("unexpected {c:?} after a quoted name")),
            }
        } else {
            loop {
                match chars.next() {
                    None => {
                        fields.push(field.trim().to_string());
                        return Ok(fields);
                    }
                    Some(',') => break,
                    Some(c) => field.push(c),
                }
            }
            fields.push(field.trim().to_string());
        }
    }
}

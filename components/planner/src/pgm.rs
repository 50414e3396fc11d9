//! Binary PGM (P5) grids: read (nonzero = traversible) and write.

use std::path::Path;

use crate::error::PlannerError;

/// A grid read from a PGM: `rows x cols`, 1 = traversible.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grid {
    pub rows: usize,
    pub cols: usize,
    pub cells: Vec<u8>,
}

/// Parses a binary P5 PGM (maxval up to 65535); every nonzero sample is traversible.
pub fn parse_pgm(bytes: &[u8]) -> Result<Grid, String> {
    let mut pos = 0usize;
    let mut tokens = Vec::with_capacity(4);
    while tokens.len() < 4 {
        // Skip whitespace and comments.
        while pos < bytes.len() {
            if bytes[pos] == b'#' {
                while pos < bytes.len() && bytes[pos] != b'\n' {
                    pos += 1;
                }
            } else if bytes[pos].is_ascii_whitespace() {
                pos += 1;
            } else {
                break;
            }
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() && bytes[pos] != b'#' {
            pos += 1;
        }
        if start == pos {
            return Err("truncated PGM header".to_string());
        }
        tokens.push(String::from_utf8_lossy(&bytes[start..pos]).into_owned());
    }
    if tokens[0] != "P5" {
        return Err(format!("not a binary PGM (magic {:?}, want P5)", tokens[0]));
    }
    let num = |s: &str, what: &str| s.parse::<usize>().map_err(|_| format!("bad PGM {what} {s:?}"));
    let cols = num(&tokens[1], "width")?;
    let rows = num(&tokens[2], "height")?;
    let maxval = num(&tokens[3], "maxval")?;
    if cols == 0 || rows == 0 || !(1..=65535).contains(&maxval) {
        return Err(format!("bad PGM size {cols}x{rows} or maxval {maxval}"));
    }
    // Exactly one whitespace byte ends the header.
    pos += 1;
    let bps = if maxval < 256 { 1 } else { 2 };
    let need = rows
        .checked_mul(cols)
        .and_then(|n| n.checked_mul(bps))
        .ok_or_else(|| "PGM too large".to_string())?;
    if bytes.len() < pos + need {
        return Err(format!(
            "PGM data truncated: need {need} bytes after the header, have {}",
            bytes.len().saturating_sub(pos)
        ));
    }
    let data = &bytes[pos..pos + need];
    let cells = if bps == 1 {
        data.iter().map(|&v| (v != 0) as u8).collect()
    } else {
        data.chunks_exact(2)
            .map(|p| (p[0] != 0 || p[1] != 0) as u8)
            .collect()
    };
    Ok(Grid { rows, cols, cells })
}

/// Reads a PGM file.
pub fn read_pgm(path: &Path) -> Result<Grid, PlannerError> {
    let err = |reason: String| PlannerError::GridFile {
        path: path.display().to_string(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    parse_pgm(&bytes).map_err(err)
}

/// Encodes a grid as P5 with maxval 255 (traversible = 255).
pub fn encode_pgm(grid: &Grid) -> Vec<u8> {
    let mut out = format!("P5\n{} {}\n255\n", grid.cols, grid.rows).into_bytes();
    out.extend(grid.cells.iter().map(|&v| if v != 0 { 255 } else { 0 }));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roundtrip_and_errors() {
        let g = Grid {
            rows: 2,
            cols: 3,
            cells: vec![1, 0, 1, 0, 0, 1],
        };
        let mut bytes = encode_pgm(&g);
        assert_eq!(parse_pgm(&bytes), Ok(g.clone()));
        // A comment in the header.
        let with_comment = b"P5\n# made by a test\n3 2\n255\n\xff\x00\xff\x00\x00\x07".to_vec();
        assert_eq!(parse_pgm(&with_comment), Ok(g));
        bytes.truncate(bytes.len() - 1);
        assert!(parse_pgm(&bytes).is_err());
        assert!(parse_pgm(b"P2\n1 1\n255\n0").is_err());
        assert!(parse_pgm(b"P5\n").is_err());
        assert!(parse_pgm(b"P5 0 3 255\n").is_err());
    }
}

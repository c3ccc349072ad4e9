//! The map_server YAML file: `image`, `resolution`, `origin: [x, y, yaw]`, `negate`,
//! `occupied_thresh`, `free_thresh` and `mode`, parsed with `yaml_serde` and checked, with
//! errors that name the key (and the line, for syntax and type errors).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::error::MetaError;

/// How pixel values become occupancy (map_server's `mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MapMode {
    /// Occupied above `occupied_thresh`, free below `free_thresh`, unknown between (the default).
    Trinary,
    /// As trinary, but pixels between the thresholds get map_server's scaled value
    /// `1 + 98 * (p - free_thresh) / (occupied_thresh - free_thresh)`, occupied from 50 up, and
    /// only fully transparent pixels are unknown.
    Scale,
    /// Raw values (costs, not occupancy): rejected.
    Raw,
}

/// `negate` as map_server writes it: `0`/`1` or `false`/`true`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(untagged)]
enum Flag {
    Bool(bool),
    Int(i64),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMeta {
    image: String,
    resolution: f64,
    origin: Vec<f64>,
    #[serde(default)]
    negate: Option<Flag>,
    occupied_thresh: f64,
    free_thresh: f64,
    #[serde(default)]
    mode: Option<MapMode>,
}

/// A checked map_server YAML file.
#[derive(Debug, Clone, PartialEq)]
pub struct MapMeta {
    /// The occupancy image, resolved against the YAML file's folder.
    pub image: PathBuf,
    /// Metres per cell.
    pub resolution: f64,
    /// Position of the lower-left pixel's outer corner, metres.
    pub origin: (f64, f64),
    /// Whether white means occupied.
    pub negate: bool,
    /// Occupancy probability above which a cell is occupied.
    pub occupied_thresh: f64,
    /// Occupancy probability below which a cell is free.
    pub free_thresh: f64,
    /// Trinary or scale.
    pub mode: MapMode,
}

/// Parses and checks the YAML text of the map file at `path` (used to resolve `image`).
/// The error names the key and says what is allowed.
pub fn parse_meta(text: &str, path: &Path) -> Result<MapMeta, MetaError> {
    let raw: RawMeta = yaml_serde::from_str(text).map_err(|e| MetaError::Yaml(e.to_string()))?;
    let key = |key: &'static str, message: String| MetaError::Key { key, message };
    if raw.image.trim().is_empty() {
        return Err(key("image", "is empty: name the PGM or PNG file".into()));
    }
    if !raw.resolution.is_finite() || raw.resolution <= 0.0 || raw.resolution > 100.0 {
        return Err(key(
            "resolution",
            format!(
                "{} is out of range: allowed (0, 100] metres per cell",
                raw.resolution
            ),
        ));
    }
    let [x, y, yaw] = raw.origin[..] else {
        return Err(key(
            "origin",
            format!("must be [x, y, yaw], got {} values", raw.origin.len()),
        ));
    };
    if !(x.is_finite() && y.is_finite() && yaw.is_finite()) {
        return Err(key("origin", format!("[{x}, {y}, {yaw}] is not finite")));
    }
    if yaw.abs() > 1e-9 {
        return Err(key(
            "origin",
            format!(
                "yaw {yaw} is not supported: only axis-aligned maps (yaw 0) are; rotate the image instead"
            ),
        ));
    }
    let (occ, free) = (raw.occupied_thresh, raw.free_thresh);
    if !(0.0..=1.0).contains(&occ) {
        return Err(key(
            "occupied_thresh",
            format!("{occ} is out of range: allowed 0 <= free_thresh < occupied_thresh <= 1"),
        ));
    }
    if !(0.0..=1.0).contains(&free) || free >= occ {
        return Err(key(
            "free_thresh",
            format!(
                "{free} is out of range: allowed 0 <= free_thresh < occupied_thresh ({occ}) <= 1"
            ),
        ));
    }
    let negate = match raw.negate {
        None | Some(Flag::Bool(false)) | Some(Flag::Int(0)) => false,
        Some(Flag::Bool(true)) | Some(Flag::Int(1)) => true,
        Some(Flag::Int(n)) => return Err(key("negate", format!("{n} is not 0 or 1"))),
    };
    let mode = raw.mode.unwrap_or(MapMode::Trinary);
    if mode == MapMode::Raw {
        return Err(key(
            "mode",
            "raw is not supported: raw values are costs, not occupancy; use trinary or scale"
                .into(),
        ));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    Ok(MapMeta {
        image: dir.join(raw.image.trim()),
        resolution: raw.resolution,
        origin: (x, y),
        negate,
        occupied_thresh: occ,
        free_thresh: free,
        mode,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "image: hall.pgm\nresolution: 0.05\norigin: [1.0, 2.0, 0.0]\n\
                        negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

    #[test]
    fn reads_map_server_yaml() {
        let m = parse_meta(GOOD, Path::new("/maps/hall.yaml")).unwrap();
        assert_eq!(m.image, PathBuf::from("/maps/hall.pgm"));
        assert_eq!(m.origin, (1.0, 2.0));
        assert_eq!(m.mode, MapMode::Trinary);
        assert!(!m.negate);
        let t = GOOD.replace("negate: 0", "negate: true\nmode: scale");
        let m = parse_meta(&t, Path::new("hall.yaml")).unwrap();
        assert!(m.negate);
        assert_eq!(m.mode, MapMode::Scale);
    }

    #[test]
    fn errors_name_the_key() {
        let p = Path::new("m.yaml");
        let err = |t: String| parse_meta(&t, p).unwrap_err().to_string();
        assert!(err(GOOD.replace("0.196", "0.7")).contains("key `free_thresh`"));
        assert!(err(GOOD.replace("0.65", "1.5")).contains("key `occupied_thresh`"));
        assert!(err(GOOD.replace("2.0, 0.0]", "2.0, 0.5]")).contains("yaw 0.5 is not supported"));
        assert!(err(GOOD.replace("[1.0, 2.0, 0.0]", "[1.0]")).contains("key `origin`"));
        assert!(err(GOOD.replace("0.05", "-1")).contains("key `resolution`"));
        assert!(err(GOOD.replace("negate: 0", "mode: raw")).contains("raw is not supported"));
        let e = err(GOOD.replace("resolution: 0.05", "resolution: fast"));
        assert!(e.contains("resolution") && e.contains("line 2"), "{e}");
        assert!(err(GOOD.replace("negate", "negat")).contains("negat"));
        assert!(err("image: [unclosed\n".into()).contains("line"));
    }
}

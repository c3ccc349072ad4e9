//! ROS map_server maps (a YAML file and a PGM or PNG occupancy image) as static worlds: the
//! YAML is read ([`meta`]), the image decoded ([`image`]), every pixel classified with
//! map_server's rule, and the occupied cells merged into few axis-aligned boxes ([`boxes`]).
//!
//! Conventions, as map_server's: image row 0 is the top of the map (largest y); `origin` is the
//! position of the lower-left pixel's outer corner; a pixel's occupancy probability is
//! `p = (255 - v) / 255` for its value `v` (the mean of its colour channels; in trinary mode
//! alpha is averaged in too), or `v / 255` with `negate`; `p > occupied_thresh` is occupied,
//! `p < free_thresh` free, anything between unknown (trinary) or scaled (scale). Unknown cells
//! count as occupied unless the scenario says `unknown: Free`.
//!
//! ```
//! use shopfloor_core::ros_map::merge_cells;
//! // Two rows of four cells, bottom row first: a full bottom row and one cell above it.
//! let grid = [true, true, true, true, false, false, true, false];
//! let boxes = merge_cells(&grid, 4, 2);
//! assert_eq!(boxes.len(), 2);
//! ```

pub mod boxes;
pub mod error;
pub mod image;
pub mod meta;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

pub use boxes::{CellRect, merge_cells};
pub use error::{ImageError, MetaError, RosMapError};
pub use image::{Raster, decode};
pub use meta::{MapMeta, MapMode, parse_meta};

/// What a cell whose occupancy is unknown becomes in the simulated world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum UnknownCells {
    /// A solid, like an occupied cell: the safe default (the robot never drives into
    /// unmapped space).
    #[default]
    Occupied,
    /// Free floor.
    Free,
}

/// The occupancy of one cell, as map_server classifies it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellState {
    /// Free.
    Free,
    /// Occupied.
    Occupied,
    /// Unknown (between the thresholds in trinary mode, or transparent in scale mode).
    Unknown,
}

/// A loaded map: its cells, the boxes they merge into, and the digest of its files.
#[derive(Debug, Clone, PartialEq)]
pub struct MapGrid {
    /// The YAML file, absolute.
    pub yaml_path: PathBuf,
    /// The image file, absolute.
    pub image_path: PathBuf,
    /// 16 hex digits of SHA-256 over the YAML and the image bytes: the map's identity.
    pub digest: String,
    /// Metres per cell.
    pub resolution: f64,
    /// Lower-left corner of the map, metres.
    pub origin: (f64, f64),
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Cell states, row-major, row 0 at the bottom (smallest y).
    pub cells: Vec<CellState>,
    /// What unknown cells became.
    pub unknown: UnknownCells,
    /// The occupied cells (unknown ones too, with [`UnknownCells::Occupied`]) as rectangles.
    pub rects: Vec<CellRect>,
}

impl MapGrid {
    /// Whether cell `(column, row)` (row 0 at the bottom) is a solid in the world.
    pub fn is_solid(&self, column: usize, row: usize) -> bool {
        match self.cells[row * self.width + column] {
            CellState::Occupied => true,
            CellState::Free => false,
            CellState::Unknown => self.unknown == UnknownCells::Occupied,
        }
    }

    /// The map's rectangle on the floor: lower-left and upper-right corners, metres.
    pub fn extent(&self) -> ((f64, f64), (f64, f64)) {
        let (x, y) = self.origin;
        let r = self.resolution;
        (
            (x, y),
            (x + self.width as f64 * r, y + self.height as f64 * r),
        )
    }

    /// A rectangle's lower-left and upper-right corners, metres.
    pub fn rect_bounds(&self, rect: &CellRect) -> ((f64, f64), (f64, f64)) {
        let (x, y) = self.origin;
        let r = self.resolution;
        (
            (x + rect.x as f64 * r, y + rect.y as f64 * r),
            (
                x + (rect.x + rect.width) as f64 * r,
                y + (rect.y + rect.height) as f64 * r,
            ),
        )
    }
}

/// Classifies one pixel's samples with map_server's rule.
pub fn classify(pixel: &[u8], has_alpha: bool, meta: &MapMeta) -> CellState {
    let n = pixel.len();
    // map_server averages alpha in with the colour in trinary mode (to keep its old
    // behaviour) and leaves it out in scale mode.
    let averaged = if meta.mode == MapMode::Trinary || !has_alpha {
        n
    } else {
        n - 1
    };
    let sum: u32 = pixel[..averaged].iter().map(|&v| v as u32).sum();
    let mut value = sum as f64 / averaged as f64;
    if meta.negate {
        value = 255.0 - value;
    }
    let p = (255.0 - value) / 255.0;
    let alpha = if has_alpha { pixel[n - 1] } else { 255 };
    if p > meta.occupied_thresh {
        CellState::Occupied
    } else if p < meta.free_thresh {
        CellState::Free
    } else if meta.mode == MapMode::Trinary || alpha == 0 {
        CellState::Unknown
    } else {
        let ratio = (p - meta.free_thresh) / (meta.occupied_thresh - meta.free_thresh);
        if 1.0 + 98.0 * ratio >= 50.0 {
            CellState::Occupied
        } else {
            CellState::Free
        }
    }
}

/// Classifies every pixel of an image, flipping it so that row 0 is the bottom.
pub fn cells_of(raster: &Raster, meta: &MapMeta) -> Vec<CellState> {
    let alpha = raster.has_alpha();
    let mut cells = Vec::with_capacity(raster.width * raster.height);
    for row in (0..raster.height).rev() {
        for column in 0..raster.width {
            cells.push(classify(raster.pixel(column, row), alpha, meta));
        }
    }
    cells
}

/// Loads a map_server map from its YAML file. The error starts with the file it is about and
/// names the YAML key where one is at fault.
pub fn load_map(yaml_path: &Path, unknown: UnknownCells) -> Result<MapGrid, RosMapError> {
    let path = || yaml_path.to_path_buf();
    let yaml_bytes = std::fs::read(yaml_path).map_err(|source| RosMapError::Read {
        path: path(),
        source,
    })?;
    let text = std::str::from_utf8(&yaml_bytes).map_err(|source| RosMapError::NotUtf8 {
        path: path(),
        source,
    })?;
    let meta = parse_meta(text, yaml_path).map_err(|error| RosMapError::Meta {
        path: path(),
        error,
    })?;
    let image_bytes = std::fs::read(&meta.image).map_err(|source| RosMapError::ReadImage {
        yaml: path(),
        image: meta.image.clone(),
        source,
    })?;
    let raster = decode(&image_bytes).map_err(|error| RosMapError::Image {
        yaml: path(),
        image: meta.image.clone(),
        error,
    })?;
    let mut hasher = Sha256::new();
    hasher.update((yaml_bytes.len() as u64).to_le_bytes());
    hasher.update(&yaml_bytes);
    hasher.update(&image_bytes);
    let digest = hex::encode(&hasher.finalize()[..8]);
    let cells = cells_of(&raster, &meta);
    let mut grid = MapGrid {
        yaml_path: yaml_path.to_path_buf(),
        image_path: meta.image.clone(),
        digest,
        resolution: meta.resolution,
        origin: meta.origin,
        width: raster.width,
        height: raster.height,
        cells,
        unknown,
        rects: Vec::new(),
    };
    let solid: Vec<bool> = (0..grid.height)
        .flat_map(|row| (0..grid.width).map(move |column| (column, row)))
        .map(|(column, row)| grid.is_solid(column, row))
        .collect();
    grid.rects = merge_cells(&solid, grid.width, grid.height);
    Ok(grid)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(mode: MapMode, negate: bool) -> MapMeta {
        MapMeta {
            image: PathBuf::new(),
            resolution: 1.0,
            origin: (0.0, 0.0),
            negate,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
            mode,
        }
    }

    #[test]
    fn classifies_like_map_server() {
        let t = meta(MapMode::Trinary, false);
        assert_eq!(classify(&[0], false, &t), CellState::Occupied);
        assert_eq!(classify(&[254], false, &t), CellState::Free);
        assert_eq!(classify(&[205], false, &t), CellState::Unknown);
        // RGB: the mean of the channels, (0 + 0 + 255) / 3 = 85 -> p = 0.667 -> occupied.
        assert_eq!(classify(&[0, 0, 255], false, &t), CellState::Occupied);
        let n = meta(MapMode::Trinary, true);
        assert_eq!(classify(&[0], false, &n), CellState::Free);
        assert_eq!(classify(&[255], false, &n), CellState::Occupied);
        let s = meta(MapMode::Scale, false);
        // p = 0.6: ratio 0.89, scaled value 88 -> occupied; p = 0.3: value 23 -> free.
        assert_eq!(classify(&[102], false, &s), CellState::Occupied);
        assert_eq!(classify(&[178], false, &s), CellState::Free);
        // Scale mode ignores alpha in the mean, and a transparent in-between pixel is unknown.
        assert_eq!(classify(&[102, 0], true, &s), CellState::Unknown);
        assert_eq!(classify(&[102, 255], true, &s), CellState::Occupied);
    }
}

//! Size limits shared by the grid and what builds grids.

/// Grids larger than this many cells (16384 x 16384) are refused: A* numbers its open-list
/// pushes (at most 8 per cell) and padded cells with `u32`.
pub const MAX_CELLS: usize = 1 << 28;

/// Most beams a lidar has (`sensing::lidar`): its directions take 16 bytes each.
pub const MAX_BEAMS: usize = 1 << 20;

/// Most ranges one batch of lidar scans returns (scans times beams): 512 MiB of `f64`.
pub const MAX_SCAN_RANGES: usize = 1 << 26;

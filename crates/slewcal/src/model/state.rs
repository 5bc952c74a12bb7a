//! The error-state layout: named blocks with index ranges (MODEL.md "Error state").
//!
//! The first nine states are always the navigation errors, in E:
//! `position` δx (m), `velocity` δv (m/s) and `attitude` φ (rad, with the computed attitude
//! `Ĉ = (I − [φ×]) C`). The instrument errors follow as one block per [`ErrorTerm`]; the
//! thesis default is the 24 gyro and accelerometer misalignment, scale-factor, bias and
//! non-orthogonality states (thesis §2.3, states 10–33). Every block of F, Φ, Q and H is
//! addressed through this layout; a state is named `<block>_<x|y|z>`.
//!
//! [`ErrorTerm`]: crate::model::instrument::ErrorTerm

use std::ops::Range;

/// Number of navigation states (position, velocity, attitude).
pub const NAV_DIM: usize = 9;

/// Index ranges of the navigation blocks; fixed, because Φ's structure relies on them.
pub mod nav {
    use std::ops::Range;
    pub const POSITION: Range<usize> = 0..3;
    pub const VELOCITY: Range<usize> = 3..6;
    pub const ATTITUDE: Range<usize> = 6..9;
    /// First row of each navigation block, for fixed-size block views.
    pub const POSITION_ROW: usize = 0;
    pub const VELOCITY_ROW: usize = 3;
    pub const ATTITUDE_ROW: usize = 6;
}

/// Whether a block moves with the navigation dynamics or is a random constant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockKind {
    Navigation,
    Instrument,
}

/// A named block of three states.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// `position`, `gyro_bias`, ...
    pub name: String,
    /// Indices in the full state vector.
    pub range: Range<usize>,
    /// Unit of each state, e.g. `m`, `rad/s`, `1` (dimensionless).
    pub unit: String,
    pub kind: BlockKind,
}

/// Axis suffixes of the three states of a block.
pub const AXES: [&str; 3] = ["x", "y", "z"];

/// The ordered set of blocks that make up the state vector.
#[derive(Debug, Clone, PartialEq)]
pub struct StateLayout {
    blocks: Vec<Block>,
    dim: usize,
}

impl StateLayout {
    /// A layout holding the three navigation blocks followed by the given instrument blocks
    /// (name, unit), three states each, in order.
    pub fn new<'a>(instrument_blocks: impl IntoIterator<Item = (&'a str, &'a str)>) -> Self {
        let mut blocks = vec![
            nav_block("position", nav::POSITION, "m"),
            nav_block("velocity", nav::VELOCITY, "m/s"),
            nav_block("attitude", nav::ATTITUDE, "rad"),
        ];
        let mut next = NAV_DIM;
        for (name, unit) in instrument_blocks {
            blocks.push(Block {
                name: name.to_string(),
                range: next..next + 3,
                unit: unit.to_string(),
                kind: BlockKind::Instrument,
            });
            next += 3;
        }
        Self { blocks, dim: next }
    }

    /// Total number of states.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of instrument states (`dim − 9`).
    pub fn instrument_dim(&self) -> usize {
        self.dim - NAV_DIM
    }

    /// Range of all instrument states in the full vector.
    pub fn instrument_range(&self) -> Range<usize> {
        NAV_DIM..self.dim
    }

    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }

    pub fn instrument_blocks(&self) -> impl Iterator<Item = &Block> {
        self.blocks
            .iter()
            .filter(|b| b.kind == BlockKind::Instrument)
    }

    /// The block of that name, if the layout has it.
    pub fn block(&self, name: &str) -> Option<&Block> {
        self.blocks.iter().find(|b| b.name == name)
    }

    /// Index of a state named `<block>_<axis>`.
    pub fn index_of(&self, state: &str) -> Option<usize> {
        let (block, axis) = state.rsplit_once('_')?;
        let k = AXES.iter().position(|a| *a == axis)?;
        self.block(block).map(|b| b.range.start + k)
    }

    /// All state names in order: `position_x, ..., accel_nonorthogonality_z`.
    pub fn state_names(&self) -> Vec<String> {
        self.blocks
            .iter()
            .flat_map(|b| AXES.iter().map(move |a| format!("{}_{}", b.name, a)))
            .collect()
    }

    /// Name and unit of state `i`.
    pub fn state(&self, i: usize) -> Option<(String, &str)> {
        let b = self.blocks.iter().find(|b| b.range.contains(&i))?;
        Some((
            format!("{}_{}", b.name, AXES[i - b.range.start]),
            b.unit.as_str(),
        ))
    }
}

fn nav_block(name: &str, range: Range<usize>, unit: &str) -> Block {
    Block {
        name: name.to_string(),
        range,
        unit: unit.to_string(),
        kind: BlockKind::Navigation,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_indices_agree() {
        let l = StateLayout::new([("gyro_bias", "rad/s"), ("accel_bias", "m/s^2")]);
        assert_eq!(l.dim(), 15);
        assert_eq!(l.instrument_dim(), 6);
        let names = l.state_names();
        assert_eq!(names[0], "position_x");
        assert_eq!(names[8], "attitude_z");
        assert_eq!(names[14], "accel_bias_z");
        for (i, n) in names.iter().enumerate() {
            assert_eq!(l.index_of(n), Some(i), "{n}");
            assert_eq!(l.state(i).unwrap().0, *n);
        }
        assert_eq!(l.index_of("gyro_bias_w"), None);
        assert_eq!(l.index_of("nope_x"), None);
        assert_eq!(l.block("accel_bias").unwrap().range, 12..15);
    }
}

//! The error-state layout: named blocks with index ranges (MODEL.md "Error state").
//!
//! The first nine states are always the navigation errors, in E:
//! `position` δx (m), `velocity` δv (m/s) and `attitude` φ (rad, with the computed attitude
//! `Ĉ = (I − [φ×]) C`). The instrument errors follow as one block per [`ErrorTerm`]; the
//! thesis default is the 24 gyro and accelerometer misalignment, scale-factor, bias and
//! non-orthogonality states (thesis §2.3, states 10–33). Every block of F, Φ, Q and H is
//! addressed through this layout. A block has as many states as its term (three for the
//! thesis's terms, nine for a scale matrix, one for a time offset); a state is named
//! `<block>_<suffix>`, the suffixes being the block's own (`x, y, z` for a vector block, `xy`
//! for row x, column y of a matrix block), or `<block>` alone for a one-state block whose
//! suffix is empty.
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

/// A named block of states.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// `position`, `gyro_bias`, ...
    pub name: String,
    /// Indices in the full state vector.
    pub range: Range<usize>,
    /// Unit of each state, e.g. `m`, `rad/s`, `1` (dimensionless).
    pub unit: String,
    pub kind: BlockKind,
    /// The suffix of each state's name, one per index of `range` (an empty suffix names the
    /// state by the block alone).
    pub suffixes: &'static [&'static str],
}

impl Block {
    /// The name of its `k`-th state: `<block>_<suffix>`, or `<block>` for an empty suffix.
    pub fn state_name(&self, k: usize) -> String {
        match self.suffixes[k] {
            "" => self.name.clone(),
            s => format!("{}_{}", self.name, s),
        }
    }
}

/// Axis suffixes of the three states of a vector block.
pub const AXES: [&str; 3] = ["x", "y", "z"];

/// One instrument block as a layout takes it: its name, unit and state suffixes (their number
/// is the block's size).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockDecl<'a> {
    pub name: &'a str,
    pub unit: &'a str,
    pub suffixes: &'static [&'static str],
}

impl<'a> From<(&'a str, &'a str)> for BlockDecl<'a> {
    /// A three-state vector block (suffixes `x, y, z`).
    fn from((name, unit): (&'a str, &'a str)) -> Self {
        BlockDecl {
            name,
            unit,
            suffixes: &AXES,
        }
    }
}

/// The ordered set of blocks that make up the state vector.
#[derive(Debug, Clone, PartialEq)]
pub struct StateLayout {
    blocks: Vec<Block>,
    dim: usize,
}

impl StateLayout {
    /// A layout holding the three navigation blocks followed by the given instrument blocks,
    /// in order: each a [`BlockDecl`], or a `(name, unit)` pair for a three-state vector block.
    pub fn new<'a, B: Into<BlockDecl<'a>>>(instrument_blocks: impl IntoIterator<Item = B>) -> Self {
        let mut blocks = vec![
            nav_block("position", nav::POSITION, "m"),
            nav_block("velocity", nav::VELOCITY, "m/s"),
            nav_block("attitude", nav::ATTITUDE, "rad"),
        ];
        let mut next = NAV_DIM;
        for decl in instrument_blocks {
            let decl = decl.into();
            let n = decl.suffixes.len();
            blocks.push(Block {
                name: decl.name.to_string(),
                range: next..next + n,
                unit: decl.unit.to_string(),
                kind: BlockKind::Instrument,
                suffixes: decl.suffixes,
            });
            next += n;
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

    /// Index of a state of that name (`<block>_<suffix>`, or `<block>` for a one-state block
    /// with an empty suffix).
    pub fn index_of(&self, state: &str) -> Option<usize> {
        self.blocks.iter().find_map(|b| {
            let rest = state.strip_prefix(b.name.as_str())?;
            let suffix = match rest {
                "" => "",
                r => r.strip_prefix('_')?,
            };
            let k = b.suffixes.iter().position(|s| *s == suffix)?;
            Some(b.range.start + k)
        })
    }

    /// All state names in order: `position_x, ..., accel_nonorthogonality_z`.
    pub fn state_names(&self) -> Vec<String> {
        self.blocks
            .iter()
            .flat_map(|b| (0..b.range.len()).map(move |k| b.state_name(k)))
            .collect()
    }

    /// Name and unit of state `i`.
    pub fn state(&self, i: usize) -> Option<(String, &str)> {
        let b = self.blocks.iter().find(|b| b.range.contains(&i))?;
        Some((b.state_name(i - b.range.start), b.unit.as_str()))
    }
}

fn nav_block(name: &str, range: Range<usize>, unit: &str) -> Block {
    Block {
        name: name.to_string(),
        range,
        unit: unit.to_string(),
        kind: BlockKind::Navigation,
        suffixes: &AXES,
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

    #[test]
    fn blocks_of_other_sizes_name_their_states() {
        const MATRIX: [&str; 4] = ["xx", "yx", "xy", "yy"];
        let l = StateLayout::new([
            BlockDecl {
                name: "gyro_scale_matrix",
                unit: "1",
                suffixes: &MATRIX,
            },
            BlockDecl {
                name: "gyro_accel_time_offset",
                unit: "s",
                suffixes: &[""],
            },
            BlockDecl::from(("accel_bias", "m/s^2")),
        ]);
        assert_eq!(l.dim(), 9 + 4 + 1 + 3);
        let names = l.state_names();
        assert_eq!(names[9], "gyro_scale_matrix_xx");
        assert_eq!(names[11], "gyro_scale_matrix_xy");
        assert_eq!(names[13], "gyro_accel_time_offset");
        assert_eq!(names[14], "accel_bias_x");
        for (i, n) in names.iter().enumerate() {
            assert_eq!(l.index_of(n), Some(i), "{n}");
            assert_eq!(l.state(i).unwrap().0, *n);
        }
        assert_eq!(l.index_of("gyro_scale_matrix_zz"), None);
        assert_eq!(l.index_of("gyro_accel_time_offset_x"), None);
        assert_eq!(l.state(13).unwrap().1, "s");
    }
}

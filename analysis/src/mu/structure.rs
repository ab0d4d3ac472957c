//! Uncertainty block structures in the MATLAB `mussv` convention.
//!
//! A structure is a list of rows `[n, m]` (mussv `BLK`):
//! - `[-n, 0]`: a repeated real scalar `δ I_n` ([-1, 0] is one real scalar),
//! - `[n, 0]`: a repeated complex scalar `δ I_n`,
//! - `[r, c]` with `c > 0`: a full complex `r × c` block (`[1, 1]` is a
//!   complex scalar).
//!
//! Δ = diag(Δ_1, …, Δ_N) is then `(Σ r_i) × (Σ c_i)` (scalar blocks count
//! `n × n`) and, as in mussv, M must be `(Σ c_i) × (Σ r_i)` so that `M Δ`
//! is square. In the loop `w = Δ z`, `z = M w`: "w-space" (dimension Σ r_i)
//! is where Δ's outputs live, "z-space" (Σ c_i) its inputs.
use super::MuError;

/// One block of the uncertainty Δ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Block {
    /// `δ I_n`, δ real.
    RepeatedReal(usize),
    /// `δ I_n`, δ complex.
    RepeatedComplex(usize),
    /// A full complex `rows × cols` matrix.
    FullComplex { rows: usize, cols: usize },
}

impl Block {
    /// Rows of Δ_i (its w-space dimension).
    pub fn rows(&self) -> usize {
        match *self {
            Block::RepeatedReal(n) | Block::RepeatedComplex(n) => n,
            Block::FullComplex { rows, .. } => rows,
        }
    }
    /// Columns of Δ_i (its z-space dimension).
    pub fn cols(&self) -> usize {
        match *self {
            Block::RepeatedReal(n) | Block::RepeatedComplex(n) => n,
            Block::FullComplex { cols, .. } => cols,
        }
    }
    /// Repeated scalar blocks carry a full Hermitian D_i (and, real ones, a
    /// G_i); full blocks only a scalar d_i (Fan, Tits & Doyle 1991).
    pub fn is_repeated(&self) -> bool {
        !matches!(self, Block::FullComplex { .. })
    }
    pub fn is_real(&self) -> bool {
        matches!(self, Block::RepeatedReal(_))
    }
}

/// The block-diagonal structure of Δ, with each block's offsets.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BlockStructure {
    blocks: Vec<Block>,
}

impl BlockStructure {
    /// From explicit blocks; at least one block, no zero dimension.
    pub fn new(blocks: Vec<Block>) -> Result<Self, MuError> {
        if blocks.is_empty() {
            return Err(MuError::InvalidStructure("no blocks".into()));
        }
        for (i, b) in blocks.iter().enumerate() {
            if b.rows() == 0 || b.cols() == 0 {
                return Err(MuError::InvalidStructure(format!("block {i} has a zero dimension: {b:?}")));
            }
        }
        Ok(BlockStructure { blocks })
    }

    /// From mussv `BLK` rows, e.g. `[[-4, 0], [-3, 0], [2, 2]]`.
    pub fn from_mussv(rows: &[[i64; 2]]) -> Result<Self, MuError> {
        let blocks = rows
            .iter()
            .enumerate()
            .map(|(i, &[n, m])| match (n, m) {
                (n, 0) if n < 0 => Ok(Block::RepeatedReal(n.unsigned_abs() as usize)),
                (n, 0) if n > 0 => Ok(Block::RepeatedComplex(n as usize)),
                (1, 1) => Ok(Block::RepeatedComplex(1)),
                (r, c) if r > 0 && c > 0 => Ok(Block::FullComplex { rows: r as usize, cols: c as usize }),
                _ => Err(MuError::InvalidStructure(format!("row {i} = [{n}, {m}] is not a mussv block"))),
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::new(blocks)
    }

    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }
    /// Σ r_i: rows of Δ, columns of M.
    pub fn delta_rows(&self) -> usize {
        self.blocks.iter().map(Block::rows).sum()
    }
    /// Σ c_i: columns of Δ, rows of M.
    pub fn delta_cols(&self) -> usize {
        self.blocks.iter().map(Block::cols).sum()
    }
    /// Whether an M of `rows` × `cols` (a system of `rows` outputs and `cols` inputs) closes the
    /// loop with this Δ: a row of M per column of Δ, a column per row.
    pub fn fits(&self, rows: usize, cols: usize) -> bool {
        rows == self.delta_cols() && cols == self.delta_rows()
    }
    /// Offsets `(w_offset, z_offset)` of each block: its first row in Δ and
    /// its first column in Δ.
    pub fn offsets(&self) -> Vec<(usize, usize)> {
        let (mut w, mut z) = (0, 0);
        self.blocks
            .iter()
            .map(|b| {
                let o = (w, z);
                w += b.rows();
                z += b.cols();
                o
            })
            .collect()
    }
    pub fn has_real(&self) -> bool {
        self.blocks.iter().any(Block::is_real)
    }
    pub fn all_real(&self) -> bool {
        self.blocks.iter().all(Block::is_real)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mu_structure_parses_mussv_rows_and_sizes_m() {
        let s = BlockStructure::from_mussv(&[[-2, 0], [3, 0], [2, 4], [1, 1]]).unwrap();
        assert_eq!(
            s.blocks(),
            &[
                Block::RepeatedReal(2),
                Block::RepeatedComplex(3),
                Block::FullComplex { rows: 2, cols: 4 },
                Block::RepeatedComplex(1)
            ]
        );
        // Δ is (2+3+2+1) × (2+3+4+1), M is 10 × 8.
        assert_eq!((s.delta_rows(), s.delta_cols()), (8, 10));
        assert_eq!(s.offsets(), vec![(0, 0), (2, 2), (5, 5), (7, 9)]);
        assert!(BlockStructure::from_mussv(&[[0, 0]]).is_err());
        assert!(BlockStructure::from_mussv(&[[-1, 2]]).is_err());
        assert!(BlockStructure::from_mussv(&[]).is_err());
    }
}

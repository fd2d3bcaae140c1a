//! Compressed rows: many short lists of `u32` in two flat arrays.
//!
//! Rationale: a 100x100 grid has tens of thousands of ground actions, each with a handful of
//! precondition and effect atoms; one allocation per list would dominate grounding time and
//! memory, so every per-action list lives in one of these.

#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Csr {
    offsets: Vec<u32>,
    items: Vec<u32>,
}

impl Csr {
    pub fn new() -> Csr {
        Csr {
            offsets: vec![0],
            items: Vec::new(),
        }
    }

    /// No rows, with room for `rows` rows of `items` items in all.
    pub fn with_capacity(rows: usize, items: usize) -> Csr {
        let mut offsets = Vec::with_capacity(rows + 1);
        offsets.push(0);
        Csr {
            offsets,
            items: Vec::with_capacity(items),
        }
    }

    pub fn push_row(&mut self, row: impl IntoIterator<Item = u32>) {
        self.items.extend(row);
        self.offsets.push(self.items.len() as u32);
    }

    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// How many items all rows hold together.
    pub fn item_count(&self) -> usize {
        self.items.len()
    }

    #[inline]
    pub fn row(&self, i: usize) -> &[u32] {
        &self.items[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Rows from `(row, item)` pairs; rows with no pair are empty.
    pub fn from_pairs(rows: usize, pairs: &[(u32, u32)]) -> Csr {
        let mut counts = vec![0u32; rows + 1];
        for &(r, _) in pairs {
            counts[r as usize + 1] += 1;
        }
        for i in 0..rows {
            counts[i + 1] += counts[i];
        }
        let mut fill = counts.clone();
        let mut items = vec![0; pairs.len()];
        for &(r, x) in pairs {
            items[fill[r as usize] as usize] = x;
            fill[r as usize] += 1;
        }
        Csr {
            offsets: counts,
            items,
        }
    }

    pub fn heap_bytes(&self) -> usize {
        (self.offsets.capacity() + self.items.capacity()) * 4
    }
}

#[cfg(test)]
mod tests {
    use super::Csr;

    #[test]
    fn rows_round_trip() {
        let mut c = Csr::with_capacity(1, 1);
        c.push_row([1, 2]);
        c.push_row([]);
        c.push_row([7]);
        assert_eq!(
            (c.len(), c.row(0), c.row(1), c.row(2)),
            (3, &[1, 2][..], &[][..], &[7][..])
        );
    }

    #[test]
    fn from_pairs_groups_by_row_in_input_order() {
        let c = Csr::from_pairs(3, &[(2, 5), (0, 1), (2, 6)]);
        assert_eq!(
            (c.row(0), c.row(1), c.row(2)),
            (&[1][..], &[][..], &[5, 6][..])
        );
    }
}

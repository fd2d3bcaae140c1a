//! Operations on bitsets stored as `&[u64]` words, bit `i` in word `i / 64`.

#[inline]
pub fn words_for(bits: usize) -> usize {
    bits.div_ceil(64)
}

#[inline]
pub fn get(words: &[u64], i: u32) -> bool {
    words[(i >> 6) as usize] >> (i & 63) & 1 == 1
}

#[inline]
pub fn set(words: &mut [u64], i: u32) {
    words[(i >> 6) as usize] |= 1 << (i & 63);
}

#[inline]
pub fn clear(words: &mut [u64], i: u32) {
    words[(i >> 6) as usize] &= !(1 << (i & 63));
}

/// Indices of the set bits, ascending.
pub fn ones(words: &[u64]) -> impl Iterator<Item = u32> + '_ {
    words.iter().enumerate().flat_map(|(w, &word)| {
        let mut rest = word;
        std::iter::from_fn(move || {
            if rest == 0 {
                return None;
            }
            let bit = rest.trailing_zeros();
            rest &= rest - 1;
            Some(w as u32 * 64 + bit)
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_get_clear_and_ones() {
        let mut w = vec![0u64; words_for(130)];
        for i in [0, 63, 64, 129] {
            set(&mut w, i);
        }
        clear(&mut w, 63);
        assert!(get(&w, 64) && !get(&w, 63));
        assert_eq!(ones(&w).collect::<Vec<_>>(), vec![0, 64, 129]);
    }
}

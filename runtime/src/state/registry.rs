//! The registry of states seen by a search: each distinct state stored once, contiguously,
//! and numbered in insertion order.
//!
//! Invariant: all states of one registry have the same number of words; a [`StateId`] indexes
//! `words[id * len .. (id + 1) * len]`.
//!
//! Rationale: one flat `Vec<u64>` plus a table of (32-bit hash, id) entries (hashbrown's
//! `HashTable`) costs `len * 8 + 9` bytes a state, against a `HashMap<Vec<u64>, _>`'s extra
//! allocation and 40-odd bytes of overhead per entry. Keeping the hash in the entry makes
//! growing the table read no state words and lets a probe reject almost every slot without
//! touching them; the table's 64-bit hash is derived from the stored 32 bits.
//!
//! Rationale: a packed state of at most [`DENSE_BITS`] significant bits in one word is its
//! own perfect hash: the registry then indexes a flat table of `2^bits` ids by the state
//! itself, one memory access a lookup and no comparison (zeroed lazily by the OS, so only
//! the pages a search touches become resident). On droneworld_scan 100x100 with four targets
//! (20 bits) this is 1.5x the hashed table's throughput.

use hashbrown::HashTable;

pub type StateId = u32;

/// The most significant bits a one-word state may have for the dense index (64 MiB of ids).
pub const DENSE_BITS: usize = 24;

pub struct StateRegistry {
    len: usize,
    count: usize,
    words: Vec<u64>,
    index: Index,
}

enum Index {
    Hashed(HashTable<(u32, StateId)>),
    /// `ids[state] = id + 1`, 0 for a state not seen.
    Dense(Vec<u32>),
}

#[inline]
fn same(a: &[u64], b: &[u64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x == y)
}

/// Word `i`'s share of a state's hash: the word keyed by its position, then MurmurHash3's
/// 64-bit finalizer.
#[inline]
fn mix(i: usize, w: u64) -> u64 {
    let mut h = w ^ (i as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    h ^ (h >> 33)
}

/// A state's 64-bit hash: the xor of its words' [`mix`]es, so that a successor's hash follows
/// from its parent's by re-mixing only the words that differ ([`successor_hash`]).
///
/// Rationale: FxHash (add, multiply) maps one-hot words to `2^b * K^m`, whose low bits are
/// zero: states of a long bitset that differ in one bit collide by the thousand. A full
/// finalizer per word avoids that, and the xor makes the hash incremental.
#[inline]
pub fn hash(state: &[u64]) -> u64 {
    state.iter().enumerate().fold(0, |h, (i, &w)| h ^ mix(i, w))
}

/// The [`hash`] of `succ`, given `h`, the hash of `parent`: a pass of word comparisons plus
/// two mixes per changed word, instead of a mix per word.
#[inline]
pub fn successor_hash(h: u64, parent: &[u64], succ: &[u64]) -> u64 {
    parent
        .iter()
        .zip(succ)
        .enumerate()
        .filter(|(_, (p, s))| p != s)
        .fold(h, |h, (i, (&p, &s))| h ^ mix(i, p) ^ mix(i, s))
}

/// The table's 64-bit hash of a stored 32-bit one.
#[inline]
fn spread(h: u32) -> u64 {
    u64::from(h).wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

impl StateRegistry {
    /// A registry of states of `state_len` words in which only the low `state_bits` bits can
    /// be set.
    pub fn new(state_len: usize, state_bits: usize) -> StateRegistry {
        let index = if state_len == 1 && state_bits <= DENSE_BITS {
            Index::Dense(vec![0; 1 << state_bits])
        } else {
            Index::Hashed(HashTable::new())
        };
        StateRegistry {
            len: state_len,
            count: 0,
            words: Vec::new(),
            index,
        }
    }

    /// The hash [`insert_hashed`](Self::insert_hashed) wants for `state` (no work, and 0, for
    /// a dense index).
    #[inline]
    pub fn hash(&self, state: &[u64]) -> u64 {
        match self.index {
            Index::Dense(_) => 0,
            Index::Hashed(_) => hash(state),
        }
    }

    /// [`hash`](Self::hash) of `succ`, a successor of `parent` whose hash is `h`.
    #[inline]
    pub fn successor_hash(&self, h: u64, parent: &[u64], succ: &[u64]) -> u64 {
        match self.index {
            Index::Dense(_) => 0,
            Index::Hashed(_) => successor_hash(h, parent, succ),
        }
    }

    /// The id of `state`, inserting it if new; the flag says whether it was new.
    #[inline]
    pub fn insert(&mut self, state: &[u64]) -> (StateId, bool) {
        self.insert_hashed(state, self.hash(state))
    }

    /// [`insert`](Self::insert) with the state's [`hash`](Self::hash) already known.
    #[inline]
    pub fn insert_hashed(&mut self, state: &[u64], full: u64) -> (StateId, bool) {
        debug_assert_eq!(state.len(), self.len);
        debug_assert_eq!(full, self.hash(state));
        let id = self.count as StateId;
        match &mut self.index {
            Index::Dense(ids) => {
                let entry = &mut ids[state[0] as usize];
                if *entry != 0 {
                    return (*entry - 1, false);
                }
                *entry = id + 1;
            }
            Index::Hashed(table) => {
                let h = (full >> 32) as u32;
                let (words, len) = (&self.words, self.len);
                let found = table.find(spread(h), |&(eh, id)| {
                    eh == h && same(&words[id as usize * len..(id as usize + 1) * len], state)
                });
                if let Some(&(_, id)) = found {
                    return (id, false);
                }
                table.insert_unique(spread(h), (h, id), |&(eh, _)| spread(eh));
            }
        }
        self.count += 1;
        self.words.extend_from_slice(state);
        (id, true)
    }

    #[inline]
    pub fn get(&self, id: StateId) -> &[u64] {
        &self.words[id as usize * self.len..(id as usize + 1) * self.len]
    }

    pub fn count(&self) -> usize {
        self.count
    }

    pub fn heap_bytes(&self) -> usize {
        self.words.capacity() * 8
            + match &self.index {
                Index::Hashed(table) => {
                    table.capacity() * (std::mem::size_of::<(u32, StateId)>() + 1)
                }
                Index::Dense(ids) => ids.len() * 4,
            }
    }
}

#[cfg(test)]
mod tests {
    use super::{hash, spread, successor_hash, StateRegistry};

    /// One-hot states of a long bitset (an interpreted grid task's states differ like this)
    /// must get distinct hashes that spread over the buckets, or probes cluster.
    #[test]
    fn one_hot_states_hash_apart() {
        let states: Vec<Vec<u64>> = (0..10_000u32)
            .map(|i| {
                let mut s = vec![0u64; 157];
                s[(i / 64) as usize] = 1 << (i % 64);
                s
            })
            .collect();
        let hashes: std::collections::HashSet<u32> =
            states.iter().map(|s| (hash(s) >> 32) as u32).collect();
        let buckets: std::collections::HashSet<u64> = states
            .iter()
            .map(|s| spread((hash(s) >> 32) as u32) & 0x3fff)
            .collect();
        assert!(hashes.len() >= 9_990, "{} distinct hashes", hashes.len());
        assert!(
            buckets.len() >= 7_000,
            "{} of 16384 buckets used",
            buckets.len()
        );
    }

    #[test]
    fn distinct_states_get_consecutive_ids_and_duplicates_are_found() {
        let mut r = StateRegistry::new(2, 128);
        assert_eq!(r.insert(&[1, 2]), (0, true));
        assert_eq!(r.insert(&[3, 4]), (1, true));
        assert_eq!(r.insert(&[1, 2]), (0, false));
        assert_eq!(r.get(1), &[3, 4][..]);
        assert_eq!((r.insert(&[3, 4]), r.count()), ((1, false), 2));
        assert_eq!((r.insert(&[9, 9]), r.count()), ((2, true), 3));
    }

    #[test]
    fn zero_length_states_are_one_state() {
        let mut r = StateRegistry::new(0, 0);
        assert_eq!(r.insert(&[]), (0, true));
        assert_eq!(r.insert(&[]), (0, false));
        assert_eq!(r.count(), 1);
    }

    #[test]
    fn many_states_survive_growth() {
        let mut r = StateRegistry::new(3, 192);
        for i in 0..100_000u64 {
            assert_eq!(r.insert(&[i, i * 7, 1]), (i as u32, true));
        }
        for i in (0..100_000u64).step_by(997) {
            assert_eq!(r.insert(&[i, i * 7, 1]), (i as u32, false));
        }
    }

    /// One-word states go to the dense index when their bits fit, to the hashed table
    /// otherwise; both must number states identically.
    #[test]
    fn dense_and_hashed_indexes_agree() {
        let states: Vec<u64> = (0..50_000u64).map(|i| (i * 7919) % 65_521).collect();
        let run = |bits: usize| {
            let mut r = StateRegistry::new(1, bits);
            let ids: Vec<(u32, bool)> = states.iter().map(|&s| r.insert(&[s])).collect();
            (ids, r.count(), r.get(17).to_vec())
        };
        let dense = run(16);
        assert!(matches!(
            StateRegistry::new(1, 16).index,
            super::Index::Dense(_)
        ));
        assert!(matches!(
            StateRegistry::new(1, super::DENSE_BITS + 1).index,
            super::Index::Hashed(_)
        ));
        assert_eq!(dense, run(64));
        assert_eq!(dense.1, 50_000usize.min(65_521));
        assert_eq!(dense.0[0], (0, true));
    }

    /// A successor's incremental hash equals its full hash, whichever words changed.
    #[test]
    fn successor_hash_equals_full_hash() {
        let parent: Vec<u64> = (0..157u64)
            .map(|i| i.wrapping_mul(0x1234_5678_9abc))
            .collect();
        for changed in [
            vec![],
            vec![0],
            vec![156],
            vec![3, 4, 99],
            (0..157).collect(),
        ] {
            let mut succ = parent.clone();
            for &i in &changed {
                succ[i] ^= 1 << (i % 64);
            }
            assert_eq!(
                successor_hash(hash(&parent), &parent, &succ),
                hash(&succ),
                "{changed:?}"
            );
        }
    }
}

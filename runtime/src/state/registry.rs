//! The registry of states seen by a search: each distinct state stored once, contiguously,
//! and numbered in insertion order.
//!
//! Invariant: all states of one registry have the same number of words; a [`StateId`] indexes
//! `words[id * len .. (id + 1) * len]`.
//!
//! Rationale: one flat `Vec<u64>` plus a table of (hash, id) entries (hashbrown's
//! `HashTable`) costs `len * 8 + ~17` bytes a state, against a `HashMap<Vec<u64>, _>`'s extra
//! allocation and 40-odd bytes of overhead per entry. Keeping the hash in the entry makes
//! growing the table rehash nothing and lets a probe reject most slots without touching the
//! state words.

use std::hash::Hasher;

use hashbrown::HashTable;
use rustc_hash::FxHasher;

pub type StateId = u32;

pub struct StateRegistry {
    len: usize,
    words: Vec<u64>,
    table: HashTable<(u64, StateId)>,
}

#[inline]
fn same(a: &[u64], b: &[u64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x == y)
}

#[inline]
fn hash(state: &[u64]) -> u64 {
    let mut h = FxHasher::default();
    for &w in state {
        h.write_u64(w);
    }
    h.finish()
}

impl StateRegistry {
    pub fn new(state_len: usize) -> StateRegistry {
        StateRegistry {
            len: state_len,
            words: Vec::new(),
            table: HashTable::new(),
        }
    }

    pub fn state_len(&self) -> usize {
        self.len
    }

    /// The id of `state`, inserting it if new; the flag says whether it was new.
    pub fn insert(&mut self, state: &[u64]) -> (StateId, bool) {
        debug_assert_eq!(state.len(), self.len);
        let h = hash(state);
        let (words, len) = (&self.words, self.len);
        let slot = |id: StateId| &words[id as usize * len..(id as usize + 1) * len];
        if let Some(&(_, id)) = self
            .table
            .find(h, |&(eh, id)| eh == h && same(slot(id), state))
        {
            return (id, false);
        }
        let id = self.count() as StateId;
        self.words.extend_from_slice(state);
        self.table.insert_unique(h, (h, id), |&(eh, _)| eh);
        (id, true)
    }

    pub fn lookup(&self, state: &[u64]) -> Option<StateId> {
        let (words, len) = (&self.words, self.len);
        let h = hash(state);
        self.table
            .find(h, |&(eh, id)| {
                eh == h && same(&words[id as usize * len..(id as usize + 1) * len], state)
            })
            .map(|&(_, id)| id)
    }

    #[inline]
    pub fn get(&self, id: StateId) -> &[u64] {
        &self.words[id as usize * self.len..(id as usize + 1) * self.len]
    }

    pub fn count(&self) -> usize {
        if self.len == 0 {
            self.table.len()
        } else {
            self.words.len() / self.len
        }
    }

    pub fn heap_bytes(&self) -> usize {
        self.words.capacity() * 8
            + self.table.capacity() * (std::mem::size_of::<(u64, StateId)>() + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::StateRegistry;

    #[test]
    fn distinct_states_get_consecutive_ids_and_duplicates_are_found() {
        let mut r = StateRegistry::new(2);
        assert_eq!(r.insert(&[1, 2]), (0, true));
        assert_eq!(r.insert(&[3, 4]), (1, true));
        assert_eq!(r.insert(&[1, 2]), (0, false));
        assert_eq!(
            (r.get(1), r.lookup(&[3, 4]), r.lookup(&[9, 9]), r.count()),
            (&[3, 4][..], Some(1), None, 2)
        );
    }

    #[test]
    fn zero_length_states_are_one_state() {
        let mut r = StateRegistry::new(0);
        assert_eq!(r.insert(&[]), (0, true));
        assert_eq!(r.insert(&[]), (0, false));
        assert_eq!(r.count(), 1);
    }
}

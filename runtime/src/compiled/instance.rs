//! A problem instantiated for a compiled domain: object lists, static index tables and the
//! packed state layout (group fields, then one bit per atom of the other fluent predicates).
//!
//! Invariant: a group field never straddles a word, so reading one is a shift and a mask.
//!
//! Rationale: everything the generated successor functions look up is an array indexed by
//! object or type-set number, built once here; nothing in their loops hashes or compares
//! strings.

use gasp_compiler::analysis::fingerprint::fingerprint;
use gasp_compiler::{excerpt, Atom, Domain, Problem};

use super::{DomainSpec, Storage};
use crate::state::bitset;
use crate::task::Csr;

const NONE: u32 = u32::MAX;

/// Digit of a mixed-radix number: `(value / stride) % len`, without the divisions where they
/// are no-ops (a stride of 1; the most significant digit needs no modulo).
#[inline(always)]
fn digit(value: u32, stride: u32, most_significant: bool, len: usize) -> usize {
    let q = if stride == 1 { value } else { value / stride } as usize;
    if most_significant {
        q
    } else {
        q % len
    }
}
/// Largest number of state bits an instance may use.
const MAX_STATE_BITS: u64 = 1 << 26;

#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum InstantiateError {
    #[error("domain `{}` does not match the compiled `{compiled}` (structural fingerprint {found:016x}, compiled {expected:016x})", excerpt(.domain))]
    Mismatch {
        domain: String,
        compiled: String,
        found: u64,
        expected: u64,
    },
    #[error(
        "the compiled state packing assumes exactly one `{predicate}` atom per group, but {detail}"
    )]
    Invariant { predicate: String, detail: String },
    #[error("the problem is too large for the compiled engine: {0}")]
    TooLarge(String),
}

/// One static predicate: its true tuples, indexed by each argument position.
struct Relation {
    arity: usize,
    rows: usize,
    tuples: Vec<u32>,
    /// `by_position[pos]`: object -> indices of the tuples with that object at `pos`.
    by_position: Vec<Csr>,
    /// For unary relations: membership by object.
    members: Vec<u64>,
}

impl Relation {
    fn tuple(&self, i: u32) -> &[u32] {
        &self.tuples[i as usize * self.arity..(i as usize + 1) * self.arity]
    }
}

/// Where a group's field for one combination of fixed arguments lives.
///
/// Rationale: a frozen group (see [`super::PredicateSpec::moving`]) has the same value in
/// every state, so it takes no bits of the state; on droneworld_scan this keeps a state with
/// four targets in one word instead of two.
#[derive(Clone, Copy)]
enum Slot {
    Field { word: u32, shift: u32 },
    Frozen(u32),
}

impl Slot {
    #[inline(always)]
    fn value(self, state: &[u64], mask: u64) -> u32 {
        match self {
            Slot::Field { word, shift } => ((state[word as usize] >> shift) & mask) as u32,
            Slot::Frozen(value) => value,
        }
    }

    /// `(word, mask, value)` such that `state[word] & mask == value` iff the field holds
    /// `v`; a frozen slot tests as a constant (word 0 always exists).
    fn test(self, mask: u64, v: u32) -> (usize, u64, u64) {
        match self {
            Slot::Field { word, shift } => (word as usize, mask << shift, u64::from(v) << shift),
            Slot::Frozen(value) => (0, 0, u64::from(value != v)),
        }
    }
}

/// An argument position in a mixed-radix number: (position, type set, stride).
type Digit = (usize, usize, u32);

struct Group {
    /// The fixed positions: which group (field) an atom belongs to.
    fixed: Vec<Digit>,
    /// The counted positions: which atom of its group (the field's value).
    counted: Vec<Digit>,
    mask: u64,
    slots: Vec<Slot>,
}

struct Bits {
    base: u32,
    size: u32,
    /// (type set, stride) of each argument position.
    digits: Vec<(usize, u32)>,
}

pub struct Instance {
    pub spec: &'static DomainSpec,
    pub objects: Vec<String>,
    /// Per type set: its objects, ascending.
    domains: Vec<Vec<u32>>,
    /// Per type set: object -> index in `domains[set]`, or NONE.
    index_in: Vec<Vec<u32>>,
    relations: Vec<Option<Relation>>,
    groups: Vec<Option<Group>>,
    bits: Vec<Option<Bits>>,
    words: usize,
    /// State bits in use: every higher bit of a state is zero.
    bits_used: usize,
    init: Vec<u64>,
    /// Goal literals as (word, mask, value): `state[word] & mask == value` for each.
    goal: Vec<(usize, u64, u64, bool)>,
    goal_unreachable: bool,
    /// Per schema: the first label of the schema; a label is `base + sum(arg_i * n^i)`.
    label_base: Vec<u64>,
    constant_tests: Vec<Option<(usize, u64, u64)>>,
    /// Per constant slot of the spec: (word, shift, mask, constant); the field's value is
    /// `(state[word] >> shift) & mask | constant` (mask 0 for a frozen group).
    constant_slots: Vec<(usize, u32, u64, u32)>,
    /// Per group predicate with moving groups: the initial atoms of the other (frozen)
    /// groups as (values ascending, fixed tuples flattened in the same order).
    frozen: Vec<Option<(Vec<u32>, Vec<u32>)>>,
    pub(super) schemas: Vec<(Vec<Atom>, Vec<Atom>)>,
}

impl Instance {
    pub fn new(
        spec: &'static DomainSpec,
        domain: &Domain,
        problem: &Problem,
    ) -> Result<Instance, InstantiateError> {
        let found = fingerprint(domain);
        if found != spec.fingerprint {
            return Err(InstantiateError::Mismatch {
                domain: domain.name.clone(),
                compiled: spec.name.to_string(),
                found,
                expected: spec.fingerprint,
            });
        }
        let n = problem.objects.len();
        let domains: Vec<Vec<u32>> = spec
            .type_sets
            .iter()
            .map(|set| {
                (0..n)
                    .filter(|&o| domain.is_of(&problem.objects[o].types, set))
                    .map(|o| o as u32)
                    .collect()
            })
            .collect();
        let index_in = domains
            .iter()
            .map(|d| {
                let mut idx = vec![NONE; n];
                for (i, &o) in d.iter().enumerate() {
                    idx[o as usize] = i as u32;
                }
                idx
            })
            .collect();
        let mut inst = Instance {
            spec,
            objects: problem.objects.iter().map(|o| o.name.clone()).collect(),
            domains,
            index_in,
            relations: Vec::new(),
            groups: Vec::new(),
            bits: Vec::new(),
            words: 0,
            bits_used: 0,
            init: Vec::new(),
            goal: Vec::new(),
            goal_unreachable: problem.goal_contradiction,
            label_base: Vec::new(),
            constant_tests: Vec::new(),
            constant_slots: Vec::new(),
            frozen: Vec::new(),
            schemas: domain
                .schemas
                .iter()
                .map(|s| (s.add.clone(), s.delete.clone()))
                .collect(),
        };
        inst.build_relations(problem);
        inst.build_layout()?;
        inst.build_labels(n)?;
        inst.init = vec![0; inst.words];
        let mut init = std::mem::take(&mut inst.init);
        let mut seen_groups: Vec<Vec<bool>> = inst
            .groups
            .iter()
            .map(|g| {
                g.as_ref()
                    .map_or(Vec::new(), |g| vec![false; g.slots.len()])
            })
            .collect();
        for atom in &problem.init {
            let args: Vec<u32> = atom.args.iter().map(|&a| a as u32).collect();
            let p = atom.predicate;
            match spec.predicates[p].storage {
                Storage::Static => {}
                Storage::Bits => {
                    let bit = inst.bit(p, &args).expect("init atoms are type-checked");
                    bitset::set(&mut init, bit);
                }
                Storage::Group { .. } => {
                    let g = inst.groups[p].as_ref().expect("group");
                    let k = inst.group_instance(g, &args);
                    if std::mem::replace(&mut seen_groups[p][k], true) {
                        return Err(inst.invariant_error(p, &args, "has a second atom in :init"));
                    }
                    let value = inst.encode(p, &args);
                    inst.write_slot(&mut init, p, k, value);
                    let slot = &mut inst.groups[p].as_mut().expect("group").slots[k];
                    if let Slot::Frozen(frozen) = slot {
                        *frozen = value;
                    }
                }
            }
        }
        for (p, seen) in seen_groups.iter().enumerate() {
            if let Some(k) = seen.iter().position(|s| !s) {
                let g = inst.groups[p].as_ref().expect("group");
                let fixed = inst.decode_fixed(g, k);
                let names: Vec<&str> = fixed
                    .iter()
                    .map(|&o| inst.objects[o as usize].as_str())
                    .collect();
                return Err(InstantiateError::Invariant {
                    predicate: spec.predicates[p].name.to_string(),
                    detail: format!(
                        "the group of ({}) has no atom in :init",
                        excerpt(&names.join(" "))
                    ),
                });
            }
        }
        inst.init = init;
        inst.constant_tests = spec
            .constant_atoms
            .iter()
            .map(|&(p, args)| inst.atom_test(p, args))
            .collect();
        inst.frozen = inst.build_frozen(problem);
        inst.constant_slots = spec
            .constant_slots
            .iter()
            .map(|&(p, objects)| {
                let g = inst.groups[p].as_ref().expect("group predicate");
                let mut args = vec![0u32; spec.predicates[p].args.len()];
                for (&(pos, _, _), &o) in g.fixed.iter().zip(objects) {
                    args[pos] = o;
                }
                match g.slots[inst.group_instance(g, &args)] {
                    Slot::Field { word, shift } => (word as usize, shift, g.mask, 0),
                    Slot::Frozen(value) => (0, 0, 0, value),
                }
            })
            .collect();
        for lit in &problem.goal {
            let args: Vec<u32> = lit.atom.args.iter().map(|&a| a as u32).collect();
            let p = lit.atom.predicate;
            match spec.predicates[p].storage {
                Storage::Static => {
                    inst.goal_unreachable |= inst.holds_static(p, &args) != lit.positive
                }
                Storage::Bits => {
                    let bit = inst.bit(p, &args).expect("goal atoms are type-checked");
                    let mask = 1u64 << (bit & 63);
                    inst.goal
                        .push(((bit >> 6) as usize, mask, mask, lit.positive));
                }
                Storage::Group { .. } => {
                    let g = inst.groups[p].as_ref().expect("group");
                    let slot = g.slots[inst.group_instance(g, &args)];
                    let (word, mask, value) = slot.test(g.mask, inst.encode(p, &args));
                    inst.goal.push((word, mask, value, lit.positive));
                }
            }
        }
        Ok(inst)
    }

    fn build_frozen(&self, problem: &Problem) -> Vec<Option<(Vec<u32>, Vec<u32>)>> {
        self.spec
            .predicates
            .iter()
            .enumerate()
            .map(|(p, pred)| {
                let moving = pred.moving?;
                let g = self.groups[p].as_ref().expect("group predicate");
                let mut rows: Vec<(u32, Vec<u32>)> = problem
                    .init
                    .iter()
                    .filter(|a| a.predicate == p)
                    .map(|a| {
                        let args: Vec<u32> = a.args.iter().map(|&o| o as u32).collect();
                        let fixed: Vec<u32> =
                            g.fixed.iter().map(|&(pos, _, _)| args[pos]).collect();
                        (self.encode(p, &args), fixed)
                    })
                    .filter(|(_, fixed)| !moving.contains(&fixed.as_slice()))
                    .collect();
                rows.sort();
                Some((
                    rows.iter().map(|r| r.0).collect(),
                    rows.into_iter().flat_map(|r| r.1).collect(),
                ))
            })
            .collect()
    }

    /// The fixed tuples of the frozen groups (see [`super::PredicateSpec::moving`]) of `p` whose
    /// atom has group value `value`.
    #[inline(always)]
    pub fn frozen(&self, p: usize, value: u32) -> impl Iterator<Item = &[u32]> + '_ {
        let (values, tuples) = self.frozen[p]
            .as_ref()
            .expect("a predicate with moving groups");
        let k = self.groups[p]
            .as_ref()
            .expect("group predicate")
            .fixed
            .len();
        let lo = values.partition_point(|&v| v < value);
        let hi = lo + values[lo..].partition_point(|&v| v == value);
        (lo..hi).map(move |i| &tuples[i * k..(i + 1) * k])
    }

    fn invariant_error(&self, p: usize, args: &[u32], what: &str) -> InstantiateError {
        let names: Vec<&str> = args
            .iter()
            .map(|&o| self.objects[o as usize].as_str())
            .collect();
        InstantiateError::Invariant {
            predicate: self.spec.predicates[p].name.to_string(),
            detail: format!(
                "({} {}) {what}",
                self.spec.predicates[p].name,
                excerpt(&names.join(" "))
            ),
        }
    }

    fn build_relations(&mut self, problem: &Problem) {
        let n = problem.objects.len();
        for (p, pred) in self.spec.predicates.iter().enumerate() {
            if pred.storage != Storage::Static {
                self.relations.push(None);
                continue;
            }
            let arity = pred.args.len();
            let mut rows: Vec<&[usize]> = problem
                .init
                .iter()
                .filter(|a| a.predicate == p)
                .map(|a| a.args)
                .collect();
            rows.sort_unstable();
            let tuples: Vec<u32> = rows
                .iter()
                .flat_map(|r| r.iter().map(|&o| o as u32))
                .collect();
            let by_position = (0..arity)
                .map(|pos| {
                    let pairs: Vec<(u32, u32)> = rows
                        .iter()
                        .enumerate()
                        .map(|(i, r)| (r[pos] as u32, i as u32))
                        .collect();
                    Csr::from_pairs(n, &pairs)
                })
                .collect();
            let mut members = vec![0u64; bitset::words_for(if arity == 1 { n } else { 0 })];
            if arity == 1 {
                for r in &rows {
                    bitset::set(&mut members, r[0] as u32);
                }
            }
            self.relations.push(Some(Relation {
                arity,
                rows: rows.len(),
                tuples,
                by_position,
                members,
            }));
        }
    }

    fn radix(
        &self,
        sets: impl Iterator<Item = usize>,
    ) -> Result<(Vec<u32>, u64), InstantiateError> {
        let mut stride = Vec::new();
        let mut size = 1u64;
        for set in sets {
            stride.push(
                u32::try_from(size)
                    .map_err(|_| InstantiateError::TooLarge("an index exceeds 32 bits".into()))?,
            );
            size = size.saturating_mul(self.domains[set].len() as u64);
        }
        if size > u64::from(u32::MAX) {
            return Err(InstantiateError::TooLarge(
                "an index exceeds 32 bits".into(),
            ));
        }
        Ok((stride, size))
    }

    fn build_layout(&mut self) -> Result<(), InstantiateError> {
        let mut word = 0u32;
        let mut shift = 0u32;
        for pred in self.spec.predicates {
            let Storage::Group { fixed } = pred.storage else {
                self.groups.push(None);
                continue;
            };
            let counted_positions: Vec<usize> = (0..pred.args.len())
                .filter(|i| !fixed.contains(i))
                .collect();
            let (fixed_stride, instances) = self.radix(fixed.iter().map(|&i| pred.args[i]))?;
            let (counted_stride, values) =
                self.radix(counted_positions.iter().map(|&i| pred.args[i]))?;
            let digits = |positions: &[usize], strides: Vec<u32>| -> Vec<Digit> {
                positions
                    .iter()
                    .zip(strides)
                    .map(|(&pos, stride)| (pos, pred.args[pos], stride))
                    .collect()
            };
            let width = (64 - values.saturating_sub(1).leading_zeros()).max(1);
            let fixed_digits = digits(fixed, fixed_stride);
            let moving: Option<Vec<usize>> = pred.moving.map(|tuples| {
                tuples
                    .iter()
                    .map(|tuple| {
                        tuple
                            .iter()
                            .zip(&fixed_digits)
                            .map(|(&o, &(_, set, stride))| self.index(set, o) * stride)
                            .sum::<u32>() as usize
                    })
                    .collect()
            });
            let mut slots = Vec::with_capacity(instances as usize);
            for k in 0..instances as usize {
                if moving.as_ref().is_some_and(|m| !m.contains(&k)) {
                    slots.push(Slot::Frozen(0));
                    continue;
                }
                if shift + width > 64 {
                    word += 1;
                    shift = 0;
                }
                slots.push(Slot::Field { word, shift });
                shift += width;
            }
            let mask = if width == 64 {
                u64::MAX
            } else {
                (1u64 << width) - 1
            };
            self.groups.push(Some(Group {
                fixed: fixed_digits,
                counted: digits(&counted_positions, counted_stride),
                mask,
                slots,
            }));
        }
        let mut next_bit = u64::from(word) * 64 + u64::from(shift);
        for pred in self.spec.predicates {
            if pred.storage != Storage::Bits {
                self.bits.push(None);
                continue;
            }
            let (stride, size) = self.radix(pred.args.iter().copied())?;
            if next_bit + size > MAX_STATE_BITS {
                return Err(InstantiateError::TooLarge(format!(
                    "more than {MAX_STATE_BITS} state bits"
                )));
            }
            let digits = pred.args.iter().copied().zip(stride).collect();
            self.bits.push(Some(Bits {
                base: next_bit as u32,
                size: size as u32,
                digits,
            }));
            next_bit += size;
        }
        self.bits_used = next_bit as usize;
        self.words = bitset::words_for(self.bits_used).max(1);
        Ok(())
    }

    fn build_labels(&mut self, n: usize) -> Result<(), InstantiateError> {
        let mut base = 0u64;
        for schema in self.spec.schemas {
            self.label_base.push(base);
            let count =
                (0..schema.params.len()).try_fold(1u64, |acc, _| acc.checked_mul(n.max(1) as u64));
            base = count
                .and_then(|c| base.checked_add(c))
                .ok_or_else(|| InstantiateError::TooLarge("action labels exceed 64 bits".into()))?;
        }
        Ok(())
    }

    #[inline(always)]
    fn index(&self, set: usize, object: u32) -> u32 {
        self.index_in[set][object as usize]
    }

    #[inline(always)]
    fn group_instance(&self, g: &Group, args: &[u32]) -> usize {
        g.fixed
            .iter()
            .map(|&(pos, set, stride)| (self.index(set, args[pos]) * stride) as usize)
            .sum()
    }

    fn decode_fixed(&self, g: &Group, k: usize) -> Vec<u32> {
        g.fixed
            .iter()
            .map(|&(_, set, stride)| {
                let d = &self.domains[set];
                d[(k / stride as usize) % d.len()]
            })
            .collect()
    }

    /// Invariant: only moving groups are written after instantiation, and they are fields.
    fn write_slot(&self, state: &mut [u64], p: usize, k: usize, value: u32) {
        let g = self.groups[p].as_ref().expect("group predicate");
        if let Slot::Field { word, shift } = g.slots[k] {
            let w = &mut state[word as usize];
            *w = (*w & !(g.mask << shift)) | (u64::from(value) << shift);
        }
    }

    pub fn state_words(&self) -> usize {
        self.words
    }

    pub fn state_bits(&self) -> usize {
        self.bits_used
    }

    pub fn initial_state(&self) -> &[u64] {
        &self.init
    }

    pub fn is_goal(&self, state: &[u64]) -> bool {
        !self.goal_unreachable
            && self
                .goal
                .iter()
                .all(|&(w, mask, value, positive)| (state[w] & mask == value) == positive)
    }

    pub fn goal_unreachable(&self) -> bool {
        self.goal_unreachable
    }

    /// The objects of type set `set`, ascending.
    #[inline(always)]
    pub fn domain(&self, set: usize) -> &[u32] {
        &self.domains[set]
    }

    #[inline(always)]
    pub fn member(&self, set: usize, object: u32) -> bool {
        self.index_in[set][object as usize] != NONE
    }

    /// The value of the group field of predicate `p` for the fixed arguments in `args`
    /// (positions not fixed are ignored).
    #[inline(always)]
    pub fn read(&self, state: &[u64], p: usize, args: &[u32]) -> u32 {
        let g = self.groups[p].as_ref().expect("group predicate");
        g.slots[self.group_instance(g, args)].value(state, g.mask)
    }

    /// The object at counted position `pos` of the atom a group value stands for.
    #[inline(always)]
    pub fn counted(&self, p: usize, value: u32, pos: usize) -> u32 {
        let g = self.groups[p].as_ref().expect("group predicate");
        let k = g
            .counted
            .iter()
            .position(|d| d.0 == pos)
            .expect("a counted position");
        let (_, set, stride) = g.counted[k];
        self.domains[set][digit(
            value,
            stride,
            k + 1 == g.counted.len(),
            self.domains[set].len(),
        )]
    }

    /// The group value of the atom of `p` with arguments `args` (fixed positions ignored);
    /// `None` if a counted argument is outside its position's type.
    #[inline(always)]
    pub fn value(&self, p: usize, args: &[u32]) -> Option<u32> {
        let g = self.groups[p].as_ref().expect("group predicate");
        let mut v = 0;
        for &(pos, set, stride) in &g.counted {
            let i = self.index(set, args[pos]);
            if i == NONE {
                return None;
            }
            v += i * stride;
        }
        Some(v)
    }

    /// Whether the atom of group predicate `p` with arguments `args` holds in `state`.
    #[inline(always)]
    pub fn holds(&self, state: &[u64], p: usize, args: &[u32]) -> bool {
        let g = self.groups[p].as_ref().expect("group predicate");
        let current = g.slots[self.group_instance(g, args)].value(state, g.mask);
        self.value(p, args) == Some(current)
    }

    /// The value of the `k`-th constant group field of the spec.
    #[inline(always)]
    pub fn read_constant(&self, state: &[u64], k: usize) -> u32 {
        let (w, shift, mask, constant) = self.constant_slots[k];
        ((state[w] >> shift) & mask) as u32 | constant
    }

    /// [`write`](Instance::write) into the `k`-th constant group field of the spec.
    #[inline(always)]
    pub fn write_constant(&self, state: &mut [u64], k: usize, p: usize, args: &[u32]) {
        let (w, shift, mask, _) = self.constant_slots[k];
        let value = u64::from(self.encode(p, args));
        state[w] = (state[w] & !(mask << shift)) | (value << shift);
    }

    /// Whether the `k`-th constant atom of the domain holds (see
    /// [`DomainSpec::constant_atoms`]); its test is precomputed.
    #[inline(always)]
    pub fn holds_constant(&self, state: &[u64], k: usize) -> bool {
        self.constant_tests[k].is_some_and(|(w, mask, value)| state[w] & mask == value)
    }

    fn encode(&self, p: usize, args: &[u32]) -> u32 {
        self.value(p, args).expect("type-checked atom")
    }

    /// Makes the atom of group predicate `p` with arguments `args` the true one of its group.
    #[inline(always)]
    pub fn write(&self, state: &mut [u64], p: usize, args: &[u32]) {
        let g = self.groups[p].as_ref().expect("group predicate");
        let k = self.group_instance(g, args);
        self.write_slot(state, p, k, self.encode(p, args));
    }

    /// The bit of the atom of `p` with arguments `args`; `None` if an argument is outside its
    /// position's type (no such atom exists).
    #[inline(always)]
    pub fn bit(&self, p: usize, args: &[u32]) -> Option<u32> {
        let b = self.bits[p].as_ref().expect("bit predicate");
        let mut bit = b.base;
        for (&o, &(set, stride)) in args.iter().zip(&b.digits) {
            let i = self.index(set, o);
            if i == NONE {
                return None;
            }
            bit += i * stride;
        }
        Some(bit)
    }

    /// The true atoms of bit predicate `p` in `state`, as offsets in the predicate's block
    /// (decode their arguments with [`bit_arg`](Instance::bit_arg)).
    #[inline(always)]
    pub fn set_bits<'s>(&'s self, state: &'s [u64], p: usize) -> impl Iterator<Item = u32> + 's {
        let b = self.bits[p].as_ref().expect("bit predicate");
        let (start, end) = (b.base as usize, (b.base + b.size) as usize);
        let words = if start == end {
            0..0
        } else {
            start / 64..(end - 1) / 64 + 1
        };
        words.flat_map(move |w| {
            let mut word = state[w];
            if w == start / 64 {
                word &= u64::MAX << (start % 64);
            }
            if w == (end - 1) / 64 && end % 64 != 0 {
                word &= u64::MAX >> (64 - end % 64);
            }
            std::iter::from_fn(move || {
                if word == 0 {
                    return None;
                }
                let bit = word.trailing_zeros();
                word &= word - 1;
                Some((w * 64 + bit as usize - start) as u32)
            })
        })
    }

    /// The object at position `pos` of the atom at offset `i` of bit predicate `p`'s block.
    #[inline(always)]
    pub fn bit_arg(&self, p: usize, i: u32, pos: usize) -> u32 {
        let b = self.bits[p].as_ref().expect("bit predicate");
        let (set, stride) = b.digits[pos];
        self.domains[set][digit(
            i,
            stride,
            pos + 1 == b.digits.len(),
            self.domains[set].len(),
        )]
    }

    #[inline(always)]
    pub fn test(&self, state: &[u64], p: usize, args: &[u32]) -> bool {
        self.bit(p, args).is_some_and(|b| bitset::get(state, b))
    }

    /// How to test a fluent atom in a state: `state[word] & mask == value`; `None` for atoms
    /// of static predicates or with an argument outside its position's type.
    pub fn atom_test(&self, p: usize, args: &[u32]) -> Option<(usize, u64, u64)> {
        match self.spec.predicates[p].storage {
            Storage::Static => None,
            Storage::Bits => self
                .bit(p, args)
                .map(|b| ((b >> 6) as usize, 1u64 << (b & 63), 1u64 << (b & 63))),
            Storage::Group { .. } => {
                let g = self.groups[p].as_ref().expect("group predicate");
                let value = self.value(p, args)?;
                Some(g.slots[self.group_instance(g, args)].test(g.mask, value))
            }
        }
    }

    /// Every fluent atom true in `state`, decoded from the fields and bits (for tests and
    /// debugging; independent of the grounded task).
    pub fn atoms(&self, state: &[u64]) -> Vec<gasp_compiler::GroundAtom> {
        let mut out = Vec::new();
        for (p, pred) in self.spec.predicates.iter().enumerate() {
            match pred.storage {
                Storage::Static => {}
                Storage::Group { .. } => {
                    let g = self.groups[p].as_ref().expect("group predicate");
                    for (k, slot) in g.slots.iter().enumerate() {
                        let value = slot.value(state, g.mask);
                        let mut args = vec![0usize; pred.args.len()];
                        for (&(pos, _, _), o) in g.fixed.iter().zip(self.decode_fixed(g, k)) {
                            args[pos] = o as usize;
                        }
                        for &(pos, _, _) in &g.counted {
                            args[pos] = self.counted(p, value, pos) as usize;
                        }
                        out.push(gasp_compiler::GroundAtom { predicate: p, args });
                    }
                }
                Storage::Bits => {
                    for i in self.set_bits(state, p) {
                        let args = (0..pred.args.len())
                            .map(|pos| self.bit_arg(p, i, pos) as usize)
                            .collect();
                        out.push(gasp_compiler::GroundAtom { predicate: p, args });
                    }
                }
            }
        }
        out.sort();
        out
    }

    /// The tuples of static predicate `p` with `object` at position `pos`.
    #[inline(always)]
    pub fn rows(&self, p: usize, pos: usize, object: u32) -> impl Iterator<Item = &[u32]> + '_ {
        let r = self.relations[p].as_ref().expect("static predicate");
        r.by_position[pos]
            .row(object as usize)
            .iter()
            .map(move |&i| r.tuple(i))
    }

    /// All tuples of static predicate `p`.
    #[inline(always)]
    pub fn all_rows(&self, p: usize) -> impl Iterator<Item = &[u32]> + '_ {
        let r = self.relations[p].as_ref().expect("static predicate");
        (0..r.rows as u32).map(move |i| r.tuple(i))
    }

    /// Whether the static atom of `p` with arguments `args` is true.
    #[inline(always)]
    pub fn holds_static(&self, p: usize, args: &[u32]) -> bool {
        let r = self.relations[p].as_ref().expect("static predicate");
        match r.arity {
            0 => r.rows > 0,
            1 => bitset::get(&r.members, args[0]),
            _ => r.by_position[0]
                .row(args[0] as usize)
                .iter()
                .any(|&i| r.tuple(i) == args),
        }
    }

    /// The label of the ground action of `schema` with arguments `args`.
    #[inline(always)]
    pub fn label(&self, schema: usize, args: &[u32]) -> u64 {
        let n = self.objects.len() as u64;
        let mut l = 0u64;
        for &a in args.iter().rev() {
            l = l * n + u64::from(a);
        }
        self.label_base[schema] + l
    }

    /// The schema and arguments of a label.
    pub fn decode(&self, label: u64) -> (usize, Vec<u32>) {
        let schema = self.label_base.partition_point(|&b| b <= label) - 1;
        let n = self.objects.len() as u64;
        let mut rest = label - self.label_base[schema];
        let args = (0..self.spec.schemas[schema].params.len())
            .map(|_| {
                let a = (rest % n) as u32;
                rest /= n;
                a
            })
            .collect();
        (schema, args)
    }
}

//! Parameters, their gradients and their initialization.
//!
//! A [`ParamStore`] owns every trainable matrix under a unique name; a [`ParamId`] is its
//! index, stable for the life of the store. [`Gradients`] holds one matrix per parameter,
//! shaped like it, so gradients from several micro-batches can be summed in a fixed order
//! with [`Gradients::add_assign`] and the sum is bit-identical however the micro-batches were
//! scheduled. [`Init`] draws initial weights from a [`SplitMix64`] seeded by `(seed, stream)`,
//! so a model's weights depend only on its seed and on which stream each layer uses.

use super::{Matrix, NnError};

/// Index of a parameter in its [`ParamStore`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParamId(u32);

impl ParamId {
    /// Position of the parameter in its store (0-based, in order of [`ParamStore::add`]).
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The id [`ParamStore::add`] gives the parameter at `index`.
    pub(crate) fn nth(index: usize) -> ParamId {
        ParamId(index as u32)
    }
}

/// Every trainable matrix, each under a unique name.
#[derive(Clone, Debug, Default)]
pub struct ParamStore {
    names: Vec<String>,
    values: Vec<Matrix>,
}

impl ParamStore {
    pub fn new() -> Self {
        Self::default()
    }

    /// Registers `value` under `name`; a name already in the store is refused.
    pub fn add(&mut self, name: impl Into<String>, value: Matrix) -> Result<ParamId, NnError> {
        let name = name.into();
        if self.get(&name).is_some() {
            return Err(NnError::DuplicateParam { name });
        }
        let id = ParamId(self.values.len() as u32);
        self.names.push(name);
        self.values.push(value);
        Ok(id)
    }

    /// The parameter's value. Panics if `id` is from another, larger store.
    pub fn value(&self, id: ParamId) -> &Matrix {
        &self.values[id.index()]
    }

    /// The parameter's value, for in-place updates. Panics if `id` is from another, larger store.
    pub fn value_mut(&mut self, id: ParamId) -> &mut Matrix {
        &mut self.values[id.index()]
    }

    /// Replaces a parameter's value by one of the same shape (e.g. from a checkpoint).
    pub fn set(&mut self, id: ParamId, value: Matrix) -> Result<(), NnError> {
        let current = self.value_mut(id);
        if current.shape() != value.shape() {
            return Err(NnError::Shape {
                op: "ParamStore::set",
                expected: format!("{:?}", current.shape()),
                found: format!("{:?}", value.shape()),
            });
        }
        *current = value;
        Ok(())
    }

    pub fn name(&self, id: ParamId) -> &str {
        &self.names[id.index()]
    }

    /// Number of parameters (matrices, not scalars).
    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    pub fn ids(&self) -> impl Iterator<Item = ParamId> {
        (0..self.values.len() as u32).map(ParamId)
    }

    pub fn get(&self, name: &str) -> Option<ParamId> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| ParamId(i as u32))
    }

    /// Number of scalars over all parameters.
    pub fn scalar_count(&self) -> usize {
        self.values.iter().map(|m| m.len()).sum()
    }

    /// Bytes held by the parameter matrices.
    pub fn bytes(&self) -> usize {
        self.scalar_count() * std::mem::size_of::<f32>()
    }
}

/// One gradient matrix per parameter of a store, shaped like the parameter.
///
/// Invariant: `values[i]` has the shape of parameter `i` of the store it was made for.
#[derive(Clone, Debug, PartialEq)]
pub struct Gradients {
    values: Vec<Matrix>,
}

impl Gradients {
    /// All-zero gradients for every parameter of `store`.
    pub fn zeros(store: &ParamStore) -> Self {
        let values = store
            .values
            .iter()
            .map(|m| Matrix::zeros(m.nrows(), m.ncols()))
            .collect();
        Self { values }
    }

    pub fn get(&self, id: ParamId) -> &Matrix {
        &self.values[id.index()]
    }

    pub fn get_mut(&mut self, id: ParamId) -> &mut Matrix {
        &mut self.values[id.index()]
    }

    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The gradients in parameter order.
    pub fn as_slice(&self) -> &[Matrix] {
        &self.values
    }

    /// `self += other`, parameter by parameter.
    ///
    /// Panics if the two were made for stores with different parameters (a programming error,
    /// like indexing out of bounds).
    pub fn add_assign(&mut self, other: &Gradients) {
        assert_eq!(
            self.values.len(),
            other.values.len(),
            "Gradients::add_assign: gradients of different stores"
        );
        for (a, b) in self.values.iter_mut().zip(&other.values) {
            assert_eq!(
                a.shape(),
                b.shape(),
                "Gradients::add_assign: gradients of different stores"
            );
            *a += b;
        }
    }

    /// `self *= c` (e.g. `1 / micro_batches` after accumulating).
    pub fn scale(&mut self, c: f32) {
        for m in &mut self.values {
            *m *= c;
        }
    }

    /// Euclidean norm of all gradients taken as one vector.
    ///
    /// Rationale: the squares are summed in f64, in parameter order, so the norm is
    /// deterministic and does not lose the small entries next to large ones.
    pub fn global_norm(&self) -> f32 {
        let squares: f64 = self
            .values
            .iter()
            .flat_map(|m| m.iter())
            .map(|&x| f64::from(x) * f64::from(x))
            .sum();
        squares.sqrt() as f32
    }

    /// Scales all gradients by `max_norm / norm` when their global norm exceeds `max_norm`;
    /// returns the norm before clipping. A non-finite norm leaves the gradients unchanged
    /// (the optimizer then refuses them).
    pub fn clip_global_norm(&mut self, max_norm: f32) -> f32 {
        let norm = self.global_norm();
        if norm.is_finite() && norm > max_norm {
            self.scale(max_norm / norm);
        }
        norm
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.values.iter().all(|m| m.iter().all(|x| x.is_finite()))
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny, fast, well-mixed 64-bit generator, enough
/// for weight initialization and tests.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// A generator for stream `stream` of `seed`: distinct streams give unrelated sequences.
    pub fn with_stream(seed: u64, stream: u64) -> Self {
        let mut base = Self::new(seed);
        let mixed = base.next_u64() ^ Self::new(stream ^ 0xA076_1D64_78BD_642F).next_u64();
        Self::new(mixed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`, from the top 24 bits.
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }
}

/// Weight initializers. Matrices are filled column by column, so a result depends only on
/// its shape and on the generator's state.
pub struct Init;

impl Init {
    /// Entries uniform in `[-bound, bound)`.
    pub fn uniform(rows: usize, cols: usize, bound: f32, rng: &mut SplitMix64) -> Matrix {
        Matrix::from_fn(rows, cols, |_, _| rng.uniform(-bound, bound))
    }

    /// He/Kaiming uniform for ReLU layers: bound `sqrt(6 / fan_in)`, so activations keep their
    /// variance through a ReLU.
    pub fn he_uniform(rows: usize, cols: usize, fan_in: usize, rng: &mut SplitMix64) -> Matrix {
        let bound = (6.0 / fan_in.max(1) as f32).sqrt();
        Self::uniform(rows, cols, bound, rng)
    }

    /// Weight of a linear layer `y = W x` with `W` of shape `(out, in)`: He uniform with
    /// `fan_in = in`, drawn from stream `stream` of `seed`.
    pub fn linear(out: usize, inp: usize, seed: u64, stream: u64) -> Matrix {
        Self::he_uniform(out, inp, inp, &mut SplitMix64::with_stream(seed, stream))
    }

    /// A bias of shape `(out, 1)`, zero.
    pub fn bias(out: usize) -> Matrix {
        Matrix::zeros(out, 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicate_names_are_refused() {
        let mut store = ParamStore::new();
        let a = store.add("a", Matrix::zeros(2, 2)).unwrap();
        assert_eq!(store.get("a"), Some(a));
        assert_eq!(
            store.add("a", Matrix::zeros(1, 1)),
            Err(NnError::DuplicateParam { name: "a".into() })
        );
        assert_eq!(store.len(), 1);
    }

    #[test]
    fn set_checks_the_shape() {
        let mut store = ParamStore::new();
        let a = store.add("a", Matrix::zeros(2, 3)).unwrap();
        assert!(matches!(
            store.set(a, Matrix::zeros(3, 2)),
            Err(NnError::Shape { .. })
        ));
        store.set(a, Matrix::from_element(2, 3, 1.0)).unwrap();
        assert_eq!(store.value(a)[(1, 2)], 1.0);
    }

    fn two_param_gradients(a: &[f32], b: &[f32]) -> Gradients {
        let mut store = ParamStore::new();
        store
            .add("a", Matrix::from_column_slice(a.len(), 1, a))
            .unwrap();
        store
            .add("b", Matrix::from_column_slice(1, b.len(), b))
            .unwrap();
        Gradients {
            values: store.values,
        }
    }

    #[test]
    fn clip_global_norm_exact_values() {
        let mut g = two_param_gradients(&[3.0], &[0.0, 4.0]);
        assert_eq!(g.global_norm(), 5.0);
        assert_eq!(g.clip_global_norm(10.0), 5.0);
        assert_eq!(g, two_param_gradients(&[3.0], &[0.0, 4.0]));
        assert_eq!(g.clip_global_norm(1.0), 5.0);
        assert_eq!(g.as_slice()[0][0], 0.6);
        assert_eq!(g.as_slice()[1][1], 0.8);
        assert!((g.global_norm() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn add_assign_and_scale() {
        let mut g = two_param_gradients(&[1.0, 2.0], &[3.0]);
        g.add_assign(&two_param_gradients(&[10.0, 20.0], &[30.0]));
        g.scale(0.5);
        assert_eq!(g, two_param_gradients(&[5.5, 11.0], &[16.5]));
    }

    #[test]
    fn init_is_deterministic_and_bounded() {
        let a = Init::linear(8, 6, 7, 1);
        assert_eq!(a, Init::linear(8, 6, 7, 1));
        assert_ne!(a, Init::linear(8, 6, 7, 2));
        assert_ne!(a, Init::linear(8, 6, 8, 1));
        let bound = (6.0f32 / 6.0).sqrt();
        assert!(a.iter().all(|x| x.abs() <= bound));
        assert_eq!(Init::bias(3), Matrix::zeros(3, 1));
    }
}

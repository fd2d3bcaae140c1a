//! The runtime side of the domain compiler.
//!
//! For every PDDL file in `domains/`, the generated crate holds a module with a [`DomainSpec`]
//! (tables of types, predicates, schemas, the storage chosen for each predicate and the feature
//! layout) and one specialized successor function per schema; the module implements
//! [`CompiledDomain`]. [`Instance`] is what a problem becomes for compiled code: objects,
//! per-type object lists, index tables over the static predicates and the packed state layout.
//! [`CompiledTask`] runs a compiled domain on an instance as a [`SearchTask`](crate::search::SearchTask).
//!
//! Invariant: generated code indexes predicates, schemas and type sets exactly as the checked
//! [`Domain`](gasp_compiler::Domain) does; [`Instance::new`] refuses a domain whose structural
//! fingerprint differs from the compiled one.

mod instance;
mod task;

pub use gasp_compiler::analysis::layout::{Column, Scope};
pub use instance::{Instance, InstantiateError};
pub use task::{CompiledTask, FluentView};

/// How a predicate's atoms live in a compiled state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Storage {
    /// Never changes: per-problem index tables, not in the state.
    Static,
    /// One bit per atom.
    Bits,
    /// An exactly-one invariant: the atoms that agree on the `fixed` argument positions hold
    /// exactly one true atom, stored as one small integer (which of them).
    Group { fixed: &'static [usize] },
}

#[derive(Debug)]
pub struct PredicateSpec {
    pub name: &'static str,
    /// Type-set index of each argument.
    pub args: &'static [usize],
    pub storage: Storage,
    /// For a group predicate whose effects all name constants at the fixed positions: those
    /// fixed tuples, the only groups that ever change. Every other group keeps its initial
    /// atom, and instances index those atoms by value ([`Instance::frozen`]).
    pub moving: Option<&'static [&'static [u32]]>,
}

#[derive(Debug)]
pub struct SchemaSpec {
    pub name: &'static str,
    /// Type-set index of each parameter.
    pub params: &'static [usize],
}

/// Everything the generator knows about a domain, as constants.
#[derive(Debug)]
pub struct DomainSpec {
    pub name: &'static str,
    /// [`gasp_compiler::analysis::fingerprint`] of the compiled file.
    pub fingerprint: u64,
    pub types: &'static [&'static str],
    /// The type sets (unions of types) that arguments and parameters range over.
    pub type_sets: &'static [&'static [usize]],
    pub predicates: &'static [PredicateSpec],
    pub schemas: &'static [SchemaSpec],
    /// Fluent atoms with constant arguments that preconditions test; instances precompute
    /// their tests ([`Instance::holds_constant`]).
    pub constant_atoms: &'static [(usize, &'static [u32])],
    /// Group fields with constant fixed arguments, `(predicate, fixed objects)`; instances
    /// precompute where they are ([`Instance::read_constant`]).
    pub constant_slots: &'static [(usize, &'static [u32])],
    pub layout: &'static [Column],
}

/// A domain compiled to Rust. Implemented by the generated modules.
pub trait CompiledDomain: 'static + Send + Sync {
    fn spec() -> &'static DomainSpec;

    /// Calls `emit(label, successor)` for every applicable ground action of `state`, with the
    /// successor written into `scratch`.
    fn successors<F: FnMut(u64, &[u64])>(
        inst: &Instance,
        state: &[u64],
        scratch: &mut [u64],
        emit: &mut F,
    );
}

/// Something to do with a compiled domain chosen at run time (the registry in the generated
/// crate dispatches on the fingerprint, then monomorphizes `visit` for that domain).
pub trait Visitor {
    type Output;
    fn visit<D: CompiledDomain>(self) -> Self::Output;
}

//! The domain compiler's code generator: a checked [`Domain`] becomes one Rust module with
//! its constant tables (`SPEC`: types, type sets, predicates with their storage, schemas, the
//! feature layout), one specialized successor function per schema (see [`join`]) and a unit
//! struct implementing `gasp_runtime::compiled::CompiledDomain`. Every index into `SPEC` the
//! code uses, and every domain constant, is a named `pub const` (see [`names`]).
//!
//! The output names runtime types but this crate does not depend on the runtime; it is
//! formatted with prettyplease and headed `// @generated`. Like prost-build, this is a plain
//! library: `generated/build.rs` calls [`compile_domain`] for every file in `domains/`, and
//! [`registry`] for the module that lists them.
//!
//! Storage: static predicates become per-problem index tables; a fluent predicate with an
//! exactly-one invariant ([`exactly_one_candidates`]) is packed as one integer per group, the
//! candidate with the most fixed positions chosen; every other fluent atom is one bit.

mod join;
mod names;
mod registry;

pub use registry::{module_name, registry, RegistryError};

use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;

use crate::analysis::fingerprint::fingerprint;
use crate::analysis::invariants::exactly_one_candidates;
use crate::analysis::layout::{columns, width, Scope};
use crate::semantic::{Domain, TypeId};
use names::Names;

#[derive(Clone, Debug, PartialEq, Eq)]
enum PredicateStorage {
    Static,
    Bits,
    Group(Vec<usize>),
}

/// The decisions the generated code is written against.
struct Plan<'d> {
    domain: &'d Domain,
    storage: Vec<PredicateStorage>,
    type_sets: Vec<Vec<TypeId>>,
    /// Fluent precondition atoms whose arguments are all constants.
    constant_atoms: Vec<(usize, Vec<u32>)>,
    /// Group fields whose fixed arguments are constants in some read or write: (predicate,
    /// the fixed positions' objects in argument order).
    constant_slots: Vec<(usize, Vec<u32>)>,
    /// Per predicate: for a group predicate whose effects all have constants at the fixed
    /// positions, those constant tuples (the only groups that change).
    moving: Vec<Option<Vec<Vec<u32>>>>,
    names: Names,
}

impl<'d> Plan<'d> {
    fn new(domain: &'d Domain) -> Plan<'d> {
        let statics = domain.static_predicates();
        let groups = exactly_one_candidates(domain);
        let storage: Vec<PredicateStorage> = (0..domain.predicates.len())
            .map(|p| {
                if statics[p] {
                    return PredicateStorage::Static;
                }
                match groups.iter().find(|m| m.predicate == p) {
                    Some(m) => PredicateStorage::Group(m.fixed.clone()),
                    None => PredicateStorage::Bits,
                }
            })
            .collect();
        let mut type_sets: Vec<Vec<TypeId>> = Vec::new();
        let sets = domain
            .predicates
            .iter()
            .flat_map(|p| p.params.iter())
            .chain(
                domain
                    .schemas
                    .iter()
                    .flat_map(|s| s.params.iter().map(|p| &p.types)),
            );
        for set in sets {
            if !type_sets.contains(set) {
                type_sets.push(set.clone());
            }
        }
        let mut constant_atoms = Vec::new();
        for schema in &domain.schemas {
            for lit in &schema.precondition {
                if let crate::semantic::Literal::Atom { atom, .. } = lit {
                    let args: Option<Vec<u32>> = atom
                        .args
                        .iter()
                        .map(|t| match *t {
                            crate::semantic::Term::Object(o) => Some(o as u32),
                            crate::semantic::Term::Param(_) => None,
                        })
                        .collect();
                    if let Some(args) =
                        args.filter(|_| storage[atom.predicate] != PredicateStorage::Static)
                    {
                        if !constant_atoms.contains(&(atom.predicate, args.clone())) {
                            constant_atoms.push((atom.predicate, args));
                        }
                    }
                }
            }
        }
        let mut constant_slots: Vec<(usize, Vec<u32>)> = Vec::new();
        for schema in &domain.schemas {
            let atoms = schema
                .precondition
                .iter()
                .filter_map(|l| match l {
                    crate::semantic::Literal::Atom {
                        atom,
                        positive: true,
                    } => Some(atom),
                    _ => None,
                })
                .chain(&schema.add);
            for atom in atoms {
                if let Some(key) = slot_key(&storage, atom) {
                    if !constant_slots.contains(&key) {
                        constant_slots.push(key);
                    }
                }
            }
        }
        let moving: Vec<Option<Vec<Vec<u32>>>> = (0..domain.predicates.len())
            .map(|p| {
                let PredicateStorage::Group(fixed) = &storage[p] else {
                    return None;
                };
                let mut tuples: Vec<Vec<u32>> = Vec::new();
                for schema in &domain.schemas {
                    for atom in schema
                        .add
                        .iter()
                        .chain(&schema.delete)
                        .filter(|a| a.predicate == p)
                    {
                        let tuple = fixed
                            .iter()
                            .map(|&f| match atom.args[f] {
                                crate::semantic::Term::Object(o) => Some(o as u32),
                                crate::semantic::Term::Param(_) => None,
                            })
                            .collect::<Option<Vec<u32>>>()?;
                        if !tuples.contains(&tuple) {
                            tuples.push(tuple);
                        }
                    }
                }
                Some(tuples)
            })
            .collect();
        for (p, tuples) in moving.iter().enumerate() {
            for t in tuples.iter().flatten() {
                if !constant_slots.contains(&(p, t.clone())) {
                    constant_slots.push((p, t.clone()));
                }
            }
        }
        let names = Names::new(domain, &type_sets, &constant_slots, &constant_atoms);
        Plan {
            domain,
            storage,
            type_sets,
            constant_atoms,
            constant_slots,
            moving,
            names,
        }
    }

    /// The constant group field of `predicate` with fixed objects `objects`.
    fn slot_of(&self, predicate: usize, objects: &[u32]) -> &Ident {
        let k = self
            .constant_slots
            .iter()
            .position(|(p, o)| *p == predicate && o == objects)
            .expect("moving tuples have constant slots");
        &self.names.groups[k]
    }

    /// The constant group field `atom` reads or writes, if its fixed arguments are constants.
    fn constant_slot(&self, atom: &crate::semantic::Atom) -> Option<&Ident> {
        let key = slot_key(&self.storage, atom)?;
        let k = self.constant_slots.iter().position(|k| *k == key)?;
        Some(&self.names.groups[k])
    }

    /// `atom` as one of `constant_atoms`, if it is one.
    fn constant_atom(&self, atom: &crate::semantic::Atom) -> Option<&Ident> {
        let k = self.constant_atoms.iter().position(|(p, args)| {
            *p == atom.predicate
                && args.len() == atom.args.len()
                && args
                    .iter()
                    .zip(&atom.args)
                    .all(|(&a, t)| *t == crate::semantic::Term::Object(a as usize))
        })?;
        Some(&self.names.atoms[k])
    }

    fn type_set(&self, set: &[TypeId]) -> &Ident {
        let k = self
            .type_sets
            .iter()
            .position(|s| s == set)
            .expect("every argument's type set is collected");
        &self.names.type_sets[k]
    }

    /// The fixed positions of a group predicate `p`; none for others.
    fn fixed(&self, p: usize) -> &[usize] {
        match &self.storage[p] {
            PredicateStorage::Group(fixed) => fixed,
            _ => &[],
        }
    }

    fn predicate(&self, p: usize) -> &Ident {
        &self.names.predicates[p]
    }

    fn object(&self, o: u32) -> &Ident {
        &self.names.objects[o as usize]
    }
}

/// `(predicate, fixed objects)` of a group atom whose fixed arguments are all constants.
fn slot_key(
    storage: &[PredicateStorage],
    atom: &crate::semantic::Atom,
) -> Option<(usize, Vec<u32>)> {
    let PredicateStorage::Group(fixed) = &storage[atom.predicate] else {
        return None;
    };
    let objects = fixed
        .iter()
        .map(|&f| match atom.args[f] {
            crate::semantic::Term::Object(o) => Some(o as u32),
            crate::semantic::Term::Param(_) => None,
        })
        .collect::<Option<Vec<u32>>>()?;
    Some((atom.predicate, objects))
}

/// The Rust type name of a compiled domain: its PDDL name in CamelCase.
pub fn type_name(domain: &Domain) -> String {
    let mut out = String::new();
    let mut upper = true;
    for c in domain.name.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(if upper { c.to_ascii_uppercase() } else { c });
            upper = false;
        } else {
            upper = true;
        }
    }
    if out.starts_with(|c: char| c.is_ascii_digit()) || out.is_empty() {
        out.insert(0, 'D');
    }
    out
}

/// Most parameters, literals and effect atoms one schema may have for [`compile_domain`]:
/// the generated expressions nest that deep, and syn and prettyplease recurse over them
/// (10,000 need about 100 MiB of stack).
pub const MAX_SCHEMA_ITEMS: usize = 10_000;

/// The first schema of `domain` too large for [`compile_domain`], with its item count.
pub fn too_large(domain: &Domain) -> Option<(&str, usize)> {
    domain
        .schemas
        .iter()
        .map(|s| {
            let items = s.params.len() + s.precondition.len() + s.add.len() + s.delete.len();
            (s.name.as_str(), items)
        })
        .find(|&(_, items)| items > MAX_SCHEMA_ITEMS)
}

/// The module of `domain` as formatted Rust source. `origin` names the input file in the
/// `@generated` header (e.g. `domains/droneworld_scan.pddl`). Its schemas must be within
/// [`MAX_SCHEMA_ITEMS`] (see [`too_large`]).
pub fn compile_domain(domain: &Domain, origin: &str) -> String {
    let plan = Plan::new(domain);
    let tokens = module(&plan);
    let file: syn::File = syn::parse2(tokens).expect("the generator emits valid Rust");
    format!(
        "// @generated by gasp-compiler from {origin}; do not edit\n// Domain `{}`: see the domain compiler (gasp_compiler::codegen).\n\n{}",
        domain.name,
        prettyplease::unparse(&file)
    )
}

/// The `pub const` of every index `plan`'s code uses (see [`names`]), each documented with
/// what it names.
fn index_constants(plan: &Plan<'_>) -> TokenStream {
    let domain = plan.domain;
    let names = &plan.names;
    let n = proc_macro2::Literal::usize_unsuffixed;
    let atom = |p: usize, positions: &[usize], objects: &[u32]| {
        let mut args = vec!["_"; domain.predicates[p].arity()];
        for (&pos, &o) in positions.iter().zip(objects) {
            args[pos] = domain.constants[o as usize].name.as_str();
        }
        std::iter::once(domain.predicates[p].name.as_str())
            .chain(args)
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mut out = TokenStream::new();
    let mut table = |idents: &[Ident], docs: Vec<String>| {
        for (i, (ident, doc)) in idents.iter().zip(docs).enumerate() {
            let i = n(i);
            out.extend(quote!(#[doc = #doc] pub const #ident: usize = #i;));
        }
    };
    table(
        &names.predicates,
        domain
            .predicates
            .iter()
            .map(|p| format!(" Predicate `{}`: its index in `SPEC.predicates`.", p.name))
            .collect(),
    );
    table(
        &names.schemas,
        domain
            .schemas
            .iter()
            .map(|s| format!(" Schema `{}`: its index in `SPEC.schemas`.", s.name))
            .collect(),
    );
    table(
        &names.type_sets,
        plan.type_sets
            .iter()
            .map(|s| {
                format!(
                    " Type set {}: its index in `SPEC.type_sets`.",
                    domain.type_name(s)
                )
            })
            .collect(),
    );
    table(
        &names.groups,
        plan.constant_slots
            .iter()
            .map(|(p, objects)| {
                format!(
                    " The group `({})` (one packed field): its index in `SPEC.constant_slots`.",
                    atom(*p, plan.fixed(*p), objects)
                )
            })
            .collect(),
    );
    table(
        &names.atoms,
        plan.constant_atoms
            .iter()
            .map(|(p, objects)| {
                format!(
                    " Atom `({})`: its index in `SPEC.constant_atoms`.",
                    atom(*p, &(0..objects.len()).collect::<Vec<_>>(), objects)
                )
            })
            .collect(),
    );
    for (o, (ident, c)) in names.objects.iter().zip(&domain.constants).enumerate() {
        let o = proc_macro2::Literal::u32_unsuffixed(o as u32);
        let doc = format!(" Constant `{}`: its object id.", c.name);
        out.extend(quote!(#[doc = #doc] pub const #ident: u32 = #o;));
    }
    out
}

fn module(plan: &Plan<'_>) -> TokenStream {
    let domain = plan.domain;
    let name = &domain.name;
    let fp = fingerprint(domain);
    let types = domain.types.iter().map(|t| &t.name);
    let n = proc_macro2::Literal::usize_unsuffixed;
    let objects = |objects: &[u32]| {
        let objects = objects.iter().map(|&o| plan.object(o));
        quote!(&[#(#objects),*])
    };
    let type_sets = plan.type_sets.iter().map(|s| {
        let s = s.iter().map(|&t| n(t));
        quote!(&[#(#s),*])
    });
    let predicates = domain.predicates.iter().zip(&plan.storage).enumerate().map(|(p_index, (p, storage))| {
            let pname = &p.name;
            let args = p.params.iter().map(|s| plan.type_set(s));
            let storage = match storage {
                PredicateStorage::Static => quote!(Storage::Static),
                PredicateStorage::Bits => quote!(Storage::Bits),
                PredicateStorage::Group(fixed) => {
                    let fixed = fixed.iter().map(|&f| n(f));
                    quote!(Storage::Group { fixed: &[#(#fixed),*] })
                }
            };
            let moving = match &plan.moving[p_index] {
                None => quote!(None),
                Some(tuples) => {
                    let tuples = tuples.iter().map(|t| objects(t));
                    quote!(Some(&[#(#tuples),*]))
                }
            };
            quote!(PredicateSpec { name: #pname, args: &[#(#args),*], storage: #storage, moving: #moving })
        });
    let schemas = domain.schemas.iter().map(|s| {
        let sname = &s.name;
        let params = s.params.iter().map(|p| plan.type_set(&p.types));
        quote!(SchemaSpec { name: #sname, params: &[#(#params),*] })
    });
    let constant_atoms = plan.constant_atoms.iter().map(|(p, args)| {
        let (p, args) = (plan.predicate(*p), objects(args));
        quote!((#p, #args))
    });
    let constant_slots = plan.constant_slots.iter().map(|(p, fixed)| {
        let (p, fixed) = (plan.predicate(*p), objects(fixed));
        quote!((#p, #fixed))
    });
    let constants = index_constants(plan);
    let cols = columns(domain, &domain.static_predicates());
    let (global_width, node_width, edge_width) = (
        width(&cols, Scope::Global),
        width(&cols, Scope::Node),
        width(&cols, Scope::Edge),
    );
    let layout = cols.into_iter().map(|c| {
        let scope = match c.scope {
            Scope::Global => quote!(Scope::Global),
            Scope::Node => quote!(Scope::Node),
            Scope::Edge => quote!(Scope::Edge),
        };
        let (p, goal, source, target) = (plan.predicate(c.predicate), c.goal, n(c.source), n(c.target));
        quote!(Column { predicate: #p, scope: #scope, goal: #goal, source: #source, target: #target })
    });
    let functions: Vec<TokenStream> = (0..domain.schemas.len())
        .map(|i| join::SchemaCode::new(plan, i).function())
        .collect();
    let calls = domain.schemas.iter().map(|s| {
        let f = join::successor_fn_name(s);
        quote!(#f(inst, state, scratch, emit);)
    });
    let ty = Ident::new(&type_name(domain), Span::call_site());
    let doc = format!(" The compiled domain `{name}`.");
    quote! {
        #[allow(unused_imports)]
        use gasp_runtime::compiled::{Column, CompiledDomain, DomainSpec, Instance, PredicateSpec, SchemaSpec, Scope, Storage};
        #[allow(unused_imports)]
        use gasp_runtime::state::bitset;

        #constants

        /// Types, predicates (with how their atoms are stored), schemas and the feature layout.
        pub static SPEC: DomainSpec = DomainSpec {
            name: #name,
            fingerprint: #fp,
            types: &[#(#types),*],
            type_sets: &[#(#type_sets),*],
            predicates: &[#(#predicates),*],
            schemas: &[#(#schemas),*],
            constant_atoms: &[#(#constant_atoms),*],
            constant_slots: &[#(#constant_slots),*],
            layout: &[#(#layout),*],
        };

        /// Global feature columns (nullary predicates; state, then goal).
        pub const GLOBAL_WIDTH: usize = #global_width;
        /// Node feature columns (unary predicates).
        pub const NODE_WIDTH: usize = #node_width;
        /// Edge types (binary predicates; each argument pair of higher arities).
        pub const EDGE_WIDTH: usize = #edge_width;

        #[doc = #doc]
        pub struct #ty;

        impl CompiledDomain for #ty {
            fn spec() -> &'static DomainSpec {
                &SPEC
            }

            fn successors<F: FnMut(u64, &[u64])>(inst: &Instance, state: &[u64], scratch: &mut [u64], emit: &mut F) {
                #(#calls)*
            }
        }

        #(#functions)*
    }
}

#[cfg(test)]
mod tests {
    use super::{compile_domain, module_name, registry, RegistryError};
    use crate::{load_domain, Domain, Source};

    fn load(file: &str) -> Domain {
        let path = format!("{}/../domains/{file}", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).unwrap();
        load_domain(&Source::new(path, text)).unwrap()
    }

    fn compiled(file: &str) -> String {
        compile_domain(&load(file), &format!("domains/{file}"))
    }

    #[test]
    fn registry_of_two_domains() {
        let (gripper, logistics) = (load("gripper.pddl"), load("logistics.pddl"));
        let source = registry(&[
            ("domains/gripper.pddl", &gripper),
            ("domains/logistics.pddl", &logistics),
        ])
        .unwrap();
        syn::parse_file(&source).expect("generated code parses");
        insta::assert_snapshot!(source);
    }

    #[test]
    fn registry_rejects_a_shared_domain_or_module_name() {
        let gripper = load("gripper.pddl");
        assert_eq!(
            registry(&[("a/gripper.pddl", &gripper), ("b/g.pddl", &gripper)]),
            Err(RegistryError::SameDomain {
                first: "a/gripper.pddl".into(),
                second: "b/g.pddl".into(),
                name: gripper.name.clone(),
            })
        );
        let logistics = load("logistics.pddl");
        assert_eq!(
            registry(&[("a/x-y.pddl", &gripper), ("b/x_y.pddl", &logistics)]),
            Err(RegistryError::SameModule {
                first: "a/x-y.pddl".into(),
                second: "b/x_y.pddl".into(),
                module: "x_y".into(),
            })
        );
    }

    #[test]
    fn module_names_are_identifiers() {
        assert_eq!(module_name("domains/Drone-World.pddl"), "drone_world");
        assert_eq!(module_name("domains/8puzzle.pddl"), "d_8puzzle");
        assert_eq!(module_name("domains/type.pddl"), "d_type");
    }

    #[test]
    fn generated_code_of_every_domain() {
        let mut files: Vec<String> =
            std::fs::read_dir(format!("{}/../domains", env!("CARGO_MANIFEST_DIR")))
                .unwrap()
                .map(|e| e.unwrap().file_name().into_string().unwrap())
                .filter(|f| f.ends_with(".pddl"))
                .collect();
        files.sort();
        assert!(files.len() >= 6, "{files:?}");
        for file in files {
            let source = compiled(&file);
            syn::parse_file(&source).expect("generated code parses");
            insta::assert_snapshot!(file.trim_end_matches(".pddl"), source);
        }
    }
}

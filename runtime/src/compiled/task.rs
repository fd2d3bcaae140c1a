//! A compiled domain on an instance, as a [`SearchTask`]; and the view that lets the grounded
//! task's heuristics evaluate compiled states.

use std::marker::PhantomData;

use gasp_compiler::{Atom, Term};

use super::{CompiledDomain, Instance, Storage};
use crate::heuristics::Heuristic;
use crate::search::SearchTask;
use crate::state::bitset;
use crate::task::{ActionId, Task};

pub struct CompiledTask<D: CompiledDomain> {
    pub instance: Instance,
    domain: PhantomData<D>,
}

impl<D: CompiledDomain> CompiledTask<D> {
    pub fn new(instance: Instance) -> CompiledTask<D> {
        CompiledTask {
            instance,
            domain: PhantomData,
        }
    }

    /// `(schema arg ...)` as in IPC plan files.
    pub fn action_text(&self, label: u64) -> String {
        let (schema, args) = self.instance.decode(label);
        let mut s = format!("({}", self.instance.spec.schemas[schema].name);
        for a in args {
            s.push(' ');
            s.push_str(&self.instance.objects[a as usize]);
        }
        s.push(')');
        s
    }
}

impl<D: CompiledDomain> SearchTask for CompiledTask<D> {
    type Action = u64;

    fn state_len(&self) -> usize {
        self.instance.state_words()
    }

    fn state_bits(&self) -> usize {
        self.instance.state_bits()
    }

    fn initial_state(&self) -> Vec<u64> {
        self.instance.initial_state().to_vec()
    }

    fn is_goal(&self, state: &[u64]) -> bool {
        self.instance.is_goal(state)
    }

    fn applicable(&self, state: &[u64], out: &mut Vec<u64>) {
        let mut scratch = vec![0; state.len()];
        D::successors(&self.instance, state, &mut scratch, &mut |label, _| {
            out.push(label)
        });
    }

    /// Applies the effects of the decoded schema (deletes, then adds).
    fn apply(&self, state: &[u64], label: u64, out: &mut [u64]) {
        let inst = &self.instance;
        let (schema, args) = inst.decode(label);
        out.copy_from_slice(state);
        let mut buf: Vec<u32> = Vec::new();
        let ground = |a: &Atom, buf: &mut Vec<u32>| {
            buf.clear();
            buf.extend(a.args.iter().map(|t| match *t {
                Term::Param(i) => args[i],
                Term::Object(o) => o as u32,
            }));
        };
        let (add, delete) = &inst.schemas[schema];
        for d in delete {
            if inst.spec.predicates[d.predicate].storage == Storage::Bits {
                ground(d, &mut buf);
                if let Some(b) = inst.bit(d.predicate, &buf) {
                    bitset::clear(out, b);
                }
            }
        }
        for a in add {
            ground(a, &mut buf);
            match inst.spec.predicates[a.predicate].storage {
                Storage::Bits => bitset::set(out, inst.bit(a.predicate, &buf).expect("typed atom")),
                Storage::Group { .. } => inst.write(out, a.predicate, &buf),
                Storage::Static => unreachable!("no schema adds a static atom"),
            }
        }
    }

    #[inline]
    fn for_each_successor<F: FnMut(u64, &[u64])>(
        &self,
        state: &[u64],
        scratch: &mut [u64],
        mut f: F,
    ) {
        D::successors(&self.instance, state, scratch, &mut f);
    }
}

/// Evaluates compiled states with a heuristic of the grounded task: each state is unpacked
/// into the task's fluent bitset, and preferred ground actions are mapped to labels.
pub struct FluentView<H> {
    inner: H,
    /// Per task fluent: (word, mask, value) in the compiled state.
    fluents: Vec<(usize, u64, u64)>,
    labels: Vec<u64>,
    bits: Vec<u64>,
    preferred: Vec<ActionId>,
}

impl<H: Heuristic<ActionId>> FluentView<H> {
    pub fn new(inner: H, task: &Task, inst: &Instance) -> FluentView<H> {
        let fluents = task
            .fluents
            .iter()
            .map(|atom| {
                let args: Vec<u32> = atom.args.iter().map(|&a| a as u32).collect();
                inst.atom_test(atom.predicate, &args)
                    .expect("fluent atoms of the task are typed")
            })
            .collect();
        let labels = (0..task.actions.len())
            .map(|a| {
                let args: Vec<u32> = task.actions.args.row(a).to_vec();
                inst.label(task.actions.schema[a] as usize, &args)
            })
            .collect();
        FluentView {
            inner,
            fluents,
            labels,
            bits: vec![0; task.state_words()],
            preferred: Vec::new(),
        }
    }
}

impl<H: Heuristic<ActionId>> Heuristic<u64> for FluentView<H> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn reached(&mut self, id: crate::state::StateId, parent: Option<crate::state::StateId>) {
        self.inner.reached(id, parent);
    }

    fn evaluate(&mut self, state: &[u64], preferred: Option<&mut Vec<u64>>) -> Option<u32> {
        self.bits.fill(0);
        for (f, &(w, mask, value)) in self.fluents.iter().enumerate() {
            if state[w] & mask == value {
                bitset::set(&mut self.bits, f as u32);
            }
        }
        match preferred {
            None => self.inner.evaluate(&self.bits, None),
            Some(out) => {
                self.preferred.clear();
                let h = self.inner.evaluate(&self.bits, Some(&mut self.preferred));
                out.extend(self.preferred.iter().map(|&a| self.labels[a as usize]));
                h
            }
        }
    }
}

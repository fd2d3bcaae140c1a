//! The problem sources of training and evaluation ([`ProblemSource`]): the generators of the
//! built-in domains, and a folder of PDDL problems ordered by size.
//!
//! Rationale: a folder's "size" is a problem's rank by object count (then name), so the size
//! curriculum walks an IPC training set from its smallest problem up.

use std::path::{Path, PathBuf};

use gasp_compiler::{Domain, Problem, Source};
use gasp_runtime::budget::Budget;
use gasp_runtime::nn::SplitMix64;
use gasp_runtime::rl::train::EVALUATION_SEEDS;
use gasp_runtime::rl::ProblemSource;

use crate::error::Error;
use crate::generators::blocksworld::{self, BlocksworldConfig};
use crate::generators::droneworld::{self, DroneDomain, DroneworldConfig};

/// Problems drawn by a generator, `size` its grid's side or its blocks.
pub struct Generated {
    domain: Domain,
    kind: Kind,
}

enum Kind {
    Drones {
        domain: DroneDomain,
        obstacles: f64,
        /// The number of targets is drawn uniformly from `targets.0..=targets.1`.
        targets: (usize, usize),
    },
    Blocks,
}

impl Generated {
    /// droneworld problems of `domain` (parsed) with `obstacles` and a number of targets in
    /// `targets` (inclusive; `(0, 0)` for droneworld_simple).
    pub fn drones(
        domain: Domain,
        which: DroneDomain,
        obstacles: f64,
        targets: (usize, usize),
    ) -> Result<Generated, Error> {
        if targets.0 > targets.1 {
            return Err(Error::Usage(format!(
                "the target range {}..{} is inverted",
                targets.0, targets.1
            )));
        }
        if which == DroneDomain::Simple && targets != (0, 0) {
            return Err(Error::Usage("droneworld_simple has no targets".into()));
        }
        Ok(Generated {
            domain,
            kind: Kind::Drones {
                domain: which,
                obstacles,
                targets,
            },
        })
    }

    /// Random-towers blocksworld problems of `domain` (parsed).
    pub fn blocks(domain: Domain) -> Generated {
        Generated {
            domain,
            kind: Kind::Blocks,
        }
    }

    pub fn domain(&self) -> &Domain {
        &self.domain
    }
}

impl ProblemSource for Generated {
    type Error = Error;

    fn problem(&self, size: usize, seed: u64) -> Result<Problem, Error> {
        let (name, pddl) = match self.kind {
            Kind::Drones {
                domain,
                obstacles,
                targets,
            } => {
                let span = (targets.1 - targets.0 + 1) as u64;
                let drawn = SplitMix64::with_stream(seed, 0x7a67).next_u64() % span;
                let p = droneworld::generate(&DroneworldConfig {
                    domain,
                    width: size,
                    height: size,
                    obstacles,
                    targets: targets.0 + drawn as usize,
                    seed,
                })?;
                (p.name, p.pddl)
            }
            Kind::Blocks => {
                let p = blocksworld::generate(&BlocksworldConfig { blocks: size, seed })?;
                (p.name, p.pddl)
            }
        };
        let source = Source::new(format!("{name}.pddl"), pddl);
        Ok(gasp_compiler::load_problem(&self.domain, &source)?)
    }

    fn max_size(&self) -> Option<usize> {
        match self.kind {
            Kind::Drones { .. } => Some((droneworld::MAX_CELLS as f64).sqrt() as usize),
            Kind::Blocks => Some(blocksworld::MAX_BLOCKS),
        }
    }
}

/// The problems of a folder, smallest first (by objects, then path). Every
/// [`HELD_OUT_EVERY`]-th of them is held out of training for its evaluations; size `k` is the
/// `k`-th (from 1) of the others, whatever the seed.
///
/// Rationale: an evaluation on the problems training plays says how well the policy fits
/// them, not how it generalizes, which is what picking the best model needs. The held-out
/// problems are spread over the folder's sizes, so an evaluation at size `k` plays those
/// nearest the `k`-th training problem (a seed from [`EVALUATION_SEEDS`] on picks the
/// first, the second nearest, ...); a folder of fewer than [`HELD_OUT_EVERY`] problems holds
/// none out and is evaluated on its training problems.
pub struct Folder {
    /// The folder's problems and their files, in size order.
    problems: Vec<(PathBuf, Problem)>,
    /// The positions in `problems` of the training problems and of the held-out ones.
    train: Vec<usize>,
    held: Vec<usize>,
}

/// One problem in this many of a folder is held out of training ([`Folder`]).
pub const HELD_OUT_EVERY: usize = 5;

impl Folder {
    /// The problem files of `dir`: every `*.pddl` file but `domain.pddl`, refused if none.
    pub fn files_of(dir: &Path) -> Result<Vec<PathBuf>, Error> {
        let io = |source| Error::Io {
            path: dir.into(),
            source,
        };
        let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(io)?
            .map(|e| e.map(|e| e.path()).map_err(io))
            .collect::<Result<_, _>>()?;
        paths.retain(|p| {
            p.extension().is_some_and(|e| e == "pddl")
                && p.file_name().is_some_and(|n| n != "domain.pddl")
        });
        if paths.is_empty() {
            return Err(Error::Usage(format!(
                "{} holds no problem files (*.pddl)",
                dir.display()
            )));
        }
        Ok(paths)
    }

    /// Whether the problem at position `i` (in size order) of a folder of `n` is held out.
    pub fn held_out(i: usize, n: usize) -> bool {
        n >= HELD_OUT_EVERY && i % HELD_OUT_EVERY == HELD_OUT_EVERY - 1
    }

    /// How many of a folder of `n` problems are trained on and how many held out.
    pub fn split(n: usize) -> (usize, usize) {
        let held = (0..n).filter(|&i| Folder::held_out(i, n)).count();
        (n - held, held)
    }

    /// Reads every problem file of `dir` ([`Folder::files_of`]) as a problem of `domain`.
    pub fn read(dir: &Path, domain: &Domain, budget: &Budget) -> Result<Folder, Error> {
        let mut problems = Folder::files_of(dir)?
            .into_iter()
            .map(|p| {
                let problem = crate::files::load_problem(domain, &p, budget)?;
                Ok((p, problem))
            })
            .collect::<Result<Vec<_>, Error>>()?;
        problems.sort_by(|(pa, a), (pb, b)| (a.objects.len(), pa).cmp(&(b.objects.len(), pb)));
        let n = problems.len();
        let (held, train) = (0..n).partition(|&i| Folder::held_out(i, n));
        Ok(Folder {
            problems,
            train,
            held,
        })
    }

    /// The training files, in size order.
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        self.train.iter().map(|&i| self.problems[i].0.as_path())
    }

    /// The held-out files, in size order.
    pub fn held_out_files(&self) -> impl Iterator<Item = &Path> {
        self.held.iter().map(|&i| self.problems[i].0.as_path())
    }
}

impl ProblemSource for Folder {
    type Error = Error;

    fn problem(&self, size: usize, seed: u64) -> Result<Problem, Error> {
        let Some(&at) = size.checked_sub(1).and_then(|k| self.train.get(k)) else {
            return Err(Error::Usage(format!(
                "size {size} is beyond the folder's {} training problems",
                self.train.len()
            )));
        };
        if seed < EVALUATION_SEEDS || self.held.is_empty() {
            return Ok(self.problems[at].1.clone());
        }
        let mut held = self.held.clone();
        held.sort_by_key(|&i| (i.abs_diff(at), i));
        let k = ((seed - EVALUATION_SEEDS) % held.len() as u64) as usize;
        Ok(self.problems[held[k]].1.clone())
    }

    fn max_size(&self) -> Option<usize> {
        Some(self.train.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin;

    #[test]
    fn generated_problems_are_deterministic_and_draw_their_targets() {
        let domain = builtin::domain(DroneDomain::Scan).unwrap();
        let source = Generated::drones(domain, DroneDomain::Scan, 0.1, (1, 3)).unwrap();
        let a = source.problem(6, 11).unwrap();
        let b = source.problem(6, 11).unwrap();
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        let targets = |p: &Problem| p.goal.len() - 1;
        let counts: std::collections::BTreeSet<usize> = (0..30)
            .map(|s| targets(&source.problem(5, s).unwrap()))
            .collect();
        assert_eq!(counts.into_iter().collect::<Vec<_>>(), vec![1, 2, 3]);
        let seven = source.problem(7, 1).unwrap();
        let cells_drone_headings = 7 * 7 + 1 + 4;
        assert_eq!(seven.objects.len(), cells_drone_headings + targets(&seven));
    }

    #[test]
    fn blocks_and_bad_target_ranges() {
        let domain = gasp_compiler::load_domain(&Source::new(
            "blocksworld.pddl",
            include_str!("../domains/blocksworld.pddl"),
        ))
        .unwrap();
        let source = Generated::blocks(domain);
        assert_eq!(source.problem(9, 2).unwrap().objects.len(), 9);
        assert!(source.problem(1, 2).is_err());
        let scan = builtin::domain(DroneDomain::Scan).unwrap();
        assert!(Generated::drones(scan, DroneDomain::Scan, 0.1, (3, 1)).is_err());
        let simple = builtin::domain(DroneDomain::Simple).unwrap();
        assert!(Generated::drones(simple, DroneDomain::Simple, 0.1, (1, 1)).is_err());
    }

    /// A folder of blocksworld problems, each file `name` of `blocks` blocks, and the domain.
    fn blocks_folder(files: &[(String, usize)]) -> (tempfile::TempDir, Domain) {
        let dir = tempfile::TempDir::new().unwrap();
        let domain = gasp_compiler::load_domain(&Source::new(
            "blocksworld.pddl",
            include_str!("../domains/blocksworld.pddl"),
        ))
        .unwrap();
        for (name, blocks) in files {
            let blocks = *blocks;
            let p = blocksworld::generate(&BlocksworldConfig { blocks, seed: 1 }).unwrap();
            std::fs::write(dir.path().join(name), p.pddl).unwrap();
        }
        (dir, domain)
    }

    /// Of twelve problems (3 to 14 blocks) the 5th and the 10th smallest are held out: the
    /// ten others are sizes 1 to 10, and an evaluation at a size plays the held-out problems
    /// nearest it first.
    #[test]
    fn every_fifth_problem_of_a_folder_is_held_out_for_evaluations() {
        let names: Vec<(String, usize)> = (3..15).map(|b| (format!("p{b:02}.pddl"), b)).collect();
        let (dir, domain) = blocks_folder(&names);
        let folder = Folder::read(dir.path(), &domain, &Budget::UNLIMITED).unwrap();
        let names = |files: Vec<&Path>| -> Vec<String> {
            files
                .iter()
                .map(|p| p.file_stem().unwrap().to_str().unwrap().to_string())
                .collect()
        };
        assert_eq!(names(folder.held_out_files().collect()), ["p07", "p12"]);
        assert_eq!(folder.files().count(), 10);
        assert_eq!(folder.max_size(), Some(10));
        assert_eq!(Folder::split(12), (10, 2));
        assert_eq!(Folder::split(4), (4, 0));
        let blocks = |size: usize, seed: u64| folder.problem(size, seed).unwrap().objects.len();
        let trained: Vec<usize> = (1..=10).map(|s| blocks(s, 0)).collect();
        assert_eq!(trained, [3, 4, 5, 6, 8, 9, 10, 11, 13, 14]);
        let evaluated = |size: usize| -> Vec<usize> {
            (0..3).map(|k| blocks(size, EVALUATION_SEEDS + k)).collect()
        };
        assert_eq!(evaluated(1), [7, 12, 7]);
        assert_eq!(evaluated(8), [12, 7, 12]);
    }

    #[test]
    fn a_folder_is_ordered_by_objects_and_its_sizes_are_ranks() {
        let names = [("a.pddl", 6), ("b.pddl", 3), ("c.pddl", 4)].map(|(n, b)| (n.to_string(), b));
        let (dir, domain) = blocks_folder(&names);
        std::fs::write(dir.path().join("domain.pddl"), "not read").unwrap();
        std::fs::write(dir.path().join("notes.txt"), "not read").unwrap();
        let folder = Folder::read(dir.path(), &domain, &Budget::UNLIMITED).unwrap();
        let names: Vec<_> = folder
            .files()
            .map(|p| p.file_name().unwrap().to_str().unwrap().to_string())
            .collect();
        assert_eq!(names, ["b.pddl", "c.pddl", "a.pddl"]);
        assert_eq!(folder.problem(1, 0).unwrap().objects.len(), 3);
        assert_eq!(folder.problem(3, 9).unwrap().objects.len(), 6);
        assert_eq!(
            folder.problem(3, EVALUATION_SEEDS).unwrap().objects.len(),
            6,
            "fewer than five problems: evaluated on the training ones"
        );
        assert!(folder.problem(0, 0).is_err() && folder.problem(4, 0).is_err());
        assert_eq!(folder.max_size(), Some(3));
        let empty = tempfile::TempDir::new().unwrap();
        assert!(matches!(
            Folder::read(empty.path(), &domain, &Budget::UNLIMITED),
            Err(Error::Usage(m)) if m.ends_with("holds no problem files (*.pddl)")
        ));
        std::fs::write(dir.path().join("d.pddl"), "(define (problem").unwrap();
        assert!(matches!(
            Folder::read(dir.path(), &domain, &Budget::UNLIMITED),
            Err(Error::Front(_))
        ));
    }
}

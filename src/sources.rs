//! The problem sources of training and evaluation ([`ProblemSource`]): the generators of the
//! built-in domains, and a folder of PDDL problems ordered by size.
//!
//! Rationale: a folder's "size" is a problem's rank by object count (then name), so the size
//! curriculum walks an IPC training set from its smallest problem up.

use std::path::{Path, PathBuf};

use gasp_compiler::{Domain, Problem, Source};
use gasp_runtime::budget::Budget;
use gasp_runtime::nn::SplitMix64;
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

/// The problems of a folder, smallest first; size `k` is the `k`-th (from 1), whatever the
/// seed.
pub struct Folder {
    problems: Vec<(PathBuf, Problem)>,
}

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
        Ok(Folder { problems })
    }

    /// The files, in size order.
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        self.problems.iter().map(|(p, _)| p.as_path())
    }
}

impl ProblemSource for Folder {
    type Error = Error;

    fn problem(&self, size: usize, _seed: u64) -> Result<Problem, Error> {
        match size.checked_sub(1).and_then(|k| self.problems.get(k)) {
            Some((_, problem)) => Ok(problem.clone()),
            None => Err(Error::Usage(format!(
                "size {size} is beyond the folder's {} problems",
                self.problems.len()
            ))),
        }
    }

    fn max_size(&self) -> Option<usize> {
        Some(self.problems.len())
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

    #[test]
    fn a_folder_is_ordered_by_objects_and_its_sizes_are_ranks() {
        let dir = tempfile::TempDir::new().unwrap();
        let domain = gasp_compiler::load_domain(&Source::new(
            "blocksworld.pddl",
            include_str!("../domains/blocksworld.pddl"),
        ))
        .unwrap();
        for (name, blocks) in [("a.pddl", 6), ("b.pddl", 3), ("c.pddl", 4)] {
            let p = blocksworld::generate(&BlocksworldConfig { blocks, seed: 1 }).unwrap();
            std::fs::write(dir.path().join(name), p.pddl).unwrap();
        }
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

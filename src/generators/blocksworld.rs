//! Random-towers blocksworld problems for `domains/blocksworld.pddl` (the four-operator IPC
//! formulation): the training set of the project's non-grid domain.
//!
//! Blocks `b1 .. bN` are shuffled and cut into towers twice, once for the initial state and
//! once for the goal; the goal lists the `on` atoms of its towers (as the IPC problems do, so
//! the bottom blocks may end anywhere on the table). Every blocksworld problem is solvable.
//! The draw is one `ChaCha8Rng` seeded from the config, so a config always yields the same
//! text, and a goal that already holds initially is drawn again.
//!
//! Rationale: each block starts a new tower with probability `1 / (1 + towers so far)`, the
//! Chinese-restaurant rule, so a draw has a few towers of mixed heights rather than many
//! singletons or one tall stack, the configurations that make random problems trivial.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Most blocks [`generate`] accepts.
pub const MAX_BLOCKS: usize = 100_000;

/// Draws before [`generate`] gives up on a goal that does not already hold (more than one
/// draw is needed only for two or three blocks).
pub const MAX_ATTEMPTS: usize = 1000;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BlocksworldConfig {
    pub blocks: usize,
    pub seed: u64,
}

/// A generated problem: its PDDL text and its towers, each listed bottom first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BlocksworldProblem {
    pub name: String,
    pub pddl: String,
    pub init: Vec<Vec<usize>>,
    pub goal: Vec<Vec<usize>>,
}

#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BlocksworldError {
    #[error(
        "a blocksworld problem needs at least 2 blocks (one can only stand on the table), got {0}"
    )]
    TooFewBlocks(usize),
    #[error("{0} blocks exceed the limit of {MAX_BLOCKS}")]
    TooManyBlocks(usize),
}

pub fn generate(config: &BlocksworldConfig) -> Result<BlocksworldProblem, BlocksworldError> {
    let n = config.blocks;
    if n < 2 {
        return Err(BlocksworldError::TooFewBlocks(n));
    }
    if n > MAX_BLOCKS {
        return Err(BlocksworldError::TooManyBlocks(n));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let init = towers(n, &mut rng);
    let mut goal = towers(n, &mut rng);
    for _ in 1..MAX_ATTEMPTS {
        if !holds(&goal, &init) {
            break;
        }
        goal = towers(n, &mut rng);
    }
    let name = format!("blocks-{n}-s{}", config.seed);
    let pddl = write(&name, n, &init, &goal);
    Ok(BlocksworldProblem {
        name,
        pddl,
        init,
        goal,
    })
}

/// Blocks `0..n` in random towers, bottom first.
fn towers(n: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<usize>> {
    let mut blocks: Vec<usize> = (0..n).collect();
    blocks.shuffle(rng);
    let mut towers: Vec<Vec<usize>> = Vec::new();
    for b in blocks {
        if rng.gen_range(0..=towers.len()) == 0 {
            towers.push(vec![b]);
        } else {
            let t = rng.gen_range(0..towers.len());
            towers[t].push(b);
        }
    }
    towers
}

/// Whether every `on` atom of `goal` holds in `state`.
fn holds(goal: &[Vec<usize>], state: &[Vec<usize>]) -> bool {
    let mut below = vec![usize::MAX; state.iter().map(Vec::len).sum()];
    for tower in state {
        for pair in tower.windows(2) {
            below[pair[1]] = pair[0];
        }
    }
    goal.iter()
        .flat_map(|t| t.windows(2))
        .all(|pair| below[pair[1]] == pair[0])
}

fn write(name: &str, n: usize, init: &[Vec<usize>], goal: &[Vec<usize>]) -> String {
    let block = |b: usize| format!("b{}", b + 1);
    let mut s = format!("(define (problem {name})\n  (:domain blocks)\n  (:objects");
    for b in 0..n {
        s.push(' ');
        s.push_str(&block(b));
    }
    s.push_str(")\n  (:init\n    (handempty)");
    for tower in init {
        s.push_str(&format!("\n    (ontable {})", block(tower[0])));
        for pair in tower.windows(2) {
            s.push_str(&format!(" (on {} {})", block(pair[1]), block(pair[0])));
        }
        s.push_str(&format!(" (clear {})", block(tower[tower.len() - 1])));
    }
    s.push_str(")\n  (:goal (and");
    for pair in goal.iter().flat_map(|t| t.windows(2)) {
        s.push_str(&format!(" (on {} {})", block(pair[1]), block(pair[0])));
    }
    s.push_str(")))\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(config: BlocksworldConfig) -> BlocksworldProblem {
        let p = generate(&config).unwrap();
        for towers in [&p.init, &p.goal] {
            let mut all: Vec<usize> = towers.iter().flatten().copied().collect();
            all.sort_unstable();
            assert_eq!(all, (0..config.blocks).collect::<Vec<_>>(), "{towers:?}");
        }
        assert!(!holds(&p.goal, &p.init), "the goal holds initially: {p:?}");
        assert_eq!(generate(&config).unwrap(), p, "not deterministic");
        p
    }

    #[test]
    fn every_block_stands_once_and_the_goal_does_not_hold_initially() {
        for blocks in [2, 3, 4, 10, 50] {
            for seed in 0..20 {
                check(BlocksworldConfig { blocks, seed });
            }
        }
    }

    #[test]
    fn the_text_lists_the_towers() {
        let p = check(BlocksworldConfig { blocks: 3, seed: 7 });
        let tower_atoms =
            |towers: &[Vec<usize>]| -> usize { towers.iter().map(|t| t.len() - 1).sum() };
        assert_eq!(p.pddl.matches("(ontable ").count(), p.init.len());
        assert_eq!(p.pddl.matches("(clear ").count(), p.init.len());
        assert_eq!(
            p.pddl.matches("(on ").count(),
            tower_atoms(&p.init) + tower_atoms(&p.goal)
        );
        assert!(p.pddl.starts_with(
            "(define (problem blocks-3-s7)\n  (:domain blocks)\n  (:objects b1 b2 b3)"
        ));
    }

    #[test]
    fn seeds_give_different_problems_and_sizes_are_checked() {
        let a = generate(&BlocksworldConfig {
            blocks: 10,
            seed: 1,
        })
        .unwrap();
        let b = generate(&BlocksworldConfig {
            blocks: 10,
            seed: 2,
        })
        .unwrap();
        assert_ne!(a.pddl, b.pddl);
        assert_eq!(
            generate(&BlocksworldConfig { blocks: 1, seed: 0 }),
            Err(BlocksworldError::TooFewBlocks(1))
        );
        assert_eq!(
            generate(&BlocksworldConfig {
                blocks: MAX_BLOCKS + 1,
                seed: 0
            }),
            Err(BlocksworldError::TooManyBlocks(MAX_BLOCKS + 1))
        );
    }
}

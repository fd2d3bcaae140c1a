//! Which problem size an episode trains on: the paper's curriculum over sizes, or the
//! baseline of sizes drawn uniformly from the same range.
//!
//! The curriculum (the paper's "Curriculum Learning") keeps the size at `base +
//! curriculum_step` until `threshold` episodes in a row succeed; then `curriculum_step` grows
//! by one (up to `max`) and `success_in_row` starts again from zero; a failure resets
//! `success_in_row` at once.
//!
//! With a [`Replay`] share, that share of the episodes plays a size drawn uniformly from the
//! range's base up to the current size instead, so the sizes learned before stay in play
//! (a run on a folder of problems otherwise ends on its largest problem alone, and forgets the
//! others); only the episodes at the current size count towards growing it.
//!
//! Rationale: episodes of an iteration run in parallel, so the size is fixed for a whole
//! iteration ([`Schedule::size`]) and the iteration's outcomes are recorded afterwards in
//! episode order ([`Schedule::record`]): a size reached in the middle of an iteration takes
//! effect at the next one, and the schedule never depends on the order episodes finish in.
//!
//! Invariant: a [`Schedule`] is its whole state (it serializes into checkpoints), and random
//! sizes are a function of `(seed, iteration, episode)` alone.

use serde::{Deserialize, Serialize};

use crate::nn::SplitMix64;

/// A range of problem sizes, `base..=max`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SizeRange {
    pub base: usize,
    pub max: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum CurriculumError {
    #[error("the size range {base}..{max} is inverted: its base must not exceed its maximum")]
    Inverted { base: usize, max: usize },
    #[error("the size range {base}..{max} starts at 0: sizes start at 1")]
    Zero { base: usize, max: usize },
    #[error("the curriculum threshold must be at least 1 success in a row")]
    Threshold,
    #[error("the replayed share of episodes is {0}: it must lie between 0 and 1")]
    Replay(f32),
}

impl SizeRange {
    pub fn new(base: usize, max: usize) -> Result<SizeRange, CurriculumError> {
        if base == 0 {
            return Err(CurriculumError::Zero { base, max });
        }
        if base > max {
            return Err(CurriculumError::Inverted { base, max });
        }
        Ok(SizeRange { base, max })
    }
}

/// The share of a curriculum's episodes that replays an earlier size, and the seed of its
/// draws.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    pub share: f32,
    pub seed: u64,
}

/// How sizes are chosen, with the curriculum's progress.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Schedule {
    Curriculum {
        range: SizeRange,
        /// Successes in a row needed to grow the size.
        threshold: usize,
        curriculum_step: usize,
        success_in_row: usize,
        /// Absent in checkpoints written before replays: none.
        #[serde(default)]
        replay: Replay,
    },
    /// Every episode's size uniform in the range.
    Random { range: SizeRange, seed: u64 },
}

impl Schedule {
    /// A curriculum at the range's base.
    pub fn curriculum(
        range: SizeRange,
        threshold: usize,
        replay: Replay,
    ) -> Result<Schedule, CurriculumError> {
        if threshold == 0 {
            return Err(CurriculumError::Threshold);
        }
        if !(0.0..=1.0).contains(&replay.share) {
            return Err(CurriculumError::Replay(replay.share));
        }
        Ok(Schedule::Curriculum {
            range,
            threshold,
            curriculum_step: 0,
            success_in_row: 0,
            replay,
        })
    }

    /// The size a curriculum has reached (the largest of the range for random sizes).
    pub fn current(&self) -> usize {
        match *self {
            Schedule::Curriculum {
                range,
                curriculum_step,
                ..
            } => (range.base + curriculum_step).min(range.max),
            Schedule::Random { range, .. } => range.max,
        }
    }

    /// The size of episode `episode` of iteration `iteration`.
    pub fn size(&self, iteration: u64, episode: u64) -> usize {
        let draw = |seed: u64| {
            SplitMix64::with_stream(seed, iteration.wrapping_mul(1 << 32) ^ episode).next_u64()
        };
        let within =
            |base: usize, max: usize, x: u64| base + (x % (max - base + 1) as u64) as usize;
        match *self {
            Schedule::Curriculum {
                range,
                replay: Replay { share, seed },
                ..
            } => {
                let current = self.current();
                let x = draw(seed);
                if ((x >> 40) as f32) < share * (1u64 << 24) as f32 {
                    within(range.base, current, draw(!seed))
                } else {
                    current
                }
            }
            Schedule::Random { range, seed } => within(range.base, range.max, draw(seed)),
        }
    }

    /// Records the outcomes of an iteration's episodes at the current size, in episode order;
    /// `true` if the size grew.
    pub fn record(&mut self, successes: impl IntoIterator<Item = bool>) -> bool {
        let Schedule::Curriculum {
            range,
            threshold,
            curriculum_step,
            success_in_row,
            ..
        } = self
        else {
            return false;
        };
        let mut grew = false;
        for success in successes {
            if !success {
                *success_in_row = 0;
                continue;
            }
            *success_in_row += 1;
            if *success_in_row >= *threshold {
                *success_in_row = 0;
                if range.base + *curriculum_step < range.max {
                    *curriculum_step += 1;
                    grew = true;
                }
            }
        }
        grew
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curriculum(base: usize, max: usize, threshold: usize) -> Schedule {
        Schedule::curriculum(
            SizeRange::new(base, max).unwrap(),
            threshold,
            Replay::default(),
        )
        .unwrap()
    }

    #[test]
    fn the_size_grows_after_threshold_successes_in_a_row_and_stops_at_the_maximum() {
        let mut s = curriculum(5, 7, 3);
        assert_eq!(s.size(0, 0), 5);
        assert!(!s.record([true, true, false, true, true]));
        assert_eq!(s.size(1, 0), 5, "a failure resets the run");
        assert!(s.record([true]));
        assert_eq!(s.size(2, 0), 6);
        assert!(s.record([true; 6]));
        assert_eq!(s.size(3, 0), 7);
        assert!(!s.record([true; 9]), "at the maximum");
        assert_eq!(s.size(4, 0), 7);
        match s {
            Schedule::Curriculum {
                curriculum_step,
                success_in_row,
                ..
            } => assert_eq!((curriculum_step, success_in_row), (2, 0)),
            Schedule::Random { .. } => unreachable!(),
        }
    }

    #[test]
    fn random_sizes_cover_the_range_and_depend_only_on_seed_iteration_and_episode() {
        let range = SizeRange::new(5, 15).unwrap();
        let s = Schedule::Random { range, seed: 7 };
        let sizes: Vec<usize> = (0..2000).map(|e| s.size(3, e)).collect();
        assert!(sizes.iter().all(|&n| (5..=15).contains(&n)));
        for n in 5..=15 {
            let count = sizes.iter().filter(|&&x| x == n).count();
            assert!(
                (120..=250).contains(&count),
                "size {n} drawn {count} times of 2000"
            );
        }
        assert_eq!(
            s.size(3, 17),
            Schedule::Random { range, seed: 7 }.size(3, 17)
        );
        let other: Vec<usize> = (0..50).map(|e| s.size(4, e)).collect();
        assert_ne!(&sizes[..50], &other[..], "iterations draw apart");
        let mut copy = s;
        assert!(!copy.record([true; 100]));
        assert_eq!(copy, s);
    }

    /// A replayed episode plays a size from the base up to the current one, uniformly, in the
    /// share asked for, drawn by `(seed, iteration, episode)` alone; the rest play the current
    /// size. Without a share every episode plays it.
    #[test]
    fn replays_draw_earlier_sizes_in_their_share() {
        let replay = Replay {
            share: 0.25,
            seed: 3,
        };
        let mut s = Schedule::curriculum(SizeRange::new(2, 9).unwrap(), 1, replay).unwrap();
        s.record([true, true, true]);
        assert_eq!(s.current(), 5);
        let sizes: Vec<usize> = (0..4000).map(|e| s.size(6, e)).collect();
        assert!(sizes.iter().all(|&n| (2..=5).contains(&n)));
        let earlier: Vec<usize> = sizes.iter().copied().filter(|&n| n < 5).collect();
        assert!(
            (650..=850).contains(&earlier.len()),
            "{} replays below 5",
            earlier.len()
        );
        for n in 2..5 {
            let count = earlier.iter().filter(|&&x| x == n).count();
            assert!(
                (200..=300).contains(&count),
                "size {n} replayed {count} times"
            );
        }
        assert_eq!(s.size(6, 17), s.size(6, 17));
        assert_ne!(
            (0..50).map(|e| s.size(6, e)).collect::<Vec<_>>(),
            (0..50).map(|e| s.size(7, e)).collect::<Vec<_>>()
        );
        let plain = curriculum(2, 9, 1);
        assert!((0..100).all(|e| plain.size(6, e) == 2));
    }

    #[test]
    fn bad_ranges_and_thresholds_are_refused_and_the_state_round_trips() {
        assert_eq!(
            SizeRange::new(15, 5),
            Err(CurriculumError::Inverted { base: 15, max: 5 })
        );
        assert_eq!(
            SizeRange::new(0, 3),
            Err(CurriculumError::Zero { base: 0, max: 3 })
        );
        assert_eq!(
            Schedule::curriculum(SizeRange::new(5, 5).unwrap(), 0, Replay::default()),
            Err(CurriculumError::Threshold)
        );
        for share in [-0.1, 1.5, f32::NAN] {
            let replay = Replay { share, seed: 0 };
            assert!(matches!(
                Schedule::curriculum(SizeRange::new(5, 9).unwrap(), 1, replay),
                Err(CurriculumError::Replay(_))
            ));
        }
        let mut s = curriculum(5, 15, 2);
        s.record([true, true, true]);
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<Schedule>(&json).unwrap(), s);
        assert!(json.contains("\"curriculum_step\":1"), "{json}");
    }
}

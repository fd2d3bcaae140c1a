//! Test inputs shared by the graph and model tests: the drone domains and a small grid,
//! blocksworld and four blocks.

pub const SIMPLE: &str = include_str!("../../../domains/droneworld_simple.pddl");
pub const SIMPLE_SIDECAR: &str = include_str!("../../../domains/droneworld_simple.toml");
pub const SCAN: &str = include_str!("../../../domains/droneworld_scan.pddl");
pub const SCAN_SIDECAR: &str = include_str!("../../../domains/droneworld_scan.toml");

/// A 3x2 grid whose cell p_2_1 is an obstacle (in no adjacency fact); the drone starts at
/// p_0_0 and must reach p_2_0.
pub const SIMPLE_3X2: &str = "(define (problem g) (:domain droneworld_simple_dir)
  (:objects drone - unit p_0_0 p_1_0 p_2_0 p_0_1 p_1_1 p_2_1 - position)
  (:init (at drone p_0_0)
    (north-of p_0_1 p_0_0) (south-of p_0_0 p_0_1) (north-of p_1_1 p_1_0) (south-of p_1_0 p_1_1)
    (east-of p_1_0 p_0_0) (west-of p_0_0 p_1_0) (east-of p_2_0 p_1_0) (west-of p_1_0 p_2_0)
    (east-of p_1_1 p_0_1) (west-of p_0_1 p_1_1))
  (:goal (at drone p_2_0)))";

/// A `width x width` droneworld_scan grid without obstacles: the drone in the middle heading
/// north, one target in the corner cell `p_0_0` (which is not safe), the goal to scan it and
/// reach the opposite corner.
pub fn scan_grid(width: usize) -> String {
    let cell = |x: usize, y: usize| format!("p_{x}_{y}");
    let mut objects = String::new();
    let mut init = format!(
        "(at drone {}) (drone-to north) (at t1 p_0_0)\n",
        cell(width / 2, width / 2)
    );
    for y in 0..width {
        for x in 0..width {
            objects.push_str(&cell(x, y));
            objects.push(' ');
            if (x, y) != (0, 0) {
                init.push_str(&format!("(safe-at {})\n", cell(x, y)));
            }
            if y + 1 < width {
                let (a, b) = (cell(x, y), cell(x, y + 1));
                init.push_str(&format!(
                    "(adjacent-north {a} {b}) (adjacent-south {b} {a})\n"
                ));
            }
            if x + 1 < width {
                let (a, b) = (cell(x, y), cell(x + 1, y));
                init.push_str(&format!(
                    "(adjacent-east {a} {b}) (adjacent-west {b} {a})\n"
                ));
            }
        }
    }
    let last = cell(width - 1, width - 1);
    format!(
        "(define (problem grid) (:domain droneworld_scan)
  (:objects t1 - unit {objects}- position)
  (:init {init})
  (:goal (and (scanned t1) (at drone {last}))))"
    )
}

pub const BLOCKS: &str = include_str!("../../../domains/blocksworld.pddl");

/// Four blocks, two towers (b on a, d on c), the goal one tower a-b-c-d.
pub const BLOCKS_4: &str = "(define (problem towers) (:domain blocks)
  (:objects a b c d)
  (:init (handempty) (ontable a) (on b a) (clear b) (ontable c) (on d c) (clear d))
  (:goal (and (on a b) (on b c) (on c d))))";

/// A `width x width` droneworld_simple grid without obstacles: the drone in the middle, the
/// goal to reach the corner cell `p_0_0`.
pub fn simple_grid(width: usize) -> String {
    let cell = |x: usize, y: usize| format!("p_{x}_{y}");
    let mut objects = String::new();
    let mut init = format!("(at drone {})\n", cell(width / 2, width / 2));
    for y in 0..width {
        for x in 0..width {
            objects.push_str(&cell(x, y));
            objects.push(' ');
            if y + 1 < width {
                let (a, b) = (cell(x, y), cell(x, y + 1));
                init.push_str(&format!("(north-of {b} {a}) (south-of {a} {b})\n"));
            }
            if x + 1 < width {
                let (a, b) = (cell(x, y), cell(x + 1, y));
                init.push_str(&format!("(east-of {b} {a}) (west-of {a} {b})\n"));
            }
        }
    }
    format!(
        "(define (problem grid) (:domain droneworld_simple_dir)
  (:objects drone - unit {objects}- position)
  (:init {init})
  (:goal (at drone p_0_0)))"
    )
}

//! Random droneworld problem generator.
//!
//! Writes `droneworld_simple_dir` and `droneworld_scan` problems that follow
//! `shared/spec/droneworld/CONVENTIONS.md`: a W x H grid of cells `p_X_Y` (X from west to
//! east, Y from south to north), distinct random start, goal and target cells, a fraction of
//! the remaining cells as obstacles, and only layouts that are solvable. The whole draw is
//! driven by one `ChaCha8Rng` seeded from the config, so a config always yields the same
//! problem text.

use std::collections::HashMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Largest grid, in cells, that [`generate`] accepts.
pub const MAX_CELLS: usize = 10_000_000;

/// Number of layouts drawn before [`generate`] gives up on finding a solvable one.
pub const MAX_ATTEMPTS: usize = 1000;

const HEADINGS: [&str; 4] = ["north", "south", "east", "west"];

/// Which of the two reference drone domains a problem is written for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DroneDomain {
    /// `droneworld_simple_dir`: a drone moving between free cells, no targets.
    Simple,
    /// `droneworld_scan`: a heading drone that must scan every target, then reach the goal.
    Scan,
}

impl DroneDomain {
    /// The domain's name as written in `(:domain ...)`.
    pub fn pddl_name(self) -> &'static str {
        match self {
            DroneDomain::Simple => "droneworld_simple_dir",
            DroneDomain::Scan => "droneworld_scan",
        }
    }
}

/// Parameters of one generated problem.
#[derive(Clone, Debug)]
pub struct DroneworldConfig {
    pub domain: DroneDomain,
    /// Number of columns (X).
    pub width: usize,
    /// Number of rows (Y).
    pub height: usize,
    /// Fraction in `[0, 1)` of the cells left after start, goal and targets that become
    /// obstacles (rounded to the nearest cell count).
    pub obstacles: f64,
    /// Number of targets; must be 0 for [`DroneDomain::Simple`].
    pub targets: usize,
    pub seed: u64,
}

/// A generated problem: its PDDL text and the layout it encodes, cells as `(x, y)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DroneworldProblem {
    pub name: String,
    pub pddl: String,
    pub start: (usize, usize),
    pub goal: (usize, usize),
    /// Target cells; `targets[i]` is the cell of object `t{i+1}`.
    pub targets: Vec<(usize, usize)>,
    /// Obstacle cells in row-major order (south row first, west to east).
    pub obstacles: Vec<(usize, usize)>,
}

/// Why [`generate`] produced no problem.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GenerateError {
    #[error("grid must have at least one column and one row, got {width}x{height}")]
    EmptyGrid { width: usize, height: usize },
    #[error("grid {width}x{height} exceeds the limit of {MAX_CELLS} cells")]
    GridTooLarge { width: usize, height: usize },
    #[error(
        "grid {width}x{height} has {cells} cells, too few for distinct start, goal and \
         {targets} target cells"
    )]
    GridTooSmall {
        width: usize,
        height: usize,
        cells: usize,
        targets: usize,
    },
    #[error("obstacle fraction must be a finite number in [0, 1), got {0}")]
    InvalidObstacleFraction(f64),
    #[error("droneworld_simple has no targets, but {0} were requested")]
    TargetsInSimple(usize),
    #[error("no solvable problem found after {attempts} attempts")]
    Unsolvable { attempts: usize },
}

/// Draws a solvable droneworld problem for `cfg`.
///
/// Start, goal and targets are distinct random cells; then
/// `round(cfg.obstacles * remaining_cells)` obstacles are drawn uniformly from the other
/// cells. A layout is kept only if the goal is reachable from the start over free cells and
/// every target has a free orthogonal neighbour reachable from the start (for
/// `droneworld_scan` target cells are not free, as `safe-at` keeps the drone out of them).
/// Otherwise everything is redrawn from the same random stream, up to [`MAX_ATTEMPTS`] times.
///
/// Obstacles are drawn lazily: a cell is decided when the reachability search first touches
/// it, with probability `obstacles_left / undecided_cells_left`, which yields a uniformly
/// random set of exactly the requested size; cells the search never touched are decided in
/// row-major order once a layout is accepted. A rejected layout therefore costs only the
/// start's component, even on huge grids.
pub fn generate(cfg: &DroneworldConfig) -> Result<DroneworldProblem, GenerateError> {
    let cells = validate(cfg)?;
    let grid = Grid {
        width: cfg.width,
        height: cfg.height,
    };
    let fixed = 2 + cfg.targets;
    let pool = cells - fixed;
    let obstacle_count = ((cfg.obstacles * pool as f64).round() as usize).min(pool);

    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut state = vec![Cell::Undecided; cells];
    let mut touched = Vec::new();
    let mut stack = Vec::new();

    for _ in 0..MAX_ATTEMPTS {
        let special = draw_distinct(&mut rng, cells, fixed);
        let (start, goal, targets) = (special[0], special[1], &special[2..]);
        state[start] = Cell::Free;
        state[goal] = Cell::Goal;
        for &t in targets {
            state[t] = Cell::Target;
        }
        let mut draw = ObstacleDraw {
            cells: pool,
            obstacles: obstacle_count,
        };
        stack.clear();
        stack.push(start);
        while let Some(c) = stack.pop() {
            for n in grid.neighbours(c).into_iter().flatten() {
                let open = match state[n] {
                    Cell::Undecided => {
                        touched.push(n);
                        if draw.next_is_obstacle(&mut rng) {
                            state[n] = Cell::Obstacle;
                            false
                        } else {
                            true
                        }
                    }
                    Cell::Goal => true,
                    Cell::Free | Cell::Obstacle | Cell::Target => false,
                };
                if open {
                    state[n] = Cell::Free;
                    stack.push(n);
                }
            }
        }
        let reached = |c: usize| state[c] == Cell::Free;
        let solvable = reached(goal)
            && targets
                .iter()
                .all(|&t| grid.neighbours(t).into_iter().flatten().any(&reached));
        if solvable {
            for c in state.iter_mut().filter(|c| **c == Cell::Undecided) {
                *c = if draw.next_is_obstacle(&mut rng) {
                    Cell::Obstacle
                } else {
                    Cell::Free
                };
            }
            let heading = HEADINGS[rng.gen_range(0..HEADINGS.len())];
            let name = problem_name(cfg);
            let mut out = Pddl {
                text: String::with_capacity(capacity_hint(cfg, grid, cells)),
                grid,
            };
            match cfg.domain {
                DroneDomain::Simple => out.simple(&name, &state, start, goal),
                DroneDomain::Scan => out.scan(&name, &state, start, goal, heading, targets),
            }
            return Ok(DroneworldProblem {
                name,
                pddl: out.text,
                start: grid.xy(start),
                goal: grid.xy(goal),
                targets: targets.iter().map(|&t| grid.xy(t)).collect(),
                obstacles: (0..cells)
                    .filter(|&c| state[c] == Cell::Obstacle)
                    .map(|c| grid.xy(c))
                    .collect(),
            });
        }
        for c in touched.drain(..).chain(special) {
            state[c] = Cell::Undecided;
        }
    }
    Err(GenerateError::Unsolvable {
        attempts: MAX_ATTEMPTS,
    })
}

/// The number of cells of `cfg`'s grid, if [`generate`] accepts `cfg`.
pub fn validate(cfg: &DroneworldConfig) -> Result<usize, GenerateError> {
    let (width, height) = (cfg.width, cfg.height);
    if width == 0 || height == 0 {
        return Err(GenerateError::EmptyGrid { width, height });
    }
    let cells = width
        .checked_mul(height)
        .filter(|&c| c <= MAX_CELLS)
        .ok_or(GenerateError::GridTooLarge { width, height })?;
    if !(0.0..1.0).contains(&cfg.obstacles) {
        return Err(GenerateError::InvalidObstacleFraction(cfg.obstacles));
    }
    if cfg.domain == DroneDomain::Simple && cfg.targets != 0 {
        return Err(GenerateError::TargetsInSimple(cfg.targets));
    }
    if !matches!(cfg.targets.checked_add(2), Some(needed) if needed <= cells) {
        return Err(GenerateError::GridTooSmall {
            width,
            height,
            cells,
            targets: cfg.targets,
        });
    }
    Ok(cells)
}

fn problem_name(cfg: &DroneworldConfig) -> String {
    match cfg.domain {
        DroneDomain::Simple => format!(
            "droneworld-simple-{}x{}-s{}",
            cfg.width, cfg.height, cfg.seed
        ),
        DroneDomain::Scan => format!(
            "droneworld-scan-{}x{}-k{}-s{}",
            cfg.width, cfg.height, cfg.targets, cfg.seed
        ),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Cell {
    Undecided,
    Free,
    Obstacle,
    Goal,
    Target,
}

fn blocked(cell: Cell) -> bool {
    matches!(cell, Cell::Obstacle | Cell::Target)
}

struct ObstacleDraw {
    cells: usize,
    obstacles: usize,
}

impl ObstacleDraw {
    fn next_is_obstacle(&mut self, rng: &mut ChaCha8Rng) -> bool {
        let hit = self.obstacles > 0
            && (self.obstacles >= self.cells || rng.gen_range(0..self.cells) < self.obstacles);
        self.cells = self.cells.saturating_sub(1);
        if hit {
            self.obstacles -= 1;
        }
        hit
    }
}

fn draw_distinct(rng: &mut ChaCha8Rng, n: usize, k: usize) -> Vec<usize> {
    let mut moved: HashMap<usize, usize> = HashMap::with_capacity(k);
    (0..k)
        .map(|i| {
            let j = rng.gen_range(i..n);
            let at_i = moved.get(&i).copied().unwrap_or(i);
            moved.insert(j, at_i).unwrap_or(j)
        })
        .collect()
}

#[derive(Clone, Copy)]
struct Grid {
    width: usize,
    height: usize,
}

impl Grid {
    fn xy(self, c: usize) -> (usize, usize) {
        (c % self.width, c / self.width)
    }

    fn neighbours(self, c: usize) -> [Option<usize>; 4] {
        let (x, y) = self.xy(c);
        [
            (y + 1 < self.height).then(|| c + self.width),
            (y > 0).then(|| c - self.width),
            (x + 1 < self.width).then(|| c + 1),
            (x > 0).then(|| c - 1),
        ]
    }

    fn adjacency_facts(self) -> usize {
        2 * (self.width * (self.height - 1) + self.height * (self.width - 1))
    }
}

fn digits(mut n: usize) -> usize {
    let mut d = 1;
    while n >= 10 {
        n /= 10;
        d += 1;
    }
    d
}

fn capacity_hint(cfg: &DroneworldConfig, grid: Grid, cells: usize) -> usize {
    let cell_name = 3 + digits(grid.width - 1) + digits(grid.height - 1);
    let fact = 22 + 2 * cell_name;
    let objects = cells
        .saturating_mul(cell_name + 1)
        .saturating_add(grid.height.saturating_mul(12));
    let adjacency = grid.adjacency_facts().saturating_mul(fact);
    let per_target = cell_name + 2 * digits(cfg.targets) + 30;
    let scan_only = match cfg.domain {
        DroneDomain::Simple => 0,
        DroneDomain::Scan => cells
            .saturating_mul(cell_name + 16)
            .saturating_add(cfg.targets.saturating_mul(per_target)),
    };
    objects
        .saturating_add(adjacency)
        .saturating_add(scan_only)
        .saturating_add(512)
}

struct Pddl {
    text: String,
    grid: Grid,
}

impl Pddl {
    fn num(&mut self, mut n: usize) {
        let mut buf = [0u8; 20];
        let mut i = buf.len();
        loop {
            i -= 1;
            buf[i] = b'0' + (n % 10) as u8;
            n /= 10;
            if n == 0 {
                break;
            }
        }
        self.text.extend(buf[i..].iter().map(|&b| char::from(b)));
    }

    fn cell(&mut self, c: usize) {
        let (x, y) = self.grid.xy(c);
        self.text.push_str("p_");
        self.num(x);
        self.text.push('_');
        self.num(y);
    }

    fn fact(&mut self, predicate: &str, a: usize, b: usize) {
        self.text.push_str("\n    (");
        self.text.push_str(predicate);
        self.text.push(' ');
        self.cell(a);
        self.text.push(' ');
        self.cell(b);
        self.text.push(')');
    }

    fn header(&mut self, name: &str, domain: DroneDomain) {
        self.text.push_str("(define (problem ");
        self.text.push_str(name);
        self.text.push_str(")\n  (:domain ");
        self.text.push_str(domain.pddl_name());
        self.text.push_str(")\n  (:objects");
    }

    fn positions(&mut self) {
        for y in 0..self.grid.height {
            self.text.push_str("\n    ");
            for x in 0..self.grid.width {
                self.cell(y * self.grid.width + x);
                self.text.push(' ');
            }
            self.text.push_str("- position");
        }
        self.text.push_str(")\n");
    }

    fn start(&mut self, start: usize) {
        self.text.push_str("  (:init\n    (at drone ");
        self.cell(start);
        self.text.push(')');
    }

    fn simple(&mut self, name: &str, state: &[Cell], start: usize, goal: usize) {
        let Grid { width, height } = self.grid;
        self.header(name, DroneDomain::Simple);
        self.text.push_str("\n    drone - unit");
        self.positions();
        self.start(start);
        for y in 0..height {
            for x in 0..width {
                let c = y * width + x;
                if blocked(state[c]) {
                    continue;
                }
                if y + 1 < height && !blocked(state[c + width]) {
                    self.fact("north-of", c + width, c);
                    self.fact("south-of", c, c + width);
                }
                if x + 1 < width && !blocked(state[c + 1]) {
                    self.fact("east-of", c + 1, c);
                    self.fact("west-of", c, c + 1);
                }
            }
        }
        self.text.push_str(")\n  (:goal (at drone ");
        self.cell(goal);
        self.text.push_str(")))\n");
    }

    fn scan(
        &mut self,
        name: &str,
        state: &[Cell],
        start: usize,
        goal: usize,
        heading: &str,
        targets: &[usize],
    ) {
        let Grid { width, height } = self.grid;
        self.header(name, DroneDomain::Scan);
        if !targets.is_empty() {
            self.text.push_str("\n   ");
            for i in 1..=targets.len() {
                self.text.push_str(" t");
                self.num(i);
            }
            self.text.push_str(" - unit");
        }
        self.positions();
        self.start(start);
        self.text.push_str("\n    (drone-to ");
        self.text.push_str(heading);
        self.text.push(')');
        for (c, _) in state.iter().enumerate().filter(|(_, &s)| !blocked(s)) {
            self.text.push_str("\n    (safe-at ");
            self.cell(c);
            self.text.push(')');
        }
        for y in 0..height {
            for x in 0..width {
                let c = y * width + x;
                if y + 1 < height {
                    self.fact("adjacent-north", c, c + width);
                    self.fact("adjacent-south", c + width, c);
                }
                if x + 1 < width {
                    self.fact("adjacent-east", c, c + 1);
                    self.fact("adjacent-west", c + 1, c);
                }
            }
        }
        for (i, &t) in targets.iter().enumerate() {
            self.text.push_str("\n    (at t");
            self.num(i + 1);
            self.text.push(' ');
            self.cell(t);
            self.text.push(')');
        }
        self.text.push_str(")\n  (:goal (and");
        for i in 1..=targets.len() {
            self.text.push_str(" (scanned t");
            self.num(i);
            self.text.push(')');
        }
        self.text.push_str(" (at drone ");
        self.cell(goal);
        self.text.push_str("))))\n");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::{HashMap, HashSet, VecDeque};

    fn config(
        domain: DroneDomain,
        width: usize,
        height: usize,
        obstacles: f64,
        targets: usize,
        seed: u64,
    ) -> DroneworldConfig {
        DroneworldConfig {
            domain,
            width,
            height,
            obstacles,
            targets,
            seed,
        }
    }

    fn cell((x, y): (usize, usize)) -> String {
        format!("p_{x}_{y}")
    }

    fn section<'a>(pddl: &'a str, open: &str, close: &str) -> &'a str {
        let from = pddl.find(open).expect("section start") + open.len();
        let to = pddl[from..].find(close).expect("section end") + from;
        &pddl[from..to]
    }

    fn init_facts(pddl: &str) -> Vec<Vec<String>> {
        section(pddl, "  (:init\n", "\n  (:goal")
            .lines()
            .map(|line| {
                assert!(line.starts_with("    ("), "bad init line {line:?}");
                let body = line.trim().trim_start_matches('(').trim_end_matches(')');
                body.split_whitespace().map(str::to_string).collect()
            })
            .collect()
    }

    fn count(facts: &[Vec<String>], predicate: &str) -> usize {
        facts.iter().filter(|f| f[0] == predicate).count()
    }

    fn sample_configs() -> Vec<DroneworldConfig> {
        use DroneDomain::{Scan, Simple};
        vec![
            config(Simple, 1, 2, 0.0, 0, 3),
            config(Simple, 2, 2, 0.0, 0, 1),
            config(Simple, 5, 5, 0.2, 0, 7),
            config(Simple, 8, 3, 0.35, 0, 11),
            config(Simple, 12, 12, 0.3, 0, 42),
            config(Scan, 2, 1, 0.0, 0, 5),
            config(Scan, 3, 3, 0.1, 1, 2),
            config(Scan, 6, 6, 0.25, 4, 9),
            config(Scan, 10, 7, 0.3, 6, 123),
            config(Scan, 15, 15, 0.2, 10, 77),
        ]
    }

    fn reachable(
        edges: &HashMap<String, Vec<String>>,
        start: &str,
        passable: impl Fn(&str) -> bool,
    ) -> HashSet<String> {
        let mut seen = HashSet::from([start.to_string()]);
        let mut queue = VecDeque::from([start.to_string()]);
        while let Some(c) = queue.pop_front() {
            for n in edges.get(&c).into_iter().flatten() {
                if passable(n) && seen.insert(n.clone()) {
                    queue.push_back(n.clone());
                }
            }
        }
        seen
    }

    #[test]
    fn same_config_gives_identical_text() {
        for cfg in sample_configs() {
            let a = generate(&cfg).unwrap();
            let b = generate(&cfg.clone()).unwrap();
            assert_eq!(a, b, "{cfg:?}");
        }
    }

    #[test]
    fn different_seeds_give_different_text() {
        for (domain, targets) in [(DroneDomain::Simple, 0), (DroneDomain::Scan, 3)] {
            let bodies: HashSet<String> = (0..30)
                .map(|seed| {
                    let p = generate(&config(domain, 6, 6, 0.2, targets, seed)).unwrap();
                    p.pddl.replace(&p.name, "")
                })
                .collect();
            assert_eq!(bodies.len(), 30, "{domain:?}");
        }
    }

    #[test]
    fn problem_names() {
        let cases = [
            (DroneDomain::Simple, 4, 3, 0, 9, "droneworld-simple-4x3-s9"),
            (DroneDomain::Scan, 5, 6, 2, 0, "droneworld-scan-5x6-k2-s0"),
            (
                DroneDomain::Scan,
                2,
                2,
                0,
                u64::MAX,
                "droneworld-scan-2x2-k0-s18446744073709551615",
            ),
        ];
        for (domain, w, h, k, seed, name) in cases {
            let p = generate(&config(domain, w, h, 0.0, k, seed)).unwrap();
            assert_eq!(p.name, name);
            assert!(p.pddl.starts_with(&format!("(define (problem {name})\n")));
            assert!(p
                .pddl
                .contains(&format!("\n  (:domain {})\n", domain.pddl_name())));
        }
    }

    #[test]
    fn special_cells_are_distinct_in_grid_and_not_obstacles() {
        for cfg in sample_configs() {
            for seed in 0..20 {
                let cfg = DroneworldConfig {
                    seed,
                    ..cfg.clone()
                };
                let p = generate(&cfg).unwrap();
                let mut special = vec![p.start, p.goal];
                special.extend(&p.targets);
                assert_eq!(p.targets.len(), cfg.targets);
                let all: Vec<_> = special.iter().chain(&p.obstacles).collect();
                let distinct: HashSet<_> = all.iter().collect();
                assert_eq!(distinct.len(), all.len(), "{cfg:?}");
                for &&(x, y) in &all {
                    assert!(x < cfg.width && y < cfg.height, "{cfg:?}");
                }
            }
        }
    }

    #[test]
    fn obstacle_count_is_rounded_fraction_of_remaining_cells() {
        use DroneDomain::{Scan, Simple};
        let cases = [
            (Simple, 3, 2, 0, 0.0, 0),
            (Simple, 10, 10, 0, 0.1, 10),
            (Simple, 4, 4, 0, 0.3, 4),
            (Simple, 7, 1, 0, 0.5, 3),
            (Scan, 10, 10, 5, 0.25, 23),
            (Scan, 5, 4, 3, 0.5, 8),
            (Scan, 3, 2, 2, 0.5, 1),
            (Scan, 20, 20, 8, 0.15, 59),
        ];
        for (domain, w, h, k, fraction, expected) in cases {
            for seed in 0..5 {
                let p = generate(&config(domain, w, h, fraction, k, seed)).unwrap();
                assert_eq!(
                    p.obstacles.len(),
                    expected,
                    "{domain:?} {w}x{h} k{k} {fraction}"
                );
                let mut sorted = p.obstacles.clone();
                sorted.sort_by_key(|&(x, y)| (y, x));
                assert_eq!(sorted, p.obstacles);
            }
        }
    }

    #[test]
    fn adjacency_fact_counts_on_open_3x2_grid() {
        let cases = [
            (
                config(DroneDomain::Simple, 3, 2, 0.0, 0, 4),
                [
                    ("north-of", 3),
                    ("south-of", 3),
                    ("east-of", 4),
                    ("west-of", 4),
                ],
            ),
            (
                config(DroneDomain::Scan, 3, 2, 0.0, 0, 4),
                [
                    ("adjacent-north", 3),
                    ("adjacent-south", 3),
                    ("adjacent-east", 4),
                    ("adjacent-west", 4),
                ],
            ),
            (
                config(DroneDomain::Scan, 3, 2, 0.5, 2, 4),
                [
                    ("adjacent-north", 3),
                    ("adjacent-south", 3),
                    ("adjacent-east", 4),
                    ("adjacent-west", 4),
                ],
            ),
        ];
        for (cfg, expected) in cases {
            let facts = init_facts(&generate(&cfg).unwrap().pddl);
            let mut total = 0;
            for (predicate, n) in expected {
                assert_eq!(count(&facts, predicate), n, "{predicate} in {cfg:?}");
                total += n;
            }
            assert_eq!(total, 14);
        }
    }

    #[test]
    fn scan_lists_every_grid_adjacency_and_safe_cells() {
        for (w, h, k, fraction) in [(1, 5, 1, 0.0), (4, 4, 2, 0.2), (7, 3, 3, 0.3)] {
            let p = generate(&config(DroneDomain::Scan, w, h, fraction, k, 8)).unwrap();
            let facts = init_facts(&p.pddl);
            assert_eq!(count(&facts, "adjacent-north"), w * (h - 1));
            assert_eq!(count(&facts, "adjacent-south"), w * (h - 1));
            assert_eq!(count(&facts, "adjacent-east"), h * (w - 1));
            assert_eq!(count(&facts, "adjacent-west"), h * (w - 1));
            for f in facts.iter().filter(|f| f[0].starts_with("adjacent-")) {
                let parse = |s: &str| -> (i64, i64) {
                    let mut it = s[2..].split('_').map(|v| v.parse::<i64>().unwrap());
                    (it.next().unwrap(), it.next().unwrap())
                };
                let (a, b) = (parse(&f[1]), parse(&f[2]));
                let step = match f[0].as_str() {
                    "adjacent-north" => (0, 1),
                    "adjacent-south" => (0, -1),
                    "adjacent-east" => (1, 0),
                    _ => (-1, 0),
                };
                assert_eq!((b.0 - a.0, b.1 - a.1), step, "{f:?}");
            }
            let safe: HashSet<String> = facts
                .iter()
                .filter(|f| f[0] == "safe-at")
                .map(|f| f[1].clone())
                .collect();
            let unsafe_cells: HashSet<String> = p
                .targets
                .iter()
                .chain(&p.obstacles)
                .map(|&c| cell(c))
                .collect();
            assert_eq!(safe.len() + unsafe_cells.len(), w * h);
            assert!(safe.is_disjoint(&unsafe_cells));
            let placed: Vec<Vec<String>> = facts
                .iter()
                .filter(|f| f.len() == 3 && f[0] == "at" && f[1] != "drone")
                .cloned()
                .collect();
            let expected: Vec<Vec<String>> = p
                .targets
                .iter()
                .enumerate()
                .map(|(i, &t)| vec!["at".into(), format!("t{}", i + 1), cell(t)])
                .collect();
            assert_eq!(placed, expected);
            assert_eq!(count(&facts, "drone-to"), 1);
        }
    }

    #[test]
    fn simple_links_exactly_the_free_neighbouring_pairs() {
        for seed in 0..10 {
            let cfg = config(DroneDomain::Simple, 6, 5, 0.3, 0, seed);
            let p = generate(&cfg).unwrap();
            let blocked: HashSet<_> = p.obstacles.iter().copied().collect();
            let mut expected = HashSet::new();
            for y in 0..cfg.height {
                for x in 0..cfg.width {
                    if blocked.contains(&(x, y)) {
                        continue;
                    }
                    let c = cell((x, y));
                    if y + 1 < cfg.height && !blocked.contains(&(x, y + 1)) {
                        let n = cell((x, y + 1));
                        expected.insert(vec!["north-of".to_string(), n.clone(), c.clone()]);
                        expected.insert(vec!["south-of".to_string(), c.clone(), n]);
                    }
                    if x + 1 < cfg.width && !blocked.contains(&(x + 1, y)) {
                        let e = cell((x + 1, y));
                        expected.insert(vec!["east-of".to_string(), e.clone(), c.clone()]);
                        expected.insert(vec!["west-of".to_string(), c, e]);
                    }
                }
            }
            let facts = init_facts(&p.pddl);
            let links: Vec<Vec<String>> = facts.into_iter().skip(1).collect();
            assert_eq!(links.len(), expected.len(), "{cfg:?}");
            assert_eq!(links.into_iter().collect::<HashSet<_>>(), expected);
        }
    }

    #[test]
    fn generated_problems_are_solvable() {
        for cfg in sample_configs() {
            for seed in 0..20 {
                let cfg = DroneworldConfig {
                    seed,
                    ..cfg.clone()
                };
                let p = generate(&cfg).unwrap();
                let facts = init_facts(&p.pddl);
                let start = cell(p.start);
                let goal = cell(p.goal);
                assert!(facts.contains(&vec!["at".into(), "drone".into(), start.clone()]));
                let mut edges: HashMap<String, Vec<String>> = HashMap::new();
                match cfg.domain {
                    DroneDomain::Simple => {
                        for f in &facts[1..] {
                            edges.entry(f[2].clone()).or_default().push(f[1].clone());
                        }
                        let seen = reachable(&edges, &start, |_| true);
                        assert!(seen.contains(&goal), "{cfg:?}");
                        assert!(p.pddl.ends_with(&format!("  (:goal (at drone {goal})))\n")));
                    }
                    DroneDomain::Scan => {
                        let safe: HashSet<String> = facts
                            .iter()
                            .filter(|f| f[0] == "safe-at")
                            .map(|f| f[1].clone())
                            .collect();
                        for f in facts.iter().filter(|f| f[0].starts_with("adjacent-")) {
                            edges.entry(f[1].clone()).or_default().push(f[2].clone());
                        }
                        assert!(safe.contains(&start));
                        let seen = reachable(&edges, &start, |c| safe.contains(c));
                        assert!(seen.contains(&goal), "{cfg:?}");
                        for &t in &p.targets {
                            let t = cell(t);
                            assert!(
                                seen.iter().any(|c| edges[c].contains(&t)),
                                "target {t} unscannable in {cfg:?}"
                            );
                        }
                        let scanned: String = (1..=cfg.targets)
                            .map(|i| format!(" (scanned t{i})"))
                            .collect();
                        let tail = format!("  (:goal (and{scanned} (at drone {goal}))))\n");
                        assert!(p.pddl.ends_with(&tail), "{cfg:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn objects_list_one_grid_row_per_line() {
        for (domain, k, first) in [
            (DroneDomain::Simple, 0, "    drone - unit"),
            (DroneDomain::Scan, 3, "    t1 t2 t3 - unit"),
            (
                DroneDomain::Scan,
                0,
                "    p_0_0 p_1_0 p_2_0 p_3_0 - position",
            ),
        ] {
            let p = generate(&config(domain, 4, 3, 0.2, k, 1)).unwrap();
            let objects = section(&p.pddl, "  (:objects\n", ")\n  (:init");
            let lines: Vec<&str> = objects.lines().collect();
            assert_eq!(lines[0], first);
            let rows = &lines[lines.len() - 3..];
            for (y, row) in rows.iter().enumerate() {
                let names: String = (0..4).map(|x| format!("p_{x}_{y} ")).collect();
                assert_eq!(*row, format!("    {names}- position"));
            }
            assert_eq!(lines.len(), if first.contains("unit") { 4 } else { 3 });
        }
    }

    #[test]
    fn simple_2x2_text_is_exact() {
        let p = generate(&config(DroneDomain::Simple, 2, 2, 0.0, 0, 1)).unwrap();
        assert!(p.obstacles.is_empty() && p.targets.is_empty());
        let expected = format!(
            "(define (problem droneworld-simple-2x2-s1)
  (:domain droneworld_simple_dir)
  (:objects
    drone - unit
    p_0_0 p_1_0 - position
    p_0_1 p_1_1 - position)
  (:init
    (at drone {start})
    (north-of p_0_1 p_0_0)
    (south-of p_0_0 p_0_1)
    (east-of p_1_0 p_0_0)
    (west-of p_0_0 p_1_0)
    (north-of p_1_1 p_1_0)
    (south-of p_1_0 p_1_1)
    (east-of p_1_1 p_0_1)
    (west-of p_0_1 p_1_1))
  (:goal (at drone {goal})))
",
            start = cell(p.start),
            goal = cell(p.goal),
        );
        assert_ne!(p.start, p.goal);
        assert_eq!(p.pddl, expected);
    }

    #[test]
    fn simple_2x2_with_obstacle_text_is_exact() {
        let p = generate(&config(DroneDomain::Simple, 2, 2, 0.5, 0, 1)).unwrap();
        assert_eq!(p.obstacles.len(), 1);
        let all = [(0, 0), (1, 0), (0, 1), (1, 1)];
        let free = all
            .iter()
            .find(|&&c| c != p.start && c != p.goal && c != p.obstacles[0])
            .copied()
            .unwrap();
        let link = |a: (usize, usize), b: (usize, usize)| {
            let (lo, hi) = if (a.1, a.0) < (b.1, b.0) {
                (a, b)
            } else {
                (b, a)
            };
            let (there, back) = if lo.0 == hi.0 {
                ("north-of", "south-of")
            } else {
                ("east-of", "west-of")
            };
            (
                (lo.1, lo.0, hi.0 != lo.0),
                format!(
                    "\n    ({there} {} {})\n    ({back} {} {})",
                    cell(hi),
                    cell(lo),
                    cell(lo),
                    cell(hi)
                ),
            )
        };
        let mut links = vec![];
        for (a, b) in [(p.start, p.goal), (p.start, free), (p.goal, free)] {
            if a.0.abs_diff(b.0) + a.1.abs_diff(b.1) == 1 {
                links.push(link(a, b));
            }
        }
        links.sort();
        let links: String = links.into_iter().map(|(_, text)| text).collect();
        let expected = format!(
            "(define (problem droneworld-simple-2x2-s1)
  (:domain droneworld_simple_dir)
  (:objects
    drone - unit
    p_0_0 p_1_0 - position
    p_0_1 p_1_1 - position)
  (:init
    (at drone {}){links})
  (:goal (at drone {})))
",
            cell(p.start),
            cell(p.goal),
        );
        assert_eq!(p.pddl, expected);
    }

    #[test]
    fn scan_2x2_text_is_exact() {
        let p = generate(&config(DroneDomain::Scan, 2, 2, 0.0, 1, 1)).unwrap();
        assert!(p.obstacles.is_empty());
        let heading = HEADINGS
            .iter()
            .find(|h| p.pddl.contains(&format!("\n    (drone-to {h})\n")))
            .expect("one heading");
        let target = p.targets[0];
        let safe: String = [(0, 0), (1, 0), (0, 1), (1, 1)]
            .into_iter()
            .filter(|&c| c != target)
            .map(|c| format!("\n    (safe-at {})", cell(c)))
            .collect();
        let expected = format!(
            "(define (problem droneworld-scan-2x2-k1-s1)
  (:domain droneworld_scan)
  (:objects
    t1 - unit
    p_0_0 p_1_0 - position
    p_0_1 p_1_1 - position)
  (:init
    (at drone {start})
    (drone-to {heading}){safe}
    (adjacent-north p_0_0 p_0_1)
    (adjacent-south p_0_1 p_0_0)
    (adjacent-east p_0_0 p_1_0)
    (adjacent-west p_1_0 p_0_0)
    (adjacent-north p_1_0 p_1_1)
    (adjacent-south p_1_1 p_1_0)
    (adjacent-east p_0_1 p_1_1)
    (adjacent-west p_1_1 p_0_1)
    (at t1 {target}))
  (:goal (and (scanned t1) (at drone {goal}))))
",
            start = cell(p.start),
            goal = cell(p.goal),
            target = cell(target),
        );
        assert_eq!(p.pddl, expected);
    }

    #[test]
    fn headings_cover_all_four_directions() {
        let seen: HashSet<&str> = (0..64)
            .map(|seed| {
                let p = generate(&config(DroneDomain::Scan, 3, 3, 0.0, 1, seed)).unwrap();
                *HEADINGS
                    .iter()
                    .find(|h| p.pddl.contains(&format!("(drone-to {h})")))
                    .unwrap()
            })
            .collect();
        assert_eq!(seen.len(), 4);
    }

    #[test]
    fn invalid_configs_are_rejected() {
        use DroneDomain::{Scan, Simple};
        use GenerateError::*;
        let cases: Vec<(DroneworldConfig, GenerateError)> = vec![
            (
                config(Simple, 0, 5, 0.1, 0, 0),
                EmptyGrid {
                    width: 0,
                    height: 5,
                },
            ),
            (
                config(Scan, 5, 0, 0.1, 1, 0),
                EmptyGrid {
                    width: 5,
                    height: 0,
                },
            ),
            (
                config(Simple, usize::MAX, usize::MAX, 0.1, 0, 0),
                GridTooLarge {
                    width: usize::MAX,
                    height: usize::MAX,
                },
            ),
            (
                config(Simple, usize::MAX, 2, 0.1, 0, 0),
                GridTooLarge {
                    width: usize::MAX,
                    height: 2,
                },
            ),
            (
                config(Scan, 10_000_001, 1, 0.1, 0, 0),
                GridTooLarge {
                    width: 10_000_001,
                    height: 1,
                },
            ),
            (
                config(Simple, 1, 1, 0.0, 0, 0),
                GridTooSmall {
                    width: 1,
                    height: 1,
                    cells: 1,
                    targets: 0,
                },
            ),
            (
                config(Scan, 2, 2, 0.0, 3, 0),
                GridTooSmall {
                    width: 2,
                    height: 2,
                    cells: 4,
                    targets: 3,
                },
            ),
            (
                config(Scan, 3, 3, 0.0, usize::MAX, 0),
                GridTooSmall {
                    width: 3,
                    height: 3,
                    cells: 9,
                    targets: usize::MAX,
                },
            ),
            (
                config(Simple, 3, 3, 1.0, 0, 0),
                InvalidObstacleFraction(1.0),
            ),
            (
                config(Simple, 3, 3, -0.1, 0, 0),
                InvalidObstacleFraction(-0.1),
            ),
            (
                config(Scan, 3, 3, f64::INFINITY, 1, 0),
                InvalidObstacleFraction(f64::INFINITY),
            ),
            (
                config(Scan, 3, 3, f64::NEG_INFINITY, 1, 0),
                InvalidObstacleFraction(f64::NEG_INFINITY),
            ),
            (config(Simple, 3, 3, 0.1, 1, 0), TargetsInSimple(1)),
            (
                config(Simple, 3, 3, 0.1, usize::MAX, 0),
                TargetsInSimple(usize::MAX),
            ),
            (config(Scan, 1, 5, 0.0, 3, 0), Unsolvable { attempts: 1000 }),
            (
                config(Scan, 3, 3, 0.0, 7, 12),
                Unsolvable { attempts: 1000 },
            ),
        ];
        for (cfg, expected) in cases {
            assert_eq!(generate(&cfg), Err(expected), "{cfg:?}");
        }
        let nan = generate(&config(Simple, 3, 3, f64::NAN, 0, 0));
        assert!(matches!(nan, Err(InvalidObstacleFraction(f)) if f.is_nan()));
    }

    #[test]
    fn error_messages_are_clear() {
        use GenerateError::*;
        let cases = [
            (
                EmptyGrid {
                    width: 0,
                    height: 3,
                },
                "grid must have at least one column and one row, got 0x3",
            ),
            (
                GridTooLarge {
                    width: 5000,
                    height: 5000,
                },
                "grid 5000x5000 exceeds the limit of 10000000 cells",
            ),
            (
                GridTooSmall {
                    width: 2,
                    height: 1,
                    cells: 2,
                    targets: 1,
                },
                "grid 2x1 has 2 cells, too few for distinct start, goal and 1 target cells",
            ),
            (
                InvalidObstacleFraction(1.5),
                "obstacle fraction must be a finite number in [0, 1), got 1.5",
            ),
            (
                TargetsInSimple(2),
                "droneworld_simple has no targets, but 2 were requested",
            ),
            (
                Unsolvable { attempts: 1000 },
                "no solvable problem found after 1000 attempts",
            ),
        ];
        for (error, message) in cases {
            assert_eq!(error.to_string(), message);
        }
    }

    #[test]
    fn zero_target_scan_and_edge_fractions_work() {
        let p = generate(&config(DroneDomain::Scan, 4, 4, 0.0, 0, 3)).unwrap();
        assert!(!p.pddl.contains("- unit"));
        assert!(p.pddl.contains("(:goal (and (at drone "));
        for seed in 0..4 {
            match generate(&config(DroneDomain::Simple, 10, 10, 0.9999, 0, seed)) {
                Ok(p) => {
                    assert_eq!(p.obstacles.len(), 98);
                    assert_eq!(
                        p.start.0.abs_diff(p.goal.0) + p.start.1.abs_diff(p.goal.1),
                        1
                    );
                }
                Err(e) => assert_eq!(e, GenerateError::Unsolvable { attempts: 1000 }),
            }
        }
        let p = generate(&config(DroneDomain::Simple, 1, 2, 0.99, 0, 3)).unwrap();
        assert!(p.obstacles.is_empty());
    }

    #[test]
    fn huge_hopeless_grids_are_accepted_and_rejected_quickly() {
        for (w, h) in [(MAX_CELLS, 1), (3000, 3000)] {
            let started = std::time::Instant::now();
            let result = generate(&config(DroneDomain::Simple, w, h, 0.9, 0, 1));
            assert_eq!(result, Err(GenerateError::Unsolvable { attempts: 1000 }));
            assert!(started.elapsed().as_secs() < 20, "{w}x{h} took too long");
        }
    }

    #[test]
    fn obstacle_draw_is_exact_and_uniform() {
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let mut subsets: HashMap<Vec<usize>, usize> = HashMap::new();
        for _ in 0..20_000 {
            let mut draw = ObstacleDraw {
                cells: 5,
                obstacles: 2,
            };
            let picked: Vec<usize> = (0..5).filter(|_| draw.next_is_obstacle(&mut rng)).collect();
            assert_eq!(picked.len(), 2);
            assert_eq!((draw.cells, draw.obstacles), (0, 0));
            *subsets.entry(picked).or_default() += 1;
        }
        assert_eq!(subsets.len(), 10);
        for (subset, n) in subsets {
            assert!((1700..2300).contains(&n), "{subset:?} drawn {n} times");
        }
        for (n, k) in [(1, 1), (5, 5), (10, 3), (1000, 999)] {
            let drawn = draw_distinct(&mut rng, n, k);
            assert_eq!(drawn.len(), k);
            assert!(drawn.iter().all(|&c| c < n));
            assert_eq!(drawn.iter().collect::<HashSet<_>>().len(), k);
        }
    }

    #[test]
    fn large_grid_has_expected_fact_counts() {
        let cfg = config(DroneDomain::Scan, 100, 100, 0.1, 10, 2024);
        let p = generate(&cfg).unwrap();
        let facts = init_facts(&p.pddl);
        let obstacles = 999;
        assert_eq!(p.obstacles.len(), obstacles);
        assert_eq!(count(&facts, "safe-at"), 10_000 - obstacles - 10);
        let adjacency = 4 * 100 * 99;
        assert_eq!(facts.len(), 2 + (10_000 - obstacles - 10) + adjacency + 10);
    }
}

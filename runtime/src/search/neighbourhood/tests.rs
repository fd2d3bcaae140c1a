use super::*;

/// An open 8x8 grid: the state is the one-hot cell `x + 8 y`, actions 0..4 move east, west,
/// south and north; the goal is the cell `goal`.
struct Open {
    start: u32,
    goal: u32,
}

const MOVES: [(i32, i32); 4] = [(1, 0), (-1, 0), (0, 1), (0, -1)];

impl SearchTask for Open {
    type Action = u32;

    fn state_len(&self) -> usize {
        1
    }
    fn initial_state(&self) -> Vec<u64> {
        vec![1 << self.start]
    }
    fn is_goal(&self, s: &[u64]) -> bool {
        s[0] == 1 << self.goal
    }
    fn applicable(&self, s: &[u64], out: &mut Vec<u32>) {
        let cell = s[0].trailing_zeros() as i32;
        let (x, y) = (cell % 8, cell / 8);
        for (a, (dx, dy)) in MOVES.iter().enumerate() {
            if (0..8).contains(&(x + dx)) && (0..8).contains(&(y + dy)) {
                out.push(a as u32);
            }
        }
    }
    fn apply(&self, s: &[u64], a: u32, out: &mut [u64]) {
        let cell = s[0].trailing_zeros() as i32;
        let (dx, dy) = MOVES[a as usize];
        out[0] = 1 << (cell + dx + 8 * dy);
    }
}

fn reaches_goal(task: &Open, plan: &[u32]) -> bool {
    let mut s = task.initial_state();
    let mut next = vec![0];
    for &a in plan {
        let mut ok = Vec::new();
        task.applicable(&s, &mut ok);
        if !ok.contains(&a) {
            return false;
        }
        task.apply(&s, a, &mut next);
        s.clone_from(&next);
    }
    task.is_goal(&s)
}

fn states(max_states: usize) -> NeighbourhoodConfig {
    NeighbourhoodConfig {
        max_states,
        ..NeighbourhoodConfig::default()
    }
}

/// From (0, 0) to (7, 0) by way of row 3: 13 steps, where 7 do. A neighbourhood of radius
/// `r` routes through states up to `r - 1` steps from the plan (those at the radius are not
/// expanded): radius 1 (32 states) changes nothing, radius 2 (46 states) finds the way along
/// row 2 (11 steps), and radius 4 (55 states) the straight line along row 0.
#[test]
fn a_detour_three_rows_away_is_straightened() {
    let task = Open { start: 0, goal: 7 };
    let detour: Vec<u32> = [vec![2; 3], vec![0; 7], vec![3; 3]].concat();
    assert!(reaches_goal(&task, &detour));
    let check = |max_states: usize, expected: usize| {
        let plan = improve(&task, &detour, &states(max_states));
        assert!(reaches_goal(&task, &plan), "{max_states} states");
        assert_eq!(plan.len(), expected, "{max_states} states: {plan:?}");
    };
    check(0, 13);
    check(40, 13);
    check(50, 11);
    check(55, 7);
    check(100_000, 7);
}

#[test]
fn an_optimal_plan_and_an_empty_one_are_kept() {
    let task = Open { start: 9, goal: 12 };
    assert_eq!(improve(&task, &[0, 0, 0], &states(1000)), vec![0, 0, 0]);
    let here = Open { start: 5, goal: 5 };
    assert_eq!(improve(&here, &[], &states(1000)), Vec::<u32>::new());
}

#[test]
fn a_budget_that_ran_out_keeps_the_plan() {
    let task = Open { start: 0, goal: 7 };
    let detour: Vec<u32> = [vec![2; 3], vec![0; 7], vec![3; 3]].concat();
    let spent = NeighbourhoodConfig {
        budget: Budget {
            deadline: Some(std::time::Instant::now()),
            max_bytes: None,
        },
        ..states(100_000)
    };
    assert_eq!(improve(&task, &detour, &spent), detour);
}

/// The shortest path over the transitions: past the detour 0 -> 1 -> 2 -> 3 -> 4 by
/// 0 -> 5 -> 4, and none to a state the transitions do not reach.
#[test]
fn the_shortest_path_over_transitions() {
    let edges = [
        (0, 10, 1),
        (0, 11, 5),
        (1, 12, 2),
        (2, 13, 3),
        (5, 14, 4),
        (3, 15, 4),
        (1, 16, 0),
    ];
    let to = |goal: StateId| move |s: StateId| s == goal;
    assert_eq!(shortest_path(&edges, 6, to(4)), Some(vec![11, 14]));
    assert_eq!(shortest_path(&edges, 6, to(3)), Some(vec![10, 12, 13]));
    assert_eq!(shortest_path(&edges, 6, to(0)), Some(vec![]));
    assert_eq!(shortest_path(&edges[..4], 6, to(4)), None);
    assert_eq!(
        shortest_path(&edges, 6, |s| s == 3 || s == 5),
        Some(vec![11])
    );
    assert_eq!(shortest_path::<u32>(&[], 1, to(0)), Some(vec![]));
    assert_eq!(shortest_path::<u32>(&[], 1, to(2)), None);
}

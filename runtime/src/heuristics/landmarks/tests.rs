use super::*;
use gasp_compiler::{load_domain, load_problem, Source};

/// Two rooms joined by a door that must be unlocked with a key found in the first room:
/// every plan holds the key and unlocks the door before it reaches the goal.
const DOMAIN: &str =
    "(define (domain door) (:constants r0 r1) (:predicates (at ?r) (key) (open) (link ?a ?b))
  (:action take :parameters () :precondition (at r0) :effect (key))
  (:action unlock :parameters () :precondition (key) :effect (open))
  (:action walk :parameters (?a ?b) :precondition (and (at ?a) (link ?a ?b) (open))
     :effect (and (at ?b) (not (at ?a)))))";

const PROBLEM: &str = "(define (problem p) (:domain door)
  (:init (at r0) (link r0 r1)) (:goal (at r1)))";

fn task() -> Task {
    let domain = load_domain(&Source::new("d.pddl", DOMAIN.to_string())).unwrap();
    let problem = load_problem(&domain, &Source::new("p.pddl", PROBLEM.to_string())).unwrap();
    Task::ground(&domain, &problem)
}

/// The fluent `text` names: what `(take)`, `(unlock)` and `(walk r0 r1)` add, what the walk
/// deletes.
fn fluent(task: &Task, text: &str) -> FluentId {
    let (action, deleted) = match text {
        "(key)" => ("(take)", false),
        "(open)" => ("(unlock)", false),
        "(at r1)" => ("(walk r0 r1)", false),
        "(at r0)" => ("(walk r0 r1)", true),
        _ => panic!("no fluent {text}"),
    };
    let a = (0..task.actions.len())
        .find(|&a| task.action_text(a as ActionId) == action)
        .unwrap_or_else(|| panic!("no action {action}"));
    let row = if deleted {
        task.actions.del.row(a)
    } else {
        task.actions.add.row(a)
    };
    assert_eq!(row.len(), 1, "{action}");
    row[0]
}

#[test]
fn the_landmarks_are_the_facts_every_relaxed_path_to_the_goal_passes() {
    let task = task();
    let lm = LandmarkCount::new(&task);
    let mut expected: Vec<FluentId> = ["(at r0)", "(key)", "(open)", "(at r1)"]
        .iter()
        .map(|t| fluent(&task, t))
        .collect();
    expected.sort_unstable();
    assert_eq!(lm.landmarks(), expected);
}

#[test]
fn the_count_follows_the_path_and_counts_lost_goals_again() {
    let task = task();
    let mut lm = LandmarkCount::new(&task);
    let mut state = task.init.clone();
    lm.reached(0, None);
    assert_eq!(lm.evaluate(&state, None), Some(3));
    bitset::set(&mut state, fluent(&task, "(key)"));
    lm.reached(1, Some(0));
    assert_eq!(lm.evaluate(&state, None), Some(2));
    bitset::set(&mut state, fluent(&task, "(open)"));
    lm.reached(2, Some(1));
    assert_eq!(lm.evaluate(&state, None), Some(1));
    let mut moved = state.clone();
    bitset::clear(&mut moved, fluent(&task, "(at r0)"));
    bitset::set(&mut moved, fluent(&task, "(at r1)"));
    lm.reached(3, Some(2));
    assert_eq!(lm.evaluate(&moved, None), Some(0));
    lm.reached(4, Some(0));
    assert_eq!(
        lm.evaluate(&state, None),
        Some(1),
        "from the initial state's path, the same state has reached the key and the door"
    );
    let mut back = task.init.clone();
    bitset::clear(&mut back, fluent(&task, "(at r0)"));
    lm.reached(5, Some(3));
    assert_eq!(
        lm.evaluate(&back, None),
        Some(1),
        "the goal reached and lost counts again"
    );
}

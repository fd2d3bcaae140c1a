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
    let lm = LandmarkCount::new(&task, &Budget::default());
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
    let mut lm = LandmarkCount::new(&task, &Budget::default());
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

#[test]
fn a_spent_budget_keeps_the_landmarks_found_before_it_ran_out() {
    let task = task();
    let out_of_time = Budget::starting_now(Some(std::time::Duration::ZERO), None);
    let out_of_memory = Budget {
        deadline: None,
        max_bytes: Some(1),
    };
    // The memory in use fits, half as much again (room for the search) does not.
    let no_room_to_grow = Budget {
        deadline: None,
        max_bytes: Some(Budget::used_bytes() / 4 * 5),
    };
    for spent in [out_of_time, out_of_memory, no_room_to_grow] {
        let graph = LandmarkGraph::new(&task, &spent);
        assert_eq!(graph.landmarks, [fluent(&task, "(at r1)")], "{spent:?}");
        assert!(graph.orderings.is_empty());
    }
    let full = LandmarkGraph::new(&task, &Budget::default());
    assert_eq!(full.landmarks.len(), 4);
}

#[test]
fn the_door_landmarks_are_ordered_greedy_necessarily_and_naturally() {
    let task = task();
    let graph = LandmarkGraph::new(&task, &Budget::default());
    let at = |l: usize| graph.landmarks[l];
    let name = |f: FluentId| {
        ["(at r0)", "(key)", "(open)", "(at r1)"]
            .into_iter()
            .find(|t| fluent(&task, t) == f)
            .unwrap()
    };
    let mut found: Vec<(&str, &str, Ordering)> = graph
        .orderings
        .iter()
        .map(|&(a, b, k)| (name(at(a)), name(at(b)), k))
        .collect();
    found.sort();
    assert_eq!(
        found,
        [
            ("(at r0)", "(at r1)", Ordering::GreedyNecessary),
            ("(at r0)", "(key)", Ordering::GreedyNecessary),
            ("(key)", "(at r1)", Ordering::Natural),
            ("(key)", "(open)", Ordering::GreedyNecessary),
            ("(open)", "(at r1)", Ordering::GreedyNecessary),
        ]
    );
    assert_eq!(graph.is_goal, [true, false, false, false]);
    assert_eq!(at(0), fluent(&task, "(at r1)"));
}

/// Cooking needs food and dirties the kitchen; the goal is a meal in a clean kitchen, and
/// eating the food loses it.
const KITCHEN: &str = "(define (domain kitchen) (:predicates (food) (cooked) (clean))
  (:action get :parameters () :effect (food))
  (:action eat :parameters () :precondition (food) :effect (not (food)))
  (:action cook :parameters () :precondition (food) :effect (and (cooked) (not (clean))))
  (:action wipe :parameters () :effect (clean)))";

fn kitchen() -> Task {
    let domain = load_domain(&Source::new("d.pddl", KITCHEN.to_string())).unwrap();
    let problem = "(define (problem p) (:domain kitchen) (:init) (:goal (and (cooked) (clean))))";
    let problem = load_problem(&domain, &Source::new("p.pddl", problem.to_string())).unwrap();
    Task::ground(&domain, &problem)
}

fn atom(task: &Task, predicate: &str) -> FluentId {
    (0..task.num_fluents())
        .find(|&f| task.names.predicates[task.fluents[f].predicate] == predicate)
        .unwrap_or_else(|| panic!("no fluent {predicate}")) as FluentId
}

#[test]
fn an_achiever_that_deletes_a_goal_is_ordered_reasonably_before_it() {
    let task = kitchen();
    let graph = LandmarkGraph::new(&task, &Budget::default());
    let index = |p| {
        graph
            .landmarks
            .iter()
            .position(|&f| f == atom(&task, p))
            .unwrap()
    };
    let (food, cooked, clean) = (index("food"), index("cooked"), index("clean"));
    assert_eq!(graph.landmarks.len(), 3);
    assert_eq!(
        graph.orderings,
        {
            let mut o = vec![
                (food, cooked, Ordering::GreedyNecessary),
                (cooked, clean, Ordering::Reasonable),
            ];
            o.sort();
            o
        },
        "the food is needed for cooking, and cooking destroys the clean kitchen"
    );
}

#[test]
fn orderings_ask_for_landmarks_again() {
    let task = kitchen();
    let mut lm = LandmarkCount::new(&task, &Budget::default());
    let apply = |state: &[u64], name: &str| {
        let a = (0..task.actions.len() as ActionId)
            .find(|&a| task.action_text(a) == format!("({name})"))
            .unwrap();
        let mut next = state.to_vec();
        task.apply(state, a, &mut next);
        next
    };
    let init = task.init.clone();
    lm.reached(0, None);
    assert_eq!(lm.evaluate(&init, None), Some(3));
    let wiped = apply(&init, "wipe");
    lm.reached(1, Some(0));
    assert_eq!(
        lm.evaluate(&wiped, None),
        Some(3),
        "a clean kitchen before the meal is cooked does not count"
    );
    let food = apply(&init, "get");
    lm.reached(2, Some(0));
    assert_eq!(lm.evaluate(&food, None), Some(2));
    let eaten = apply(&food, "eat");
    lm.reached(3, Some(2));
    assert_eq!(
        lm.evaluate(&eaten, None),
        Some(3),
        "the food is needed again: the meal is not cooked yet"
    );
    let cooked = apply(&food, "cook");
    lm.reached(4, Some(2));
    assert_eq!(lm.evaluate(&cooked, None), Some(1));
    let fed = apply(&cooked, "eat");
    lm.reached(5, Some(4));
    assert_eq!(
        lm.evaluate(&fed, None),
        Some(1),
        "the food is not needed once the meal is cooked"
    );
    lm.reached(6, Some(5));
    assert_eq!(lm.evaluate(&apply(&fed, "wipe"), None), Some(0));
}

/// A robot on directed roads from a through b to c1 or c2 and on to g, which is blocked.
const ROADS: &str = "(define (domain roads) (:requirements :strips :negative-preconditions)
  (:predicates (at ?p) (road ?a ?b) (blocked ?p))
  (:action move :parameters (?f ?t)
     :precondition (and (at ?f) (road ?f ?t) (not (blocked ?t)))
     :effect (and (at ?t) (not (at ?f))))
  (:action unblock :parameters (?p) :precondition (blocked ?p) :effect (not (blocked ?p))))";

#[test]
fn negative_preconditions_and_transition_graphs_give_landmarks() {
    let domain = load_domain(&Source::new("d.pddl", ROADS.to_string())).unwrap();
    let problem = "(define (problem p) (:domain roads) (:objects a b c1 c2 g)
      (:init (at a) (road a b) (road b c1) (road b c2) (road c1 g) (road c2 g) (blocked g))
      (:goal (at g)))";
    let problem = load_problem(&domain, &Source::new("p.pddl", problem.to_string())).unwrap();
    let task = Task::ground(&domain, &problem);
    let n = task.num_fluents() as u32;
    let text = |l: u32| {
        let atom = &task.fluents[(l % n) as usize];
        let args: Vec<&str> = atom
            .args
            .iter()
            .map(|&o| task.names.objects[o].as_str())
            .collect();
        let name = format!(
            "({} {})",
            task.names.predicates[atom.predicate],
            args.join(" ")
        );
        if l >= n {
            format!("(not {name})")
        } else {
            name
        }
    };
    let graph = LandmarkGraph::new(&task, &Budget::default());
    let mut landmarks: Vec<String> = graph.landmarks.iter().map(|&l| text(l)).collect();
    landmarks.sort();
    assert_eq!(
        landmarks,
        [
            "(at a)",
            "(at b)",
            "(at g)",
            "(blocked g)",
            "(not (blocked g))"
        ]
    );
    let mut found: Vec<(String, String, Ordering)> = graph
        .orderings
        .iter()
        .map(|&(a, b, k)| (text(graph.landmarks[a]), text(graph.landmarks[b]), k))
        .collect();
    found.sort();
    let expected = [
        ("(at a)", "(at b)", Ordering::GreedyNecessary),
        ("(at a)", "(at g)", Ordering::Natural),
        ("(at b)", "(at g)", Ordering::Natural),
        (
            "(blocked g)",
            "(not (blocked g))",
            Ordering::GreedyNecessary,
        ),
        ("(not (blocked g))", "(at g)", Ordering::GreedyNecessary),
    ];
    assert_eq!(
        found,
        expected.map(|(a, b, k)| (a.to_string(), b.to_string(), k)),
        "b is on every road to g (its mutex group's transition graph), c1 and c2 are not"
    );
}

use std::f32::consts::FRAC_PI_4;
use std::sync::Arc;

use gasp_compiler::{
    load_domain, load_problem, Domain, GroundAtom, GroundAtomRef, GroundAtoms, Problem, Source,
};

use super::*;

use super::fixtures::{SCAN, SCAN_SIDECAR, SIMPLE, SIMPLE_3X2, SIMPLE_SIDECAR};

fn load(domain: &str, problem: &str) -> (Domain, Problem) {
    let d = load_domain(&Source::new("d.pddl", domain)).unwrap();
    let p = load_problem(&d, &Source::new("p.pddl", problem)).unwrap();
    (d, p)
}

fn layout(d: &Domain, sidecar: Option<&str>, config: GraphConfig) -> FeatureLayout {
    let spatial = sidecar.map(|s| SpatialConfig::parse(&Source::new("d.toml", s), d).unwrap());
    FeatureLayout::new(d, None, spatial, config)
}

fn owned(atoms: &GroundAtoms) -> Vec<GroundAtom> {
    atoms.iter().map(GroundAtomRef::to_owned).collect()
}

/// The graph of the initial state.
fn initial(l: &FeatureLayout, d: &Domain, p: &Problem) -> Graph {
    ProblemGraph::new(l, d, p).unwrap().encode(l, &p.init)
}

/// Checks named node features of named objects.
fn check_nodes(l: &FeatureLayout, p: &Problem, g: &Graph, expected: &[(&str, &str, f32)]) {
    for &(object, feature, value) in expected {
        let i = p.objects.iter().position(|o| o.name == object).unwrap();
        let f = l.feature_names()[0]
            .iter()
            .position(|n| n == feature)
            .unwrap();
        let found = g.node_x[i * l.node_width + f];
        assert!(
            (found - value).abs() < 1e-6,
            "{object} {feature}: {found}, expected {value}"
        );
    }
}

/// The edges as (source, target, names of the features set).
fn edges(l: &FeatureLayout, p: &Problem, g: &Graph) -> Vec<(String, String, Vec<String>)> {
    let mut out: Vec<_> = (0..g.edges())
        .map(|e| {
            let names = (0..l.edge_width)
                .filter(|&c| g.edge_x[e * l.edge_width + c] != 0.0)
                .map(|c| l.feature_names()[1][c].clone())
                .collect();
            (
                p.objects[g.src[e] as usize].name.clone(),
                p.objects[g.dst[e] as usize].name.clone(),
                names,
            )
        })
        .filter(|(_, _, names): &(String, String, Vec<String>)| !names.is_empty())
        .collect();
    out.sort();
    out
}

#[test]
fn droneworld_simple_layout_names_every_feature() {
    let (d, _) = load(SIMPLE, SIMPLE_3X2);
    let l = layout(&d, Some(SIMPLE_SIDECAR), GraphConfig::default());
    assert_eq!(
        l.feature_names()[0],
        [
            "type:object",
            "type:unit",
            "type:position",
            "x",
            "y",
            "no-coordinates",
            "goal:dx",
            "goal:dy",
            "goal:distance",
            "goal:angle"
        ]
    );
    assert_eq!(
        l.feature_names()[1],
        [
            "at[0->1]",
            "north-of[0->1]",
            "south-of[0->1]",
            "east-of[0->1]",
            "west-of[0->1]",
            "goal:at[0->1]"
        ]
    );
    assert!(l.feature_names()[2].is_empty());
    let plain = layout(
        &d,
        Some(SIMPLE_SIDECAR),
        GraphConfig {
            goal_aware: false,
            ..GraphConfig::default()
        },
    );
    assert_eq!(plain.node_width, 6);
    assert_eq!(plain.edge_width, 5);
}

#[test]
fn goal_aware_node_features_follow_the_direction_facts() {
    let (d, p) = load(SIMPLE, SIMPLE_3X2);
    let l = layout(&d, Some(SIMPLE_SIDECAR), GraphConfig::default());
    let g = initial(&l, &d, &p);
    let third = 1.0 / 3.0;
    check_nodes(
        &l,
        &p,
        &g,
        &[
            ("p_0_0", "x", 0.0),
            ("p_0_0", "y", 0.0),
            ("p_0_0", "type:position", 1.0),
            ("p_0_0", "type:unit", 0.0),
            ("p_0_0", "goal:dx", 2.0 * third),
            ("p_0_0", "goal:dy", 0.0),
            ("p_0_0", "goal:distance", 2.0 * third),
            ("p_0_0", "goal:angle", 0.0),
            ("p_1_1", "x", third),
            ("p_1_1", "y", third),
            ("p_1_1", "goal:dx", third),
            ("p_1_1", "goal:dy", -third),
            ("p_1_1", "goal:distance", 2f32.sqrt() * third),
            ("p_1_1", "goal:angle", -FRAC_PI_4),
            ("p_2_0", "goal:distance", 0.0),
            ("p_2_0", "no-coordinates", 0.0),
            ("p_2_1", "no-coordinates", 1.0),
            ("p_2_1", "goal:dx", 0.0),
            ("p_2_1", "goal:distance", 0.0),
            ("drone", "no-coordinates", 1.0),
            ("drone", "type:unit", 1.0),
            ("drone", "type:object", 1.0),
        ],
    );
}

/// Scale-free, the goal's descriptors count cells up to the horizon whatever the grid's side:
/// the cells near the goal read the same at 10x10 and at 40x40, far ones read the horizon,
/// the signs and the direction hold at any distance, and the agent's neighbours read
/// whether a step to them nears the goal.
#[test]
fn scale_free_descriptors_count_cells_up_to_the_horizon() {
    let cells = GraphConfig {
        spatial: SpatialScale::Cells {
            horizon: 4,
            headings: true,
            paths: true,
        },
        ..GraphConfig::default()
    };
    for width in [10, 40] {
        let (d, p) = load(SIMPLE, &super::fixtures::simple_grid(width));
        let l = layout(&d, Some(SIMPLE_SIDECAR), cells);
        let g = initial(&l, &d, &p);
        let far = format!("p_{}_1", width - 1);
        let w = width as f32;
        let long = ((w - 1.0) * (w - 1.0) + 1.0).sqrt();
        check_nodes(
            &l,
            &p,
            &g,
            &[
                ("p_1_0", "goal:sx", -1.0),
                ("p_1_0", "goal:sy", 0.0),
                ("p_1_0", "goal:dx", -0.25),
                ("p_1_0", "goal:dy", 0.0),
                ("p_1_0", "goal:distance", 0.25),
                ("p_1_0", "goal:ux", -1.0),
                ("p_1_0", "goal:uy", 0.0),
                ("p_3_2", "goal:sx", -1.0),
                ("p_3_2", "goal:sy", -1.0),
                ("p_3_2", "goal:dx", -0.75),
                ("p_3_2", "goal:dy", -0.5),
                ("p_3_2", "goal:distance", 1.0),
                ("p_3_2", "goal:ux", -3.0 / 13f32.sqrt()),
                ("p_3_2", "goal:uy", -2.0 / 13f32.sqrt()),
                (far.as_str(), "goal:dx", -1.0),
                (far.as_str(), "goal:dy", -0.25),
                (far.as_str(), "goal:distance", 1.0),
                (far.as_str(), "goal:ux", (1.0 - w) / long),
                (far.as_str(), "goal:uy", -1.0 / long),
                ("p_0_0", "goal:sx", 0.0),
                ("p_0_0", "goal:distance", 0.0),
                ("p_0_0", "goal:ux", 0.0),
                ("drone", "no-coordinates", 1.0),
                ("drone", "goal:sx", 0.0),
            ],
        );
        let (x, y) = (width / 2, width / 2);
        let at = |dx: i64, dy: i64| format!("p_{}_{}", x as i64 + dx, y as i64 + dy);
        let (west, east, north, south, here, beyond) = (
            at(-1, 0),
            at(1, 0),
            at(0, 1),
            at(0, -1),
            at(0, 0),
            at(-2, 0),
        );
        check_nodes(
            &l,
            &p,
            &g,
            &[
                (west.as_str(), "goal:step", 1.0),
                (south.as_str(), "goal:step", 1.0),
                (east.as_str(), "goal:step", -1.0),
                (north.as_str(), "goal:step", -1.0),
                (here.as_str(), "goal:step", 0.0),
                (beyond.as_str(), "goal:step", 0.0),
                ("p_1_0", "goal:step", 0.0),
            ],
        );
        let names = &l.feature_names()[0];
        assert!(
            !names.iter().any(|n| n == "x" || n == "goal:angle"),
            "{names:?}"
        );
        let paper = layout(&d, Some(SIMPLE_SIDECAR), GraphConfig::default());
        let g = initial(&paper, &d, &p);
        check_nodes(
            &paper,
            &p,
            &g,
            &[("p_1_0", "goal:dx", -1.0 / w), ("p_1_0", "x", 1.0 / w)],
        );
    }
}

#[test]
fn sparse_edges_are_the_facts_and_full_edges_every_pair() {
    let (d, p) = load(SIMPLE, SIMPLE_3X2);
    let l = layout(&d, Some(SIMPLE_SIDECAR), GraphConfig::default());
    let g = initial(&l, &d, &p);
    assert_eq!(
        g.edges(),
        12,
        "10 direction facts, the drone's cell, the goal cell"
    );
    let e = edges(&l, &p, &g);
    assert!(e.contains(&("drone".into(), "p_0_0".into(), vec!["at[0->1]".into()])));
    assert!(e.contains(&("drone".into(), "p_2_0".into(), vec!["goal:at[0->1]".into()])));
    assert!(e.contains(&(
        "p_0_1".into(),
        "p_0_0".into(),
        vec!["north-of[0->1]".into()]
    )));

    let full = layout(
        &d,
        Some(SIMPLE_SIDECAR),
        GraphConfig {
            mode: GraphMode::Full,
            goal_aware: true,
            spatial: SpatialScale::Side,
        },
    );
    let fg = initial(&full, &d, &p);
    assert_eq!(fg.edges(), 7 * 7);
    assert_eq!(
        edges(&full, &p, &fg),
        e,
        "the same facts on the dense graph"
    );
    assert_eq!(fg.node_x, g.node_x);
}

#[test]
fn a_state_at_the_goal_cell_shares_the_goal_edge() {
    let (d, p) = load(SIMPLE, SIMPLE_3X2);
    let l = layout(&d, Some(SIMPLE_SIDECAR), GraphConfig::default());
    let pg = ProblemGraph::new(&l, &d, &p).unwrap();
    let mut state = owned(&p.init);
    state[0].args[1] = p.objects.iter().position(|o| o.name == "p_2_0").unwrap();
    let g = pg.encode(&l, &state);
    assert_eq!(g.edges(), 11);
    assert!(edges(&l, &p, &g).contains(&(
        "drone".into(),
        "p_2_0".into(),
        vec!["at[0->1]".into(), "goal:at[0->1]".into()]
    )));
}

/// A 3x1 corridor with two targets; t2's cell comes first in row-major order.
const SCAN_3X1: &str = "(define (problem s) (:domain droneworld_scan)
  (:objects t1 t2 - unit p_0_0 p_1_0 p_2_0 - position)
  (:init (at drone p_0_0) (drone-to east) (safe-at p_0_0)
    (adjacent-east p_0_0 p_1_0) (adjacent-west p_1_0 p_0_0)
    (adjacent-east p_1_0 p_2_0) (adjacent-west p_2_0 p_1_0)
    (at t1 p_2_0) (at t2 p_1_0) (scanned t1))
  (:goal (and (scanned t1) (scanned t2) (at drone p_0_0))))";

#[test]
fn the_scanned_flag_leaves_a_target_out_of_the_slots() {
    let (d, p) = load(SCAN, SCAN_3X1);
    let l = layout(&d, Some(SCAN_SIDECAR), GraphConfig::default());
    assert_eq!(l.node_width, 4 + 5 + 5 + 3 + 4 + 4 * 5);
    assert_eq!(
        &l.feature_names()[0][4..10],
        [
            "const:drone",
            "const:north",
            "const:south",
            "const:east",
            "const:west",
            "drone-to"
        ]
    );
    let g = initial(&l, &d, &p);
    let third = 1.0 / 3.0;
    check_nodes(
        &l,
        &p,
        &g,
        &[
            ("p_0_0", "target0:done", 0.0),
            ("p_0_0", "target0:dx", third),
            ("p_2_0", "target0:angle", std::f32::consts::PI),
            ("p_0_0", "target1:done", 1.0),
            ("p_0_0", "target1:dx", 0.0),
            ("p_0_0", "target1:distance", 0.0),
            ("drone", "target0:done", 0.0),
            ("drone", "target0:dx", 0.0),
            ("p_1_0", "target2:done", 1.0),
            ("p_1_0", "drone-to", 0.0),
            ("east", "drone-to", 1.0),
            ("east", "const:east", 1.0),
            ("east", "const:west", 0.0),
            ("drone", "const:drone", 1.0),
            ("p_0_0", "const:drone", 0.0),
            ("t1", "const:drone", 0.0),
            ("t1", "goal:scanned", 1.0),
            ("t1", "scanned", 1.0),
            ("t2", "scanned", 0.0),
            ("p_0_0", "safe-at", 1.0),
            ("p_1_0", "safe-at", 0.0),
        ],
    );
}

/// A 7x1 corridor with five targets (more than the sidecar's four slots), the drone at
/// `DRONE`: t1 at x = 0, t2 at 6, t3 at 2, t4 at 5, t5 at 3.
fn corridor_of_five(drone: &str, scanned: &str) -> String {
    let cells: Vec<String> = (0..7).map(|x| format!("p_{x}_0")).collect();
    let adjacent: String = (0..6)
        .map(|x| {
            format!(
                "(adjacent-east p_{x}_0 p_{}_0) (adjacent-west p_{}_0 p_{x}_0) ",
                x + 1,
                x + 1
            )
        })
        .collect();
    format!(
        "(define (problem s) (:domain droneworld_scan)
          (:objects t1 t2 t3 t4 t5 - unit {} - position)
          (:init (at drone {drone}) (drone-to east) {adjacent} {scanned}
            (at t1 p_0_0) (at t2 p_6_0) (at t3 p_2_0) (at t4 p_5_0) (at t5 p_3_0))
          (:goal (and (scanned t1) (scanned t2) (scanned t3) (scanned t4) (scanned t5)
            (at drone p_1_0))))",
        cells.join(" ")
    )
}

/// Slots hold the open targets nearest the drone, re-chosen in every state: the dx read at
/// the drone's cell names which target each slot holds.
#[test]
fn target_slots_hold_the_nearest_open_targets() {
    let check = |drone: &str, scanned: &str, expected: [Option<i32>; 4]| {
        let (d, p) = load(SCAN, &corridor_of_five(drone, scanned));
        let l = layout(&d, Some(SCAN_SIDECAR), GraphConfig::default());
        let g = initial(&l, &d, &p);
        let from: i32 = drone[2..3].parse().unwrap();
        let slots: Vec<(&str, String, f32)> = expected
            .iter()
            .enumerate()
            .flat_map(|(slot, x)| {
                let (done, dx) = match x {
                    Some(x) => (0.0, (x - from) as f32 / 7.0),
                    None => (1.0, 0.0),
                };
                [
                    (drone, format!("target{slot}:done"), done),
                    (drone, format!("target{slot}:dx"), dx),
                ]
            })
            .collect();
        let slots: Vec<(&str, &str, f32)> =
            slots.iter().map(|(o, f, v)| (*o, f.as_str(), *v)).collect();
        check_nodes(&l, &p, &g, &slots);
    };
    check("p_1_0", "", [Some(0), Some(2), Some(3), Some(5)]);
    check("p_4_0", "", [Some(3), Some(5), Some(2), Some(6)]);
    check("p_6_0", "", [Some(6), Some(5), Some(3), Some(2)]);
    check(
        "p_4_0",
        "(scanned t5) (scanned t4)",
        [Some(2), Some(6), Some(0), None],
    );
    check(
        "p_4_0",
        "(scanned t1) (scanned t2) (scanned t3) (scanned t4) (scanned t5)",
        [None; 4],
    );
}

fn node_rows(l: &FeatureLayout, g: &Graph) -> Vec<Vec<u32>> {
    let mut rows: Vec<Vec<u32>> = g
        .node_x
        .chunks(l.node_width)
        .map(|r| r.iter().map(|x| x.to_bits()).collect())
        .collect();
    rows.sort();
    rows
}

/// Two states that differ only in the drone's heading: the constants' identity columns keep
/// them from being the same graph with the headings renamed.
#[test]
fn states_that_differ_only_in_a_constant_are_different_graphs() {
    let (d, p) = load(SCAN, SCAN_3X1);
    let l = layout(&d, Some(SCAN_SIDECAR), GraphConfig::default());
    let pg = ProblemGraph::new(&l, &d, &p).unwrap();
    let heading = |name: &str| {
        let dir = p.objects.iter().position(|o| o.name == name).unwrap();
        let mut state = owned(&p.init);
        let at = state
            .iter()
            .position(|a| d.predicates[a.predicate].name == "drone-to")
            .unwrap();
        state[at].args[0] = dir;
        pg.encode(&l, &state)
    };
    let (north, south) = (heading("north"), heading("south"));
    assert_eq!(
        (north.src.clone(), north.edge_x.clone()),
        (south.src.clone(), south.edge_x.clone())
    );
    assert_ne!(node_rows(&l, &north), node_rows(&l, &south));
    let plain = |g: &Graph| -> Vec<Vec<u32>> {
        let mut rows: Vec<Vec<u32>> = node_rows(&l, g)
            .into_iter()
            .map(|mut r| {
                r.drain(l.constant_base()..l.predicate_base());
                r
            })
            .collect();
        rows.sort();
        rows
    };
    assert_eq!(
        plain(&north),
        plain(&south),
        "without the identities they are isomorphic"
    );
}

#[test]
fn grid_errors_are_reported() {
    let (d, _) = load(SIMPLE, SIMPLE_3X2);
    let l = layout(&d, Some(SIMPLE_SIDECAR), GraphConfig::default());
    let check = |problem: &str, expected: GraphError| {
        let p = load_problem(&d, &Source::new("p.pddl", problem)).unwrap();
        assert_eq!(ProblemGraph::new(&l, &d, &p).unwrap_err(), expected);
    };
    check(
        "(define (problem g) (:domain droneworld_simple_dir)
          (:objects drone - unit a b c - position)
          (:init (at drone a) (north-of b a) (north-of c b) (north-of c a))
          (:goal (at drone c)))",
        GraphError::Grid(GridError::Inconsistent { cell: "a".into() }),
    );
    check(
        "(define (problem g) (:domain droneworld_simple_dir)
          (:objects drone - unit a b - position)
          (:init (at drone a) (north-of b a))
          (:goal (and (at drone a) (at drone b))))",
        GraphError::Grid(GridError::ManyGoalCells { count: 2 }),
    );
    let (sd, _) = load(SCAN, SCAN_3X1);
    let p = load_problem(&sd, &Source::new("p.pddl", SCAN_3X1)).unwrap();
    assert!(matches!(
        ProblemGraph::new(&l, &sd, &p).unwrap_err(),
        GraphError::WrongDomain { .. }
    ));
}

#[test]
fn sidecar_errors_point_at_the_offending_text() {
    let (d, _) = load(SIMPLE, SIMPLE_3X2);
    let check = |text: &str, line_col: (usize, usize), snippet: &str, message: &str| {
        let source: Arc<Source> = Source::new("d.toml", text);
        let e = SpatialConfig::parse(&source, &d).unwrap_err();
        let loc = e.location();
        assert_eq!((loc.line, loc.col), line_col, "{text}: {e}");
        assert_eq!(e.snippet(), snippet, "{text}");
        assert!(e.to_string().contains(message), "{e}");
    };
    let step = |body: &str| format!("[[step]]\n{body}\n");
    check(
        &step("predicate = \"up-of\"\nfrom = 1\nto = 0\ndx = 0\ndy = 1"),
        (2, 13),
        "\"up-of\"",
        "unknown predicate `up-of`",
    );
    check(
        &step("predicate = \"north-of\"\nfrom = 2\nto = 0\ndx = 0\ndy = 1"),
        (3, 8),
        "2",
        "argument position 2 is out of range",
    );
    check(
        &step("predicate = \"north-of\"\nfrom = 0\nto = 0\ndx = 0\ndy = 1"),
        (4, 6),
        "0",
        "must be different",
    );
    check(
        &step("predicate = \"north-of\"\nfrom = 1\nto = 0\ndx = 0\ndy = 1\nextra = 3"),
        (7, 1),
        "extra",
        "unknown field `extra`",
    );
    check("[[step]\n", (1, 7), "]", "invalid sidecar");
    check(
        &format!(
            "{}[targets]\npredicate = \"at\"\nobject = 0\nlocated_by = \"at\"\nlocated_object = 0\nlocated_cell = 1\nslots = 0\n",
            step("predicate = \"north-of\"\nfrom = 1\nto = 0\ndx = 0\ndy = 1")
        ),
        (13, 9),
        "0",
        "`slots` must be between 1 and 64",
    );
    check(
        &step("predicate = \"north-of\"\nfrom = \"one\"\nto = 0\ndx = 0\ndy = 1"),
        (3, 8),
        "\"one\"",
        "invalid type",
    );
}

#[test]
fn a_batch_renumbers_nodes_and_segments_by_graph() {
    let (d, p) = load(SIMPLE, SIMPLE_3X2);
    let l = layout(&d, Some(SIMPLE_SIDECAR), GraphConfig::default());
    let g = initial(&l, &d, &p);
    let b = Batch::new(&[&g, &g], l.widths());
    assert_eq!((b.graphs, b.nodes, b.edges), (2, 14, 24));
    assert_eq!(b.node_offsets, [0, 7, 14]);
    assert_eq!(b.src[12], g.src[0] + 7);
    assert_eq!(&b.node_graph[5..9], &[0, 0, 1, 1]);
    assert_eq!(b.edge_graph[11..13], [0, 1]);
    assert_eq!(b.node_x.shape(), (10, 14));
    assert_eq!(
        b.node_x[(3, 8)],
        g.node_x[10 + 3],
        "column = node, row = feature"
    );
    let actions = ActionLayout::new(&d);
    assert_eq!(actions.width, 4 + 2 * 5);
    assert_eq!(actions.max_arity, 3);
    let a = [ActionRef {
        schema: 1,
        args: vec![0, 1, 4],
    }];
    let ab = ActionBatch::new(&actions, &b, &[&a, &a]);
    assert_eq!(ab.actions, 2);
    assert_eq!(&*ab.state, &[0, 1]);
    assert_eq!(&*ab.args[2].1, &[4, 11]);
    assert_eq!(ab.x[(1, 1)], 1.0);
    assert_eq!(ab.x[(0, 1)], 0.0);
}

/// The same facts listed in another order give the same graph, bit for bit.
#[test]
fn the_graph_does_not_depend_on_the_order_of_the_facts() {
    let (d, p) = load(SIMPLE, SIMPLE_3X2);
    let l = layout(&d, Some(SIMPLE_SIDECAR), GraphConfig::default());
    let g = initial(&l, &d, &p);
    let mut reversed = p.clone();
    let mut atoms = owned(&p.init);
    atoms.reverse();
    reversed.init = atoms.into_iter().collect();
    assert_ne!(reversed.init, p.init);
    assert_eq!(initial(&l, &d, &reversed), g);
}

/// Target slots beyond the problem's targets read as done (nothing left to scan there).
#[test]
fn empty_target_slots_are_done() {
    let (d, p) = load(SCAN, SCAN_3X1);
    let l = layout(&d, Some(SCAN_SIDECAR), GraphConfig::default());
    let g = initial(&l, &d, &p);
    check_nodes(
        &l,
        &p,
        &g,
        &[
            ("p_0_0", "target2:done", 1.0),
            ("p_0_0", "target3:done", 1.0),
            ("p_0_0", "target3:dx", 0.0),
            ("p_0_0", "target3:distance", 0.0),
        ],
    );
}

/// Targets located by a static predicate get their offsets from the problem's facts.
#[test]
fn a_static_locator_places_targets() {
    let domain = "(define (domain spot) (:types cell thing)
      (:predicates (east ?a ?b - cell) (in ?t - thing ?c - cell) (here ?c - cell) (seen ?t - thing))
      (:action go :parameters (?a ?b - cell) :precondition (and (here ?a) (east ?a ?b))
        :effect (and (not (here ?a)) (here ?b)))
      (:action look :parameters (?t - thing ?c - cell) :precondition (and (here ?c) (in ?t ?c))
        :effect (seen ?t)))";
    let sidecar = "[[step]]\npredicate = \"east\"\nfrom = 0\nto = 1\ndx = 1\ndy = 0\n
[targets]\npredicate = \"seen\"\nobject = 0\nlocated_by = \"in\"\nlocated_object = 0\nlocated_cell = 1\nslots = 1\n";
    let problem = "(define (problem s) (:domain spot) (:objects a b c - cell x - thing)
      (:init (here a) (east a b) (east b c) (in x c)) (:goal (seen x)))";
    let (d, p) = load(domain, problem);
    let l = layout(&d, Some(sidecar), GraphConfig::default());
    let g = initial(&l, &d, &p);
    check_nodes(
        &l,
        &p,
        &g,
        &[
            ("a", "target0:dx", 2.0 / 3.0),
            ("b", "target0:dx", 1.0 / 3.0),
            ("c", "target0:distance", 0.0),
            ("a", "target0:done", 0.0),
        ],
    );
}

/// A full graph over more than 2^16 objects would need more than 2^32 edges: refused before
/// anything is allocated.
#[test]
fn a_full_graph_beyond_32_bit_edge_ids_is_refused() {
    let (d, _) = load(SIMPLE, SIMPLE_3X2);
    let cells: Vec<String> = (0..65_536).map(|i| format!("c{i}")).collect();
    let problem = format!(
        "(define (problem big) (:domain droneworld_simple_dir)
          (:objects drone - unit {} - position) (:init (at drone c0)) (:goal (at drone c1)))",
        cells.join(" ")
    );
    let p = load_problem(&d, &Source::new("p.pddl", problem)).unwrap();
    let full = layout(
        &d,
        None,
        GraphConfig {
            mode: GraphMode::Full,
            goal_aware: true,
            spatial: SpatialScale::Side,
        },
    );
    assert_eq!(
        ProblemGraph::new(&full, &d, &p).unwrap_err(),
        GraphError::TooLarge {
            objects: 65_537,
            edges: 65_537u128 * 65_537
        }
    );
}

/// Bytes a graph's vectors hold, by their capacities.
fn allocated(g: &Graph) -> u64 {
    4 * (g.node_x.capacity()
        + g.src.capacity()
        + g.dst.capacity()
        + g.edge_x.capacity()
        + g.global_x.capacity()) as u64
}

/// The size of a full graph is known from its objects alone, and the bytes of a graph from
/// its size: in full mode and in sparse mode (where the 3x2 grid relates each ordered pair by
/// one atom at most, so its edges are its binary atoms: 10 adjacency facts, the drone's
/// position and its goal), with and without goal features.
#[test]
fn graph_sizes_and_bytes_are_known_before_building() {
    let (d, p) = load(SIMPLE, SIMPLE_3X2);
    for goal_aware in [true, false] {
        for mode in [GraphMode::Full, GraphMode::Sparse] {
            let l = layout(
                &d,
                Some(SIMPLE_SIDECAR),
                GraphConfig {
                    mode,
                    goal_aware,
                    spatial: SpatialScale::Side,
                },
            );
            let g = initial(&l, &d, &p);
            let size = match mode {
                GraphMode::Full => BatchSize::full(p.objects.len(), 0).unwrap(),
                GraphMode::Sparse => BatchSize {
                    graphs: 1,
                    nodes: p.objects.len(),
                    edges: 11 + usize::from(goal_aware),
                    actions: 0,
                },
            };
            assert_eq!((size.nodes, size.edges), (g.nodes, g.edges()), "{mode:?}");
            assert_eq!(size.graph_bytes(&l), allocated(&g), "{mode:?}");
            assert_eq!(size.times(3).graph_bytes(&l), 3 * allocated(&g), "{mode:?}");
        }
    }
    assert_eq!(
        BatchSize::full(65_537, 0).unwrap_err(),
        GraphError::TooLarge {
            objects: 65_537,
            edges: 65_537u128 * 65_537
        }
    );
    assert_eq!(BatchSize::full(65_535, 0).unwrap().edges, 65_535 * 65_535);
}

/// Scale-free, droneworld_scan's agent neighbours read whether a step to them nears the goal
/// and each target slot's target: the target lies south-west of the drone and the goal
/// north-east, and a slot with no target left reads done with no step. With `headings`, each
/// heading constant reads the step of the neighbour in its direction; without, zero. Without
/// obstacles, moves and Manhattan cells count the same steps.
#[test]
fn the_step_descriptor_is_set_towards_the_goal_and_every_target() {
    let (d, p) = load(SCAN, &super::fixtures::scan_grid(9));
    for (headings, paths) in [(false, false), (true, false), (true, true)] {
        let cells = GraphConfig {
            spatial: SpatialScale::Cells {
                horizon: 4,
                headings,
                paths,
            },
            ..GraphConfig::default()
        };
        let l = layout(&d, Some(SCAN_SIDECAR), cells);
        let g = initial(&l, &d, &p);
        let mut expected = Vec::new();
        for (cell, heading, towards_goal) in [
            ("p_5_4", "east", 1.0),
            ("p_4_5", "north", 1.0),
            ("p_3_4", "west", -1.0),
            ("p_4_3", "south", -1.0),
        ] {
            expected.push((cell, "goal:step", towards_goal));
            expected.push((cell, "target0:step", -towards_goal));
            expected.push((cell, "target1:step", 0.0));
            expected.push((cell, "target1:done", 1.0));
            let read = if headings { towards_goal } else { 0.0 };
            expected.push((heading, "goal:step", read));
            expected.push((heading, "target0:step", -read));
            expected.push((heading, "target1:step", 0.0));
        }
        expected.extend([
            ("p_4_4", "goal:step", 0.0),
            ("p_4_4", "target0:step", 0.0),
            ("p_2_4", "target0:step", 0.0),
            ("p_4_4", "target0:done", 0.0),
            ("drone", "goal:step", 0.0),
            ("drone", "target0:step", 0.0),
        ]);
        check_nodes(&l, &p, &g, &expected);
    }
}

/// Counted in moves, `step` goes around what the agent cannot enter, and the target slots
/// hold the targets nearest in moves. On droneworld_scan 5x5 the drone at p_2_2 has unsafe
/// cells east (p_3_1 ... p_3_3) and north (p_2_3, p_1_3, p_0_3) of it: the goal p_4_4 is
/// 2+2 Manhattan cells north-east but 8 moves away by the south, and target t2 at p_2_4 is 2
/// cells north but 10 moves away (to p_3_4 beside it), so t1 in the corner p_0_0 (4 either
/// way) comes first.
#[test]
fn steps_in_moves_go_around_cells_the_agent_cannot_enter() {
    let mut text = super::fixtures::scan_grid(5)
        .replace("t1 - unit", "t1 t2 - unit")
        .replace("(at t1 p_0_0)", "(at t1 p_0_0) (at t2 p_2_4)")
        .replace("(scanned t1)", "(scanned t1) (scanned t2)");
    for wall in ["p_3_1", "p_3_2", "p_3_3", "p_2_3", "p_1_3", "p_0_3"] {
        text = text.replace(&format!("(safe-at {wall})\n"), "");
    }
    let (d, p) = load(SCAN, &text);
    for paths in [false, true] {
        let cells = GraphConfig {
            spatial: SpatialScale::Cells {
                horizon: 4,
                headings: true,
                paths,
            },
            ..GraphConfig::default()
        };
        let l = layout(&d, Some(SCAN_SIDECAR), cells);
        let g = initial(&l, &d, &p);
        let (by_moves, by_cells) = (f32::from(paths), f32::from(!paths));
        let mut expected = Vec::new();
        for (cell, heading, goal, first) in [
            ("p_2_1", "south", 2.0 * by_moves - 1.0, 2.0 * by_moves - 1.0),
            ("p_1_2", "west", -1.0, 2.0 * by_moves - 1.0),
            ("p_3_2", "east", 2.0 * by_cells - 1.0, -1.0),
            ("p_2_3", "north", 2.0 * by_cells - 1.0, 1.0 - 2.0 * by_moves),
        ] {
            expected.extend([
                (cell, "goal:step", goal),
                (heading, "goal:step", goal),
                (cell, "target0:step", first),
                (heading, "target0:step", first),
            ]);
        }
        expected.extend([
            ("p_2_2", "target0:sx", -by_moves),
            ("p_2_2", "target0:sy", by_cells - by_moves),
            ("p_2_2", "target1:sx", -by_cells),
            ("p_2_2", "target1:sy", by_moves - by_cells),
        ]);
        check_nodes(&l, &p, &g, &expected);
    }
}

/// What the agent's moves ask of the cell they enter: droneworld_scan's forward moves
/// `(safe-at ?to)` (not `(drone-to north)`, which a state changes, nor the step fact);
/// droneworld_simple's nothing.
#[test]
fn entries_are_the_static_guards_of_the_cell_a_move_enters() {
    let check = |domain: &str, sidecar: &str, expected: &[((i32, i32), &[&str])]| {
        let d = load_domain(&Source::new("d.pddl", domain)).unwrap();
        let s = SpatialConfig::parse(&Source::new("d.toml", sidecar), &d).unwrap();
        let found: Vec<((i32, i32), Vec<String>)> = s
            .entries(&d)
            .into_iter()
            .map(|e| {
                let guards = e.guards.iter().map(|(predicate, args)| {
                    let args: Vec<&str> = args
                        .iter()
                        .map(|a| a.map_or("?to", |c| d.constants[c].name.as_str()))
                        .collect();
                    format!("({} {})", d.predicates[*predicate].name, args.join(" "))
                });
                (e.direction, guards.collect())
            })
            .collect();
        let expected: Vec<((i32, i32), Vec<String>)> = expected
            .iter()
            .map(|(dir, g)| (*dir, g.iter().map(|s| s.to_string()).collect()))
            .collect();
        assert_eq!(found, expected, "{}", d.name);
    };
    let safe: &[&str] = &["(safe-at ?to)"];
    check(
        SCAN,
        SCAN_SIDECAR,
        &[
            ((0, 1), safe),
            ((1, 0), safe),
            ((0, -1), safe),
            ((-1, 0), safe),
        ],
    );
    check(
        SIMPLE,
        SIMPLE_SIDECAR,
        &[((0, 1), &[]), ((0, -1), &[]), ((1, 0), &[]), ((-1, 0), &[])],
    );
}

/// A heading is a constant that guards the agent's moves in one direction: droneworld_scan's
/// four, not its drone (in every move); droneworld_simple has none.
#[test]
fn headings_are_the_constants_that_guard_one_direction_of_moves() {
    let check = |domain: &str, sidecar: &str, expected: &[(&str, (i32, i32))]| {
        let d = load_domain(&Source::new("d.pddl", domain)).unwrap();
        let s = SpatialConfig::parse(&Source::new("d.toml", sidecar), &d).unwrap();
        let found: Vec<(&str, (i32, i32))> = s
            .headings(&d)
            .into_iter()
            .map(|(c, dir)| (d.constants[c].name.as_str(), dir))
            .collect();
        assert_eq!(found, expected, "{}", d.name);
    };
    check(
        SCAN,
        SCAN_SIDECAR,
        &[
            ("north", (0, 1)),
            ("south", (0, -1)),
            ("east", (1, 0)),
            ("west", (-1, 0)),
        ],
    );
    check(SIMPLE, SIMPLE_SIDECAR, &[]);
}

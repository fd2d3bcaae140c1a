use super::*;

const GBFS_GNN: Planner = Planner::Learned(LearnedPlanner::GbfsGnn, Network::Trained);
const POLICY: Planner = Planner::Learned(LearnedPlanner::Policy, Network::Trained);

fn record(
    planner: Planner,
    seed: u64,
    solved: bool,
    expanded: u64,
    wall_s: f64,
    length: usize,
) -> RunRecord {
    RunRecord {
        planner,
        size: 25,
        seed,
        problem: format!("p{seed}.pddl"),
        status: if solved { "solved" } else { "time-limit" }.into(),
        solved,
        expanded: Some(expanded),
        wall_s,
        plan_length: solved.then_some(length),
    }
}

#[test]
fn the_table_counts_validated_plans_and_divides_by_the_optimal_lengths() {
    let records = [
        record(Planner::Bfs, 1, true, 900, 0.5, 10),
        record(Planner::Bfs, 2, false, 5000, 2.0, 0),
        record(Planner::Bfs, 3, true, 800, 0.4, 20),
        record(GBFS_GNN, 1, true, 10, 0.1, 11),
        record(GBFS_GNN, 2, true, 30, 0.3, 40),
        record(GBFS_GNN, 3, false, 99, 2.0, 0),
    ];
    let rows = summarize(&records, &[GBFS_GNN, Planner::Bfs], &[25]);
    let gnn = &rows[0];
    assert_eq!((gnn.planner, gnn.problems, gnn.solved), (GBFS_GNN, 3, 2));
    assert_eq!(gnn.median_expanded, Some(20.0));
    assert_eq!(gnn.mean_expanded, Some(20.0));
    assert!((gnn.mean_wall_s.unwrap() - 0.2).abs() < 1e-12);
    assert_eq!(gnn.mean_plan_length, Some(25.5));
    assert_eq!((gnn.length_ratio, gnn.ratio_problems), (Some(1.1), 1));
    let bfs = &rows[1];
    assert_eq!((bfs.solved, bfs.median_expanded), (2, Some(850.0)));
    assert_eq!((bfs.length_ratio, bfs.ratio_problems), (Some(1.0), 2));
    let csv = summary_csv(&rows);
    assert_eq!(
        csv.lines().nth(1),
        Some("gbfs-gnn,25,3,2,0.6667,20.0,20.0,0.2000,25.50,1.1000,1")
    );
    assert_eq!(
        summary_table(&rows),
        "size  planner   solved  success  median exp  mean exp  mean s  mean len    len/opt\n  \
         25  gbfs-gnn     2/3      67%          20        20   0.200      25.5  1.100 (1)\n  \
         25  bfs          2/3      67%         850       850   0.450      15.0  1.000 (2)\n"
    );
}

#[test]
fn a_success_curve_rises_by_each_solved_problem_over_all_problems() {
    let records = [
        record(Planner::GbfsFf, 1, true, 5, 0.3, 1),
        record(Planner::GbfsFf, 2, false, 5, 9.0, 1),
        record(Planner::GbfsFf, 3, true, 5, 0.1, 1),
        record(Planner::GbfsFf, 4, true, 5, 0.2, 1),
        record(Planner::Bfs, 1, true, 5, 0.05, 1),
    ];
    let curve = success_curve(&records, Planner::GbfsFf, |r| Some(r.wall_s));
    assert_eq!(curve, [(0.1, 25.0), (0.2, 50.0), (0.3, 75.0)]);
    assert!(success_curve(&records, POLICY, |r| Some(r.wall_s)).is_empty());
}

#[test]
fn csv_fields_with_separators_are_quoted() {
    let mut r = record(POLICY, 7, false, 3, 0.25, 0);
    r.problem = "a,\"b\".pddl".into();
    assert_eq!(
        runs_csv(&[r]).lines().nth(1),
        Some("policy,25,7,\"a,\"\"b\"\".pddl\",time-limit,false,3,0.250000,")
    );
}

#[test]
fn sizes_and_counts_out_of_range_are_usage_errors() {
    let config = |sizes: Vec<usize>, n: usize, domain: EvalDomain| EvalConfig {
        domain,
        sizes,
        n,
        targets: (1, 3),
        obstacles: 0.1,
        time_limit: None,
        fast_downward: None,
        budget: Budget::UNLIMITED,
    };
    let simple = EvalDomain::Drones(DroneDomain::Simple);
    let check = |c: EvalConfig, expected: &str| match problems(&c, Path::new("/nonexistent")) {
        Err(Error::Usage(m)) => assert_eq!(m, expected),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("accepted: {expected}"),
    };
    check(
        config(vec![25], 0, simple),
        "--n must be between 1 and 10000, not 0",
    );
    check(
        config(vec![25], 10_001, simple),
        "--n must be between 1 and 10000, not 10001",
    );
    check(
        config(vec![], 5, simple),
        "--widths needs at least one size",
    );
    check(
        config(vec![25, 1], 5, simple),
        "--widths: 1 is out of range; sizes must be between 2 and 3162",
    );
    check(
        config(vec![0], 5, EvalDomain::Blocksworld),
        &format!(
            "--widths: 0 is out of range; sizes must be between 1 and {}",
            blocksworld::MAX_BLOCKS
        ),
    );
    let made = problems(&config(vec![4, 5], 3, simple), Path::new("/d")).unwrap();
    assert_eq!(made.len(), 6);
    assert!(made.iter().all(|p| p.seed >= EVAL_SEEDS));
    assert_eq!((made[0].size, made[3].size), (4, 5));
}

#[test]
fn a_rejected_plan_makes_the_run_invalid_and_counts_no_length() {
    let steps = ["(a)".to_string(), "(b)".to_string()];
    for (plan, valid, expected) in [
        (Some(&steps[..]), true, ("solved", Some(2))),
        (Some(&steps[..]), false, ("invalid-plan", None)),
        (None, false, ("solved", None)),
    ] {
        let (status, length) = checked("solved".into(), plan, valid);
        assert_eq!((status.as_str(), length), expected, "{plan:?} {valid}");
    }
}

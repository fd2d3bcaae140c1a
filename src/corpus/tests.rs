use super::*;

fn record(planner: &str, family: &str, problem: &str, length: Option<usize>) -> CorpusRecord {
    CorpusRecord {
        planner: planner.into(),
        family: family.into(),
        problem: problem.into(),
        status: if length.is_some() {
            "solved"
        } else {
            "time-limit"
        }
        .into(),
        solved: length.is_some(),
        expanded: length.map(|l| l as u64 * 10),
        wall_s: 0.5,
        plan_length: length,
    }
}

fn planners(names: &[&str]) -> Vec<CorpusPlanner> {
    names
        .iter()
        .map(|n| CorpusPlanner::parse(n).unwrap())
        .collect()
}

#[test]
fn planner_names_parse_into_overrides_of_the_defaults() {
    let p = CorpusPlanner::parse("gbfs-ff:eager:fifo:neighbourhood=0").unwrap();
    let options = GreedyOptions {
        evaluation: Some(Evaluation::Eager),
        ties: Some(TieBreak::Fifo),
        neighbourhood: Some(0),
        landmarks: None,
        restart_after: None,
    };
    assert_eq!(p.kind, PlannerKind::GbfsFf(options));
    assert_eq!(
        options.config(Budget::UNLIMITED).neighbourhood.max_states,
        0
    );
    let config = GreedyOptions::default().config(Budget::UNLIMITED);
    let plain = classical(Algorithm::GbfsFf, Budget::UNLIMITED);
    assert_eq!(
        (config.evaluation, config.ties),
        (plain.evaluation, plain.ties)
    );
    assert_eq!(
        (config.landmarks, config.restart_after),
        (true, Some(engine::RESTART_AFTER))
    );
    let config_of = |text: &str| match CorpusPlanner::parse(text).unwrap().kind {
        PlannerKind::GbfsFf(o) => o.config(Budget::UNLIMITED),
        PlannerKind::LamaFirst => panic!("{text}"),
    };
    let c = config_of("gbfs-ff:landmarks:restart=0");
    assert_eq!((c.landmarks, c.restart_after), (true, None));
    let c = config_of("gbfs-ff:no-landmarks");
    assert_eq!((c.landmarks, c.restart_after), (false, None));
    let c = config_of("gbfs-ff:eager");
    assert_eq!((c.evaluation, c.landmarks), (Evaluation::Eager, false));
    let c = config_of("gbfs-ff:restart=7");
    assert_eq!((c.landmarks, c.restart_after), (true, Some(7)));
    assert_eq!(
        CorpusPlanner::parse("lama-first").unwrap().kind,
        PlannerKind::LamaFirst
    );
    for bad in [
        "gbfs-ff:quick",
        "gbfs-ff:neighbourhood=many",
        "gbfs-ff:restart=soon",
        "gbfs-ff:eager:landmarks",
        "lama-first:eager",
        "astar",
        "",
    ] {
        let e = CorpusPlanner::parse(bad).unwrap_err().to_string();
        assert!(e.starts_with("--planners: "), "{bad}: {e}");
    }
}

#[test]
fn the_config_refuses_repeats_and_lama_first_without_fast_downward() {
    let config = |names: &[&str], fd: Option<&str>| CorpusConfig {
        planners: planners(names),
        time_limit: None,
        fast_downward: fd.map(PathBuf::from),
        work_dir: PathBuf::from("."),
        budget: Budget::UNLIMITED,
    };
    assert!(config(&["gbfs-ff", "gbfs-ff:eager"], None).check().is_ok());
    assert!(config(&[], None).check().is_err());
    let twice = config(&["gbfs-ff", "gbfs-ff"], None).check().unwrap_err();
    assert!(twice.to_string().contains("given twice"), "{twice}");
    let lama = config(&["gbfs-ff", "lama-first"], None)
        .check()
        .unwrap_err();
    assert!(lama.to_string().contains("fast-downward"), "{lama}");
    let with = config(&["gbfs-ff", "lama-first"], Some("/bin/fd"));
    assert_eq!((with.check().is_ok(), with.reference()), (true, 1));
    assert_eq!(config(&["gbfs-ff:eager", "gbfs-ff"], None).reference(), 0);
}

#[test]
fn the_table_counts_coverage_and_compares_lengths_where_both_solved() {
    let records = [
        record("gbfs-ff", "blocks", "p1", Some(20)),
        record("lama-first", "blocks", "p1", Some(10)),
        record("gbfs-ff", "blocks", "p2", Some(30)),
        record("lama-first", "blocks", "p2", None),
        record("gbfs-ff", "grid", "p1", Some(5)),
        record("lama-first", "grid", "p1", Some(10)),
        record("gbfs-ff", "grid", "p2", None),
        record("lama-first", "grid", "p2", Some(7)),
        record("gbfs-ff", "grid", "p3", Some(9)),
        record("lama-first", "grid", "p3", Some(9)),
    ];
    let ps = planners(&["gbfs-ff", "lama-first"]);
    let rows = summarize(&records, &ps, 1);
    assert_eq!(rows.len(), 3);
    let (blocks, grid, total) = (&rows[0], &rows[1], &rows[2]);
    assert_eq!(blocks.family.as_deref(), Some("blocks"));
    assert_eq!((blocks.problems, blocks.planners[0].solved), (2, 2));
    assert_eq!(blocks.planners[1].solved, 1);
    assert_eq!(blocks.planners[0].ratios, vec![2.0]);
    assert!(blocks.planners[1].ratios.is_empty());
    assert_eq!(grid.planners[0].ratios, vec![0.5, 1.0]);
    assert_eq!(grid.planners[0].median_ratio(), Some(0.75));
    assert_eq!((total.family.as_deref(), total.problems), (None, 5));
    assert_eq!((total.planners[0].solved, total.planners[1].solved), (4, 4));
    assert_eq!(total.planners[0].ratios, vec![2.0, 0.5, 1.0]);
    assert_eq!(total.planners[0].ratio_range(), Some((0.5, 2.0)));
    assert_eq!(total.planners[0].wall_s, 2.5);
    assert_eq!(
        summary_table(&rows, 1),
        "family  problems  gbfs-ff  len/lama-first  lama-first\n\
         blocks         2        2        2.00 (1)           1\n\
         grid           3        2        0.75 (2)           3\n\
         total          5        4        1.00 (3)           4\n\
         gbfs-ff: 4/5 solved in 2.5 s; plan length over lama-first's 0.50x-2.00x\n\
         lama-first: 4/5 solved in 2.5 s\n"
    );
    assert_eq!(
        runs_csv(&records[..2]),
        "planner,family,problem,status,solved,expanded,wall_s,plan_length\n\
         gbfs-ff,blocks,p1,solved,true,200,0.500000,20\n\
         lama-first,blocks,p1,solved,true,100,0.500000,10\n"
    );
}

const DOMAIN: &str = "(define (domain switch) (:predicates (on ?x) (off ?x)) \
    (:action turn :parameters (?x) :precondition (off ?x) :effect (and (on ?x) (not (off ?x)))))";

fn problem(lights: usize) -> String {
    let objects: Vec<String> = (0..lights).map(|i| format!("l{i}")).collect();
    let init: Vec<String> = objects.iter().map(|o| format!("(off {o})")).collect();
    let goal: Vec<String> = objects.iter().map(|o| format!("(on {o})")).collect();
    format!(
        "(define (problem p) (:domain switch) (:objects {}) (:init {}) (:goal (and {})))",
        objects.join(" "),
        init.join(" "),
        goal.join(" ")
    )
}

#[test]
fn the_corpus_is_every_problem_beside_a_domain_and_each_run_is_validated() {
    let root = tempfile::tempdir().unwrap();
    let family = root.path().join("switch");
    std::fs::create_dir(&family).unwrap();
    std::fs::create_dir(root.path().join("no-domain")).unwrap();
    std::fs::write(root.path().join("no-domain/p1.pddl"), problem(1)).unwrap();
    std::fs::write(family.join("domain.pddl"), DOMAIN).unwrap();
    std::fs::write(family.join("p2.pddl"), problem(2)).unwrap();
    std::fs::write(family.join("p1.pddl"), problem(1)).unwrap();
    std::fs::write(family.join("notes.txt"), "not a problem").unwrap();
    let problems = discover(root.path(), &[]).unwrap();
    let names: Vec<(&str, &str)> = problems
        .iter()
        .map(|p| (p.family.as_str(), p.name.as_str()))
        .collect();
    assert_eq!(names, [("switch", "p1"), ("switch", "p2")]);
    assert_eq!(discover(root.path(), &["switch".into()]).unwrap(), problems);
    let unknown = discover(root.path(), &["grid".into()]).unwrap_err();
    assert!(
        unknown.to_string().contains("no family `grid`"),
        "{unknown}"
    );
    let empty = discover(&root.path().join("no-domain"), &[]).unwrap_err();
    assert!(empty.to_string().contains("holds no problems"), "{empty}");

    let config = CorpusConfig {
        planners: planners(&["gbfs-ff", "gbfs-ff:eager:fifo"]),
        time_limit: Some(Duration::from_secs(10)),
        fast_downward: None,
        work_dir: root.path().to_path_buf(),
        budget: Budget::UNLIMITED,
    };
    let mut seen = 0;
    let records = benchmark(&config, &problems, |_| seen += 1).unwrap();
    assert_eq!(seen, 4);
    let lengths: Vec<(&str, &str, Option<usize>, bool)> = records
        .iter()
        .map(|r| {
            (
                r.planner.as_str(),
                r.problem.as_str(),
                r.plan_length,
                r.solved,
            )
        })
        .collect();
    assert_eq!(
        lengths,
        [
            ("gbfs-ff", "p1", Some(1), true),
            ("gbfs-ff:eager:fifo", "p1", Some(1), true),
            ("gbfs-ff", "p2", Some(2), true),
            ("gbfs-ff:eager:fifo", "p2", Some(2), true),
        ]
    );
    let spent = CorpusConfig {
        budget: Budget::starting_now(Some(Duration::ZERO), None),
        ..config
    };
    std::thread::sleep(Duration::from_millis(2));
    let records = benchmark(&spent, &problems, |_| {}).unwrap();
    assert!(records.iter().all(|r| r.status == "not-run" && !r.solved));
}

#[test]
fn a_plan_the_validator_refuses_is_not_counted() {
    let root = tempfile::tempdir().unwrap();
    std::fs::write(root.path().join("domain.pddl"), DOMAIN).unwrap();
    std::fs::write(root.path().join("p.pddl"), problem(2)).unwrap();
    let p = CorpusProblem {
        family: "switch".into(),
        name: "p".into(),
        domain: root.path().join("domain.pddl"),
        problem: root.path().join("p.pddl"),
    };
    assert!(valid(&p, "(turn l0)\n(turn l1)\n").unwrap());
    assert!(!valid(&p, "(turn l0)\n").unwrap());
    assert!(!valid(&p, "(turn l0)\n(turn l0)\n(turn l1)\n").unwrap());
    assert!(!valid(&p, "(jump l0)\n").unwrap());
}

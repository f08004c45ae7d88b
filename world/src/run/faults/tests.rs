use super::*;

fn specs() -> FaultSpecs {
    FaultSpecs::default()
}

fn parse(s: FaultSpecs) -> Result<FaultSchedule, FaultError> {
    FaultSchedule::parse(&s, 10)
}

#[test]
fn parses_kills_hangs_and_resumes() {
    let s = parse(FaultSpecs {
        kills: vec!["3@200".into(), " 1@100 ".into()],
        hangs: vec!["4@50".into(), "5@60:0.25s".into(), "6@70:3".into()],
        resumes: vec!["4@80".into()],
        chaos: Some(0.01),
        kill_world: Some(900),
        respawn: false,
        deadline: Some(Duration::from_millis(500)),
    })
    .unwrap();
    assert_eq!(
        s.kills,
        vec![
            Kill {
                tick: 100,
                robot: 1
            },
            Kill {
                tick: 200,
                robot: 3
            }
        ]
    );
    assert_eq!(s.hangs[0].resume, Resume::AtTick(80));
    assert_eq!(s.hangs[1].resume, Resume::After(Duration::from_millis(250)));
    assert_eq!(s.deadline, Duration::from_millis(500));
    assert!(s.hangs[0].fails(s.deadline));
    assert!(!s.hangs[1].fails(s.deadline));
    assert!(s.hangs[2].fails(s.deadline));
    assert_eq!(s.kill_world, Some(900));
    assert_eq!(
        s.to_string(),
        "--kill 1@100 --kill 3@200 --hang 4@50 --resume 4@80 --hang 5@60:0.25 \
         --hang 6@70:3 --chaos 0.01 --kill-world 900 --deadline 0.5"
    );
}

#[test]
fn default_deadline_is_two_seconds() {
    assert_eq!(parse(specs()).unwrap().deadline, Duration::from_secs(2));
    assert!(parse(specs()).unwrap().is_empty());
}

#[test]
fn rejects_malformed_specs() {
    for bad in ["3", "3@5:1"] {
        let e = parse(FaultSpecs {
            kills: vec![bad.into()],
            ..specs()
        })
        .unwrap_err();
        assert!(
            matches!(e, FaultError::Malformed { flag: "kill", .. }),
            "{bad}: {e}"
        );
        assert!(e.to_string().contains("expected ID@TICK"), "{e}");
    }
    // Each field is named with the value it was given.
    for (bad, field) in [
        ("3@", "TICK"),
        ("@5", "ID"),
        ("x@5", "ID"),
        ("3@five", "TICK"),
        ("3@5@6", "TICK"),
        ("-1@5", "ID"),
        ("4294967296@5", "ID"),
        ("3@18446744073709551616", "TICK"),
    ] {
        let e = parse(FaultSpecs {
            kills: vec![bad.into()],
            ..specs()
        })
        .unwrap_err();
        assert!(
            matches!(e, FaultError::Field { flag: "kill", field: f, .. } if f == field),
            "{bad}: {e}"
        );
        assert!(
            e.to_string()
                .starts_with(&format!("--kill {bad:?}: {field} ")),
            "{e}"
        );
    }
    for secs in ["soon", "1e300", "nan", "inf", "-1", "86401"] {
        let spec = format!("3@50:{secs}");
        let e = parse(FaultSpecs {
            hangs: vec![spec.clone()],
            ..specs()
        })
        .unwrap_err();
        assert!(
            matches!(
                e,
                FaultError::Field {
                    flag: "hang",
                    field: "SECS",
                    ..
                }
            ),
            "{spec}: {e}"
        );
        let text = e.to_string();
        assert!(text.contains(&spec) && text.contains(secs), "{text}");
    }
}

#[test]
fn rejects_out_of_range_robots_and_tick_zero() {
    for (flag, spec) in [("kill", "11@5"), ("kill", "0@5"), ("hang", "11@5")] {
        let mut s = specs();
        if flag == "kill" {
            s.kills.push(spec.into());
        } else {
            s.hangs.push(spec.into());
        }
        let e = parse(s).unwrap_err();
        assert!(
            matches!(e, FaultError::NoSuchRobot { robots: 10, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("robots are 1..=10"), "{e}");
    }
    let e = parse(FaultSpecs {
        kills: vec!["3@0".into()],
        ..specs()
    })
    .unwrap_err();
    assert!(matches!(e, FaultError::TickZero { .. }), "{e}");
    let e = parse(FaultSpecs {
        kill_world: Some(0),
        ..specs()
    })
    .unwrap_err();
    assert_eq!(e, FaultError::KillWorldTickZero);
}

#[test]
fn rejects_resume_without_hang() {
    for (hangs, resume) in [
        (vec![], "3@10"),
        (vec!["3@20".to_string()], "3@10"),
        (vec!["4@5".to_string()], "3@10"),
    ] {
        let e = parse(FaultSpecs {
            hangs,
            resumes: vec![resume.into()],
            ..specs()
        })
        .unwrap_err();
        assert!(
            matches!(
                e,
                FaultError::ResumeWithoutHang {
                    robot: 3,
                    tick: 10,
                    ..
                }
            ),
            "{e}"
        );
    }
    // Two resumes of one hang.
    let e = parse(FaultSpecs {
        hangs: vec!["3@5".into()],
        resumes: vec!["3@10".into(), "3@12".into()],
        ..specs()
    })
    .unwrap_err();
    assert!(
        matches!(e, FaultError::ResumeWithoutHang { tick: 12, .. }),
        "{e}"
    );
    // A timed hang with a resume too.
    let e = parse(FaultSpecs {
        hangs: vec!["3@5:0.1".into()],
        resumes: vec!["3@10".into()],
        ..specs()
    })
    .unwrap_err();
    assert!(matches!(e, FaultError::DoubleResume { .. }), "{e}");
}

#[test]
fn hang_again_only_after_resume() {
    let e = parse(FaultSpecs {
        hangs: vec!["3@5".into(), "3@9".into()],
        ..specs()
    })
    .unwrap_err();
    assert!(
        matches!(e, FaultError::HangWhileHung { since: 5, .. }),
        "{e}"
    );
    let ok = parse(FaultSpecs {
        hangs: vec!["3@5".into(), "3@9".into(), "3@7:0.1".into()],
        resumes: vec!["3@5".into()],
        ..specs()
    });
    assert!(ok.is_ok(), "{ok:?}");
}

#[test]
fn second_kill_needs_respawn() {
    let two = vec!["3@5".to_string(), "3@9".to_string()];
    let e = parse(FaultSpecs {
        kills: two.clone(),
        ..specs()
    })
    .unwrap_err();
    assert!(matches!(e, FaultError::KilledTwice { first: 5, .. }), "{e}");
    assert!(
        parse(FaultSpecs {
            kills: two,
            respawn: true,
            ..specs()
        })
        .is_ok()
    );
}

#[test]
fn rejects_bad_rates_and_deadlines() {
    for r in [-0.1, 1.5, f64::NAN] {
        assert!(matches!(
            parse(FaultSpecs {
                chaos: Some(r),
                ..specs()
            }),
            Err(FaultError::ChaosRate(_))
        ));
    }
    for d in [Duration::ZERO, Duration::from_secs(86_401), Duration::MAX] {
        assert!(matches!(
            parse(FaultSpecs {
                deadline: Some(d),
                ..specs()
            }),
            Err(FaultError::Deadline(_))
        ));
    }
}

/// A schedule that comes as data (a run spec) is held to the command line's rules, and
/// every parsed schedule passes them, also after a trip through JSON.
#[test]
fn a_schedule_as_data_is_checked_like_the_flags() {
    let good = parse(FaultSpecs {
        kills: vec!["3@200".into(), "1@100".into()],
        hangs: vec!["4@50".into(), "5@60:0.25".into()],
        resumes: vec!["4@80".into()],
        chaos: Some(0.01),
        kill_world: Some(900),
        ..specs()
    })
    .unwrap();
    good.check(10).unwrap();
    let json = serde_json::to_string(&good).unwrap();
    let back: FaultSchedule = serde_json::from_str(&json).unwrap();
    assert_eq!(back, good);
    let e = good.check(3).unwrap_err();
    assert!(e.to_string().contains("robots are 1..=3"), "{e}");

    let bad = |f: &dyn Fn(&mut FaultSchedule)| {
        let mut s = good.clone();
        f(&mut s);
        s.check(10).unwrap_err()
    };
    let e = bad(&|s| s.kills.reverse());
    assert!(
        matches!(e, FaultError::Unsorted { list: "kills", .. }),
        "{e}"
    );
    let e = bad(&|s| s.kills[1].robot = 1);
    assert!(
        matches!(e, FaultError::KilledTwice { first: 100, .. }),
        "{e}"
    );
    let e = bad(&|s| s.kills[0].tick = 0);
    assert!(
        matches!(e, FaultError::TickZero { flag: "kill", .. }),
        "{e}"
    );
    let e = bad(&|s| s.hangs[0].resume = Resume::AtTick(10));
    assert!(
        matches!(
            e,
            FaultError::ResumeWithoutHang {
                robot: 4,
                tick: 10,
                ..
            }
        ),
        "{e}"
    );
    let e = bad(&|s| s.hangs[1].resume = Resume::After(Duration::from_secs(86_401)));
    assert!(matches!(e, FaultError::Field { field: "SECS", .. }), "{e}");
    let e = bad(&|s| s.hangs[1].robot = 4);
    assert!(
        matches!(e, FaultError::HangWhileHung { since: 50, .. }),
        "{e}"
    );
    let e = bad(&|s| s.hangs.reverse());
    assert!(
        matches!(e, FaultError::Unsorted { list: "hangs", .. }),
        "{e}"
    );
    assert!(matches!(bad(&|s| s.chaos = 2.0), FaultError::ChaosRate(_)));
    assert!(matches!(
        bad(&|s| s.kill_world = Some(0)),
        FaultError::KillWorldTickZero
    ));
    assert!(matches!(
        bad(&|s| s.deadline = Duration::ZERO),
        FaultError::Deadline(_)
    ));
}

#[test]
fn chaos_is_a_pure_function_of_seed_tick_and_live_set() {
    let live: Vec<u32> = (1..=20).collect();
    let draws: Vec<_> = (1..2000).map(|t| chaos_victim(7, t, 0.01, &live)).collect();
    // Same inputs, any order of asking: the same victims.
    for t in (1..2000).rev() {
        assert_eq!(chaos_victim(7, t, 0.01, &live), draws[t as usize - 1]);
    }
    let kills = draws.iter().flatten().count();
    assert!(
        (5..=45).contains(&kills),
        "{kills} kills in 1999 ticks at 1%"
    );
    // Another seed draws differently.
    let other: Vec<_> = (1..2000).map(|t| chaos_victim(8, t, 0.01, &live)).collect();
    assert_ne!(draws, other);
    // Victims are live robots; rate 0 and 1 are exact.
    let some = [2u32, 9, 17];
    for t in 1..500 {
        assert!(chaos_victim(3, t, 1.0, &some).is_some_and(|v| some.contains(&v)));
        assert_eq!(chaos_victim(3, t, 0.0, &some), None);
        assert_eq!(chaos_victim(3, t, 1.0, &[]), None);
    }
}

#[test]
fn chaos_victims_are_uniform() {
    let live: Vec<u32> = (1..=10).collect();
    let mut counts = [0u32; 10];
    for t in 1..=20_000 {
        counts[chaos_victim(11, t, 1.0, &live).unwrap() as usize - 1] += 1;
    }
    for c in counts {
        assert!((1700..2300).contains(&c), "{counts:?}");
    }
}

#[test]
fn injector_kills_each_robot_once_and_tracks_the_live_set() {
    let schedule = parse(FaultSpecs {
        kills: vec!["2@3".into()],
        hangs: vec!["4@3".into(), "5@4:0.1".into()],
        resumes: vec!["4@6".into()],
        chaos: Some(0.2),
        kill_world: Some(50),
        ..specs()
    })
    .unwrap();
    let run = || {
        let mut inj = FaultInjector::new(schedule.clone(), 42, 10);
        let actions: Vec<_> = (1..=60).map(|t| (t, inj.at_tick(t))).collect();
        (actions, inj.live_robots())
    };
    let (actions, live) = run();
    assert_eq!(run(), (actions.clone(), live.clone()));
    let tick3 = &actions[2].1;
    assert_eq!(
        tick3[0],
        FaultAction::Kill {
            robot: 2,
            chaos: false,
            respawn: false
        }
    );
    assert!(tick3.contains(&FaultAction::Stop {
        robot: 4,
        fails: true,
        resume_after: None
    }));
    assert!(actions[5].1.contains(&FaultAction::Continue { robot: 4 }));
    assert_eq!(actions[49].1[0], FaultAction::KillWorld);
    let mut killed = Vec::new();
    for (_, a) in &actions {
        for a in a {
            if let FaultAction::Kill { robot, .. } = a {
                assert!(!killed.contains(robot), "robot {robot} killed twice");
                killed.push(*robot);
            }
        }
    }
    assert!(killed.len() >= 3, "{killed:?}");
    assert!(!live.contains(&2) && !live.contains(&4));
    for r in &killed {
        assert!(!live.contains(r));
    }
}

/// A transport sends frames early only at ticks `may_act_at` calls quiet: it must never
/// call a tick quiet that brings an action, and it must call most ticks quiet.
#[test]
fn ticks_with_actions_are_never_called_quiet() {
    let schedule = parse(FaultSpecs {
        kills: vec!["2@3".into(), "7@9".into()],
        hangs: vec!["4@3".into(), "5@4:0.1".into()],
        resumes: vec!["4@6".into()],
        chaos: Some(0.05),
        kill_world: Some(50),
        ..specs()
    })
    .unwrap();
    let mut inj = FaultInjector::new(schedule, 42, 10);
    let mut quiet = 0;
    for t in 1..=60 {
        let may = inj.may_act_at(t);
        let acts = !inj.at_tick(t).is_empty();
        assert!(may || !acts, "tick {t} brings actions but was called quiet");
        quiet += usize::from(!may);
    }
    assert!(quiet > 40, "only {quiet} of 60 ticks quiet");
    let none = FaultInjector::new(parse(specs()).unwrap(), 1, 10);
    assert!((1..=100).all(|t| !none.may_act_at(t)));
}

#[test]
fn with_respawn_kills_keep_robots_live() {
    let schedule = parse(FaultSpecs {
        kills: vec!["2@3".into(), "2@5".into()],
        chaos: Some(0.5),
        respawn: true,
        ..specs()
    })
    .unwrap();
    let mut inj = FaultInjector::new(schedule, 1, 4);
    let mut kills = 0;
    for t in 1..=100 {
        for a in inj.at_tick(t) {
            assert!(matches!(a, FaultAction::Kill { respawn: true, .. }));
            kills += 1;
        }
    }
    assert!(kills > 30);
    assert_eq!(inj.live_robots(), vec![1, 2, 3, 4]);
}

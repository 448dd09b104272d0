//! The external-method protocol, command by command: the request a command reads, the
//! answers it may give, and every failure mode failing only its own case with a message
//! naming the method. The commands are one-line `sh` scripts.

use demhom::app::config::Config;
use demhom::core::case::{Case, Problem, Property, TopEdge};
use demhom::core::method::Method;
use demhom::harness::external::{ExternalMethod, ExternalSpec, PROTOCOL_VERSION};

fn spec(id: &str, script: &str, problems: &[&str], timeout: f64) -> ExternalSpec {
    ExternalSpec {
        id: id.to_string(),
        row: None,
        description: None,
        command: vec!["sh".into(), "-c".into(), script.into()],
        problems: problems.iter().map(|p| p.to_string()).collect(),
        timeout,
        settings: serde_json::json!({ "order": 3 }),
        working_dir: None,
    }
}

fn method(id: &str, script: &str, problems: &[&str]) -> ExternalMethod {
    ExternalMethod::new(spec(id, script, problems, 5.0)).unwrap()
}

fn case(problem: Problem, contrast: f64) -> Case {
    Config::default().case(problem, contrast).unwrap()
}

fn failure(m: &ExternalMethod, case: &Case) -> String {
    m.solve(case).unwrap_err().to_string()
}

/// The request carries the protocol version, the case (cell geometry, both phases,
/// problem, contrast, properties asked) and the settings, as the command reads it: `cat`
/// echoes it to a file and the test reads it back.
#[test]
fn the_request_holds_the_whole_case() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("request.json");
    let script = format!("cat > '{}'; echo '{{\"value\": 1.5}}'", file.display());
    let m = method("echo", &script, &["thermal"]);
    let c = case(Problem::Thermal, 10.0);
    let answer = m.solve(&c).unwrap();
    assert_eq!(answer.values, vec![(Property::Conductivity, 1.5)]);
    let request: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(request, m.request(&c));
    assert_eq!(request["protocol"], PROTOCOL_VERSION);
    assert_eq!(request["method"], "echo");
    assert_eq!(request["problem"], "thermal");
    assert_eq!(request["contrast"], 10.0);
    assert_eq!(request["properties"], serde_json::json!(["conductivity"]));
    assert_eq!(request["settings"]["order"], 3);
    assert_eq!(request["matrix"]["conductivity"], 30.0);
    assert_eq!(request["inclusion"]["conductivity"], 300.0);
    let circle = &request["cell"]["geometry"]["circles"][0];
    assert_eq!(circle["radius"], 0.00875);
    assert_eq!(request["cell"]["geometry"]["lx"], 0.035);
    // A perfect conductor's contrast is the string "inf" (JSON has no infinity).
    let inf = m.request(&Case {
        contrast: f64::INFINITY,
        ..c.clone()
    });
    assert_eq!(inf["contrast"], "inf");
}

/// Tension needs the Poisson ratio too; the normalized tensor comes back in SI units
/// (times the matrix modulus) and the diagnostics are kept.
#[test]
fn an_answer_may_carry_a_tensor_and_diagnostics() {
    let m = method(
        "tensorial",
        r#"cat > /dev/null; echo '{"value": 2.0, "poisson": 0.25, "tensor": [[2,0.5,0],[0.5,2,0],[0,0,0.75]], "diagnostics": {"iterations": 7}}'"#,
        &["tension"],
    );
    let c = case(
        Problem::Tension {
            top: TopEdge::Plane,
        },
        4.0,
    );
    let answer = m.solve(&c).unwrap();
    assert_eq!(
        answer.values,
        vec![(Property::Young, 2.0), (Property::Poisson, 0.25)]
    );
    let tensor = answer.tensor.unwrap();
    assert_eq!(tensor[0][0], 2.0 * c.matrix.young);
    assert_eq!(tensor[2][2], 0.75 * c.matrix.young);
    assert_eq!(c.normalized_tensor(&tensor)[0][1], 0.5);
    assert_eq!(answer.info.extra["iterations"], 7.0);
    assert!(m.supports(&Problem::Tension {
        top: TopEdge::Plane
    }));
    assert!(!m.supports(&Problem::Thermal));
    let e = failure(&m, &case(Problem::Thermal, 2.0));
    assert!(e.contains("`tensorial`") && e.contains("thermal"), "{e}");
    // Without the Poisson ratio a tension answer is incomplete.
    let no_nu = method(
        "no-nu",
        r#"cat > /dev/null; echo '{"value": 2.0}'"#,
        &["tension"],
    );
    let e = failure(&no_nu, &c);
    assert!(e.contains("`no-nu`") && e.contains("`poisson`"), "{e}");
}

/// Each failure mode is an error naming the method and what went wrong.
#[test]
fn every_failure_mode_is_a_clear_error() {
    let c = case(Problem::Thermal, 10.0);
    let cases: [(&str, &str, &[&str]); 8] = [
        (
            "cat > /dev/null; echo 'bad mesh' >&2; exit 3",
            "exited",
            &["bad mesh"],
        ),
        (
            "cat > /dev/null; echo 'not json'",
            "not one JSON object",
            &[],
        ),
        ("cat > /dev/null; echo '[1, 2]'", "not a JSON object", &[]),
        ("cat > /dev/null; echo '{}'", "no `value`", &[]),
        (
            "cat > /dev/null; echo '{\"value\": \"big\"}'",
            "not a number",
            &[],
        ),
        (
            "cat > /dev/null; echo '{\"value\": -0.5}'",
            ">= 0",
            &["-0.5"],
        ),
        (
            "cat > /dev/null; echo '{\"value\": NaN}'",
            "not one JSON object",
            &[],
        ),
        (
            "cat > /dev/null; echo '{\"value\": 1, \"tensor\": [[1, 0]]}'",
            "2 x 2",
            &[],
        ),
    ];
    for (script, expected, also) in cases {
        let e = failure(&method("faulty", script, &["thermal"]), &c);
        assert!(
            e.contains("external method `faulty`") && e.contains(expected),
            "{script}: {e}"
        );
        assert!(e.contains("thermal at contrast 10"), "{e}");
        for word in also {
            assert!(e.contains(word), "{script}: {e}");
        }
    }
    let missing = ExternalMethod::new(ExternalSpec {
        command: vec!["/nonexistent/solver".into()],
        ..spec("ghost", "", &["thermal"], 5.0)
    })
    .unwrap();
    let e = failure(&missing, &c);
    assert!(e.contains("`ghost`") && e.contains("cannot start"), "{e}");
}

/// A command that runs past its timeout is killed, and the case fails soon after the
/// limit rather than when the command would have ended.
#[test]
fn a_slow_command_times_out() {
    let m = ExternalMethod::new(spec("slow", "sleep 20", &["thermal"], 0.5)).unwrap();
    let started = std::time::Instant::now();
    let e = failure(&m, &case(Problem::Thermal, 10.0));
    assert!(
        e.contains("`slow`") && e.contains("timed out after 0.5 s"),
        "{e}"
    );
    assert!(started.elapsed().as_secs_f64() < 15.0);
}

/// A sweep in which some cases fail: each answer goes to its own case.
#[test]
fn a_failing_case_leaves_the_others_alone() {
    // Fails for contrast 2 only (the request holds `"contrast":2.0`).
    let m = method(
        "picky",
        r#"if grep -q '"contrast":2.0'; then exit 1; else echo '{"value": 1.25}'; fi"#,
        &["thermal"],
    );
    let cases: Vec<Case> = [1.0, 2.0, 4.0]
        .iter()
        .map(|&c| case(Problem::Thermal, c))
        .collect();
    let answers = std::sync::Mutex::new(Vec::new());
    m.solve_sweep(&cases, &|k, answer| {
        answers
            .lock()
            .unwrap()
            .push((k, answer.map(|a| a.values[0].1)));
    });
    let mut answers = answers.into_inner().unwrap();
    answers.sort_by_key(|a| a.0);
    assert_eq!(answers[0].1.as_ref().unwrap(), &1.25);
    assert!(answers[1]
        .1
        .as_ref()
        .unwrap_err()
        .to_string()
        .contains("`picky`"));
    assert_eq!(answers[2].1.as_ref().unwrap(), &1.25);
}

/// Bad declarations are refused before anything runs.
#[test]
fn bad_declarations_are_refused() {
    let bad = |s: ExternalSpec, word: &str| {
        let e = ExternalMethod::new(s).unwrap_err().to_string();
        assert!(e.contains(word), "{e}");
    };
    bad(spec("a b", "true", &["thermal"], 5.0), "id");
    bad(spec("ok", "true", &["heat"], 5.0), "unknown problem 'heat'");
    bad(spec("ok", "true", &[], 5.0), "no problem");
    bad(spec("ok", "true", &["thermal"], 0.0), "timeout");
    bad(
        ExternalSpec {
            command: vec![],
            ..spec("ok", "true", &["thermal"], 5.0)
        },
        "command is empty",
    );
}

/// The case keys change with the command and with the content of a script it names, so
/// that editing the solver recomputes its cases.
#[test]
fn the_settings_follow_the_script_content() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("solver.sh");
    let settings = |body: &str| {
        std::fs::write(&script, body).unwrap();
        ExternalMethod::new(ExternalSpec {
            command: vec!["sh".into(), script.display().to_string()],
            ..spec("script", "", &["thermal"], 5.0)
        })
        .unwrap()
        .settings()
    };
    let first = settings("echo '{\"value\": 1}'\n");
    assert_eq!(first, settings("echo '{\"value\": 1}'\n"));
    assert_ne!(first, settings("echo '{\"value\": 2}'\n"));
}

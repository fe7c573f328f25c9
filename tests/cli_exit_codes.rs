//! Exit codes of the command line (issue 6 item 1): usage 2, input 3, resource 5, output 1,
//! each with one `error:` line on stderr; `--help` lists every code.

mod common;
use common::TmpDir;
use std::path::Path;
use std::process::Command;

fn tmp_dir(test: &str) -> TmpDir {
    TmpDir::new(test)
}

/// Runs meshsal with `args` in `dir`; returns (code, stdout, stderr).
fn run(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    (
        o.status.code().expect("exited, not killed by a signal"),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Asserts exit `code` and one `error:` line on stderr containing `piece`.
fn expect(dir: &Path, args: &[&str], code: i32, piece: &str) {
    let (c, _, err) = run(dir, args);
    assert_eq!(c, code, "{args:?}: {err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{args:?}: one error line: {err}");
    assert!(errors[0].contains(piece), "{args:?}: {err}");
}

#[test]
fn help_lists_every_exit_code() {
    let d = tmp_dir("cli-help");
    let (c, out, _) = run(&d, &["--help"]);
    assert_eq!(c, 0);
    for line in [
        "0    success",
        "1    other failure",
        "2    usage error",
        "3    unreadable or invalid input",
        "4    numerical failure",
        "5    resource limit",
        "130  interrupted by SIGINT",
        "143 by SIGTERM",
        "--max-vertices <N>",
        "[default: 2000000]",
    ] {
        assert!(out.contains(line), "--help lacks '{line}':\n{out}");
    }
    let (c, out, _) = run(&d, &["--version"]);
    assert_eq!(c, 0);
    assert!(out.starts_with("meshsal "));
}

#[test]
fn usage_input_resource_and_output_errors() {
    let d = tmp_dir("cli-codes");
    let m = meshsal::testdata::corpus::sphere(1);
    let obj = d.join("s.obj");
    std::fs::write(
        &obj,
        meshsal::testdata::corpus::obj_text(&m.vertices, &m.faces),
    )
    .unwrap();
    std::fs::write(d.join("bad.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 3\n").unwrap();
    // usage: clap's own errors and our value checks
    for args in [
        &["info", "--bogus", "s.obj"][..],
        &["info"],
        &["no-such-command"],
        &["--max-vertices", "many", "info", "s.obj"],
        &["render", "s.obj", "--size", "0"],
        &["render", "s.obj", "--range", "5,1"],
        &["segment", "s.obj"],
    ] {
        let (c, _, err) = run(&d, args);
        assert_eq!(c, 2, "{args:?}: {err}");
        assert!(err.contains("error"), "{args:?}: {err}");
    }
    // no command at all: the help, on stderr, as a usage error
    assert_eq!(run(&d, &[]).0, 2);
    // input
    expect(&d, &["info", "missing.obj"], 3, "missing.obj: no such file");
    expect(
        &d,
        &["info", "bad.obj"],
        3,
        "bad.obj: line 3: face index 3 out of range (2 vertices)",
    );
    expect(&d, &["render", "bad.obj"], 3, "bad.obj: line 3");
    expect(
        &d,
        &["segment", "bad.obj", "-k", "2", "--no-saliency"],
        3,
        "bad.obj",
    );
    // resource: --max-vertices on every command that reads a mesh
    for cmd in [
        &["info", "s.obj"][..],
        &["render", "s.obj"],
        &["segment", "s.obj", "-k", "2", "--no-saliency"],
        &["saliency", "s.obj"],
        &["saliency", "s.obj", "--method", "song2014"],
        &["spectrum", "s.obj"],
        &["smooth", "s.obj"],
        &["figure", "ranks", "s.obj"],
        &["bench", "s.obj"],
    ] {
        let mut args = vec!["--max-vertices", "10"];
        args.extend_from_slice(cmd);
        expect(
            &d,
            &args,
            5,
            "s.obj: 42 vertices, more than the limit of 10 (--max-vertices)",
        );
    }
    // the default limit lets a normal mesh through
    assert_eq!(run(&d, &["info", "s.obj"]).0, 0);
    // output that cannot be written: exit 1, naming the path
    std::fs::write(d.join("afile"), "x").unwrap();
    expect(
        &d,
        &["render", "s.obj", "--size", "64", "-o", "afile/pic.png"],
        1,
        "afile/pic.png: cannot write",
    );
}

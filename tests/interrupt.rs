//! Interrupts (issue 6 item 2): SIGINT / SIGTERM stop a run promptly with exit code 130 / 143,
//! one line on stderr, and no partial output; the cancellation flag stops atomic writes.
//!
//! The flag is process-wide, so this file holds every in-process test that sets it (one test,
//! run in order); the other tests start the `meshsal` binary and signal it.

mod common;
use common::TmpDir;
use meshsal::cancel;
use meshsal::io::atomic::write_atomic;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn tmp_dir(test: &str) -> TmpDir {
    TmpDir::new(test)
}

/// Files in `dir` (names), sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = match std::fs::read_dir(dir) {
        Ok(r) => r
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect(),
        Err(_) => Vec::new(),
    };
    v.sort();
    v
}

/// Sends `sig` (e.g. "INT") to `child` after `after`, then waits for it; returns (exit code,
/// seconds from the signal to the exit, stderr).
fn signal_and_wait(mut child: Child, sig: &str, after: Duration) -> (Option<i32>, f64, String) {
    std::thread::sleep(after);
    assert!(
        child.try_wait().unwrap().is_none(),
        "the command ended before the signal: choose a longer job"
    );
    let st = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(st.success());
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t.elapsed() > Duration::from_secs(10) {
            let _ = child.kill();
            panic!("no exit 10 s after SIG{sig}");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let secs = t.elapsed().as_secs_f64();
    let mut err = String::new();
    use std::io::Read;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (status.code(), secs, err)
}

/// A mesh that takes several seconds to render at a large size, written as OBJ.
fn big_mesh(dir: &Path) -> PathBuf {
    let m = meshsal::mesh::generate::icosphere(5);
    let p = dir.join("sphere.obj");
    std::fs::write(
        &p,
        meshsal::testdata::corpus::obj_text(&m.vertices, &m.faces),
    )
    .unwrap();
    p
}

/// A stage without cancellation checks (rendering): the handler exits on its own within its
/// grace period, with the signal's exit code, leaving the output folder empty.
#[test]
fn render_stops_on_sigint_and_sigterm() {
    let d = tmp_dir("interrupt-render");
    let mesh = big_mesh(&d);
    for (sig, code) in [("INT", 130), ("TERM", 143)] {
        let out = d.join(format!("out-{sig}"));
        std::fs::create_dir_all(&out).unwrap();
        let child = Command::new(env!("CARGO_BIN_EXE_meshsal"))
            .args(["render", "--size", "2048", "--supersample", "4"])
            .args(["--views", "front,back,left,right,top,bottom", "-o"])
            .arg(out.join("pic.png"))
            .arg(&mesh)
            .stderr(Stdio::piped())
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        let (got, secs, err) = signal_and_wait(child, sig, Duration::from_millis(1000));
        assert_eq!(got, Some(code), "SIG{sig}: {err}");
        assert!(secs < 2.0, "SIG{sig}: exit {secs:.2} s after the signal");
        let lines: Vec<&str> = err.lines().collect();
        assert_eq!(lines.len(), 1, "one line: {err:?}");
        assert!(
            lines[0].contains(&format!("interrupted by SIG{sig}")),
            "{err}"
        );
        assert_eq!(listing(&out), Vec::<String>::new(), "nothing left");
    }
}

/// In process: once a cancellation is requested, `check()` fails with the `interrupted` error
/// and an atomic write in progress does not rename its file into place (the temporary is
/// removed, an older file at the destination is kept).
#[test]
fn cancellation_flag_and_atomic_writes() {
    cancel::reset();
    assert!(cancel::check().is_ok());
    let d = tmp_dir("interrupt-atomic");
    let p = d.join("out.bin");
    write_atomic(&p, |w| w.write_all(b"old")).unwrap();
    let r = write_atomic(&p, |w| {
        w.write_all(b"half")?;
        cancel::request_signal(15);
        w.write_all(b" of the new content")
    });
    let e = r.unwrap_err();
    assert!(cancel::is_interrupted(&e), "{e}");
    assert_eq!(e.exit_code(), 1);
    assert_eq!(std::fs::read(&p).unwrap(), b"old");
    assert_eq!(
        listing(&d),
        vec!["out.bin".to_string()],
        "temporary removed"
    );
    // no new write starts either
    assert!(cancel::is_interrupted(
        &write_atomic(&d.join("new.bin"), |w| w.write_all(b"x")).unwrap_err()
    ));
    assert_eq!(listing(&d), vec!["out.bin".to_string()]);
    cancel::request_signal(2);
    assert_eq!(cancel::signal(), Some(15), "the first signal wins");
    cancel::reset();
    assert!(cancel::check().is_ok() && cancel::signal().is_none());
    write_atomic(&d.join("new.bin"), |w| w.write_all(b"x")).unwrap();
}

/// `meshsal saliency` on `mesh` into `out`, stderr piped (no `--quiet`: the estimate line of a
/// large mesh is progress output).
fn spawn_saliency(mesh: &Path, out: &Path, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .arg("saliency")
        .arg(mesh)
        .arg("-o")
        .arg(out)
        .args(["--threads", "2"])
        .args(extra)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

/// Asserts the stderr of an interrupted run ends with the one line about SIGINT.
fn assert_interrupt_line(err: &str) {
    let last = err.lines().last().unwrap_or("");
    assert!(last.contains("interrupted by SIGINT"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// A real saliency run (bumpy sphere, 40,962 vertices) signalled at several points of the
/// pipeline (spectrum, the O(n²) stream, GoDec, depending on the machine's speed): every time
/// exit code 130 within 2 s of the signal, and no output folder.
#[test]
fn saliency_stops_on_sigint() {
    let d = tmp_dir("interrupt-saliency");
    // Not the 10k sphere: on a Zen 3 machine its whole run ended within the 3 s below.
    let m = meshsal::mesh::generate::bumpy_sphere(6, &meshsal::mesh::generate::demo_bumps());
    let mesh = d.join("bumpy.obj");
    std::fs::write(
        &mesh,
        meshsal::testdata::corpus::obj_text(&m.vertices, &m.faces),
    )
    .unwrap();
    for ms in [300, 1500, 3000] {
        let out = d.join(format!("out-{ms}"));
        let child = spawn_saliency(&mesh, &out, &[]);
        let (got, secs, err) = signal_and_wait(child, "INT", Duration::from_millis(ms));
        eprintln!("SIGINT after {ms} ms: exit {got:?} {secs:.3} s after the signal");
        assert_eq!(got, Some(130), "{err}");
        assert!(secs < 2.0, "exit {secs:.2} s after the signal");
        assert_interrupt_line(&err);
        assert!(!out.exists(), "no output folder after SIGINT at {ms} ms");
        assert_eq!(listing(&d), vec!["bumpy.obj".to_string()], "nothing left");
    }
}

/// SIGINT once the first outputs are complete (`saliency.csv` in place, the pictures still to
/// come): the files already written are taken back too, and the folder the run created.
#[test]
fn saliency_sigint_while_writing_leaves_nothing() {
    let d = tmp_dir("interrupt-saliency-writing");
    let m = meshsal::mesh::generate::bumpy_sphere(3, &meshsal::mesh::generate::demo_bumps());
    let mesh = d.join("bumpy.obj");
    std::fs::write(
        &mesh,
        meshsal::testdata::corpus::obj_text(&m.vertices, &m.faces),
    )
    .unwrap();
    let mut attempts = 0;
    loop {
        attempts += 1;
        let out = d.join(format!("out-{attempts}"));
        let mut child = spawn_saliency(&mesh, &out, &["--render", "--html"]);
        let t = Instant::now();
        while !out.join("saliency.csv").exists() && child.try_wait().unwrap().is_none() {
            assert!(
                t.elapsed() < Duration::from_secs(300),
                "no output after 300 s"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        if child.try_wait().unwrap().is_some() {
            // finished between two polls: try again (bounded)
            assert!(attempts < 4, "the run always ended before the signal");
            continue;
        }
        let (got, secs, err) = signal_and_wait(child, "INT", Duration::ZERO);
        eprintln!("SIGINT while writing: exit {got:?} {secs:.3} s after the signal");
        assert_eq!(got, Some(130), "{err}");
        assert!(secs < 2.0, "exit {secs:.2} s after the signal");
        assert_interrupt_line(&err);
        assert!(!out.exists(), "completed outputs and the folder removed");
        break;
    }
}

/// A mesh above 50,000 vertices: the estimate of time and memory comes on stderr before the
/// spectrum and the O(n²) stream start (and equals the library's model); SIGINT right after it
/// stops the run with 130. `--max-vertices` below its size refuses it with exit code 5.
#[test]
fn large_mesh_estimate_then_sigint() {
    use std::io::{BufRead, BufReader};
    let d = tmp_dir("interrupt-large");
    let m = meshsal::mesh::generate::icosphere(7);
    let n = m.n_vertices();
    assert!(n > meshsal::saliency::ESTIMATE_ABOVE_VERTICES);
    let mesh = d.join("sphere.obj");
    std::fs::write(
        &mesh,
        meshsal::testdata::corpus::obj_text(&m.vertices, &m.faces),
    )
    .unwrap();

    let o = Command::new(env!("CARGO_BIN_EXE_meshsal"))
        .arg("saliency")
        .arg(&mesh)
        .args(["--max-vertices", "100000", "-o"])
        .arg(d.join("refused"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(5), "{err}");
    assert!(err.contains("--max-vertices"), "{err}");
    assert!(!d.join("refused").exists());

    let out = d.join("out");
    let mut child = spawn_saliency(&mesh, &out, &[]);
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let expected = meshsal::saliency::estimate_cost(n, 200, 2).describe();
    let t = Instant::now();
    let line = loop {
        let l = lines
            .next()
            .expect("stderr closed before the estimate")
            .unwrap();
        if l.contains("expect") {
            break l;
        }
        assert!(!l.starts_with("error:"), "{l}");
    };
    eprintln!(
        "{line} ({:.1} s after the start)",
        t.elapsed().as_secs_f64()
    );
    assert!(line.contains(&format!("{n} vertices")), "{line}");
    assert!(line.contains(&expected), "{line} vs {expected}");
    let st = Command::new("kill")
        .arg("-INT")
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(st.success());
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "no exit 10 s after SIGINT"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    let secs = t.elapsed().as_secs_f64();
    let rest: Vec<String> = lines.map_while(|l| l.ok()).collect();
    eprintln!("exit {:?} {secs:.3} s after the signal", status.code());
    assert_eq!(status.code(), Some(130), "{rest:?}");
    assert!(secs < 2.0, "exit {secs:.2} s after the signal");
    assert_interrupt_line(&rest.join("\n"));
    assert!(!out.exists());
}

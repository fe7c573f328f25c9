//! Interrupts (issue 6 item 2): SIGINT / SIGTERM stop a run promptly with exit code 130 / 143,
//! one line on stderr, and no partial output; the cancellation flag stops atomic writes.
//!
//! The flag is process-wide, so this file holds every in-process test that sets it (one test,
//! run in order); the other tests start the `meshsal` binary and signal it.

use meshsal::cancel;
use meshsal::io::atomic::write_atomic;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn tmp_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("meshsal-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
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

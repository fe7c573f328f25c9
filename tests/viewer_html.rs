//! The HTML viewer in a real browser: headless Chromium opens the page, takes screenshots, and
//! the test checks that the canvas shows the mesh and that switching the field (through the URL
//! hash `#field=N`) changes the pixels — for the WebGL path and for the canvas-2D fallback.
//!
//! Needs `chromium` (Debian's package; `.ci/run` installs it). Without it the test prints a SKIP
//! notice and returns — except in CI (`CI=true`), where a missing browser is a failure.

mod common;
use common::TmpDir;
use meshsal::mesh::generate::demo;
use meshsal::render::html::{ViewerOptions, viewer_html, write_viewer};
use meshsal::render::image::Image;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("MESHSAL_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser", "google-chrome"] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Runs headless Chromium on `url` with `extra` flags, killing it after 90 s.
fn chromium(bin: &Path, profile: &Path, url: &str, extra: &[String]) -> Vec<u8> {
    let mut cmd = Command::new(bin);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--hide-scrollbars",
        "--window-size=800,600",
        "--virtual-time-budget=20000",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .args(extra)
    .arg(url)
    .stdin(Stdio::null())
    // To a file, not a pipe: --dump-dom prints the whole page, more than a pipe buffers.
    .stdout(std::fs::File::create(profile.with_extension("out")).expect("stdout file"))
    .stderr(Stdio::null());
    let mut child = cmd.spawn().expect("start chromium");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(90) {
            let _ = child.kill();
            panic!("chromium did not finish within 90 s on {url}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    std::fs::read(profile.with_extension("out")).expect("chromium output")
}

fn screenshot(bin: &Path, dir: &Path, page: &Path, hash: &str, tag: &str) -> Image {
    let shot = dir.join(format!("{tag}.png"));
    let _ = std::fs::remove_file(&shot);
    let url = format!("file://{}#{hash}", page.display());
    chromium(
        bin,
        &dir.join(format!("profile-{tag}")),
        &url,
        &[format!("--screenshot={}", shot.display())],
    );
    let bytes = std::fs::read(&shot).unwrap_or_else(|e| panic!("no screenshot for #{hash}: {e}"));
    Image::decode_png(&bytes).expect("screenshot is a PNG")
}

/// Pixels of the drawing area (below the tool bar, outside the legend box).
fn canvas_pixels(img: &Image) -> Vec<[u8; 4]> {
    let mut v = Vec::new();
    for y in 60..img.height.saturating_sub(10) {
        for x in 10..img.width.saturating_sub(10) {
            let in_legend = x > img.width - 280 && y > img.height - 90;
            if !in_legend {
                v.push(img.get(x, y));
            }
        }
    }
    v
}

fn colored(p: &[u8; 4]) -> bool {
    let (mx, mn) = (p[0].max(p[1]).max(p[2]), p[0].min(p[1]).min(p[2]));
    mx - mn > 40
}

#[test]
fn viewer_page_is_self_contained() {
    let mesh = demo();
    let y: Vec<f64> = mesh.vertices.iter().map(|p| p[1]).collect();
    let html = viewer_html(
        &mesh,
        &[meshsal::render::html::Field::new("a</script><b>", &y)],
        &ViewerOptions::default(),
    )
    .unwrap();
    // No external resources and the field name cannot break out of the data block.
    for needle in ["http://", "https://", "src=", "<link", "a</script>"] {
        assert!(!html.contains(needle), "page contains {needle:?}");
    }
    assert_eq!(html.matches("</script>").count(), 2);
    // Wrong-length fields are an input error.
    let short = vec![0.0; 3];
    let e = viewer_html(
        &mesh,
        &[meshsal::render::html::Field::new("s", &short)],
        &ViewerOptions::default(),
    )
    .unwrap_err();
    assert_eq!(e.kind, meshsal::ErrorKind::Input);
}

#[test]
fn viewer_shows_the_mesh_and_switches_fields_in_chromium() {
    let Some(bin) = find_chromium() else {
        if std::env::var("CI").as_deref() == Ok("true") {
            panic!("chromium not found in CI: .ci/run must install it");
        }
        eprintln!("SKIP viewer_shows_the_mesh_and_switches_fields_in_chromium: chromium not found");
        return;
    };
    let dir = TmpDir::new("viewer");
    let mesh = demo();
    // Two fields that color the mesh differently: height (y) and the x coordinate.
    let y: Vec<f64> = mesh.vertices.iter().map(|p| p[1]).collect();
    let x: Vec<f64> = mesh.vertices.iter().map(|p| p[0]).collect();
    let page = dir.join("viewer.html");
    write_viewer(
        &page,
        &mesh,
        &[("height", &y), ("x", &x)],
        &ViewerOptions::default(),
    )
    .unwrap();

    // Which renderer did the page pick, and is it ready?
    let dom = String::from_utf8_lossy(&chromium(
        &bin,
        &dir.join("profile-dom"),
        &format!("file://{}#field=1", page.display()),
        &["--dump-dom".to_string()],
    ))
    .into_owned();
    let body = dom
        .find("<body")
        .map(|i| &dom[i..dom.len().min(i + 400)])
        .unwrap_or("");
    assert!(body.contains("data-ready=\"1\""), "page not ready: {body}");
    assert!(
        body.contains("data-field=\"x\""),
        "hash did not choose field 1: {body}"
    );
    assert!(
        body.contains("data-renderer=\"webgl\""),
        "WebGL (SwiftShader) unavailable in headless Chromium: {body}"
    );
    eprintln!(
        "viewer body attributes: {}",
        &body[..body.find('>').unwrap_or(0) + 1]
    );

    for renderer in ["webgl", "2d"] {
        let a = screenshot(
            &bin,
            &dir,
            &page,
            &format!("field=0&renderer={renderer}"),
            &format!("{renderer}-0"),
        );
        let b = screenshot(
            &bin,
            &dir,
            &page,
            &format!("field=1&renderer={renderer}"),
            &format!("{renderer}-1"),
        );
        let (pa, pb) = (canvas_pixels(&a), canvas_pixels(&b));
        let n = pa.len() as f64;
        // Not blank: a good part of the drawing area shows the colored mesh.
        let ca = pa.iter().filter(|p| colored(p)).count() as f64 / n;
        let cb = pb.iter().filter(|p| colored(p)).count() as f64 / n;
        assert!(
            ca > 0.05 && cb > 0.05,
            "{renderer}: colored fractions {ca:.3} {cb:.3}"
        );
        // Same silhouette (same camera), different colors.
        let bg = |p: &[u8; 4]| p[0] > 250 && p[1] > 250 && p[2] > 250;
        let sil_diff = pa.iter().zip(&pb).filter(|(p, q)| bg(p) != bg(q)).count() as f64 / n;
        assert!(
            sil_diff < 0.01,
            "{renderer}: silhouettes differ on {sil_diff:.3}"
        );
        let changed = pa
            .iter()
            .zip(&pb)
            .filter(|(p, q)| (0..3).any(|k| p[k].abs_diff(q[k]) > 40))
            .count() as f64
            / n;
        assert!(
            changed > 0.03,
            "{renderer}: switching the field changed only {changed:.4}"
        );
        eprintln!("{renderer}: colored {ca:.3}/{cb:.3}, changed by the switch {changed:.3}");
    }
}

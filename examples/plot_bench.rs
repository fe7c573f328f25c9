//! Re-plots a `meshsal bench` result: `cargo run --release --example plot_bench -- BENCH_JSON
//! OUT.png [wall|cpu]` — log-log total time (wall seconds, or the child's CPU seconds, which
//! stay stable on a loaded shared machine) against n, with the fitted exponent.
use meshsal::render::plot::{Point, loglog};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 3 {
        eprintln!("usage: plot_bench BENCH_JSON OUT.png [wall|cpu]");
        std::process::exit(2);
    }
    let cpu = a.get(3).is_some_and(|s| s == "cpu");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&a[1]).expect("read bench.json"))
            .expect("parse bench.json");
    let pts: Vec<Point> = j["rows"]
        .as_array()
        .expect("rows")
        .iter()
        .map(|r| Point {
            x: r["n"].as_f64().unwrap(),
            y: r[if cpu { "cpu" } else { "total" }].as_f64().unwrap(),
            label: r["mesh"]
                .as_str()
                .unwrap()
                .split('.')
                .next()
                .unwrap()
                .to_string(),
        })
        .collect();
    let (title, ylabel) = if cpu {
        (
            "meshsal saliency: CPU time against n",
            "CPU seconds (user+sys)",
        )
    } else {
        ("meshsal saliency: total time against n", "seconds")
    };
    let (img, fit) = loglog(&pts, title, "vertices n", ylabel, (720, 520)).expect("plot");
    img.write_png(std::path::Path::new(&a[2]))
        .expect("write png");
    println!(
        "exponent {:.3}, coefficient {:.3e}",
        fit.exponent, fit.coefficient
    );
}

//! Log-log scatter plots with a fitted power law (the README's "time against n" figure).

use super::font::{TextStyle, draw_text, draw_text_centered, rotate_ccw, text_image, text_width};
use super::image::{BLACK, Image, WHITE};
use crate::{Error, Result};

/// A power law `y = c · x^exponent` fitted by least squares on `(ln x, ln y)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerFit {
    pub exponent: f64,
    pub coefficient: f64,
}

impl PowerFit {
    /// The fit's value at `x`.
    pub fn at(&self, x: f64) -> f64 {
        self.coefficient * x.powf(self.exponent)
    }
}

/// Least-squares fit of `ln y = ln c + b ln x` over points with `x, y > 0`.
///
/// - `points`  #P pairs `(x, y)`; at least two distinct positive `x` are needed
/// - returns the exponent `b` and coefficient `c`, or an error for fewer usable points
pub fn fit_power_law(points: &[(f64, f64)]) -> Result<PowerFit> {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = p.len() as f64;
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxx: f64 = p.iter().map(|q| (q.0 - mx) * (q.0 - mx)).sum();
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    if p.len() < 2 || !(sxx > 0.0) {
        return Err(Error::invalid(
            "a power-law fit needs two or more points with distinct positive x",
        ));
    }
    let b = sxy / sxx;
    Ok(PowerFit {
        exponent: b,
        coefficient: (my - b * mx).exp(),
    })
}

/// One labelled point of a [`loglog`] plot.
#[derive(Clone, Debug)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

/// Decades (powers of 10, with 2 and 5 between when the span is short) covering `[lo, hi]`.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let mults: &[f64] = if b - a <= 2 { &[1.0, 2.0, 5.0] } else { &[1.0] };
    let mut t = Vec::new();
    for e in a..=b {
        for m in mults {
            let v = m * 10f64.powi(e);
            if v >= lo * 0.999 && v <= hi * 1.001 {
                t.push(v);
            }
        }
    }
    t
}

fn tick_label(v: f64) -> String {
    if v >= 1000.0 {
        format!("{}k", v / 1000.0)
    } else if v >= 1.0 {
        format!("{v}")
    } else {
        format!("{v:.2}")
    }
}

fn line(img: &mut Image, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 4], w: i64) {
    let steps = ((x1 - x0).abs().max((y1 - y0).abs()) * 2.0).ceil().max(1.0) as usize;
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
        for dx in 0..w {
            for dy in 0..w {
                img.set(
                    x.round() as i64 + dx - w / 2,
                    y.round() as i64 + dy - w / 2,
                    c,
                );
            }
        }
    }
}

/// A log-log scatter plot of `points` with the fitted power law drawn through them and its
/// exponent in the legend.
///
/// - `points`  #P labelled `(x, y)`, all positive (others are dropped)
/// - `size`    image width and height in pixels (≥ 200)
/// - returns the RGBA image and the fit
pub fn loglog(
    points: &[Point],
    title: &str,
    xlabel: &str,
    ylabel: &str,
    size: (u32, u32),
) -> Result<(Image, PowerFit)> {
    let pts: Vec<&Point> = points.iter().filter(|p| p.x > 0.0 && p.y > 0.0).collect();
    let fit = fit_power_law(&pts.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>())?;
    let (w, h) = (size.0.max(200), size.1.max(200));
    let mut img = Image::new(w, h, WHITE);
    let small = TextStyle::new(12);
    let (left, right, top, bottom) = (80.0, 30.0, 50.0, 60.0);
    let (pw, ph) = (w as f64 - left - right, h as f64 - top - bottom);
    let (mut xlo, mut xhi, mut ylo, mut yhi) = (f64::MAX, 0.0f64, f64::MAX, 0.0f64);
    for p in &pts {
        xlo = xlo.min(p.x);
        xhi = xhi.max(p.x);
        ylo = ylo.min(p.y);
        yhi = yhi.max(p.y);
    }
    // a margin of 15% of the span on each side, in log space
    let pad = |lo: f64, hi: f64| {
        let s = (hi / lo).ln().max(1.0) * 0.15;
        (lo * (-s).exp(), hi * s.exp())
    };
    let ((xlo, xhi), (ylo, yhi)) = (pad(xlo, xhi), pad(ylo, yhi));
    let px = |x: f64| left + (x / xlo).ln() / (xhi / xlo).ln() * pw;
    let py = |y: f64| top + ph - (y / ylo).ln() / (yhi / ylo).ln() * ph;
    let grid = [225, 225, 225, 255];
    for t in ticks(xlo, xhi) {
        line(&mut img, (px(t), top), (px(t), top + ph), grid, 1);
        draw_text_centered(
            &mut img,
            &tick_label(t),
            px(t) as i64,
            (top + ph + 6.0) as i64,
            &small,
        );
    }
    for t in ticks(ylo, yhi) {
        line(&mut img, (left, py(t)), (left + pw, py(t)), grid, 1);
        let s = tick_label(t);
        let tw = text_width(&s, &small) as f64;
        draw_text(
            &mut img,
            &s,
            (left - tw - 6.0) as i64,
            (py(t) - 6.0) as i64,
            &small,
        );
    }
    line(&mut img, (left, top + ph), (left + pw, top + ph), BLACK, 2);
    line(&mut img, (left, top), (left, top + ph), BLACK, 2);
    // the fit
    let blue = [31, 119, 180, 255];
    let (fx0, fx1) = (xlo * 1.05, xhi / 1.05);
    line(
        &mut img,
        (px(fx0), py(fit.at(fx0))),
        (px(fx1), py(fit.at(fx1))),
        blue,
        2,
    );
    // the points and their labels: each label takes the first of four places beside its point
    // (right or left, above or below) that stays inside the image and clear of the points and
    // of the labels already placed, the first place when none is
    let red = [214, 39, 40, 255];
    let style = TextStyle::new(10).color([60, 60, 60, 255]);
    let mut placed: Vec<[i64; 4]> = pts
        .iter()
        .map(|p| {
            let (x, y) = (px(p.x) as i64, py(p.y) as i64);
            [x - 4, y - 4, x + 5, y + 5]
        })
        .collect();
    for p in &pts {
        let (cx, cy) = (px(p.x), py(p.y));
        for dy in -4i64..=4 {
            for dx in -4i64..=4 {
                if dx * dx + dy * dy <= 16 {
                    img.set(cx as i64 + dx, cy as i64 + dy, red);
                }
            }
        }
        let (tw, th) = (text_width(&p.label, &style) as i64, 13i64);
        let (cx, cy) = (cx as i64, cy as i64);
        let places = [
            (cx + 7, cy - 12),
            (cx + 7, cy + 2),
            (cx - 7 - tw, cy - 12),
            (cx - 7 - tw, cy + 2),
        ];
        let clear = |&(x, y): &(i64, i64)| {
            x >= 0
                && y >= 0
                && x + tw <= w as i64
                && y + th <= h as i64
                && placed
                    .iter()
                    .all(|r| x + tw <= r[0] || r[2] <= x || y + th <= r[1] || r[3] <= y)
        };
        let (x, y) = places.iter().copied().find(clear).unwrap_or(places[0]);
        placed.push([x, y, x + tw, y + th]);
        draw_text(&mut img, &p.label, x, y, &style);
    }
    draw_text_centered(
        &mut img,
        title,
        (w / 2) as i64,
        12,
        &TextStyle::new(16).bold(),
    );
    draw_text_centered(
        &mut img,
        xlabel,
        (left + pw / 2.0) as i64,
        (h as f64 - 28.0) as i64,
        &TextStyle::new(13),
    );
    let yl = rotate_ccw(&text_image(ylabel, &TextStyle::new(13)));
    img.blit(&yl, 10, (top + ph / 2.0 - yl.height as f64 / 2.0) as i64);
    let legend = format!("fit: t = {:.2e} * n^{:.2}", fit.coefficient, fit.exponent);
    draw_text(
        &mut img,
        &legend,
        (left + 14.0) as i64,
        (top + 10.0) as i64,
        &TextStyle::new(14).color(blue),
    );
    Ok((img, fit))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_a_power_law() {
        let pts: Vec<(f64, f64)> = [1e3, 5e3, 2e4, 1e5]
            .iter()
            .map(|&x| (x, 3e-7 * f64::powf(x, 1.8)))
            .collect();
        let f = fit_power_law(&pts).unwrap();
        assert!((f.exponent - 1.8).abs() < 1e-12, "{f:?}");
        assert!((f.coefficient / 3e-7 - 1.0).abs() < 1e-9, "{f:?}");
        assert!(fit_power_law(&[(1.0, 2.0)]).is_err());
        assert!(fit_power_law(&[(2.0, 1.0), (2.0, 3.0)]).is_err());
    }

    #[test]
    fn plot_draws_points_and_fit() {
        let pts: Vec<Point> = [(1e4, 2.0), (4e4, 20.0), (1.6e5, 190.0)]
            .iter()
            .map(|&(x, y)| Point {
                x,
                y,
                label: format!("{x}"),
            })
            .collect();
        let (img, fit) = loglog(&pts, "t", "n", "s", (480, 360)).unwrap();
        assert_eq!((img.width, img.height), (480, 360));
        assert!((fit.exponent - 1.62).abs() < 0.05, "{fit:?}");
        let red = img
            .pixels
            .iter()
            .filter(|p| **p == [214, 39, 40, 255])
            .count();
        assert!(red >= 3 * 40, "three dots of ~49 pixels, got {red}");
        let blue = img
            .pixels
            .iter()
            .filter(|p| **p == [31, 119, 180, 255])
            .count();
        assert!(blue > 200, "fit line and legend, got {blue}");
    }
}

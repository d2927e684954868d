//! `shiftsweep map` and `simulate --plot` as a user runs them: every picture
//! and slice file, pictures of the right size whose cells show the values of
//! the slice CSV (the extremes where the CSV has them, no-value cells where
//! runs failed), exact gradients, and bad input (exit status 2).

use std::path::Path;

use crate::common::{shiftsweep, stderr};
use shiftsweep::report::plot::{CATEGORY, MAP_SIZE, NO_VALUE, TRACE_SIZE, colour, map_frame};
use shiftsweep::sweep::SweepPlan;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `map SPEC --out-dir OUT --data DATA --at AT`.
fn map_at(spec: &Path, out: &Path, data: &Path, at: &str) -> std::process::Output {
    shiftsweep(&[
        "map",
        s(spec),
        "--out-dir",
        s(out),
        "--data",
        s(data),
        "--at",
        at,
    ])
}

const GRID: &str = include_str!("../data/map-grid.toml");

/// The synthetic response: y = −(u − 0.5)² − 2(v + 1/3)² + w in coded
/// units, its maximum inside the slice at level indices (6, 2) and its
/// minimum at (0, 6).
fn response(x: &[f64]) -> f64 {
    let (u, v, w) = (
        (x[0] - 16.5) / 1.5,
        (x[1] - 12.5) / 0.5,
        (x[2] - 10.5) / 1.5,
    );
    -(u - 0.5).powi(2) - 2.0 * (v + 1.0 / 3.0).powi(2) + w
}

/// ∂y/∂tha in actual units.
fn d_tha(x: &[f64]) -> f64 {
    let u = (x[0] - 16.5) / 1.5;
    -2.0 * (u - 0.5) / 1.5
}

/// The failed run: tha level 3, thb level 4, thc mid (level 1).
const FAILED: [usize; 3] = [3, 4, 1];

/// Writes the spec and a results CSV of the synthetic response over its grid.
fn setup(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let spec = dir.join("grid.toml");
    std::fs::write(&spec, GRID).unwrap();
    let plan = SweepPlan::parse(GRID, "grid.toml").unwrap();
    let mut csv = String::from("run,tha,thb,thc,status,up.engine_speed.overshoot,up.lock_time\n");
    for (r, x) in plan.points.iter().enumerate() {
        let m = [r / 21, r / 3 % 7, r % 3];
        if m == FAILED {
            csv.push_str(&format!("{r},{},{},{},non_finite,,\n", x[0], x[1], x[2]));
        } else {
            csv.push_str(&format!(
                "{r},{},{},{},ok,{:?},13.0\n",
                x[0],
                x[1],
                x[2],
                response(x)
            ));
        }
    }
    let data = dir.join("results.csv");
    std::fs::write(&data, csv).unwrap();
    (spec, data)
}

fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    (info.width, info.height, buf)
}

#[test]
fn map_draws_every_pair_and_response_with_the_extremes_where_the_csv_has_them() {
    let dir = tempfile::tempdir().unwrap();
    let (spec, data) = setup(dir.path());
    let out = dir.path().join("maps");
    let o = shiftsweep(&["map", s(&spec), "--out-dir", s(&out), "--data", s(&data)]);
    assert!(o.status.success(), "{}", stderr(&o));
    for (a, b) in [("tha", "thb"), ("tha", "thc"), ("thb", "thc")] {
        assert!(out.join(format!("slice-{a}-{b}.csv")).is_file());
        for r in ["up.engine_speed.overshoot", "up.lock_time"] {
            for kind in ["map", "influence"] {
                let png = out.join(format!("{kind}-{a}-{b}-{r}.png"));
                let (w, h, _) = decode(&png);
                assert_eq!((w, h), MAP_SIZE, "{}", png.display());
            }
        }
    }

    // The slice CSV: thc at its middle level, every cell, the failed one empty.
    let mut reader = csv::Reader::from_path(out.join("slice-tha-thb.csv")).unwrap();
    let head = reader.headers().unwrap().clone();
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 9 * 7);
    let num = |r: &csv::StringRecord, c: usize| r[c].parse::<f64>().ok();
    let (y_col, thc_col) = (col("up.engine_speed.overshoot"), col("thc"));
    let xs: Vec<f64> = (0..9).map(|i| num(&rows[i * 7], 0).unwrap()).collect();
    let ys: Vec<f64> = (0..7).map(|j| num(&rows[j], 1).unwrap()).collect();
    let mut best = (0, f64::NEG_INFINITY);
    let mut worst = (0, f64::INFINITY);
    for (c, r) in rows.iter().enumerate() {
        assert_eq!(num(r, thc_col), Some(10.5));
        let Some(y) = num(r, y_col) else {
            assert_eq!(c, FAILED[0] * 7 + FAILED[1], "only the failed run is empty");
            continue;
        };
        if y > best.1 {
            best = (c, y);
        }
        if y < worst.1 {
            worst = (c, y);
        }
        // The gradient: central (and one-sided second-order) differences
        // are exact on a quadratic, except next to the failed run.
        let x = [num(r, 0).unwrap(), num(r, 1).unwrap(), 10.5];
        let g = num(r, col("d(up.engine_speed.overshoot)/d(tha)"));
        let (i, j) = (c / 7, c % 7);
        if j != FAILED[1] || i.abs_diff(FAILED[0]) > 2 {
            let g = g.expect("a gradient where every neighbour has a value");
            assert!((g - d_tha(&x)).abs() < 1e-9, "∂/∂tha at {x:?}: {g}");
        }
    }
    assert_eq!(best.0, 6 * 7 + 2, "the synthetic maximum");
    assert_eq!(worst.0, 7 - 1, "the synthetic minimum");

    // The picture: the cell centres of the CSV's extremes carry the colour
    // bar's ends, and the failed run's cell carries the no-value grey.
    let (_, _, rgb) = decode(&out.join("map-tha-thb-up.engine_speed.overshoot.png"));
    let frame = map_frame(&xs, &ys);
    let pixel = |c: usize| {
        let (px, py) = frame.pixel(xs[c / 7], ys[c % 7]);
        let k = 3 * (py as usize * MAP_SIZE.0 as usize + px as usize);
        [rgb[k], rgb[k + 1], rgb[k + 2]]
    };
    let dist = |p: [u8; 3], q: plotters::style::RGBColor| {
        p.iter()
            .zip([q.0, q.1, q.2])
            .map(|(a, b)| (i32::from(*a) - i32::from(b)).abs())
            .max()
            .unwrap()
    };
    let nearest =
        |q: plotters::style::RGBColor| (0..rows.len()).min_by_key(|&c| dist(pixel(c), q)).unwrap();
    assert_eq!(nearest(colour(1.0)), best.0, "the hottest cell");
    assert_eq!(dist(pixel(best.0), colour(1.0)), 0);
    assert_eq!(nearest(colour(0.0)), worst.0, "the coldest cell");
    assert_eq!(dist(pixel(worst.0), colour(0.0)), 0);
    assert_eq!(dist(pixel(FAILED[0] * 7 + FAILED[1]), NO_VALUE), 0);
}

#[test]
fn at_holds_a_factor_at_its_nearest_level() {
    let dir = tempfile::tempdir().unwrap();
    let (spec, data) = setup(dir.path());
    let out = dir.path().join("maps");
    let o = map_at(&spec, &out, &data, "thc=11.6");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("thc = 11.6: the nearest grid level, 12"),
        "{}",
        stderr(&o)
    );
    let text = std::fs::read_to_string(out.join("slice-tha-thb.csv")).unwrap();
    let line = text.lines().nth(1).unwrap();
    assert_eq!(line.split(',').nth(2), Some("12.0"), "{line}");
}

#[test]
fn map_refuses_a_design_that_is_not_a_grid_and_bad_at() {
    let dir = tempfile::tempdir().unwrap();
    let bbd = dir.path().join("bbd.toml");
    let text = GRID.replace("kind = \"grid\"\nlevels = [9, 7, 3]", "kind = \"bbd\"");
    std::fs::write(&bbd, text).unwrap();
    let out = dir.path().join("never");
    let o = shiftsweep(&["map", s(&bbd), "--out-dir", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("bbd.toml") && e.contains("grid design"), "{e}");
    assert!(!out.exists(), "nothing written");

    let (spec, data) = setup(dir.path());
    for (at, says) in [
        ("thd=10", "`thd` is not a factor"),
        ("thc=20", "outside the factor's range"),
        ("thc", "expected FACTOR=VALUE"),
    ] {
        let o = map_at(&spec, &out, &data, at);
        assert_eq!(o.status.code(), Some(2), "{at}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{at}: {}", stderr(&o));
    }
    assert!(!out.exists(), "nothing written");
}

#[test]
fn map_runs_the_sweep_when_no_data_is_given() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("small.toml");
    let text = GRID.replace("levels = [9, 7, 3]", "levels = [3, 2, 2]");
    std::fs::write(&spec, text).unwrap();
    let out = dir.path().join("maps");
    let o = shiftsweep(&[
        "map",
        s(&spec),
        "--out-dir",
        s(&out),
        "--backend",
        "cpu",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("results.csv"))
            .unwrap()
            .lines()
            .count(),
        13
    );
    assert!(
        out.join("map-tha-thb-up.engine_speed.overshoot.png")
            .is_file()
    );
}

#[test]
fn simulate_plots_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("sub/run.png");
    let o = shiftsweep(&["simulate", "--plot", s(&png)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h, rgb) = decode(&png);
    assert_eq!((w, h), TRACE_SIZE);
    // Every one of the six panels (stacked evenly below the title) has a
    // curve in the first curve colour across its width: far more pixels
    // than its legend's sample line.
    let first = CATEGORY[0];
    let band = (h as usize - 40) / 6;
    for panel in 0..6 {
        let rows = 40 + panel * band..40 + (panel + 1) * band;
        let n = rows
            .flat_map(|y| (0..w as usize).map(move |x| 3 * (y * w as usize + x)))
            .filter(|&k| rgb[k..k + 3] == [first.0, first.1, first.2])
            .count();
        assert!(n > 500, "panel {panel}: {n} curve pixels");
    }
}

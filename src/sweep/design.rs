//! Experimental designs in coded units (each factor on [−1, 1], DESIGN.md's
//! coded = 2·(x − mid)/(high − low)), each with a fixed, documented run order.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` points drawn uniformly and independently over `ranges` ([low, high]
/// each, natural units, not coded) from `seed` (ChaCha8, one draw per point
/// and range in order): the random strategies of `bench`, the
/// work-precision study and the tests, drawn one way.
pub fn uniform(ranges: &[(f64, f64)], n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            ranges
                .iter()
                .map(|&(low, high)| rng.random_range(low..=high))
                .collect()
        })
        .collect()
}

/// Full factorial over `levels[i]` equally spaced levels per factor, ends
/// included. Order: the first factor varies slowest, the last fastest.
pub fn grid(levels: &[usize]) -> Vec<Vec<f64>> {
    let total: usize = levels.iter().product();
    (0..total)
        .map(|mut r| {
            let mut point = vec![0.0; levels.len()];
            for (i, &l) in levels.iter().enumerate().rev() {
                let j = r % l;
                r /= l;
                point[i] = -1.0 + 2.0 * j as f64 / (l - 1) as f64;
            }
            point
        })
        .collect()
}

/// Box–Behnken: for every pair of factors (i < j, in lexicographic order) the
/// four edge midpoints (−,−), (+,−), (−,+), (+,+) with the other factors at 0:
/// 2k(k−1) points; then `center` centre points. For k = 3…5 this is the classic
/// design (Design-Expert's standard order); for 6 and 7 factors it is the same
/// pairwise construction (60 and 84 edge points), not the BIBD-based variants.
pub fn bbd(k: usize, center: usize) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    for i in 0..k {
        for j in i + 1..k {
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                let mut p = vec![0.0; k];
                p[i] = a;
                p[j] = b;
                out.push(p);
            }
        }
    }
    out.extend(std::iter::repeat_n(vec![0.0; k], center));
    out
}

/// The axial distance of a rotatable central composite design, (2^k)^(1/4).
pub fn rotatable_alpha(k: usize) -> f64 {
    (2f64.powi(k as i32)).powf(0.25)
}

/// Central composite: the 2^k factorial points in standard (Yates) order (the
/// first factor alternates fastest), then the axial points (−α, +α) factor by
/// factor, then `center` centre points.
pub fn ccd(k: usize, alpha: f64, center: usize) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    for r in 0..1usize << k {
        out.push(
            (0..k)
                .map(|i| if r >> i & 1 == 1 { 1.0 } else { -1.0 })
                .collect(),
        );
    }
    for i in 0..k {
        for a in [-alpha, alpha] {
            let mut p = vec![0.0; k];
            p[i] = a;
            out.push(p);
        }
    }
    out.extend(std::iter::repeat_n(vec![0.0; k], center));
    out
}

/// Latin hypercube: each factor's range cut into `n` equal strata, one point in
/// each, at a uniform position within it; the strata are matched across factors
/// by independent random permutations. ChaCha8 seeded with `seed`, so the same
/// seed gives the same design on every platform. Order: sample index.
pub fn lhs(k: usize, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut columns = Vec::with_capacity(k);
    for _ in 0..k {
        let mut strata: Vec<usize> = (0..n).collect();
        strata.shuffle(&mut rng);
        let column: Vec<f64> = strata
            .into_iter()
            .map(|s| {
                let u = (s as f64 + rng.random::<f64>()) / n as f64;
                2.0 * u - 1.0
            })
            .collect();
        columns.push(column);
    }
    (0..n)
        .map(|s| columns.iter().map(|c| c[s]).collect())
        .collect()
}

/// Owen-scrambled Sobol' points (Burley's hash-based scrambling, `sobol_burley`),
/// dimension i for factor i, scrambled with `seed`. Order: sequence index.
/// Any power-of-two prefix is a (0, m, 1)-net in every dimension: each of the
/// n equal intervals holds exactly one point.
pub fn sobol(k: usize, n: usize, seed: u32) -> Vec<Vec<f64>> {
    (0..n as u32)
        .map(|s| {
            (0..k as u32)
                .map(|d| 2.0 * sobol_burley::sample(s, d, seed) as f64 - 1.0)
                .collect()
        })
        .collect()
}

/// The most factors `sobol` supports.
pub const SOBOL_MAX_DIMS: usize = sobol_burley::NUM_DIMENSIONS as usize;

/// Saltelli's scheme (`sensitivity`): the N·(d + 2) points in coded units, in
/// the order A (N rows), B (N rows), A_B^(1), …, A_B^(d) (N rows each). A and
/// B are the first and last d dimensions of one Owen-scrambled Sobol'
/// sequence over [0, 1)^d, mapped to [−1, 1).
pub fn saltelli(d: usize, n: usize, seed: u32) -> Vec<Vec<f64>> {
    assert!(
        2 * d <= sobol_burley::NUM_DIMENSIONS as usize,
        "too many factors for the Sobol' sequence"
    );
    let point = |j: usize, offset: usize| -> Vec<f64> {
        (0..d)
            .map(|k| {
                2.0 * f64::from(sobol_burley::sample(j as u32, (offset + k) as u32, seed)) - 1.0
            })
            .collect()
    };
    let a: Vec<Vec<f64>> = (0..n).map(|j| point(j, 0)).collect();
    let b: Vec<Vec<f64>> = (0..n).map(|j| point(j, d)).collect();
    let mut out = Vec::with_capacity(n * (d + 2));
    out.extend(a.iter().cloned());
    out.extend(b.iter().cloned());
    for i in 0..d {
        out.extend(a.iter().zip(&b).map(|(ra, rb)| {
            let mut r = ra.clone();
            r[i] = rb[i];
            r
        }));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(points: &[Vec<f64>], f: impl Fn(&[f64]) -> bool) -> usize {
        points.iter().filter(|p| f(p)).count()
    }

    #[test]
    fn grid_is_the_full_factorial_with_ends() {
        let g = grid(&[3, 2]);
        assert_eq!(
            g,
            vec![
                vec![-1.0, -1.0],
                vec![-1.0, 1.0],
                vec![0.0, -1.0],
                vec![0.0, 1.0],
                vec![1.0, -1.0],
                vec![1.0, 1.0]
            ]
        );
        let g = grid(&[32, 32, 32]);
        assert_eq!(g.len(), 32768);
        let mut sorted = g.clone();
        sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
        sorted.dedup();
        assert_eq!(sorted.len(), g.len());
    }

    #[test]
    fn bbd_has_every_edge_midpoint_and_the_centres() {
        for k in 3..=7 {
            let d = bbd(k, 5);
            assert_eq!(d.len(), 2 * k * (k - 1) + 5);
            // Each edge point: exactly two coordinates at ±1, the rest 0; all distinct.
            let edges = &d[..2 * k * (k - 1)];
            for p in edges {
                assert_eq!(p.iter().filter(|c| c.abs() == 1.0).count(), 2);
                assert_eq!(p.iter().filter(|c| **c == 0.0).count(), k - 2);
            }
            let mut s = edges.to_vec();
            s.sort_by(|a, b| a.partial_cmp(b).unwrap());
            s.dedup();
            assert_eq!(s.len(), edges.len());
            assert_eq!(count(&d, |p| p.iter().all(|c| *c == 0.0)), 5);
        }
    }

    #[test]
    fn ccd_has_factorial_axial_and_centre_points() {
        for k in 2..=5 {
            let a = rotatable_alpha(k);
            let d = ccd(k, a, 4);
            assert_eq!(d.len(), (1 << k) + 2 * k + 4);
            assert_eq!(count(&d, |p| p.iter().all(|c| c.abs() == 1.0)), 1 << k);
            for i in 0..k {
                for s in [-a, a] {
                    assert_eq!(
                        count(&d, |p| p[i] == s
                            && p.iter().filter(|c| **c == 0.0).count() == k - 1),
                        1
                    );
                }
            }
            assert_eq!(count(&d, |p| p.iter().all(|c| *c == 0.0)), 4);
        }
        assert!((rotatable_alpha(3) - 1.681792830507429).abs() < 1e-15);
    }

    #[test]
    fn lhs_puts_one_point_in_every_stratum() {
        let n = 50;
        let d = lhs(4, n, 9);
        for i in 0..4 {
            let mut strata: Vec<usize> = d
                .iter()
                .map(|p| (((p[i] + 1.0) / 2.0) * n as f64).floor() as usize)
                .collect();
            strata.sort();
            assert_eq!(strata, (0..n).collect::<Vec<_>>());
        }
        assert_eq!(lhs(4, n, 9), d, "deterministic for a seed");
        assert_ne!(lhs(4, n, 10), d);
    }

    #[test]
    fn sobol_prefixes_are_balanced() {
        for n in [16usize, 64, 256] {
            let d = sobol(5, n, 3);
            for i in 0..5 {
                let mut cells: Vec<usize> = d
                    .iter()
                    .map(|p| (((p[i] + 1.0) / 2.0) * n as f64).floor() as usize)
                    .collect();
                cells.sort();
                assert_eq!(cells, (0..n).collect::<Vec<_>>(), "n = {n}, dim {i}");
            }
        }
    }

    #[test]
    fn decode_maps_ends_exactly() {
        let decode = |c, low, high| crate::sweep::Coding { low, high }.decode(c);
        assert_eq!(decode(-1.0, 0.1, 0.7), 0.1);
        assert_eq!(decode(1.0, 0.1, 0.7), 0.7);
        assert_eq!(decode(0.0, 15.0, 18.0), 16.5);
    }
}

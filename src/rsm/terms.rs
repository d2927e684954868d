//! Polynomial terms of a response surface: the term sets of each model order,
//! their names (DESIGN.md: `1`, `tha`, `tha*thb`, `tha^2`, `tha^3`), the
//! hierarchy between them, the coding of factors to [−1, 1] and the expansion
//! of coded coefficients into actual units.

use std::collections::BTreeMap;

use crate::sweep::{Coding, Order};

/// A monomial ∏ xᵢ^pᵢ: one exponent per factor (the intercept has all zero).
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Term {
    pub powers: Vec<u8>,
}

impl Term {
    pub fn intercept(factors: usize) -> Term {
        Term {
            powers: vec![0; factors],
        }
    }

    pub fn degree(&self) -> u32 {
        self.powers.iter().map(|&p| p as u32).sum()
    }

    pub fn is_intercept(&self) -> bool {
        self.degree() == 0
    }

    /// `1`, `tha`, `tha*thb`, `tha^2`, `tha^2*thb`.
    pub fn name(&self, factors: &[String]) -> String {
        if self.is_intercept() {
            return "1".into();
        }
        let parts: Vec<String> = (self.powers.iter().zip(factors))
            .filter(|(p, _)| **p > 0)
            .map(|(&p, f)| {
                if p == 1 {
                    f.clone()
                } else {
                    format!("{f}^{p}")
                }
            })
            .collect();
        parts.join("*")
    }

    /// Whether `self` divides `other` and differs from it: `tha` is contained
    /// in `tha*thb` and in `tha^2`. A hierarchical model keeps every term
    /// contained in one of its terms.
    pub fn contained_in(&self, other: &Term) -> bool {
        self != other && self.powers.iter().zip(&other.powers).all(|(a, b)| a <= b)
    }

    /// The monomial at one point (coded or actual, as given).
    pub fn eval(&self, x: &[f64]) -> f64 {
        let mut v = 1.0;
        for (&p, &xi) in self.powers.iter().zip(x) {
            for _ in 0..p {
                v *= xi;
            }
        }
        v
    }
}

impl Order {
    /// The full term set of this order for `d` factors, in Design-Expert's
    /// order: intercept, main effects, interactions, squares, then the cubic
    /// terms (`A*B*C`, `A^2*B`, …, `A^3`).
    pub fn terms(self, d: usize) -> Vec<Term> {
        let max_degree = match self {
            Order::Mean => 0,
            Order::Linear => 1,
            Order::TwoFi | Order::Quadratic => 2,
            Order::Cubic => 3,
        };
        let mut out = Vec::new();
        let mut powers = vec![0u8; d];
        monomials(&mut powers, 0, max_degree, &mut out);
        out.retain(|t| self != Order::TwoFi || t.powers.iter().all(|&p| p <= 1));
        // Degree first; within a degree, lower maximum power first (so
        // interactions precede squares); then A before B (descending exponents).
        out.sort_by(|a, b| {
            let key = |t: &Term| (t.degree(), t.powers.iter().copied().max().unwrap_or(0));
            key(a).cmp(&key(b)).then_with(|| b.powers.cmp(&a.powers))
        });
        out
    }
}

fn monomials(powers: &mut Vec<u8>, i: usize, left: u32, out: &mut Vec<Term>) {
    if i == powers.len() {
        out.push(Term {
            powers: powers.clone(),
        });
        return;
    }
    for p in 0..=left {
        powers[i] = p as u8;
        monomials(powers, i + 1, left - p, out);
    }
    powers[i] = 0;
}

/// Coefficients in actual units from coefficients in coded units. Each coded
/// monomial ∏ ((xᵢ − mᵢ)/hᵢ)^pᵢ expands binomially,
///   ((x − m)/h)^p = Σₖ C(p, k) xᵏ (−m)^(p−k) / h^p,
/// and the actual coefficient of a monomial is the sum of its shares. The term
/// set must be hierarchical, so that every share lands on one of its terms.
pub fn actual_coefficients(terms: &[Term], coded: &[f64], coding: &[Coding]) -> Vec<f64> {
    let mut acc: BTreeMap<Vec<u8>, f64> = BTreeMap::new();
    for (t, &b) in terms.iter().zip(coded) {
        let mut shares: Vec<(Vec<u8>, f64)> = vec![(vec![0; t.powers.len()], b)];
        for (i, (&p, c)) in t.powers.iter().zip(coding).enumerate() {
            let (m, h) = (c.mid(), c.half());
            let mut next = Vec::new();
            for (pw, v) in &shares {
                for k in 0..=p {
                    let mut pw = pw.clone();
                    pw[i] = k;
                    let factor = binomial(p, k) * (-m).powi((p - k) as i32) / h.powi(p as i32);
                    next.push((pw, v * factor));
                }
            }
            shares = next;
        }
        for (pw, v) in shares {
            *acc.entry(pw).or_insert(0.0) += v;
        }
    }
    let out: Vec<f64> = terms
        .iter()
        .map(|t| acc.remove(&t.powers).unwrap_or(0.0))
        .collect();
    assert!(acc.is_empty(), "term set is not hierarchical");
    out
}

fn binomial(n: u8, k: u8) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Whether every term contained in a term of the set is in the set too.
pub fn is_hierarchical(terms: &[Term]) -> bool {
    terms.iter().all(|t| {
        let mut all = Vec::new();
        divisors(t, &mut vec![0; t.powers.len()], 0, &mut all);
        all.iter().all(|d| terms.contains(d))
    })
}

/// Every monomial dividing `t`, `t` itself included.
fn divisors(t: &Term, powers: &mut Vec<u8>, i: usize, out: &mut Vec<Term>) {
    if i == powers.len() {
        out.push(Term {
            powers: powers.clone(),
        });
        return;
    }
    for p in 0..=t.powers[i] {
        powers[i] = p;
        divisors(t, powers, i + 1, out);
    }
    powers[i] = 0;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(order: Order) -> Vec<String> {
        let f: Vec<String> = ["A", "B", "C"].map(String::from).to_vec();
        order.terms(3).iter().map(|t| t.name(&f)).collect()
    }

    #[test]
    fn term_sets_in_design_expert_order() {
        assert_eq!(names(Order::Linear), ["1", "A", "B", "C"]);
        assert_eq!(
            names(Order::TwoFi),
            ["1", "A", "B", "C", "A*B", "A*C", "B*C"]
        );
        assert_eq!(names(Order::Quadratic)[7..], ["A^2", "B^2", "C^2"]);
        let cubic = names(Order::Cubic);
        assert_eq!(cubic.len(), 20);
        assert_eq!(
            cubic[10..],
            [
                "A*B*C", "A^2*B", "A^2*C", "A*B^2", "A*C^2", "B^2*C", "B*C^2", "A^3", "B^3", "C^3"
            ]
        );
        for o in Order::FITTED {
            assert!(is_hierarchical(&o.terms(3)));
        }
    }

    #[test]
    fn actual_coefficients_reproduce_the_coded_polynomial() {
        let coding = [
            Coding {
                low: 15.0,
                high: 18.0,
            },
            Coding {
                low: 12.0,
                high: 13.0,
            },
        ];
        let terms = Order::Cubic.terms(2);
        let coded: Vec<f64> = (0..terms.len())
            .map(|i| (i as f64 * 0.7).sin() * 10.0)
            .collect();
        let actual = actual_coefficients(&terms, &coded, &coding);
        for x in [[15.0, 12.0], [16.1, 12.7], [18.0, 13.0]] {
            let xc: Vec<f64> = x.iter().zip(&coding).map(|(v, c)| c.code(*v)).collect();
            let by_coded: f64 = terms.iter().zip(&coded).map(|(t, b)| b * t.eval(&xc)).sum();
            let by_actual: f64 = terms.iter().zip(&actual).map(|(t, b)| b * t.eval(&x)).sum();
            // Actual-unit monomials reach 18³ ≈ 6e3 times coefficients that
            // cancel to O(10): allow that cancellation times a few ε.
            let scale: f64 = terms
                .iter()
                .zip(&actual)
                .map(|(t, b)| (b * t.eval(&x)).abs())
                .sum();
            assert!((by_coded - by_actual).abs() <= 16.0 * f64::EPSILON * scale);
        }
    }

    #[test]
    fn hierarchy() {
        let a = Term { powers: vec![1, 0] };
        let ab = Term { powers: vec![1, 1] };
        let a2 = Term { powers: vec![2, 0] };
        assert!(a.contained_in(&ab) && a.contained_in(&a2) && !ab.contained_in(&a2));
        assert!(!is_hierarchical(&[Term::intercept(2), ab.clone()]));
        assert!(is_hierarchical(&[
            Term::intercept(2),
            a,
            Term { powers: vec![0, 1] },
            ab
        ]));
    }
}

//! Constraints as written in a sweep file: `"thb <= tha - 2"`,
//! `"up.thrust.overshoot <= 4000"`, `"2*tha + thc >= 30"`. Each side is a
//! sum of terms `[number *] name` or `number`; names are factors or
//! responses. Parsed into the canonical form  Σ aⱼ·xⱼ + Σ cₖ·rₖ ≤ b.

use thiserror::Error;

use crate::model::ParamError;
use crate::robust::column::Column;

/// Why a name in an objective or a constraint is not a usable response.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ResponseError {
    /// Not in the catalogue (with the nearest name).
    #[error(transparent)]
    Unknown(#[from] ParamError),
    #[error("`{0}` is not among the sweep's `responses` (add it there)")]
    NotRecorded(String),
    #[error(
        "`{0}` is one run's response; a robust sweep's objectives name its per-point columns: `{0}.p95`, `{0}.mean` (a statistic it writes) or `ok_fraction`"
    )]
    PerPoint(String),
    #[error("`{name}`: the sweep does not write `{statistic}` (add it to [robust] statistics)")]
    Unwritten { name: String, statistic: String },
}

/// A constraint that does not parse, or names what it cannot use.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ExprError {
    #[error("`{0}` is not a number")]
    NotANumber(String),
    #[error("`{0}` must be `{0}=` (constraints are inclusive)")]
    Strict(char),
    #[error("unexpected `{0}`")]
    Unexpected(char),
    #[error("a side of the inequality is empty")]
    EmptySide,
    #[error("expected `+` or `-` between terms")]
    ExpectedSign,
    #[error("expected a number or a name")]
    ExpectedTerm,
    #[error("a constraint needs exactly one `<=` or `>=`, not {0}")]
    Relations(usize),
    #[error("the constraint names no factor or response")]
    Empty,
    #[error(transparent)]
    Response(#[from] ResponseError),
}

/// A linear inequality in factors and responses: a·x + c·r ≤ b.
#[derive(Clone, Debug, PartialEq)]
pub struct Inequality {
    /// One coefficient per factor.
    pub factors: Vec<f64>,
    /// (column, coefficient), each column once.
    pub responses: Vec<(Column, f64)>,
    pub bound: f64,
    /// The text as written, for reports.
    pub text: String,
}

impl Inequality {
    /// g = a·x + c·r − b (≤ 0 when met), `r(k)` the value of column k.
    pub fn excess(&self, x: &[f64], r: &dyn Fn(Column) -> f64) -> f64 {
        let lin: f64 = self.factors.iter().zip(x).map(|(a, v)| a * v).sum();
        let resp: f64 = self.responses.iter().map(|&(k, c)| c * r(k)).sum();
        lin + resp - self.bound
    }

    /// True when only factors appear: a linear constraint on the factors.
    pub fn is_linear(&self) -> bool {
        self.responses.is_empty()
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Token {
    Number(f64),
    Name(String),
    Plus,
    Minus,
    Times,
    Le,
    Ge,
}

fn tokens(text: &str) -> Result<Vec<Token>, ExprError> {
    let mut out = Vec::new();
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let name_char = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '.';
        match c {
            ' ' | '\t' => i += 1,
            '+' | '-' | '*' => {
                out.push(match c {
                    '+' => Token::Plus,
                    '-' => Token::Minus,
                    _ => Token::Times,
                });
                i += 1;
            }
            '<' | '>' if chars.get(i + 1) == Some(&'=') => {
                out.push(if c == '<' { Token::Le } else { Token::Ge });
                i += 2;
            }
            c if c.is_ascii_digit() || c == '.' => {
                // A number, with an optional exponent (1e3, 2.5E-2).
                let start = i;
                while i < chars.len()
                    && (chars[i].is_ascii_digit()
                        || chars[i] == '.'
                        || ((chars[i] == 'e' || chars[i] == 'E') && i > start)
                        || ((chars[i] == '+' || chars[i] == '-')
                            && matches!(chars[i - 1], 'e' | 'E')))
                {
                    i += 1;
                }
                let s: String = chars[start..i].iter().collect();
                out.push(Token::Number(
                    s.parse().map_err(|_| ExprError::NotANumber(s.clone()))?,
                ));
            }
            c if c.is_ascii_alphabetic() || c == '_' => {
                let start = i;
                while i < chars.len() && name_char(chars[i]) {
                    i += 1;
                }
                out.push(Token::Name(chars[start..i].iter().collect()));
            }
            '<' | '>' => return Err(ExprError::Strict(c)),
            _ => return Err(ExprError::Unexpected(c)),
        }
    }
    Ok(out)
}

/// One side: (name, coefficient) terms and a constant.
type Side = (Vec<(String, f64)>, f64);

fn side(toks: &[Token]) -> Result<Side, ExprError> {
    let (mut terms, mut constant) = (Vec::new(), 0.0);
    let mut i = 0;
    if toks.is_empty() {
        return Err(ExprError::EmptySide);
    }
    while i < toks.len() {
        let mut sign = 1.0;
        if i > 0 || matches!(toks[0], Token::Plus | Token::Minus) {
            match toks[i] {
                Token::Plus => {}
                Token::Minus => sign = -1.0,
                _ => return Err(ExprError::ExpectedSign),
            }
            i += 1;
        }
        match (toks.get(i), toks.get(i + 1), toks.get(i + 2)) {
            (Some(Token::Number(c)), Some(Token::Times), Some(Token::Name(n))) => {
                terms.push((n.clone(), sign * c));
                i += 3;
            }
            (Some(Token::Number(c)), _, _) => {
                constant += sign * c;
                i += 1;
            }
            (Some(Token::Name(n)), _, _) => {
                terms.push((n.clone(), sign));
                i += 1;
            }
            _ => return Err(ExprError::ExpectedTerm),
        }
    }
    Ok((terms, constant))
}

/// Parses `text`, resolving names among `factors` first, then by `response`
/// (a catalogue lookup that explains a miss).
pub fn parse(
    text: &str,
    factors: &[String],
    response: &dyn Fn(&str) -> Result<Column, ResponseError>,
) -> Result<Inequality, ExprError> {
    let toks = tokens(text)?;
    let ops: Vec<usize> = (0..toks.len())
        .filter(|&i| matches!(toks[i], Token::Le | Token::Ge))
        .collect();
    let [op] = ops[..] else {
        return Err(ExprError::Relations(ops.len()));
    };
    let (left, right) = (side(&toks[..op])?, side(&toks[op + 1..])?);
    // left ≤ right  ⇔  left − right ≤ 0; ≥ flips the sign.
    let s = if toks[op] == Token::Le { 1.0 } else { -1.0 };
    let mut ineq = Inequality {
        factors: vec![0.0; factors.len()],
        responses: Vec::new(),
        bound: s * (right.1 - left.1),
        text: text.trim().to_string(),
    };
    let terms = left
        .0
        .into_iter()
        .map(|(n, c)| (n, s * c))
        .chain(right.0.into_iter().map(|(n, c)| (n, -s * c)));
    for (name, c) in terms {
        if let Some(j) = factors.iter().position(|f| *f == name) {
            ineq.factors[j] += c;
        } else {
            let k = response(&name)?;
            match ineq.responses.iter_mut().find(|(r, _)| *r == k) {
                Some((_, v)) => *v += c,
                None => ineq.responses.push((k, c)),
            }
        }
    }
    if ineq.factors.iter().all(|&a| a == 0.0) && ineq.responses.iter().all(|&(_, c)| c == 0.0) {
        return Err(ExprError::Empty);
    }
    Ok(ineq)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn factors() -> Vec<String> {
        ["tha", "thb", "thc"].map(String::from).to_vec()
    }

    const THRUST: Column = Column::Response(7);

    fn resp(n: &str) -> Result<Column, ResponseError> {
        match n {
            "up.thrust.overshoot" => Ok(THRUST),
            _ => Err(ResponseError::NotRecorded(n.to_string())),
        }
    }

    #[test]
    fn linear_and_response_constraints() {
        let c = parse("thb <= tha - 2", &factors(), &resp).unwrap();
        assert_eq!(c.factors, vec![-1.0, 1.0, 0.0]);
        assert_eq!(c.bound, -2.0);
        assert!(c.is_linear());
        let c = parse("2*tha + thc >= 3e1", &factors(), &resp).unwrap();
        assert_eq!(c.factors, vec![-2.0, 0.0, -1.0]);
        assert_eq!(c.bound, -30.0);
        let c = parse("up.thrust.overshoot <= 4000", &factors(), &resp).unwrap();
        assert_eq!(c.responses, vec![(THRUST, 1.0)]);
        assert_eq!(c.bound, 4000.0);
        assert!(!c.is_linear());
        let r = |k: Column| if k == THRUST { 4500.0 } else { 0.0 };
        assert_eq!(c.excess(&[0.0; 3], &r), 500.0);
    }

    #[test]
    fn malformed_constraints_are_explained() {
        for (text, says) in [
            ("tha < 3", "`<=`"),
            ("tha <= 3 <= 4", "exactly one"),
            ("thx <= 3", "`thx` is not among"),
            ("3 <= 4", "names no factor"),
            ("tha thb <= 3", "`+` or `-`"),
            ("<= 3", "empty"),
        ] {
            let e = parse(text, &factors(), &resp).unwrap_err();
            assert!(e.to_string().contains(says), "{text}: {e}");
        }
    }
}

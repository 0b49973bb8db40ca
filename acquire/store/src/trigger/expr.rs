//! A trigger condition on decoded role values: `p_piston > 15MPa`, `rising phi >= 20deg`,
//! `p_piston > 15MPa and p_accumulator < 8MPa` (the grammar is in the [`super`] docs).
//!
//! Values are compared in the role's column unit (the decoder's unit: MPa, rad, %, degC);
//! the threshold's unit is converted to it with [`Role::factor_from`], the project's one
//! table of unit factors, so `150bar` and `15MPa` are the same threshold.

use std::fmt;

use crate::{Error, Result};
use hydrobench_can::stand::{Role, StandConfig};

/// The grammar, for error messages.
pub const GRAMMAR: &str = "`cycle` or `[rising|falling] ROLE >|>=|<|<= VALUE UNIT`, joined by `and`/`or` (e.g. 'p_piston > 15MPa')";

/// A comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cmp {
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `<`
    Lt,
    /// `<=`
    Le,
}

impl Cmp {
    fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Cmp::Gt => a > b,
            Cmp::Ge => a >= b,
            Cmp::Lt => a < b,
            Cmp::Le => a <= b,
        }
    }

    fn symbol(self) -> &'static str {
        match self {
            Cmp::Gt => ">",
            Cmp::Ge => ">=",
            Cmp::Lt => "<",
            Cmp::Le => "<=",
        }
    }
}

/// When a comparison fires.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Edge {
    /// At every sample where it holds.
    Level,
    /// At the sample where it starts to hold (the sample before it did not).
    Rising,
    /// At the sample where it stops holding (the sample before it did).
    Falling,
}

/// One comparison of a role's latest value with a threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct Atom {
    /// Level or edge.
    pub edge: Edge,
    /// The role compared.
    pub role: Role,
    /// The comparison.
    pub cmp: Cmp,
    /// The threshold in the role's column unit (MPa, rad, %, degC).
    pub threshold: f64,
    /// The threshold as written (`15MPa`), for messages and metadata.
    pub text: String,
}

/// A condition: atoms joined by `and` (binding first) and `or`.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    /// `or` of `and`s: `any(all(atoms))`, indexes into `atoms`.
    groups: Vec<Vec<usize>>,
    atoms: Vec<Atom>,
}

/// The units the parser knows, tried against a role with [`Role::factor_from`].
const UNITS: [&str; 9] = ["MPa", "bar", "kPa", "Pa", "rad", "deg", "%", "degC", "°C"];

/// The units that fit `role`.
fn units_of(role: Role) -> Vec<&'static str> {
    UNITS
        .into_iter()
        .filter(|u| role.factor_from(u).is_some())
        .collect()
}

/// Splits `text` into words; `>=`, `<=`, `>`, `<` are words of their own.
fn words(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c.is_whitespace() {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
        } else if c == '<' || c == '>' {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            let mut op = c.to_string();
            if chars.peek() == Some(&'=') {
                chars.next();
                op.push('=');
            }
            out.push(op);
        } else {
            cur.push(c);
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Splits `15MPa` into (15, "MPa"); the unit may also be the next word (`15 MPa`).
fn split_value(word: &str) -> Option<(f64, &str)> {
    // the longest prefix that is a number (`2e3kPa`: 2e3 and kPa)
    (1..=word.len())
        .rev()
        .filter(|&end| word.is_char_boundary(end))
        .find_map(|end| {
            let v: f64 = word[..end].parse().ok()?;
            let digits = word[..end].bytes().any(|b| b.is_ascii_digit());
            (digits && v.is_finite()).then_some((v, &word[end..]))
        })
}

impl Condition {
    /// Parses `text` for `stand`: every role must be one stand.toml maps, every unit one
    /// that fits its role. The errors name the word and what was expected.
    pub fn parse(text: &str, stand: &StandConfig) -> Result<Condition> {
        let bad = |msg: String| Error::Trigger(format!("{text:?}: {msg}"));
        let w = words(text);
        if w.is_empty() {
            return Err(bad(format!("empty; expected {}", GRAMMAR)));
        }
        let mut atoms = Vec::new();
        let mut groups: Vec<Vec<usize>> = vec![Vec::new()];
        let mut i = 0;
        loop {
            // [rising|falling] ROLE OP VALUE[UNIT] [UNIT]
            let mut edge = Edge::Level;
            if let Some(e) = w.get(i).and_then(|x| match x.as_str() {
                "rising" => Some(Edge::Rising),
                "falling" => Some(Edge::Falling),
                _ => None,
            }) {
                edge = e;
                i += 1;
            }
            let Some(key) = w.get(i) else {
                return Err(bad(format!(
                    "ends where a role was expected; expected {}",
                    GRAMMAR
                )));
            };
            let mapped: Vec<&str> = stand.roles.iter().map(|r| r.role.key()).collect();
            let role = Role::from_key(key)
                .filter(|r| mapped.contains(&r.key()))
                .ok_or_else(|| {
                    let known = if Role::from_key(key).is_some() {
                        format!("role {key:?} is not mapped in stand.toml")
                    } else {
                        format!("unknown role {key:?}")
                    };
                    bad(format!(
                        "{known}; the stand's roles are {}",
                        mapped.join(", ")
                    ))
                })?;
            i += 1;
            let cmp = match w.get(i).map(String::as_str) {
                Some(">") => Cmp::Gt,
                Some(">=") => Cmp::Ge,
                Some("<") => Cmp::Lt,
                Some("<=") => Cmp::Le,
                other => {
                    return Err(bad(format!(
                        "after {key}: expected one of > >= < <=, found {}",
                        other.map_or("the end".to_owned(), |o| format!("{o:?}"))
                    )));
                }
            };
            i += 1;
            let units = units_of(role);
            let expected_value = || {
                format!(
                    "a number with a unit of {key} ({}), e.g. {}",
                    units.join(", "),
                    match role.column_unit() {
                        "MPa" => "15MPa",
                        "rad" => "20deg",
                        "%" => "50%",
                        _ => "60degC",
                    }
                )
            };
            let Some((value, unit)) = w.get(i).and_then(|v| split_value(v)) else {
                return Err(bad(format!(
                    "after {key} {}: expected {}, found {}",
                    cmp.symbol(),
                    expected_value(),
                    w.get(i).map_or("the end".to_owned(), |o| format!("{o:?}"))
                )));
            };
            let mut written = w[i].clone();
            i += 1;
            let unit = if unit.is_empty() {
                match w.get(i) {
                    Some(u) if u != "and" && u != "or" => {
                        i += 1;
                        written.push_str(u);
                        u.clone()
                    }
                    _ => {
                        return Err(bad(format!(
                            "{written}: no unit; expected {}",
                            expected_value()
                        )));
                    }
                }
            } else {
                unit.to_owned()
            };
            let factor = role.factor_from(&unit).ok_or_else(|| {
                bad(format!(
                    "unit {unit:?} does not fit {key}, which is in {} (use {})",
                    role.column_unit(),
                    units.join(", ")
                ))
            })?;
            if let Some(g) = groups.last_mut() {
                g.push(atoms.len());
            }
            atoms.push(Atom {
                edge,
                role,
                cmp,
                threshold: value * factor,
                text: written,
            });
            match w.get(i).map(String::as_str) {
                None => break,
                Some("and") => {}
                Some("or") => groups.push(Vec::new()),
                Some(other) => {
                    return Err(bad(format!(
                        "expected `and`, `or` or the end after {}, found {other:?}",
                        atoms.last().map_or(String::new(), |a| a.text.clone())
                    )));
                }
            }
            i += 1;
        }
        Ok(Condition { groups, atoms })
    }

    /// The atoms, in the order written.
    pub fn atoms(&self) -> &[Atom] {
        &self.atoms
    }

    /// Whether the condition reads `role`.
    pub fn reads(&self, role: Role) -> bool {
        self.atoms.iter().any(|a| a.role == role)
    }
}

impl fmt::Display for Condition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (gi, g) in self.groups.iter().enumerate() {
            if gi > 0 {
                f.write_str(" or ")?;
            }
            for (k, &ai) in g.iter().enumerate() {
                if k > 0 {
                    f.write_str(" and ")?;
                }
                let a = &self.atoms[ai];
                let edge = match a.edge {
                    Edge::Level => "",
                    Edge::Rising => "rising ",
                    Edge::Falling => "falling ",
                };
                write!(f, "{edge}{} {} {}", a.role.key(), a.cmp.symbol(), a.text)?;
            }
        }
        Ok(())
    }
}

/// Evaluates a [`Condition`] on the stream of samples: the latest valid value of each
/// role (a flagged sample makes it unknown: no comparison with it holds), and each atom's
/// state at the previous evaluation (for the edges).
#[derive(Debug, Clone)]
pub struct Evaluator {
    condition: Condition,
    latest: [Option<f64>; Role::COUNT],
    /// Per atom: whether its comparison held at the previous evaluation (`None` before
    /// the first, so that the first sample is never an edge).
    before: Vec<Option<bool>>,
}

impl Evaluator {
    /// Starts with no value known.
    pub fn new(condition: Condition) -> Evaluator {
        let n = condition.atoms.len();
        Evaluator {
            condition,
            latest: [None; Role::COUNT],
            before: vec![None; n],
        }
    }

    /// The condition.
    pub fn condition(&self) -> &Condition {
        &self.condition
    }

    /// A sample of `role` (`None`: flagged).
    pub fn set(&mut self, role: Role, value: Option<f64>) {
        self.latest[role.index()] = value;
    }

    /// Evaluates once (after the samples of a frame): whether the condition fires now.
    pub fn fires(&mut self) -> bool {
        let mut fired = vec![false; self.condition.atoms.len()];
        for (k, a) in self.condition.atoms.iter().enumerate() {
            let now = self.latest[a.role.index()].is_some_and(|v| a.cmp.holds(v, a.threshold));
            let before = self.before[k];
            fired[k] = match a.edge {
                Edge::Level => now,
                Edge::Rising => before == Some(false) && now,
                Edge::Falling => before == Some(true) && !now,
            };
            self.before[k] = Some(now);
        }
        self.condition
            .groups
            .iter()
            .any(|g| !g.is_empty() && g.iter().all(|&k| fired[k]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stand() -> StandConfig {
        StandConfig::from_toml_str(hydrobench_can::STAND_TOML).expect("built-in stand")
    }

    #[test]
    fn thresholds_are_converted_to_the_roles_unit() -> Result<()> {
        let c = Condition::parse("p_piston > 150bar", &stand())?;
        assert_eq!(c.atoms()[0].threshold, 15.0);
        let c = Condition::parse("rising phi>=90 deg or p_rod<=2e3kPa", &stand())?;
        assert_eq!(c.atoms()[0].edge, Edge::Rising);
        assert!((c.atoms()[0].threshold - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(c.atoms()[1].cmp, Cmp::Le);
        assert_eq!(c.atoms()[1].threshold, 2.0);
        assert_eq!(c.to_string(), "rising phi >= 90deg or p_rod <= 2e3kPa");
        Ok(())
    }

    #[test]
    fn bad_conditions_say_what_was_expected() {
        let s = stand();
        let msg = |t: &str| Condition::parse(t, &s).expect_err(t).to_string();
        assert!(msg("p_foo > 15MPa").contains("unknown role \"p_foo\""));
        assert!(msg("p_piston > 15deg").contains(
            "unit \"deg\" does not fit p_piston, which is in MPa (use MPa, bar, kPa, Pa)"
        ));
        assert!(msg("p_piston > 15").contains("no unit"));
        assert!(msg("p_piston = 15MPa").contains("expected one of > >= < <=, found \"=\""));
        assert!(msg("p_piston > 15MPa xor phi > 1rad").contains("found \"xor\""));
        assert!(msg("p_piston > 15MPa and").contains("ends where a role was expected"));
        assert!(msg("").contains("empty"));
    }

    #[test]
    fn edges_fire_once_per_crossing_and_and_binds_first() -> Result<()> {
        let s = stand();
        let mut e = Evaluator::new(Condition::parse("rising p_piston > 15MPa", &s)?);
        let fired: Vec<bool> = [16.0, 14.0, 15.0, 15.5, 16.0, 14.0, 15.1]
            .into_iter()
            .map(|v| {
                e.set(Role::PPiston, Some(v));
                e.fires()
            })
            .collect();
        // the first sample is no edge; 15.0 is not > 15
        assert_eq!(fired, [false, false, false, true, false, false, true]);
        let mut e = Evaluator::new(Condition::parse(
            "p_rod > 1MPa or p_piston > 15MPa and phi < 1rad",
            &s,
        )?);
        e.set(Role::PPiston, Some(16.0));
        assert!(!e.fires(), "phi unknown: the and does not hold");
        e.set(Role::Phi, Some(0.5));
        assert!(e.fires());
        e.set(Role::PPiston, None);
        assert!(!e.fires(), "a flagged sample holds no comparison");
        e.set(Role::PRod, Some(2.0));
        assert!(e.fires());
        Ok(())
    }
}

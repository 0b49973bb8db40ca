//! [`InjectedFault`]: a sensor fault the virtual stand sends, and its text form
//! `ROLE:FROM..TO[:error|na]` (`sim --fault`, the `faults` run metadata).

use std::fmt;
use std::str::FromStr;

use crate::Error;
use hydrobench_can::encode::Marker;
use hydrobench_can::stand::Role;

/// A sensor fault: from `from_s` (inclusive) to `to_s` (exclusive) of trace time, the
/// role's signal sends the J1939 `marker` instead of a measurement.
///
/// Its text is `ROLE:FROM..TO[:error|na]` (seconds of trace time; the marker defaults to
/// `error`):
///
/// ```
/// use hydrobench_can::{encode::Marker, stand::Role};
/// use hydrobench_stand::virtual_stand::InjectedFault;
///
/// let f: InjectedFault = "p_piston:10..12.5:na".parse()?;
/// assert_eq!((f.role, f.from_s, f.to_s, f.marker), (Role::PPiston, 10.0, 12.5, Marker::NotAvailable));
/// assert_eq!(f.to_string(), "p_piston:10..12.5:na");
/// # Ok::<(), hydrobench_can::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InjectedFault {
    /// The sensor.
    pub role: Role,
    /// Start \[s of trace time\].
    pub from_s: f64,
    /// End \[s of trace time\].
    pub to_s: f64,
    /// What the signal sends meanwhile.
    pub marker: Marker,
}

impl InjectedFault {
    /// True when this fault is on `role` at trace time `t` \[s\].
    pub(super) fn active(&self, role: Role, t: f64) -> bool {
        self.role == role && t >= self.from_s && t < self.to_s
    }
}

impl FromStr for InjectedFault {
    type Err = Error;

    /// Parses `ROLE:FROM..TO[:error|na]`; the error says which part is wrong (the
    /// times' order is checked by [`super::VirtualStand::new`], which knows the roles'
    /// signals too).
    fn from_str(text: &str) -> Result<Self, Error> {
        let bad = |reason: String| Error::FaultSpec { reason };
        let mut parts = text.split(':');
        let role_key = parts.next().unwrap_or_default();
        let role = Role::from_key(role_key).ok_or_else(|| {
            let known: Vec<&str> = Role::ALL.iter().map(|r| r.key()).collect();
            bad(format!(
                "unknown role {role_key:?}, known: {}",
                known.join(", ")
            ))
        })?;
        let (from, to) = parts
            .next()
            .and_then(|r| r.split_once(".."))
            .ok_or_else(|| bad("no FROM..TO".into()))?;
        let seconds = |x: &str| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| bad(format!("{x:?} is not a number of seconds")))
        };
        let (from_s, to_s) = (seconds(from)?, seconds(to)?);
        let marker = match parts.next() {
            None | Some("error") => Marker::Error,
            Some("na") => Marker::NotAvailable,
            Some(m) => return Err(bad(format!("marker {m:?}, expected error or na"))),
        };
        if parts.next().is_some() {
            return Err(bad("too many fields".into()));
        }
        Ok(InjectedFault {
            role,
            from_s,
            to_s,
            marker,
        })
    }
}

impl fmt::Display for InjectedFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let marker = match self.marker {
            Marker::Error => "error",
            Marker::NotAvailable => "na",
        };
        write!(
            f,
            "{}:{}..{}:{marker}",
            self.role.key(),
            self.from_s,
            self.to_s
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reason(text: &str) -> String {
        match text.parse::<InjectedFault>() {
            Err(Error::FaultSpec { reason }) => reason,
            other => panic!("{text}: {other:?}"),
        }
    }

    #[test]
    fn fault_text_is_parsed_and_written_back() -> Result<(), Error> {
        let f: InjectedFault = "phi:1.5..2".parse()?;
        assert_eq!(
            f,
            InjectedFault {
                role: Role::Phi,
                from_s: 1.5,
                to_s: 2.0,
                marker: Marker::Error,
            }
        );
        assert_eq!(f.to_string(), "phi:1.5..2:error");
        assert_eq!(f.to_string().parse::<InjectedFault>()?, f);
        assert_eq!(
            " 3 ".parse::<f64>().ok(),
            None,
            "the times are trimmed by the parser, not by f64"
        );
        assert_eq!("t_oil: 3 ..4:na".parse::<InjectedFault>()?.from_s, 3.0);
        Ok(())
    }

    #[test]
    fn a_bad_fault_text_says_which_part_is_wrong() {
        assert!(reason("p_tank:1..2").starts_with("unknown role \"p_tank\", known: phi, "));
        assert_eq!(reason("p_rod"), "no FROM..TO");
        assert_eq!(reason("p_rod:1-2"), "no FROM..TO");
        assert_eq!(reason("p_rod:1..x"), "\"x\" is not a number of seconds");
        assert_eq!(
            reason("p_rod:1..2:off"),
            "marker \"off\", expected error or na"
        );
        assert_eq!(reason("p_rod:1..2:na:3"), "too many fields");
    }
}

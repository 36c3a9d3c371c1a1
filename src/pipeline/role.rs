//! The roles of a stage's inputs, typed: the plan writes them and the stage reads them back with
//! the same type, so that neither side formats or parses a role string of its own. A [`Port`] is
//! one fixed input (`traj`, `summary`, ...); a [`Role`] one of a panel's replicate inputs.
//!
//! The text form is the one the cache keys hold (inputs are keyed by role name), so it must not
//! change: `seed3` (a replicate's analysis), `L800/seed3` (of a sized panel, e.g. S(q) per box),
//! `stationary/seed3` (the run's stationary part), and an `alt/` prefix for the replicates of
//! the second start.

use std::fmt;

/// A stage's fixed input, by the name its cache key holds (which must not change).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Port {
    /// A run's trajectory (a `simulate` entry).
    Traj,
    /// A run's stationary part (a `stationarity` entry).
    Stationary,
    /// A run's per-cell pressure labels (a `pressure` entry).
    Pressure,
    /// A panel's summary (a `panel`, `exp_panel`, `study` or `sweep` entry).
    Summary,
    /// The summary of the panel a figure draws in grey behind its own.
    CompareSummary,
    /// A dataset's monolayer stress (a `bism` entry).
    Stress,
    /// A dataset's tractions (an `fttc_stack` entry).
    Traction,
    /// A dataset's displacement fields (a `piv_stack` entry).
    Piv,
}

impl Port {
    pub fn as_str(self) -> &'static str {
        match self {
            Port::Traj => "traj",
            Port::Stationary => "stationary",
            Port::Pressure => "pressure",
            Port::Summary => "summary",
            Port::CompareSummary => "compare/summary",
            Port::Stress => "stress",
            Port::Traction => "traction",
            Port::Piv => "piv",
        }
    }

    /// The port with the name a composite gives it for its panel `letter` (`b/summary`).
    pub fn of_panel(self, letter: &str) -> String {
        format!("{letter}/{}", self.as_str())
    }
}

impl fmt::Display for Port {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One replicate run of a panel: which start, which box (sized panels only), which seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Replicate {
    /// From the second start (`numerics.starts[1]`).
    pub alt: bool,
    /// The box size, for panels that compare boxes (S(q)); `None` for one-box panels.
    pub size: Option<usize>,
    pub seed: u64,
}

/// What an input is to a panel stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Role {
    /// The replicate's per-run analysis (g(r), r(d), S(q)).
    Analysis(Replicate),
    /// The replicate's stationary part.
    Stationary(Replicate),
}

impl Role {
    pub fn replicate(&self) -> Replicate {
        match self {
            Role::Analysis(r) | Role::Stationary(r) => *r,
        }
    }

    /// Parse a role as [`Display`](fmt::Display) writes it (`None`: not a replicate role, e.g.
    /// `traj`).
    pub fn parse(s: &str) -> Option<Role> {
        let (alt, s) = match s.strip_prefix("alt/") {
            Some(rest) => (true, rest),
            None => (false, s),
        };
        let (stationary, s) = match s.strip_prefix("stationary/") {
            Some(rest) => (true, rest),
            None => (false, s),
        };
        let (size, s) = match s.strip_prefix('L') {
            Some(rest) => {
                let (l, tail) = rest.split_once('/')?;
                (Some(l.parse().ok()?), tail)
            }
            None => (None, s),
        };
        let seed = s.strip_prefix("seed")?.parse().ok()?;
        let r = Replicate { alt, size, seed };
        Some(if stationary { Role::Stationary(r) } else { Role::Analysis(r) })
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.replicate();
        if r.alt {
            f.write_str("alt/")?;
        }
        if matches!(self, Role::Stationary(_)) {
            f.write_str("stationary/")?;
        }
        if let Some(l) = r.size {
            write!(f, "L{l}/")?;
        }
        write!(f, "seed{}", r.seed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roles_keep_their_text_and_round_trip() {
        let r = |alt, size, seed| Replicate { alt, size, seed };
        for (role, text) in [
            (Role::Analysis(r(false, None, 3)), "seed3"),
            (Role::Stationary(r(false, None, 12)), "stationary/seed12"),
            (Role::Analysis(r(false, Some(800), 1)), "L800/seed1"),
            (Role::Stationary(r(true, Some(2400), 2)), "alt/stationary/L2400/seed2"),
            (Role::Analysis(r(true, None, 5)), "alt/seed5"),
        ] {
            assert_eq!(role.to_string(), text);
            assert_eq!(Role::parse(text), Some(role));
        }
        for other in ["traj", "summary", "compare/summary", "seed", "Lx/seed1", "stationary/seedx"] {
            assert_eq!(Role::parse(other), None, "{other}");
        }
    }
}

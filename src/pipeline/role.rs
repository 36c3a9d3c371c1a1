//! The roles of a panel stage's replicate inputs, typed: the plan writes them and the panel
//! stage reads them back with the same type, so that neither side formats or parses a role
//! string of its own.
//!
//! The text form is the one the cache keys hold (inputs are keyed by role name), so it must not
//! change: `seed3` (a replicate's analysis), `L800/seed3` (of a sized panel, e.g. S(q) per box),
//! `stationary/seed3` (the run's stationary part), and an `alt/` prefix for the replicates of
//! the second start.

use std::fmt;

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

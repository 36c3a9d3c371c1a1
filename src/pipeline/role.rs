//! The roles of a stage's inputs, typed: the plan writes them and the stage reads them back with
//! the same type, so that neither side formats or parses a role string of its own. A [`Port`] is
//! one fixed input (`traj`, `summary`, ...); a [`Role`] one of a panel's replicate inputs; a
//! [`StudyRun`] a study's run and a [`PointInput`] what a sweep reads of a point's run.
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
    /// The claims' calibration table (a `calibration` entry).
    Calibration,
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
            Port::Calibration => "calibration",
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

/// A run of a speed-accuracy study: `seed3` (a seeds study, whose setting k uses the first k
/// seeds) or `v02/seed3` (setting 2 of the study's values).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct StudyRun {
    /// The setting's index among the study's values (`None`: a seeds study).
    pub value: Option<usize>,
    pub seed: u64,
}

impl fmt::Display for StudyRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(i) = self.value {
            write!(f, "v{i:02}/")?;
        }
        write!(f, "seed{}", self.seed)
    }
}

/// What a sweep reads of each run of a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PointPort {
    Wincorr,
    Gr,
    Sq,
    Stationary,
    Shape,
}

impl PointPort {
    pub fn as_str(self) -> &'static str {
        match self {
            PointPort::Wincorr => "wincorr",
            PointPort::Gr => "gr",
            PointPort::Sq => "sq",
            PointPort::Stationary => "stationary",
            PointPort::Shape => "shape",
        }
    }
}

/// One input of a sweep: what it reads (`port`) of one run (`seed`) of point `point`
/// (`p03/gr/seed2`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct PointInput {
    pub point: usize,
    pub port: PointPort,
    pub seed: u64,
}

impl PointInput {
    /// The prefix every run's input of `port` at `point` starts with (`p03/gr/`).
    pub fn prefix(point: usize, port: PointPort) -> String {
        format!("p{point:02}/{}/", port.as_str())
    }
}

impl fmt::Display for PointInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}seed{}", PointInput::prefix(self.point, self.port), self.seed)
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
        // a study's and a sweep's inputs keep the text their cache keys hold
        assert_eq!(StudyRun { value: None, seed: 4 }.to_string(), "seed4");
        assert_eq!(StudyRun { value: Some(3), seed: 1 }.to_string(), "v03/seed1");
        let p = PointInput { point: 7, port: PointPort::Stationary, seed: 2 };
        assert_eq!(p.to_string(), "p07/stationary/seed2");
        assert!(p.to_string().starts_with(&PointInput::prefix(7, PointPort::Stationary)));
    }
}

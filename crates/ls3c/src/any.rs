//! Choosing a cell by name: `"gru"` or `"ls3c"`.

use std::fmt;
use std::str::FromStr;

use nn::{ParamId, ParamStore, Var};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::{GruCell, GruCellConfig, Ls3cCell, Ls3cConfig, RecurrentCell};

/// The recurrent cells a config can name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CellKind {
    /// [`GruCell`], DreamerV1's cell.
    #[default]
    Gru,
    /// [`Ls3cCell`], the paper's cell.
    Ls3c,
}

/// A cell name that is neither `"gru"` nor `"ls3c"`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownCell(pub String);

impl fmt::Display for UnknownCell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown cell `{}` (known: gru, ls3c)", self.0)
    }
}

impl std::error::Error for UnknownCell {}

impl FromStr for CellKind {
    type Err = UnknownCell;
    fn from_str(s: &str) -> Result<Self, UnknownCell> {
        match s {
            "gru" => Ok(CellKind::Gru),
            "ls3c" => Ok(CellKind::Ls3c),
            other => Err(UnknownCell(other.to_string())),
        }
    }
}

impl fmt::Display for CellKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            CellKind::Gru => "gru",
            CellKind::Ls3c => "ls3c",
        })
    }
}

/// One of the cells, chosen at run time.
#[derive(Clone, Debug)]
pub enum AnyCell {
    /// A GRU.
    Gru(GruCell),
    /// An LS3C.
    Ls3c(Ls3cCell),
}

impl AnyCell {
    /// A cell of `kind` with its default configuration (for LS3C, `ls3c` if given), registered
    /// under `name`.
    pub fn init(
        kind: CellKind,
        ls3c: Option<Ls3cConfig>,
        d_input: usize,
        d_state: usize,
        store: &mut ParamStore,
        name: &str,
        rng: &mut impl Rng,
    ) -> Self {
        match kind {
            CellKind::Gru => {
                AnyCell::Gru(GruCellConfig::new(d_input, d_state).init(store, name, rng))
            }
            CellKind::Ls3c => {
                let cfg = Ls3cConfig {
                    d_input,
                    d_state,
                    ..ls3c.unwrap_or_else(|| Ls3cConfig::new(d_input, d_state))
                };
                AnyCell::Ls3c(cfg.init(store, name, rng))
            }
        }
    }

    /// The kind of cell.
    pub fn kind(&self) -> CellKind {
        match self {
            AnyCell::Gru(_) => CellKind::Gru,
            AnyCell::Ls3c(_) => CellKind::Ls3c,
        }
    }

    fn inner(&self) -> &dyn RecurrentCell {
        match self {
            AnyCell::Gru(c) => c,
            AnyCell::Ls3c(c) => c,
        }
    }
}

impl RecurrentCell for AnyCell {
    fn d_input(&self) -> usize {
        self.inner().d_input()
    }
    fn d_state(&self) -> usize {
        self.inner().d_state()
    }
    fn params(&self) -> Vec<ParamId> {
        self.inner().params()
    }
    fn step<'t>(&self, x: Var<'t>, s: Var<'t>) -> Var<'t> {
        self.inner().step(x, s)
    }
    fn step_composed<'t>(&self, x: Var<'t>, s: Var<'t>) -> Var<'t> {
        self.inner().step_composed(x, s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for k in [CellKind::Gru, CellKind::Ls3c] {
            assert_eq!(k.to_string().parse::<CellKind>(), Ok(k));
        }
        assert!("lstm"
            .parse::<CellKind>()
            .unwrap_err()
            .to_string()
            .contains("lstm"));
    }
}

//! What a search is asked for ([`AStarOptions`]: heuristic, method, corner rule) and what it
//! returns ([`GridPath`]).

use crate::error::{Error, Result};
use crate::grid::Cell;

/// The admissible, consistent heuristics of the searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Heuristic {
    /// The fastest exact choice for the map: [`Heuristic::Bfs`] on cluttered maps,
    /// [`Heuristic::Octile`] on open ones (see [`crate::search`] for the statistic).
    #[default]
    Auto,
    /// Straight-line distance (the classic choice; weaker than octile on 8-connected grids).
    Euclidean,
    /// Exact free-space cost on an 8-connected grid: `max + (sqrt2 - 1) * min`.
    Octile,
    /// No heuristic: Dijkstra's algorithm.
    Zero,
    /// A bound from the fewest moves to the goal, counted by a breadth-first search over
    /// the grid before each search: near the true cost in clutter and mazes, where the
    /// octile one falls far short, at the price of that search. The octile distance in
    /// free space.
    Bfs,
}

impl Heuristic {
    /// The name the bindings and [`std::str::FromStr`] use.
    pub fn name(self) -> &'static str {
        match self {
            Heuristic::Auto => "auto",
            Heuristic::Euclidean => "euclidean",
            Heuristic::Octile => "octile",
            Heuristic::Zero => "zero",
            Heuristic::Bfs => "bfs",
        }
    }
}

impl std::str::FromStr for Heuristic {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(Self::Auto),
            "euclidean" => Ok(Self::Euclidean),
            "octile" => Ok(Self::Octile),
            "zero" => Ok(Self::Zero),
            "bfs" => Ok(Self::Bfs),
            other => Err(Error::InvalidInput(format!(
                "heuristic must be 'auto', 'euclidean', 'octile', 'zero' or 'bfs', got {other:?}"
            ))),
        }
    }
}

/// How a search runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Method {
    /// The fastest exact choice for the map: jump point search on open maps (and on
    /// cluttered ones, see [`crate::search`]); plain A* when corners may be cut.
    #[default]
    Auto,
    /// Textbook A*: every reached cell goes through the open list.
    AStar,
    /// Jump point search: same optimal cost, far fewer open-list operations; needs
    /// `allow_corner_cutting = false`.
    JumpPoint,
}

impl Method {
    /// The name the bindings and [`std::str::FromStr`] use.
    pub fn name(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::AStar => "astar",
            Method::JumpPoint => "jps",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(Self::Auto),
            "astar" => Ok(Self::AStar),
            "jps" => Ok(Self::JumpPoint),
            other => Err(Error::InvalidInput(format!(
                "method must be 'auto', 'astar' or 'jps', got {other:?}"
            ))),
        }
    }
}

/// Options of a search; the default is the fastest exact search for the map, without
/// corner cutting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct AStarOptions {
    /// Heuristic guiding the search.
    pub heuristic: Heuristic,
    /// Plain A* or jump point search.
    pub method: Method,
    /// When true a diagonal step needs only one of the two cells it passes between to be
    /// free (it may cut a corner, never squeeze between two occupied cells).
    pub allow_corner_cutting: bool,
}

/// A path of grid cells from start to goal.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPath {
    /// Cells from start to goal inclusive; consecutive cells are 8-neighbours.
    pub cells: Vec<Cell>,
    /// Sum of step costs (m).
    pub cost: f64,
    /// Number of cells expanded (closed) by the search.
    pub expanded: usize,
    /// The heuristic that ran (never [`Heuristic::Auto`]).
    pub heuristic: Heuristic,
    /// The method that ran (never [`Method::Auto`]).
    pub method: Method,
}

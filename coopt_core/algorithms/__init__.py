"""Generic algorithms on the core interfaces: the co-optimization loop and design-only baselines."""

from coopt_core.algorithms.baselines import FixedDesign, RandomSearch
from coopt_core.algorithms.coopt import CoOptimization
from coopt_core.algorithms.design_search import SequentialDesignSearch
from coopt_core.algorithms.leaderboard import Leaderboard

__all__ = ["CoOptimization", "FixedDesign", "Leaderboard", "RandomSearch", "SequentialDesignSearch"]

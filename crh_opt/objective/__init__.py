"""The one objective: J (7)-(9) of heading vectors, and the lookahead's continuation value.

Every solver is scored by `evaluate_positions` (through `crh_opt.crh.PkProblem`), so a number
means the same thing everywhere. `TargetArrays` holds the active targets as P_k sees them
(`target_arrays`, posed by `target_positions`); `continuation` values visiting the rest.
"""

from crh_opt.objective.continuation import continuation
from crh_opt.objective.expected import (
    Continuation,
    TargetArrays,
    TargetTerm,
    evaluate_positions,
    evaluate_terms,
)
from crh_opt.objective.targets import target_arrays, target_positions

__all__ = [
    "Continuation",
    "TargetArrays",
    "TargetTerm",
    "continuation",
    "evaluate_positions",
    "evaluate_terms",
    "target_arrays",
    "target_positions",
]

"""The step model of Section III-B that every step-model bound is about.

A *sequence* lists every target once, each with a lead and a helper (a lead and ``b_j - 1``
helpers for a team of b); one visit at a time, the lead flies straight to the target point and
the helper towards it, and the visit collects ``R_j(tau) * p_step(h)``, ``h`` the helper's
distance at the lead's arrival. The derivation, what the model leaves out, teams of b and how
each mission feature is treated are in docs/bounds.md, *The step model*.

- `bounds.model.arrays`: `KernelArrays`, the model as the compiled kernels take it;
- `bounds.model.step`: `StepModel` (the data, one visit, a sequence's replay) and `Visit`;
- `bounds.model.build`: `step_model`, the model of a scenario from a given state.
"""

from bounds.model.arrays import KernelArrays
from bounds.model.build import step_model
from bounds.model.step import StepModel, Visit, t_plus

__all__ = ["KernelArrays", "StepModel", "Visit", "step_model", "t_plus"]

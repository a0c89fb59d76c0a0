"""Reward upper bounds, completion-time lower bounds, and the feasible sequences beside them.

Two different quantities are bounded (docs/bounds.md, *Two different quantities*):

- the optimum of the *step model* of Section III-B (`bounds.model`: one visit at a time, the
  capture timed at the lead's arrival, step probability p_max within d* else p_min, targets
  present at the start; teams of b, joining vehicles and vanishing targets as documented there),
  by the methods ``exhaustive`` (the paper's search, exact: `bounds.exhaustive`), ``assignment``
  (`bounds.assignment`), ``lp`` (`bounds.lp`) and ``route`` (`bounds.route`);
- the expected reward of *every* controller in the simulator, by ``certified``
  (`bounds.certified`): continuous g, disk entries, any paths, emerging targets, failures.

The methods are entry points of the group ``crh_opt.bounds`` (`bounds.registry`); run one by
name with `crh_opt.workflow.bounding.compute_bound`. Each takes a scenario (or, for the
step-model methods, a `bounds.model.StepModel`), is configured by its frozen options
(`bounds.options`) and returns a `bounds.result.BoundResult`; the step-model results also carry
a completion-time lower bound (`bounds.timebound`) and a feasible sequence's value
(`bounds.feasible`). `bounds.emerging` bounds, in expectation, what a causal controller can get
from targets that appear at random places. Every search stops on work, never on the clock
unless asked; the compiled parts are in `bounds.kernels`. Moving targets are refused by every
method (status ``unsupported``).
"""

"""crh-opt: cooperative receding-horizon control of multi-vehicle rendezvous missions.

The package is layered; each subpackage imports only those below it (checked by import-linter,
``pyproject.toml``):

- `crh_opt.cli`: the ``crh-opt`` command line;
- `crh_opt.render`: figures, animations, and tables in Markdown, LaTeX and CSV;
- `crh_opt.workflow`: families, sweeps, paired comparisons, Table I's rows, bound methods;
- `crh_opt.api`: the convenience functions re-exported here (`simulate`, `plan`, ...);
- `crh_opt.crh`: formulations, the problem P_k, the solver protocol, the CRH controller;
- `crh_opt.team`: the team formulation's plan, kernels and grouping search;
- `crh_opt.objective` and `crh_opt.sim`: the one objective J; the simulator, policy protocol
  and results;
- `crh_opt.model`: the immutable `Scenario`, its file format, reward and capture rules;
- `crh_opt.plugins`, `crh_opt.options`, `crh_opt.fileio`, `crh_opt.errors`: utilities.

P_k solvers (``solvers``), bounds (``bounds``) and baseline policies (``policies``) plug in
through entry points (`crh_opt.plugins`), so the core never imports them.
"""

from crh_opt.api import (
    expected_reward,
    expected_reward_terms,
    initial_state,
    make_policy,
    plan,
    simulate,
)
from crh_opt.crh import Formulation, PkProblem, SolveResult, SolverSpec, build_problem
from crh_opt.errors import CrhError, OptionError, ScenarioError
from crh_opt.model import MissionState, Scenario, load_scenario, parse
from crh_opt.sim import (
    Decision,
    DecisionStats,
    MissionResult,
    Policy,
    PolicySpec,
    ResultError,
    RunControl,
    load_result,
    run_mission,
)
from crh_opt.workflow.bounding import BoundSpec, compute_bound

__version__ = "0.1.0"

__all__ = [
    "BoundSpec",
    "CrhError",
    "Decision",
    "DecisionStats",
    "Formulation",
    "MissionResult",
    "MissionState",
    "OptionError",
    "PkProblem",
    "Policy",
    "PolicySpec",
    "ResultError",
    "RunControl",
    "Scenario",
    "ScenarioError",
    "SolveResult",
    "SolverSpec",
    "__version__",
    "build_problem",
    "compute_bound",
    "expected_reward",
    "expected_reward_terms",
    "initial_state",
    "load_result",
    "load_scenario",
    "make_policy",
    "parse",
    "plan",
    "run_mission",
    "simulate",
]

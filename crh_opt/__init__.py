"""crh-opt: cooperative receding-horizon control of multi-vehicle rendezvous missions.

The core (scenario, reward and capture models, objective J, P_k problem, controller, simulator,
results, command line) lives here; P_k solvers in ``solvers``, reward and time bounds in
``bounds`` and baseline policies in ``policies`` plug in through entry points
(`crh_opt.plugins`), so the core never imports them.
"""

from crh_opt.api import expected_reward, expected_reward_terms, initial_state, plan, simulate
from crh_opt.errors import CrhError, OptionError, ScenarioError
from crh_opt.problem import PkProblem, build_problem
from crh_opt.result import MissionResult, ResultError, load_result
from crh_opt.scenario import Scenario, load_scenario, parse

__version__ = "0.1.0"

__all__ = [
    "CrhError",
    "MissionResult",
    "OptionError",
    "PkProblem",
    "ResultError",
    "Scenario",
    "ScenarioError",
    "__version__",
    "build_problem",
    "expected_reward",
    "expected_reward_terms",
    "initial_state",
    "load_result",
    "load_scenario",
    "parse",
    "plan",
    "simulate",
]

"""The certified bound: an upper bound on the expected reward of *every* controller, exact model.

Unlike the step-model bounds (`bounds.model`), this one bounds what the simulator can score:
the continuous capture probability g of (5), a capture on entering the disk, any trajectories at
the vehicles' speeds, capture overrides, targets that appear (known in hindsight), vanish or
need teams of b, vehicles that fail or join, and the mission time. Each capture's value is
split into per-vehicle credits, every vehicle flies a relaxed path through (target, ring, slot)
visits, and a Lagrangian of the targets' capacity rows, improved by column generation, bounds
the total. Moving targets are refused (status ``unsupported``). The derivation (Steps 1-5) is
in docs/bounds.md, *The certified bound*.

- `bounds.certified.credits`: the capture profile and helper rings (Step 1);
- `bounds.certified.mission`: the scenario's data, the simple bound and the tail (Steps 3-4);
- `bounds.certified.nodes`: the nodes and their credits per slot (Steps 1, 3, 5);
- `bounds.certified.classes`: vehicle classes, slot offsets, ng memories (Steps 2, 3, 5);
- `bounds.certified.problem`: `Relaxation`, all of the above for one scenario;
- `bounds.certified.lagrangian`: `certified`, the column generation (Step 4).
"""

from bounds.certified.credits import helper_radii, probability_profile
from bounds.certified.lagrangian import certified
from bounds.certified.problem import PAIR_LAST_LEVEL, Relaxation, relaxation

__all__ = ["PAIR_LAST_LEVEL", "Relaxation", "certified", "helper_radii", "probability_profile",
           "relaxation"]

"""Path planners for disc worlds: the paper's APF family and graph references.

The registry `PLANNERS` and `make_planner` are wired here once every planner module exists.
"""

from __future__ import annotations

from planners.base import STATUSES, Planner, PlanningProblem, PlanResult

__all__ = ["STATUSES", "Planner", "PlanningProblem", "PlanResult"]

"""Policies: everything with SB3's ``predict(observation, state, episode_start, deterministic)``.

One registry of policy names, one factory; the benchmark, ``lunar-nav demo`` and the tests
all build their policies with `make_policy`:

* every planner of `planners.PLANNERS` (``"rapf"``, ``"a_star"``, ...), driven by the
  adapter `planner_policy.PlannerPolicy` (through `PlannerPolicy.for_env`, so it takes the
  env's goal radius, bounds and gait limits);
* ``"reactive"``: `reactive.ReactivePolicy`, the memoryless floor of the tables;
* ``"sb3:NAME_OR_PATH"``: a trained Stable-Baselines3 model (a shipped model's name or a
  ``.zip`` path), loaded by `agents.policies.sb3.make_sb3_policy` (the ``rl`` extra);
* ``"safe:POLICY"``: POLICY (an ``sb3:`` name or ``"reactive"``) with the planners' own
  executor safety layer on its actions (`agents.policies.shield.SafetyShield`); a planner
  has it already.

    from agents.policies import POLICIES, make_policy
    policy = make_policy("rapf", env)   # env already reset
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, is_dataclass
from typing import Any

from gymnasium import spaces

from planners import PLANNERS

#: Prefix of trained SB3 policies: ``"sb3:NAME_OR_PATH"``.
SB3_PREFIX = "sb3:"
#: Prefix of shielded policies: ``"safe:POLICY"`` (`agents.policies.shield`).
SAFE_PREFIX = "safe:"
SB3_UNAVAILABLE = (
    "policy {name!r}: SB3 policies need a shipped model name or a .zip path (sb3:NAME_OR_PATH) and "
    "the rl extra (pip install 'lunar-nav-env[rl]'); loading SB3 models is not available "
    "in this installation"
)


def _planner_policy(name: str) -> Callable[..., Any]:
    def make(env: Any, **kwargs: Any) -> Any:
        from agents.policies.planner_policy import PlannerPolicy

        return PlannerPolicy.for_env(env, name, **kwargs)

    make.__doc__ = f"The planner {PLANNERS[name].name} as a policy (`PlannerPolicy.for_env`)."
    return make


def _reactive(env: Any, **kwargs: Any) -> Any:
    """The reactive floor (`ReactivePolicy`); it needs nothing from the env."""
    from agents.policies.reactive import ReactivePolicy

    return ReactivePolicy(**kwargs)


#: Policy name -> factory ``(env, **kwargs) -> policy``: every planner, then ``"reactive"``.
#: ``"sb3:NAME_OR_PATH"`` names are accepted by `make_policy` besides these.
POLICIES: dict[str, Callable[..., Any]] = {
    **{name: _planner_policy(name) for name in PLANNERS},
    "reactive": _reactive,
}

#: Policies that plan with a planner of `planners.PLANNERS` (they take ``replan=...``).
PLANNER_POLICIES = tuple(PLANNERS)


def policy_choices() -> str:
    """The accepted names, for messages and help texts."""
    return ", ".join(POLICIES) + f", {SB3_PREFIX}NAME_OR_PATH, or {SAFE_PREFIX}POLICY"


def check_policy_name(name: str) -> None:
    """Raise `ValueError` unless `name` is a registered name or an ``sb3:`` name."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"a policy name must be a non-empty string, got {name!r}")
    if name.startswith(SAFE_PREFIX):
        inner = name[len(SAFE_PREFIX) :]
        if inner in PLANNER_POLICIES or inner.startswith(SAFE_PREFIX):
            raise ValueError(
                f"policy {name!r}: {inner!r} drives through the safety layer already; "
                f"{SAFE_PREFIX}POLICY takes an {SB3_PREFIX} name or 'reactive'"
            )
        if not inner:
            raise ValueError(f"policy {name!r} names no policy; give {SAFE_PREFIX}POLICY")
        try:
            check_policy_name(inner)
        except ValueError as e:
            raise ValueError(f"policy {name!r}: {e}") from None
        return
    if name.startswith(SB3_PREFIX):
        if not name[len(SB3_PREFIX) :].strip():
            raise ValueError(
                f"policy {name!r} names no model; give {SB3_PREFIX}NAME_OR_PATH (a shipped "
                "model name or a .zip path)"
            )
        return
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; choose from {policy_choices()}")


def make_policy(name: str, env: Any, **kwargs: Any) -> Any:
    """The policy called `name` for `env`.

    Args:
        name: a key of `POLICIES`, ``"sb3:NAME_OR_PATH"`` or ``"safe:POLICY"``.
        env: the env it will drive; planner policies need it reset (they read its field's
            goal radius and bounds) and every scripted policy needs continuous actions.
        **kwargs: passed to the policy's constructor (e.g. ``replan="blocked"`` for a
            planner policy, ``clearance_m=0.2`` for ``"reactive"``; none for ``sb3:``).

    Returns:
        An object with SB3's ``predict``.

    Raises:
        ValueError: for an unknown name, an env whose actions the policy cannot produce,
            keyword arguments the policy does not take, or an SB3 policy that cannot be
            loaded.
    """
    check_policy_name(name)
    if name.startswith(SAFE_PREFIX):
        from agents.policies.shield import SafetyShield

        inner = name[len(SAFE_PREFIX) :]
        return SafetyShield(make_policy(inner, env, **kwargs), env, inner)
    if name.startswith(SB3_PREFIX):
        return _load_sb3(name, env, **kwargs)
    space = env.action_space
    if not (isinstance(space, spaces.Box) and space.shape == (2,)):
        raise ValueError(
            f"policy {name!r} drives with continuous actions (action_type='continuous'); "
            f"this env's action space is {space}"
        )
    try:
        return POLICIES[name](env, **kwargs)
    except TypeError as e:  # an unknown keyword argument
        raise ValueError(f"policy {name!r}: {e}") from e


def _load_sb3(name: str, env: Any, **kwargs: Any) -> Any:
    if kwargs:
        raise ValueError(f"policy {name!r} takes no options, got {sorted(kwargs)}")
    try:
        from agents.policies.sb3 import make_sb3_policy
    except ImportError as e:  # the loader, or SB3 itself (the rl extra), is missing
        raise ValueError(SB3_UNAVAILABLE.format(name=name)) from e
    return make_sb3_policy(name, env)


def policy_params(policy: Any) -> dict[str, Any]:
    """JSON-able parameters identifying what a policy does (kept in benchmark stores).

    A policy's own ``params()`` if it has one, else its planner's (`PlannerPolicy`), else
    its public attributes of JSON-able types.
    """
    if callable(getattr(policy, "params", None)):
        return jsonable(policy.params())
    planner = getattr(policy, "planner", None)
    if planner is not None and callable(getattr(planner, "params", None)):
        return jsonable(planner.params())
    return jsonable(
        {
            k: v
            for k, v in vars(policy).items()
            if not k.startswith("_") and isinstance(v, (str, int, float, bool, type(None)))
        }
    )


def jsonable(value: Any) -> Any:
    """`value` with dataclasses, tuples and numpy values turned into JSON types."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if is_dataclass(value) and not isinstance(value, type):
        return jsonable(asdict(value))
    if hasattr(value, "tolist"):
        return jsonable(value.tolist())
    return repr(value)


__all__ = [
    "PLANNER_POLICIES",
    "POLICIES",
    "SAFE_PREFIX",
    "SB3_PREFIX",
    "check_policy_name",
    "jsonable",
    "make_policy",
    "policy_choices",
    "policy_params",
]

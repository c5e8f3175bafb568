"""The `lunar-nav` command line.

It lives in `agents/` because it composes the environment with policies (the environment
package itself knows nothing of planners or agents).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _policy(name: str, env):
    if name == "reactive":
        from agents.reactive import ReactivePolicy

        return ReactivePolicy()
    try:
        from agents.planner_policy import PlannerPolicy
        from planners import PLANNERS
    except ImportError as e:  # pragma: no cover - before the planners land
        raise SystemExit(f"lunar-nav: error: planner policies are unavailable: {e}") from e
    if name not in PLANNERS:
        raise SystemExit(
            f"lunar-nav: error: unknown policy {name!r}; choose reactive or one of {sorted(PLANNERS)}"
        )
    return PlannerPolicy.for_env(env, name)


def cmd_demo(args: argparse.Namespace) -> int:
    """Roll out one episode and save a GIF (and a PNG of the last frame)."""
    import gymnasium as gym

    import lunar_nav_env  # noqa: F401  (registers the ids)
    from lunar_nav_env.rendering import save_gif, save_png

    env_id = "LunarNavField-v0" if args.scenario == "field" else f"LunarNav-{args.scenario}-v0"
    env = gym.make(env_id, render_mode="rgb_array", sensor=args.sensor, slip=args.slip)
    obs, info = env.reset(seed=args.seed)
    policy = _policy(args.policy, env)
    frames = [env.render()]
    episode_start = True
    state = None
    terminated = truncated = False
    steps = 0
    while not (terminated or truncated) and steps < args.max_steps:
        if getattr(policy, "gave_up", False):
            break
        action, state = policy.predict(obs, state, episode_start, deterministic=True)
        episode_start = False
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        overlay = getattr(policy, "overlay", None)
        if overlay is not None:
            env.unwrapped.set_render_overlay(overlay())
        if steps % args.frame_every == 0 or terminated or truncated:
            frames.append(env.render())
    status = info["status"]
    if status == "running":
        status = getattr(policy, "error_flag", None) or "timeout"
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_gif(frames, str(out), fps=10)
    png = out.with_suffix(".png")
    save_png(frames[-1], str(png))
    env.close()
    print(
        f"{env_id} seed={args.seed} policy={args.policy}: status={status} steps={steps} "
        f"distance={info['distance_m']:.2f} m -> {out} ({len(frames)} frames), {png}"
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lunar-nav", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="roll out a policy on one map and save a GIF + PNG")
    demo.add_argument("--scenario", default="A", choices=["A", "B", "C", "field"])
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--policy", "--planner", dest="policy", default="reactive")
    demo.add_argument(
        "--sensor", default="virtual", choices=["virtual", "camera", "oracle", "wide"]
    )
    demo.add_argument("--slip", type=float, default=1.0)
    demo.add_argument("--max-steps", type=int, default=1500)
    demo.add_argument("--frame-every", type=int, default=5, help="keep every Nth frame")
    demo.add_argument("--out", default="out/demo.gif")
    demo.set_defaults(func=cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as e:
        print(f"lunar-nav: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""The benchmark: episode records, resumable runs, parallel backends, report, CLI errors.

Runs are tiny (scenario A, 3-10 maps, the three fastest planners) so the module stays well
under a minute; the Ray test is skipped without Ray. The store itself (lock, damage, code
digest) is tested in ``tests/test_store.py``.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import agents.bench
from agents.bench.config import BenchmarkError, make_config
from agents.bench.evaluation import (
    FAILURE_REASONS,
    RAW_TO_REASON,
    EpisodeSettings,
    exact_optimum,
    run_episode,
    trail_metrics,
)
from agents.bench.paper import PAPER_MAPS, PAPER_ORDER, TABLE_III
from agents.bench.report import TIMING_COLUMNS, build_report
from agents.bench.runner import run_benchmark
from agents.bench.store import ResultStore
from agents.cli import main

ROOT = Path(__file__).resolve().parent.parent
POLICIES = "rapf,apf,rvf"
MAPS = 3
CLI_ARGS = ["--scenarios", "A", "--policies", POLICIES, "--maps", str(MAPS), "--first-seed", "0"]


def config(maps: int = MAPS, **kwargs):
    return make_config(scenarios=["A"], policies=POLICIES.split(","), maps=maps, **kwargs)


def deterministic_view(directory: Path) -> str:
    """Every deterministic column of a store (records, trails, maps, summary) as JSON."""
    store = ResultStore.read(directory)
    try:
        eps = [
            {**e.deterministic_dict(), "trail": hashlib.sha256(e.trail.tobytes()).hexdigest()}
            for e in store.episodes(with_trails=True)
        ]
        maps = [
            {k: v for k, v in m.to_dict().items() if k != "optimal_time_s"}
            for m in store.maps().values()
        ]
    finally:
        store.close()
    rows = [
        {k: v for k, v in r.items() if k not in TIMING_COLUMNS}
        for r in build_report(directory).rows
    ]
    return json.dumps({"episodes": eps, "maps": maps, "rows": rows}, sort_keys=True)


def n_episodes(directory: Path) -> int:
    path = directory / "results.sqlite"
    if not path.exists():
        return 0
    try:
        conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5)
        try:
            return conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
        finally:
            conn.close()
    except sqlite3.Error:
        return 0


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """An uninterrupted run with two local worker processes."""
    out = tmp_path_factory.mktemp("reference")
    summary = run_benchmark(config(), out, jobs=2, progress=False)
    assert summary.errors == 0
    assert summary.completed == summary.total == MAPS * (3 + 1)
    return out


# --------------------------------------------------------------------------- records


@pytest.mark.integration
def test_records_are_consistent(reference):
    store = ResultStore.read(reference)
    eps = store.episodes(with_trails=True)
    maps = store.maps()
    store.close()
    assert len(eps) == MAPS * 3
    assert any(e.success for e in eps), "the tiny run should contain successes"
    for e in eps:
        assert e.success == (e.reason is None) == (e.raw_reason is None)
        if not e.success:
            assert e.reason in FAILURE_REASONS
            assert RAW_TO_REASON[e.raw_reason] == e.reason
        else:
            assert e.env_status == "reached" and e.goal_distance_m <= 0.5
        assert e.n_replans == max(e.n_plans - 1, 0)
        assert e.planning_time_s == pytest.approx(math.fsum(e.plan_times_s))
        assert len(e.plan_times_s) == e.n_plans >= 1
        assert e.trail.shape == (e.steps + 1, 2)
        assert 0 < e.path_length_m < 1.2 * 0.1 * e.steps + 1e-9
        assert e.n_obstacles == maps[("A", e.seed)].n_obstacles
        assert e.min_clearance_m > 0.0 or e.reason in ("collision", "crater")
    # Paired: every policy saw the same map for a seed, and seeds differ.
    for seed in range(MAPS):
        digests = {e.field_digest for e in eps if e.seed == seed}
        assert digests == {maps[("A", seed)].field_digest}
    assert len({m.field_digest for m in maps.values()}) == MAPS
    for m in maps.values():
        assert m.optimal_status == "reached"
        assert 36.0 < m.optimal_length_m < 45.0  # straight line start -> goal disc: 36.27 m
        assert m.to_field().n_obstacles == m.n_obstacles


@pytest.mark.integration
def test_time_limit_is_a_timeout():
    settings = EpisodeSettings.build(max_episode_steps=20)
    r = run_episode("A", "rapf", 0, settings)
    assert not r.success
    assert (r.reason, r.raw_reason, r.steps) == ("timeout", "time_limit", 20)


def test_trail_metrics_hand_computed():
    trail = np.array([[0.0, 0.0], [2.0, 0.0]])
    obstacles = np.array([[1.0, 1.0, 0.5], [5.0, 0.0, 1.0], [1.0, -3.0, 0.2]])
    safety, clearance = trail_metrics(trail, obstacles, [0, 1])
    assert safety == pytest.approx((1.0 + 3.0) / 2)  # centre distances, eq. 20
    assert clearance == pytest.approx(0.5)  # surface of obstacle 0
    assert math.isnan(trail_metrics(trail, obstacles, [])[0])


def test_exact_optimum_equals_full_visibility_graph():
    from planners import PlanningProblem
    from planners.visibility import VisibilityGraph

    settings = EpisodeSettings.build()
    for seed in (0, 1):
        env = settings.make_env("C")
        env.reset(seed=seed)
        fld = env.unwrapped.field
        length, status, used = exact_optimum(fld)
        problem = PlanningProblem(
            fld.start[:2], fld.goal, fld.goal_radius_m, fld.obstacles, 0.2, fld.bounds
        )
        full = VisibilityGraph().plan(problem)
        assert status == full.status == "reached"
        assert used < fld.n_obstacles  # the pruning did prune
        assert length == pytest.approx(full.info["length_exact_m"], abs=1e-9)


def test_paper_table_iii_is_transcribed():
    assert set(TABLE_III) == set(PAPER_ORDER)
    for rows in TABLE_III.values():
        assert set(rows) == {"A", "B", "C"}
        for reach, _, _ in rows.values():  # a share of 500 maps: a whole number of them
            assert reach * PAPER_MAPS / 100 == pytest.approx(round(reach * PAPER_MAPS / 100))
    assert TABLE_III["rapf"]["A"] == (96.4, 589.6, 39.8)
    assert TABLE_III["a_star"]["C"] == (100.0, 7699.1, 38.7)


# --------------------------------------------------------------------------- store, resume


@pytest.mark.integration
def test_jobs_1_and_2_give_identical_tables(reference, tmp_path):
    summary = run_benchmark(config(), tmp_path, jobs=1, progress=False)
    assert summary.completed == summary.total
    assert deterministic_view(tmp_path) == deterministic_view(reference)
    # A second call finds everything done and runs nothing.
    again = run_benchmark(config(), tmp_path, jobs=2, progress=False)
    assert (again.completed, again.already_done) == (0, again.total)


@pytest.mark.integration
def test_resume_after_kill_9(reference, tmp_path):
    """SIGKILL a running CLI once some records exist; the rerun completes the same table."""
    maps = 10  # long enough to be killed mid-run
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "agents.cli", "benchmark", "--scenarios", "A", "--policies",
           POLICIES, "--maps", str(maps), "--out", str(out), "--quiet", "--no-plots"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([*cmd, "--jobs", "2"], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 60
    while n_episodes(out) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = n_episodes(out)
    assert 3 <= before < maps * 3, f"kill came too late or too early ({before} records)"

    done = subprocess.run([*cmd, "--jobs", "1"], cwd=ROOT, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert n_episodes(out) == maps * 3  # nothing lost, nothing duplicated

    uninterrupted = tmp_path / "uninterrupted"
    run_benchmark(config(maps=maps), uninterrupted, jobs=2, progress=False)
    assert deterministic_view(out) == deterministic_view(uninterrupted)
    # and its first MAPS seeds agree with the reference run's records
    small = json.loads(deterministic_view(reference))["episodes"]
    big = json.loads(deterministic_view(out))["episodes"]
    assert [e for e in big if e["seed"] < MAPS] == small


@pytest.mark.integration
def test_mismatched_store_is_refused(reference, capsys):
    before = deterministic_view(reference)
    rc = main(["benchmark", *CLI_ARGS, "--slip", "0.5", "--out", str(reference), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and "different configuration" in err[0] and "slip" in err[0]
    assert deterministic_view(reference) == before


@pytest.mark.integration
def test_store_from_other_code_is_refused(reference, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(reference, copy)
    conn = sqlite3.connect(copy / "results.sqlite")
    with conn:
        conn.execute("UPDATE meta SET value='0000' WHERE key='code_digest'")
    conn.close()
    with pytest.raises(BenchmarkError, match="different code"):
        run_benchmark(config(), copy, progress=False)


# --------------------------------------------------------------------------- report


@pytest.mark.integration
def test_report_rebuilds_tables_and_plots(reference, capsys):
    rc = main(["report", str(reference), "--map", "A:1"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "Reachability [%] A" in out and "RAPF" in out and "*96.4*" in out
    md = (reference / "table.md").read_text()
    assert "## Table III" in md and "## Scenario A: details" in md and "## Targets" in md
    csv_text = (reference / "table.csv").read_text().splitlines()
    assert len(csv_text) == 1 + 3 and "mcnemar_p" in csv_text[0]
    assert len((reference / "episodes.csv").read_text().splitlines()) == 1 + MAPS * 3
    for png in ("boxplots.png", "paths_A_1.png"):
        data = (reference / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    report = build_report(reference)
    assert report.pairing_errors == []
    rows = {r["policy"]: r for r in report.rows}
    assert rows["rapf"]["mcnemar_p"] is None
    assert 0.0 <= rows["apf"]["mcnemar_p"] <= 1.0
    assert rows["apf"]["mcnemar_pairs"] == MAPS
    for r in report.rows:
        assert r["ci_low_pct"] <= r["reachability_pct"] <= r["ci_high_pct"]
    assert "SPL" in md and "spl" in csv_text[0]
    assert "spl" in (reference / "episodes.csv").read_text().splitlines()[0]


@pytest.mark.integration
def test_spl_of_the_store_by_hand(reference):
    df = agents.bench.load(reference)
    assert len(df) == MAPS * 3 and {"optimal_length_m", "spl"} <= set(df.columns)
    store = ResultStore.read(reference)
    episodes, maps = store.episodes(), store.maps()
    store.close()
    by_hand = {}
    for e in episodes:  # S_i l_i / max(p_i, l_i), l_i the map's exact optimum
        opt = maps[(e.scenario, e.seed)].optimal_length_m
        term = opt / max(e.path_length_m, opt) if e.success else 0.0
        by_hand.setdefault(e.policy, []).append(term)
    rows = {r["policy"]: r for r in build_report(reference).rows}
    for policy, terms in by_hand.items():
        assert rows[policy]["spl"] == pytest.approx(sum(terms) / len(terms), abs=1e-12)
        assert df[df.policy == policy].spl.mean() == pytest.approx(rows[policy]["spl"])
    assert 0.0 < rows["rapf"]["spl"] <= 1.0


@pytest.mark.integration
def test_progress_bar_counts_stored_tasks(tmp_path):
    stream = io.StringIO()
    cfg = make_config(scenarios=["field"], policies=["reactive"], maps=2)
    run_benchmark(cfg, tmp_path, progress=True, stream=stream)
    assert "4/4" in stream.getvalue() and "task/s" in stream.getvalue()
    bigger = make_config(scenarios=["field"], policies=["reactive"], maps=3)
    shutil.rmtree(tmp_path)
    run_benchmark(cfg, tmp_path, progress=False)
    with pytest.raises(BenchmarkError, match="maps: 3 here vs 2 there"):
        run_benchmark(bigger, tmp_path, progress=True, stream=stream)


# --------------------------------------------------------------------------- Ctrl-C


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.integration
def test_ctrl_c_with_two_jobs_is_one_clean_line(tmp_path):
    """SIGINT to the CLI (alone, and to its whole process group as a terminal's Ctrl-C does)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for i, (group, delay_s) in enumerate([(False, 0.0), (False, 0.4), (True, 0.0), (True, 0.4)]):
        out = tmp_path / f"run{i}"
        cmd = [sys.executable, "-m", "agents.cli", "benchmark", "--scenarios", "A",
               "--policies", POLICIES, "--maps", "300", "--out", str(out), "--jobs", "2",
               "--no-plots"]  # fmt: skip
        # 300 maps: far more than the run makes before the signal (on loaded cores a 30-map
        # run once finished before its first episode was seen in the store).
        # The run gets SIGINT's default disposition, as a command typed at a terminal does:
        # a test session started in the background by a non-interactive shell (`cmd &`)
        # ignores SIGINT, its children inherit that through exec, and a Python started with
        # SIGINT ignored never raises KeyboardInterrupt (the CLI rightly keeps it ignored).
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True, start_new_session=True,
                                preexec_fn=_default_sigint)  # fmt: skip
        deadline = time.monotonic() + 60
        while n_episodes(out) < 1 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(delay_s)
        assert proc.poll() is None, "the run ended before it was interrupted"
        (os.killpg if group else os.kill)(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        lines = [ln for ln in err.splitlines() if ln.strip() and "task" not in ln]  # no bar
        assert proc.returncode == 130, err
        assert lines == ["lunar-nav: interrupted; stored records are kept, rerun the same "
                         "command to resume"], err  # fmt: skip
        for _ in range(50):  # the workers are gone too
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.1)
        else:
            pytest.fail(f"worker processes outlived the interrupted run (try {i})")


# --------------------------------------------------------------------------- CLI errors


@pytest.mark.integration
@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--policies", "rapf,nope"], "nope"),
        (["--scenarios", "A,Z"], "Z"),
        (["--maps", "0"], "--maps"),
        (["--maps", "abc"], "--maps"),
        (["--jobs", "0"], "--jobs"),
        (["--policies", "sb3:model.zip"], "no SB3 model 'model.zip'"),
        (["--env-kwarg", "bogus=1"], "bogus"),
        (["--env-kwarg", "sensor=camera"], "sensor"),
        (["--backend", "spark"], "backend"),
        (["--env-kwarg", "action_type=discrete"], "continuous actions"),
        (["--env-kwarg", "camera_range_m=1e300"], "camera_range_m=1e+300"),
        (["--first-seed", "1e21"], "--first-seed"),
        (["--first-seed", "-1"], "--first-seed"),
        (["--first-seed", "9223372036854775807", "--maps", "2"], "largest seed"),
        (["--slip", "nan"], "slip must be finite, got nan"),
        (["--out", ""], "--out"),
        (["--map", "A"], "--map"),
    ],
)
def test_bad_arguments_give_one_line_before_the_run(args, needle, tmp_path, capsys):
    out = ["--out", str(tmp_path / "out")] if "--out" not in args else []
    assert cli_exit_code(["benchmark", "--maps", "1", *args, *out, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("lunar-nav") and needle in err[0]
    assert "np.float64" not in err[0] and "issue" not in err[0]
    assert not (tmp_path / "out").exists()  # refused before anything was written


@pytest.mark.integration
def test_unwritable_directory_gives_one_line(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    proc = subprocess.run(
        [sys.executable, "-m", "agents.cli", "benchmark", *CLI_ARGS, "--out", str(blocker / "sub")],
        cwd=ROOT, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "cannot write" in err[0] and "Traceback" not in proc.stderr


def cli_exit_code(argv: list[str]) -> int:
    """`main`'s exit status, whether it returns it or argparse exits."""
    try:
        return main(argv)
    except SystemExit as e:
        return int(e.code)


# --------------------------------------------------------------------------- Ray


@pytest.mark.integration
def test_ray_backend_matches_local(reference, tmp_path):
    pytest.importorskip("ray")
    summary = run_benchmark(config(), tmp_path, jobs=2, backend="ray", progress=False)
    assert summary.errors == 0 and summary.completed == summary.total
    assert deterministic_view(tmp_path) == deterministic_view(reference)

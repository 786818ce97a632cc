"""Benchmarks behind ``ftc_arm bench``: wall-time figures measured side by side in one run."""

from __future__ import annotations

import math
import os
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from .core import ConfigError, Scenario, SimulationResult, simulate
from .core.params import PLANT_PARAMS, TRAJECTORY_PARAMS, validate
from .errors import BenchError


def offline(
    scenario: Scenario,
    controllers: Sequence[str] = ("ctc", "ftc"),
    repeat: int = 7,
    progress: TextIO | None = sys.stderr,
    results: dict[str, SimulationResult] | None = None,
) -> dict[str, Any]:
    """Median wall time of the whole scenario per controller, runs interleaved.

    Interleaving (ctc, ftc, ctc, ftc, ...) exposes both to the same machine load, so the
    ratio stays meaningful on a noisy shared host even when absolute times drift. ``results``,
    when given, receives each controller's last run (the runs are deterministic), so a caller
    that also needs the traces does not simulate again.
    """
    times: dict[str, list[float]] = {c: [] for c in controllers}
    simulate(scenario, controllers[0])  # warm caches and imports before timing
    started = time.perf_counter()
    for i in range(repeat):
        for c in controllers:
            run = simulate(scenario, c)
            times[c].append(run.exec_time_s)
            if results is not None:
                results[c] = run
        if progress is not None:
            print(f"\r  offline bench: round {i + 1}/{repeat} ({time.perf_counter() - started:.1f} s)",
                  end="", file=progress, flush=True)
    if progress is not None:
        print(file=progress)
    steps = scenario.steps + 1
    rows = {}
    for c, ts in times.items():
        med = statistics.median(ts)
        rows[c] = {"median_s": med, "min_s": min(ts), "max_s": max(ts), "steps_per_s": steps / med, "runs": len(ts)}
    result: dict[str, Any] = {"duration_s": scenario.duration, "steps": steps, "controllers": rows}
    if "ctc" in rows:
        base = rows["ctc"]["median_s"]
        result["ratio_to_ctc"] = {c: r["median_s"] / base for c, r in rows.items()}
    return result


def format_offline(result: dict[str, Any]) -> str:
    """Human-readable lines of :func:`offline`'s result."""
    lines = [
        f"offline core, {result['duration_s']:g} s scenario ({result['steps']} steps), "
        f"median of {next(iter(result['controllers'].values()))['runs']} interleaved runs",
        f"{'controller':<12}{'median (s)':>12}{'min (s)':>10}{'max (s)':>10}{'steps/s':>12}{'ratio/ctc':>11}",
    ]
    ratios = result.get("ratio_to_ctc", {})
    for c, r in result["controllers"].items():
        ratio = f"{ratios[c]:.3f}" if c in ratios else "-"
        lines.append(
            f"{c:<12}{r['median_s']:>12.4f}{r['min_s']:>10.4f}{r['max_s']:>10.4f}{r['steps_per_s']:>12.0f}{ratio:>11}"
        )
    return "\n".join(lines)


def batch(
    config: Path,
    runs: int = 1000,
    controller: str = "ftc",
    repeat: int = 3,
    sweep: bool = True,
    progress: TextIO | None = sys.stderr,
) -> dict[str, Any]:
    """Per-run cost of one batch of ``runs`` scenarios against one scalar ``simulate()``, side by side.

    The batch's runs are the config's scenario with ``runs`` different sensor-noise seeds (and
    a small noise), so no two are alike; the scalar run is the first of them. Rounds alternate
    scalar and batch so both meet the same load; figures are medians over the rounds. With
    ``sweep``, the whole ``ftc_arm sweep`` command on a campaign of the same ``runs`` runs is
    timed too, from process start to exit, and compared with the scalar run.
    """
    import dataclasses
    import resource
    import subprocess
    import tempfile

    from .core.batch import simulate_batch
    from .core.config import load_scenario
    from .core.plant import SensorNoiseParams

    if runs < 1:
        raise ValueError(f"runs: {runs}; give at least 1")
    base = load_scenario(config)
    noise = SensorNoiseParams(position_std=(1e-5, 1e-5), velocity_std=(1e-4, 1e-4))
    scenarios = [dataclasses.replace(base, plant=dataclasses.replace(
        base.plant, sensor_noise=dataclasses.replace(noise, seed=i))) for i in range(runs)]
    simulate(scenarios[0], controller)  # warm caches and imports before timing
    scalar_s: list[float] = []
    batch_s: list[float] = []
    for i in range(repeat):
        start = time.perf_counter()
        simulate(scenarios[0], controller)
        scalar_s.append(time.perf_counter() - start)
        start = time.perf_counter()
        results = simulate_batch(scenarios, controller)
        batch_s.append(time.perf_counter() - start)
        if progress is not None:
            print(f"\r  batch bench: round {i + 1}/{repeat}", end="", file=progress, flush=True)
    if progress is not None:
        print(file=progress)
    failed = sum(r.diverged for r in results)
    scalar = statistics.median(scalar_s)
    per_run = statistics.median(batch_s) / runs
    out: dict[str, Any] = {
        "runs": runs, "controller": controller, "duration_s": base.duration, "steps": base.steps + 1,
        "rounds": repeat, "scalar_s": scalar, "batch_s": statistics.median(batch_s), "batch_per_run_s": per_run,
        "per_run_speedup": scalar / per_run, "diverged": failed,
        "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "machine": f"{os.cpu_count()} CPUs, {sys.platform}, Python {sys.version.split()[0]}",
    }
    if sweep:
        with tempfile.TemporaryDirectory(prefix="ftc_arm_bench_") as tmp:
            campaign = Path(tmp) / "campaign.yaml"
            campaign.write_text(
                f"base: {config}\ncontrollers: [{controller}]\nrandom:\n  samples: {runs}\n  seed: 1\n"
                "  arm_plant.noise_seed: {integers: [0, 1000000]}\n")
            start = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "ftc_arm_ros.cli", "sweep", str(campaign), "--out",
                                   str(Path(tmp) / "out")], capture_output=True, text=True)
            wall = time.perf_counter() - start
            if done.returncode != 0:
                raise RuntimeError(f"ftc_arm sweep failed ({done.returncode}): {done.stderr[-2000:]}")
        out |= {"sweep_wall_s": wall, "sweep_to_scalar": wall / scalar}
    return out


def format_batch(result: dict[str, Any]) -> str:
    """Human-readable lines of :func:`batch`'s result."""
    lines = [
        f"batch engine, {result['duration_s']:g} s scenario ({result['steps']} steps), {result['controller']}, "
        f"{result['runs']} runs per batch, median of {result['rounds']} interleaved rounds ({result['machine']})",
        f"  one scalar simulate(): {result['scalar_s']:.4f} s",
        f"  one batch:             {result['batch_s']:.3f} s = {1e3 * result['batch_per_run_s']:.3f} ms per run "
        f"({result['per_run_speedup']:.1f}x cheaper per run); {result['diverged']} diverged; "
        f"peak RSS {result['max_rss_mb']:.0f} MB",
    ]
    if "sweep_wall_s" in result:
        lines.append(f"  ftc_arm sweep of {result['runs']} runs, start to exit: {result['sweep_wall_s']:.2f} s "
                     f"= {result['sweep_to_scalar']:.1f}x one scalar run")
    return "\n".join(lines)


TABLE3_LAWS = ("ftc", "ctc", "pid_fc", "mrac_pid", "ftsmc_fc", "ftc_rls")
"""The laws of ``--table3``: the paper's methods and ftc_rls, the rows of Table 3 and Fig. 5."""
GRAPH_LAYOUTS = ("separate", "respawn", "pinned", "composed")
"""Separate processes; separate with the checkpoints ``ftc_arm run --respawn`` writes (their cost
side by side with separate); separate with the lockstep pair on one CPU (``ftc_arm run --pin``);
one composed process."""
QUICK_GRAPH_LAYOUTS = ("separate", "composed")
"""What ``ftc_arm bench --graph`` measures without ``--full``: the two ways ``ftc_arm run`` works."""


def graph(
    config: Path,
    repeat: int = 3,
    executors: Sequence[str] = ("events", "single"),
    layouts: Sequence[str] = GRAPH_LAYOUTS,
    record: bool = True,
    domain_id: int | None = None,
    progress: TextIO | None = sys.stderr,
) -> dict[str, Any]:
    """Real-time factor and CPU per process of the lockstep graph, with the offline core beside.

    Every (executor, layout) pair runs once per round and the rounds repeat, so all of them
    meet the same machine load; the figures are medians over the rounds. A run is what
    ``ftc_arm run`` does (recording included unless ``record`` is false), minus the analysis.
    """
    import tempfile

    from .core import load_scenario
    from .graph import Progress, RunStats, isolated_env, run_composed, run_processes
    from .nodes.lifecycle import EXECUTOR_ENV

    scenario = load_scenario(config)
    combos = [(e, lay) for e in executors for lay in layouts]
    samples: dict[tuple[str, str], list[tuple[float, RunStats]]] = {c: [] for c in combos}
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ftc_arm_bench_") as tmp:
        for i in range(repeat):
            for n, (executor, layout) in enumerate(combos):
                if progress is not None:
                    print(f"  graph bench: round {i + 1}/{repeat}, {executor} executor, {layout} "
                          f"({time.perf_counter() - started:.0f} s so far)", file=progress, flush=True)
                run_dir = Path(tmp) / f"{i}-{n}"
                bag = run_dir / "bag" if record else None
                watch = Progress(duration=scenario.duration, out=None)
                old = os.environ.get(EXECUTOR_ENV)
                os.environ[EXECUTOR_ENV] = executor
                try:
                    if layout == "composed":
                        stats = run_composed(config, [], watch, bag, quiet=True, env=isolated_env(domain_id))
                    else:
                        stats = run_processes(
                            config, [], watch, bag, run_dir / "logs", isolated_env(domain_id),
                            pin_cpu=max(os.sched_getaffinity(0)) if layout == "pinned" else None,
                            checkpoint_dir=run_dir / "checkpoints" if layout == "respawn" else None)
                finally:
                    if old is None:
                        os.environ.pop(EXECUTOR_ENV, None)
                    else:
                        os.environ[EXECUTOR_ENV] = old
                samples[(executor, layout)].append((watch.real_time_factor, stats))
    core = offline(scenario, ("ftc",), repeat=max(3, repeat), progress=progress)
    core_s = core["controllers"]["ftc"]["median_s"]
    rows = []
    for (executor, layout), runs in samples.items():
        rtfs = [r for r, _ in runs]
        cpu: dict[str, list[float]] = {}
        for _, stats in runs:
            for name, pct in stats.cpu_percent().items():
                cpu.setdefault(name, []).append(pct)
        rows.append({
            "executor": executor, "layout": layout, "recording": record,
            "real_time_factor": statistics.median(rtfs), "rtf_runs": rtfs,
            "cpu_percent": {n: statistics.median(v) for n, v in cpu.items()},
            "target": GRAPH_TARGETS[layout],
        })
    return {
        "duration_s": scenario.duration, "steps": scenario.steps + 1, "repeat": repeat,
        "graph": rows,
        "offline_core": {"controller": "ftc", "median_s": core_s, "real_time_factor": scenario.duration / core_s},
    }


GRAPH_TARGETS = {"separate": 3.0, "respawn": 3.0, "pinned": 3.0, "composed": 5.0}
"""Real-time factors the issue asks for on this machine (lockstep, 10-s paper scenario)."""


def format_graph(result: dict[str, Any]) -> str:
    """Human-readable lines of :func:`graph`'s result."""
    lines = [
        f"node graph, lockstep, {result['duration_s']:g} s paper scenario ({result['steps']} steps), "
        f"median of {result['repeat']} interleaved runs"
        + (", recording to a bag" if result["graph"] and result["graph"][0]["recording"] else ", no recording"),
        f"{'executor':<10}{'layout':<10}{'RTF':>7}{'target':>8}  {'runs':<20}CPU per process (% of one core)",
    ]
    for row in result["graph"]:
        runs = " ".join(f"{r:.2f}" for r in row["rtf_runs"])
        cpu = ", ".join(f"{n} {p:.0f}" for n, p in sorted(row["cpu_percent"].items(), key=lambda kv: -kv[1]))
        ok = "ok" if row["real_time_factor"] >= row["target"] else "MISS"
        lines.append(f"{row['executor']:<10}{row['layout']:<10}{row['real_time_factor']:>7.2f}"
                     f"{row['target']:>6.0f} {ok:<4} {runs:<16}{cpu}")
    by = {(row["executor"], row["layout"]): row["real_time_factor"] for row in result["graph"]}
    for executor in dict.fromkeys(row["executor"] for row in result["graph"]):
        with_ckpt, without = by.get((executor, "respawn")), by.get((executor, "separate"))
        if with_ckpt and without:
            lines.append(f"checkpoints ({executor}): respawn {with_ckpt:.2f} / separate {without:.2f} "
                         f"= {with_ckpt / without:.3f} of the speed without them")
    core = result["offline_core"]
    lines.append(f"offline core (ftc, same run): {core['median_s']:.4f} s, "
                 f"real-time factor {core['real_time_factor']:.0f}")
    return "\n".join(lines)


def table3(
    config: Path,
    out_dir: Path,
    repeat: int = 5,
    graph: bool = True,
    progress: TextIO | None = sys.stderr,
    domain_id: int | None = None,
) -> dict[str, Any]:
    """Every method on the paper scenario: offline and through the composed graph, one run.

    Offline: the Table 3 metrics, the median loop time over ``repeat`` interleaved runs and its
    ratio to ctc, and the chattering figure (total variation of u per second). Through the
    graph (``graph``): one recorded composed run per method, its metrics from the bag and the
    largest relative difference to the offline ones. Writes Fig. 5 with all of them into
    ``out_dir``. ``domain_id``: the graph runs' ROS domain (None: ROS_DOMAIN_ID's), localhost only.
    """
    import tempfile

    from .analysis import analyse_bag, series_from_trace
    from .analysis.plots import fig5_comparison
    from .core import load_scenario, result_report
    from .core.metrics import total_variation_rate

    scenario = load_scenario(config)
    t_f = scenario.fault.fault_time
    simulated: dict[str, SimulationResult] = {}
    timing = offline(scenario, TABLE3_LAWS, repeat=repeat, progress=progress, results=simulated)
    rows: dict[str, dict[str, Any]] = {}
    runs = []
    for name in TABLE3_LAWS:
        res = simulated[name]
        rep = result_report(res, t_f)
        rep["exec_time_s"] = timing["controllers"][name]["median_s"]
        rows[name] = {"report": rep, "ratio_to_ctc": timing["ratio_to_ctc"][name],
                      "chattering_nm_per_s": total_variation_rate(res.trace.u, scenario.duration)}
        runs.append(series_from_trace(res.trace, name, t_f))
    if graph:
        from .graph import Progress, isolated_env, run_composed

        with tempfile.TemporaryDirectory(prefix="ftc_arm_table3_") as tmp:
            for i, name in enumerate(TABLE3_LAWS):
                if progress is not None:
                    print(f"  table3 bench: graph run {i + 1}/{len(TABLE3_LAWS)} ({name})",
                          file=progress, flush=True)
                watch = Progress(duration=scenario.duration, out=None)
                bag = Path(tmp) / name / "bag"
                run_composed(config, [f"ftc_controller:controller:={name}"], watch, bag, quiet=True,
                             env=isolated_env(domain_id))
                from_bag = analyse_bag(bag, name, t_f).report
                offline_rep = rows[name]["report"]
                diff = max(abs(from_bag[k] - offline_rep[k]) / abs(offline_rep[k])
                           for k in ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q"))
                rows[name]["graph"] = {"rmse_q": from_bag["rmse_q"], "max_rel_diff": diff,
                                       "real_time_factor": watch.real_time_factor}
    figure = fig5_comparison(runs, Path(out_dir) / "fig5_comparison.png")
    return {"repeat": repeat, "methods": rows, "fig5": str(figure)}


def format_table3(result: dict[str, Any]) -> str:
    """Table 3 beside the paper's, then times, ratios, chattering and the graph check."""
    from .analysis import table3 as table3_text
    from .analysis.paper import TABLE3

    methods = result["methods"]
    lines = [table3_text([m["report"] for m in methods.values()]), "",
             f"{'method':<10}{'time (s)':>10}{'ratio/ctc':>11}{'paper ratio':>13}{'TV(u) N m/s':>13}"
             f"{'graph RMSE(q)':>15}{'graph vs core':>15}{'graph RTF':>11}"]
    paper_ctc = TABLE3["ctc"].exec_time_s
    for name, m in methods.items():
        g = m.get("graph")
        graph_cols = (f"{g['rmse_q']:>15.4g}{g['max_rel_diff']:>15.1e}{g['real_time_factor']:>11.2f}"
                      if g else f"{'-':>15}{'-':>15}{'-':>11}")
        paper_ratio = f"{TABLE3[name].exec_time_s / paper_ctc:>13.2f}" if name in TABLE3 else f"{'-':>13}"
        lines.append(f"{name:<10}{m['report']['exec_time_s']:>10.4f}{m['ratio_to_ctc']:>11.2f}"
                     f"{paper_ratio}{m['chattering_nm_per_s']:>13.2f}{graph_cols}")
    lines.append(f"\nFig. 5 with every method (the paper's five and ftc_rls): {result['fig5']}")
    return "\n".join(lines)


def realtime(
    config: Path,
    duration: float = 60.0,
    rate_hz: float = 500.0,
    load: bool = True,
    domain_id: int | None = None,
    progress: TextIO | None = sys.stderr,
    pin: bool = True,
) -> dict[str, Any]:
    """The graph in realtime sync as separate processes, with the other cores busy.

    ``pin``: the plant and the controller on the last CPU (``ftc_arm run --pin``), the load
    and the other nodes on the others, as a real-time deployment would reserve a core.

    The plant steps on a wall-clock timer at ``rate_hz`` (dt = 1 / rate_hz, real-time factor
    1) for ``duration`` seconds; a busy-loop process per other CPU loads the machine. Late
    steps and command latency (state published to the first command after it) come from the
    plant's /diagnostics. A control loop made unstable by the latencies ends the run where the
    arm diverged (``diverged``), with the figures up to there.
    """
    import subprocess
    import tempfile

    from .graph import Progress, isolated_env, run_processes

    check_realtime(duration, rate_hz)
    dt = 1.0 / rate_hz
    overrides = ["arm_plant:sync:=realtime", "arm_plant:real_time_factor:=1.0", f"arm_plant:dt:={dt!r}",
                 f"trajectory_generator:duration:={duration!r}", "fault_injector:fault_time:=4.0"]
    burners: list[subprocess.Popen[bytes]] = []
    cpus = sorted(os.sched_getaffinity(0))
    pin_cpu = cpus[-1] if pin and len(cpus) > 1 else None
    if load:
        for cpu in cpus[:-1] or cpus:
            burner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
            if pin_cpu is not None:
                os.sched_setaffinity(burner.pid, {cpu})
            burners.append(burner)
    watch = Progress(duration=duration, out=progress, collect_diagnostics=True)
    try:
        with tempfile.TemporaryDirectory(prefix="ftc_arm_rt_") as tmp:
            run_processes(config, overrides, watch, Path(tmp) / "bag", Path(tmp) / "logs", isolated_env(domain_id),
                          timeout_s=duration * 5 + 60, pin_cpu=pin_cpu)
    finally:
        for b in burners:
            b.kill()
            b.wait()
    plant = watch.plant
    return {
        "duration_s": duration, "rate_hz": rate_hz, "period_ms": 1e3 * dt, "load_processes": len(burners),
        "pinned_cpu": pin_cpu,
        "steps": plant.steps, "late_steps_pct": plant.late_steps_pct,
        "missing_commands": plant.missing_commands,
        "latency_p50_ms": plant.latency_p50_ms,
        "latency_p99_ms": plant.latency_p99_ms,
        "watchdog_trips": plant.watchdog_trips,
        "diverged": plant.diverged,
        "targets": {"late_steps_pct": 1.0, "latency_p99_ms": 1e3 * dt},
    }


_DURATION = next(s for s in TRAJECTORY_PARAMS if s.name == "duration")
_DT = next(s for s in PLANT_PARAMS if s.name == "dt")


def check_realtime(duration: float, rate_hz: float) -> None:
    """Refuse a ``--duration`` or ``--rate`` of the realtime bench before anything starts, in its words.

    The rules are the nodes' own (trajectory_generator.duration; arm_plant.dt = 1 / rate): left to
    them, a node dies after the graph has started, with ftc_arm run's advice instead of the bench's.
    """
    try:
        validate(_DURATION, duration)
    except ConfigError:
        raise BenchError(f"--duration {duration:g}: expected {_DURATION.allowed()}, the seconds the realtime "
                         "bench runs; give e.g. --duration 60") from None
    try:
        validate(_DT, 1.0 / rate_hz if rate_hz > 0.0 else math.inf)
    except ConfigError:
        least = f"at least {1.0 / _DT.high:g} Hz, " if _DT.high else ""
        raise BenchError(f"--rate {rate_hz:g}: the plant steps every 1 / rate s, and its dt must be "
                         f"{_DT.allowed()}; give a rate of {least}e.g. --rate 500") from None


def format_realtime(result: dict[str, Any]) -> str:
    """Human-readable lines of :func:`realtime`'s result."""
    late_ok = "ok" if result["late_steps_pct"] < result["targets"]["late_steps_pct"] else "MISS"
    lat_ok = "ok" if result["latency_p99_ms"] < result["targets"]["latency_p99_ms"] else "MISS"
    return "\n".join([
        f"realtime sync, separate processes, {result['duration_s']:g} s at {result['rate_hz']:g} Hz "
        f"(period {result['period_ms']:g} ms), {result['load_processes']} busy-loop process(es) loading the machine"
        + (f", plant and controller on CPU {result['pinned_cpu']}" if result["pinned_cpu"] is not None else ""),
        f"  steps {result['steps']}, late steps {result['late_steps_pct']:.3f} % (target < 1 %: {late_ok}), "
        f"steps without a fresh command {result['missing_commands']}",
        f"  command latency p50 {result['latency_p50_ms']:.3f} ms, p99 {result['latency_p99_ms']:.3f} ms "
        f"(target p99 < {result['targets']['latency_p99_ms']:g} ms: {lat_ok}); "
        f"watchdog trips {result['watchdog_trips']}",
        *(["  the arm diverged (the plant refused a step and the run stopped there): the control loop "
           "was unstable under these latencies"] if result["diverged"] else []),
    ])


AGAINST_FIGURES: dict[str, tuple[tuple[str, ...], str]] = {
    "offline ftc median (s)": (("offline", "controllers", "ftc", "median_s"), "lower"),
    "offline ctc median (s)": (("offline", "controllers", "ctc", "median_s"), "lower"),
    "batch per run (s)": (("batch", "batch_per_run_s"), "lower"),
    "batch speed-up per run (x)": (("batch", "per_run_speedup"), "higher"),
    "composed graph real-time factor": (("graph", "composed"), "higher"),
    "separate graph real-time factor": (("graph", "separate"), "higher"),
}
"""The figures ``--against`` compares: where each sits in ``ftc_arm bench --json``, and which way is better."""


def _figure(result: dict[str, Any], path: tuple[str, ...]) -> float | None:
    """One figure of a ``bench --json`` result; the graph's by layout (events executor); None if absent."""
    if path[0] == "graph":
        rows = result.get("graph", {}).get("graph", [])
        got = [r["real_time_factor"] for r in rows if r["layout"] == path[1] and r["executor"] == "events"]
        return float(got[0]) if got else None
    node: Any = result
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return float(node)


def against(other: Path, flags: Sequence[str], rounds: int = 3, progress: TextIO | None = sys.stderr,
            ) -> dict[str, Any]:
    """The same benchmarks on this checkout and on ``other`` (another version's source tree), side by side.

    Each round runs ``ftc_arm bench FLAGS --json`` once with this package and once with
    ``other``'s (first on ``PYTHONPATH``, so its ``ftc_arm_ros`` is imported), alternating, so both
    meet the same machine load; the figures are medians over the rounds, and the ratio is
    this / other. The interpreter and the installed libraries are the same for both.
    """
    import json
    import subprocess

    root = Path(__file__).resolve().parents[1]
    other = other.resolve()
    if not (other / "ftc_arm_ros" / "__init__.py").is_file():
        raise BenchError(f"--against: {other} holds no ftc_arm_ros package; give the root of a checkout "
                         "(e.g. git worktree add /tmp/before <commit>)")
    samples: dict[str, list[dict[str, Any]]] = {"this": [], "other": []}
    for i in range(rounds):
        for label, tree in (("this", root), ("other", other)):
            if progress is not None:
                print(f"  against: round {i + 1}/{rounds}, {label} ({tree})", file=progress, flush=True)
            env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tree), os.environ.get("PYTHONPATH", "")])}
            done = subprocess.run([sys.executable, "-m", "ftc_arm_ros.cli", "bench", *flags, "--json"], cwd=tree,
                                  env=env, capture_output=True, text=True, check=False)
            if done.returncode != 0:
                raise BenchError(f"--against: ftc_arm bench {' '.join(flags)} failed in {tree} "
                                 f"(exit {done.returncode}): {done.stderr.strip()[-400:]}")
            samples[label].append(json.loads(done.stdout))
    rows = []
    for name, (path, better) in AGAINST_FIGURES.items():
        mine = [v for r in samples["this"] if (v := _figure(r, path)) is not None]
        theirs = [v for r in samples["other"] if (v := _figure(r, path)) is not None]
        if not mine or not theirs:
            continue
        a, b = statistics.median(mine), statistics.median(theirs)
        rows.append({"figure": name, "this": a, "other": b, "ratio": a / b, "better": better,
                     "this_runs": mine, "other_runs": theirs})
    return {"this": str(root), "other": str(other), "flags": list(flags), "rounds": rounds, "figures": rows,
            "machine": f"{os.cpu_count()} CPUs, {sys.platform}, Python {sys.version.split()[0]}"}


def format_against(result: dict[str, Any]) -> str:
    """Human-readable lines of :func:`against`'s result."""
    lines = [f"this checkout against {result['other']}: ftc_arm bench {' '.join(result['flags'])}, "
             f"median of {result['rounds']} alternating rounds ({result['machine']})",
             f"{'figure':<34}{'this':>12}{'other':>12}{'this/other':>12}"]
    for row in result["figures"]:
        lines.append(f"{row['figure']:<34}{row['this']:>12.4g}{row['other']:>12.4g}{row['ratio']:>12.3f}"
                     f"  ({row['better']} is better)")
    return "\n".join(lines)

"""Running a campaign: batches to an engine, in this process or on a dask cluster, rows streamed to disk.

Batches hold the runs of one controller with one (dt, duration), at most :data:`BATCH_SIZE` of
them; the plan is a function of the campaign alone, so both backends (and a resumed sweep, whose
cut batches are whole ones) hand the engine the same batches. A batch's rows are appended to
results.csv and flushed as it finishes; nothing holds more than a few batches of results.
"""

from __future__ import annotations

import contextlib
import json
import logging
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from ..core.batch import BatchResult, simulate_batch
from ..core.config import Scenario
from ..core.errors import ConfigError, MetricsError, SimulationError
from ..core.simulation import detect_result, result_report, simulate
from .campaign import Campaign, Document, base_value, build_scenario, render_params, run_document
from .errors import BackendError, CampaignError, ResumeError, SweepError, SweepInterrupted
from .results import (
    CAMPAIGN_JSON,
    RESULTS_CSV,
    SUMMARY_JSON,
    ResultsFile,
    cell,
    detection_cells,
    header,
    metric_cells,
    read_results,
    summary,
    value_cells,
    write_json,
)

BATCH_SIZE = 1000
URDF_BATCH_SIZE = 50
"""Runs per batch on a URDF arm: pinocchio is called lane by lane, so a large batch saves nothing,
and 50 Panda runs (about 11 s here) keep the progress line and a resume point coming."""
"""Runs per engine call (and per dask task): memory stays bounded, progress comes often enough."""
MAX_PENDING_BATCHES = 4
"""Runs waiting for their batch to fill, at most this many batches' worth (then the largest group goes)."""
BACKENDS = ("local", "dask")

Engine = Callable[[Sequence[Scenario], str], list[BatchResult]]
"""``engine(scenarios, controller)``: one result per scenario, in order (``core.batch.simulate_batch``)."""


def scalar_engine(scenarios: Sequence[Scenario], controller: str) -> list[BatchResult]:
    """The reference engine: ``simulate``, ``result_report`` and ``detection_report`` one scenario at a time.

    A diverged run is ``diverged=True``, ``stopped_at_s`` the sim time it stopped at, ``reason`` the
    simulation's message; like a run without metrics, it has no report and no detection (as the
    batch engine). The detection keys are ``detection_report``'s (``detect_result``), whose
    detection and onset times are kept for the row too.
    """
    out: list[BatchResult] = []
    for scenario in scenarios:
        try:
            result = simulate(scenario, controller)
        except SimulationError as exc:
            out.append(BatchResult(controller=controller, report=None, diverged=True, stopped_at_s=exc.at,
                                   reason=str(exc), unsafe=exc.unsafe))
            continue
        try:
            report = result_report(result, scenario.fault.fault_time)
        except MetricsError as exc:
            out.append(BatchResult(controller=controller, report=None, diverged=False, stopped_at_s=None,
                                   reason=f"no metrics: {exc}"))
            continue
        detected, scored = detect_result(result, scenario)
        report = {**report, **scored.report_keys()}
        out.append(BatchResult(controller=controller, report=report, diverged=False, stopped_at_s=None, reason="",
                               detected_at_s=list(detected), fault_onset_s=scored.onset_s))
    return out


@dataclass(frozen=True)
class BatchTask:
    """What one engine call needs, compact enough to send to a dask worker: the rows are built there."""

    controller: str
    base: Document
    layout: tuple[tuple[str, int], ...]
    """Each varied parameter and its CSV width (see :class:`~.campaign.Varied`)."""
    runs: tuple[tuple[str, dict[str, Any]], ...]
    """(run id, varied values) of each run."""
    joints: int
    """The campaign's arm's joint count (:attr:`~.campaign.Campaign.joints`): the per-joint columns."""


def _one_line(text: str) -> str:
    return " ".join(text.split("\n"))


def run_batch(task: BatchTask, engine: Engine) -> list[list[str]]:
    """Build the batch's scenarios, run the engine on those the config accepts, return the CSV rows.

    A run the config refuses is a row with ``diverged`` false and reason ``refused: <why>``. The
    per-joint cells are ``task.joints`` wide (the config refuses a run's arm of another joint
    count: its per-joint lists are the base's).
    """
    rows: list[list[str] | None] = [None] * len(task.runs)
    scenarios: list[Scenario] = []
    ran: list[int] = []

    def row(i: int, result: BatchResult | None, reason: str) -> list[str]:
        run_id, values = task.runs[i]
        cells = [c for path, width in task.layout for c in value_cells(values[path], width)]
        if result is None:
            outcome = [*metric_cells(None, task.joints), *detection_cells(None, None, task.joints), cell(False),
                       cell(None)]
        else:
            stopped = None if result.stopped_at_s is None else float(result.stopped_at_s)
            outcome = [*metric_cells(result.report, task.joints),
                       *detection_cells(result.detected_at_s, result.fault_onset_s, task.joints),
                       cell(bool(result.diverged)), cell(stopped)]
        return [run_id, task.controller, *cells, *outcome, _one_line(reason)]

    for i, (run_id, values) in enumerate(task.runs):
        try:
            scenarios.append(build_scenario(run_document(task.base, values, task.controller), run_id))
            ran.append(i)
        except ConfigError as exc:
            rows[i] = row(i, None, f"refused: {exc}")
    if scenarios:
        results = engine(scenarios, task.controller)
        if len(results) != len(scenarios):
            raise SweepError(f"the engine returned {len(results)} results for {len(scenarios)} scenarios")
        for i, res in zip(ran, results, strict=True):
            rows[i] = row(i, res, res.reason)
    return [r for r in rows if r is not None]


def plan(campaign: Campaign, batch_size: int = BATCH_SIZE) -> Iterator[tuple[str, list[tuple[str, dict[str, Any]]]]]:
    """The batches of a campaign, in order: (controller, [(run id, values)]), one (dt, duration) each.

    Runs wait in a group per (controller, dt, duration) until it holds ``batch_size``; when more
    than MAX_PENDING_BATCHES batches' worth wait, the largest group goes as it is.
    """
    pending: dict[tuple[str, str, str], list[tuple[str, dict[str, Any]]]] = {}
    waiting = 0
    limit = MAX_PENDING_BATCHES * batch_size
    for point in range(campaign.points):
        values = campaign.values(point)
        timing = (json.dumps(campaign.run_setting(values, "arm_plant.dt")),
                  json.dumps(campaign.run_setting(values, "trajectory_generator.duration")))
        for controller in campaign.controllers:
            key = (controller, *timing)
            group = pending.setdefault(key, [])
            group.append((campaign.run_id(point, controller), values))
            waiting += 1
            if len(group) >= batch_size:
                waiting -= len(group)
                yield controller, pending.pop(key)
            elif waiting > limit:
                largest = max(pending, key=lambda k: len(pending[k]))
                waiting -= len(pending[largest])
                yield largest[0], pending.pop(largest)
    for key, group in pending.items():
        yield key[0], group


def tasks(campaign: Campaign, done: set[str], batch_size: int = BATCH_SIZE) -> Iterator[BatchTask]:
    """The planned batches less the runs already done (whole batches, after an interruption)."""
    layout = tuple((v.path, v.width) for v in campaign.varied)
    for controller, runs in plan(campaign, batch_size):
        todo = tuple(r for r in runs if r[0] not in done)
        if todo:
            yield BatchTask(controller, campaign.base, layout, todo, campaign.joints)


class Progress:
    """Runs done / total, rate and time left on a stream: rewritten in place on a tty, a line per batch else."""

    def __init__(self, total: int, done: int, stream: TextIO | None) -> None:
        self.total, self.start_done = total, done
        self.stream = stream
        self.tty = bool(stream is not None and stream.isatty())
        self.start = time.monotonic()
        self.shown = False

    def update(self, done: int) -> None:
        """Show the state after a batch."""
        if self.stream is None:
            return
        elapsed = time.monotonic() - self.start
        rate = (done - self.start_done) / elapsed if elapsed > 0 else 0.0
        left = f", {_duration((self.total - done) / rate)} left" if rate > 0 and done < self.total else ""
        line = (f"ftc_arm sweep: {done}/{self.total} runs ({100.0 * done / max(self.total, 1):.1f} %), "
                f"{rate:.1f} runs/s{left}")
        self.stream.write(f"\r{line}\x1b[K" if self.tty else line + "\n")
        self.stream.flush()
        self.shown = True

    def finish(self) -> None:
        """End the in-place line."""
        if self.stream is not None and self.tty and self.shown:
            self.stream.write("\n")
            self.stream.flush()


def _duration(seconds: float) -> str:
    s = round(seconds)
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


@dataclass(frozen=True)
class SweepResult:
    """What a finished sweep left: counts, summary.json's content and the figures written."""

    out: Path
    total: int
    done: int
    ran: int
    """Runs this call ran (the others were done by an earlier one)."""
    summary: dict[str, Any]
    figures: list[Path]


def prepare_out(campaign: Campaign, out: Path) -> None:
    """Create the folder and its campaign.json, or refuse one that holds another campaign's results."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / CAMPAIGN_JSON
    if path.exists():
        try:
            fingerprint = json.loads(path.read_text(encoding="utf-8")).get("fingerprint")
        except (OSError, ValueError, AttributeError) as exc:
            raise ResumeError(f"{path}: unreadable ({exc}); choose another --out") from None
        if fingerprint != campaign.fingerprint:
            raise ResumeError(f"--out {out} holds the results of another campaign (fingerprint "
                              f"{str(fingerprint)[:12]}, this one's {campaign.fingerprint[:12]}); "
                              f"choose another --out, or delete {out} to start afresh")
        return
    if (out / RESULTS_CSV).exists():
        raise ResumeError(f"--out {out} has a {RESULTS_CSV} but no {CAMPAIGN_JSON} (not a sweep's folder); "
                          "choose another --out")
    write_json(path, campaign.resolved())


def check_backend(backend: str, workers: int | None, scheduler: str | None) -> None:
    """Refuse options that do not fit together."""
    if backend not in BACKENDS:
        raise BackendError(f"--backend: {backend!r}; expected one of {', '.join(BACKENDS)}")
    if backend == "local" and (workers is not None or scheduler is not None):
        raise BackendError("--workers and --scheduler are for --backend dask")
    if workers is not None and scheduler is not None:
        raise BackendError("--workers starts a local cluster, --scheduler uses a running one: give one of them")
    if workers is not None and workers < 1:
        raise BackendError(f"--workers: {workers}; expected at least 1")


def default_batch_size(campaign: Campaign) -> int:
    """:data:`BATCH_SIZE`, or :data:`URDF_BATCH_SIZE` when the base runs a URDF arm."""
    described = base_value(campaign.base, "arm_plant.robot_description")
    return URDF_BATCH_SIZE if isinstance(described, str) and described.strip() else BATCH_SIZE


def run_sweep(campaign: Campaign, out: str | Path, *, engine: Engine | None = None, backend: str = "local",
              workers: int | None = None, scheduler: str | None = None, batch_size: int | None = None,
              progress: TextIO | None = sys.stderr, plots: bool = True) -> SweepResult:
    """Run what is not done yet of ``campaign`` into ``out``; summary.json and the figures at the end.

    ``engine`` defaults to ``core.batch.simulate_batch``. ``backend="dask"``: ``workers`` starts a
    LocalCluster of that many single-threaded processes (closed at the end, also on an error or
    Ctrl-C), ``scheduler`` connects to a running one; neither: a LocalCluster of one worker per CPU.
    ``batch_size``: runs per batch (None: :func:`default_batch_size`).
    Ctrl-C raises :class:`SweepInterrupted` with what is done (in results.csv, flushed); so does
    any KeyboardInterrupt, e.g. the one ``graph.stop_on_signals`` makes of SIGTERM (its ``signum`` is kept).
    """
    check_backend(backend, workers, scheduler)
    run_engine: Engine = simulate_batch if engine is None else engine
    folder = Path(out)
    prepare_out(campaign, folder)
    results = ResultsFile(folder / RESULTS_CSV, header(campaign)).open()
    try:
        start_done = len(results.done)
        shown = Progress(campaign.runs, start_done, progress)
        batches = tasks(campaign, results.done, default_batch_size(campaign) if batch_size is None else batch_size)

        def write(rows: list[list[str]]) -> None:
            results.append(rows)
            shown.update(len(results.done))

        try:
            if backend == "local":
                for task in batches:
                    write(run_batch(task, run_engine))
            else:
                _run_dask(batches, run_engine, write, workers, scheduler)
        except KeyboardInterrupt as stop:  # Ctrl-C, or a signal the caller turned into one (graph.RunInterrupted)
            shown.finish()
            raise SweepInterrupted(len(results.done), campaign.runs, str(results.path),
                                   getattr(stop, "signum", signal.SIGINT)) from None
        shown.finish()
        done = len(results.done)
    finally:
        results.close()
    data = read_results(folder / RESULTS_CSV, campaign.joints)
    content = summary(campaign, data)
    write_json(folder / SUMMARY_JSON, content)
    figures: list[Path] = []
    if plots:
        from .plots import write_figures

        figures = write_figures(campaign, data, folder)
    return SweepResult(folder, campaign.runs, done, done - start_done, content, figures)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored in the block (main thread only), so that processes started in it ignore it too."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _run_dask(batches: Iterator[BatchTask], engine: Engine, write: Callable[[list[list[str]]], None],
              workers: int | None, scheduler: str | None) -> None:
    """One dask task per batch, a bounded number in flight, rows written as each finishes."""
    try:
        from dask import distributed
    except ImportError:
        raise BackendError("--backend dask needs dask.distributed: pip install 'dask[distributed]'") from None
    dd: Any = distributed  # its functions are not annotated
    Client, LocalCluster, as_completed = dd.Client, dd.LocalCluster, dd.as_completed  # noqa: N806
    with contextlib.ExitStack() as stack:
        if scheduler is not None:
            try:
                client = stack.enter_context(Client(scheduler, timeout="30s"))
            except OSError as exc:
                raise BackendError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        else:
            with _sigint_ignored():  # inherited by the worker processes: Ctrl-C stops the sweep, which closes them
                cluster = stack.enter_context(LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                           dashboard_address=None, silence_logs=logging.ERROR))
            client = stack.enter_context(Client(cluster))
        threads = sum(client.nthreads().values())
        in_flight = as_completed()

        def submit() -> bool:
            task = next(batches, None)
            if task is None:
                return False
            in_flight.add(client.submit(run_batch, task, engine, pure=False))
            return True

        for _ in range(max(4, 2 * threads)):
            if not submit():
                break
        for future in in_flight:
            rows: list[list[str]] = future.result()
            future.release()
            write(rows)
            submit()


def load_resolved(out: str | Path) -> Campaign:
    """The campaign of a sweep's output folder (its campaign.json)."""
    path = Path(out) / CAMPAIGN_JSON
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise CampaignError(f"{path}: cannot read it ({exc.strerror or exc}); give the --out folder of a sweep") \
            from None
    except ValueError as exc:
        raise CampaignError(f"{path}: not JSON ({exc})") from None
    if not isinstance(data, dict):
        raise CampaignError(f"{path}: not a campaign.json of ftc_arm sweep")
    return Campaign.from_resolved(data, str(path))


def emit_config(out: str | Path, run_id: str) -> str:
    """The ROS parameter file of one run of a sweep: the base file with the run's values and controller.

    ``ftc_arm run --config FILE`` (and ``ftc_arm sim``, ``load_scenario``) replay it;
    the run's id names its controller (``r000042-ctc``), which the file sets too.
    """
    campaign = load_resolved(out)
    point, controller = campaign.parse_run_id(run_id)
    values = campaign.values(point)
    varied = ", ".join(f"{p} = {json.dumps(v)}" for p, v in values.items()) or "nothing (the base file as is)"
    comments = [
        f"ftc_arm sweep: run {run_id} of the campaign in {Path(out)} (fingerprint {campaign.fingerprint[:12]})",
        f"base: {campaign.base_path}" if campaign.base_path else "base: (as resolved in campaign.json)",
        f"varied: {varied}",
        f"replay: ftc_arm run --config FILE --out DIR (or ftc_arm sim --config FILE); controller {controller}",
    ]
    return render_params(campaign.document(point, controller), comments)

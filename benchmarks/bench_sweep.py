"""Sweep throughput and per-case overhead on a LocalCluster: 1 worker and 2 side by side.

The default job over stiffness, height error and noise seed (one shared plan). The same cases
run three ways, alternately in each repeat so the machine's load hits them alike:
- inline: `plan_case` once and `run_case` in a loop in this process (the sweep's own work: its
  shared plan and its cases, no Dask);
- on a warm LocalCluster of 1 worker, and of 2 (worker start, imports, numba kernels and the
  plan fetch done by a warm-up sweep first; fresh output folders, so nothing is resumed).
Overhead per case = sweep wall x workers / cases - inline wall / cases. The sweep wall runs from
submitting the cases to the last one stored (the outputs, ~0.5 s per sweep for sweep.png, come
after). Also printed: the gap between one case's end and the next one's start on a worker,
from Dask's task stream, and Dask's own cost per task measured with tasks of a fixed 20 ms busy
wait (what any Dask program pays on this machine at this load).

Overhead beyond the case's own work as its worker timed it (`runtime_s` of each case): sweep wall
x workers / cases - mean runtime_s. The inline comparison also counts what running two
processes at once on two cores costs each of them (shared caches and memory bandwidth, this
process's client and scheduler): that is the machine's, not Dask's; this one is Dask's alone.

Marginal overhead per case: each repeat also runs the same sweep with twice the cases (the first
half are the same cases). ((wall_2n - wall_n) x workers - (own_2n - own_n)) / n is what one more
case costs beyond its own work; the fixed costs of a sweep (the workers waiting for the shared
plan, the last cases running on one worker while the other is idle) cancel out of it.

CPU time per case is printed too (the workers' processes and this one, which holds the client
and the scheduler): unlike wall time it does not depend on the other work on a shared machine,
and gives the throughput two cores could reach if they were ours alone.

Run: .venv/bin/python benchmarks/bench_sweep.py [--cases 40] [--repeats 3]
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import distributed

from process.sweep import run_sweep, start_local_cluster
from process.sweep_case import CaseTask, plan_case, run_case
from process.sweep_file import Sweep, load_sweep

SWEEP = """
[sweep]
job = "{job}"
cases = {cases}
seed = {seed}
[parameters]
"surface.stiffness_N_per_m" = {{ log_uniform = [1.0e3, 1.0e5] }}
"surface.height_offset_m" = {{ uniform = [-0.0005, 0.0005] }}
"force.sensor.seed" = {{ range = [0, 20] }}
"""

JOB = Path(__file__).resolve().parents[1] / "examples" / "aluminium_plate.toml"


def _sweep(folder: Path, cases: int, seed: int) -> Sweep:
    path = folder / f"sweep_{seed}.toml"
    path.write_text(SWEEP.format(job=JOB, cases=cases, seed=seed))
    return load_sweep(path)


def _inline(sweep: Sweep) -> tuple[float, float]:
    """Wall and CPU time [s] of the shared plan and the cases, in a loop in this thread.

    The same work as the sweep does: its one shared plan, then every case.
    """
    start, cpu = time.perf_counter(), time.thread_time()
    shared = plan_case(sweep.cases[0].data, str(sweep.job_path))
    for case in sweep.cases:
        run_case(
            CaseTask(case.index, case.case_hash, case.values, case.data, str(sweep.job_path), None),
            shared,
        )
    return time.perf_counter() - start, time.thread_time() - cpu


def _process_cpu() -> float:
    import psutil

    times = psutil.Process().cpu_times()
    return times.user + times.system


def _workers_cpu(client: Any) -> float:
    return sum(client.run(_process_cpu).values())


def _sweep_cpu(client: Any, sweep: Sweep, out: Path) -> tuple[Any, float, float]:
    """run_sweep, and the CPU [s] its workers and this process (client and scheduler) spent
    until the last case was stored (the outputs after it excluded)."""
    marks: dict[str, float] = {}

    def mark(_result: Any, finished: int) -> None:
        if finished == len(sweep.cases):
            marks["client"] = _process_cpu()

    workers, client_cpu = _workers_cpu(client), _process_cpu()
    result = run_sweep(sweep, out, client=client, on_case_done=mark)
    return result, _workers_cpu(client) - workers, marks["client"] - client_cpu


def _gaps(stream: list[dict[str, Any]]) -> list[float]:
    spans: dict[str, list[tuple[float, float]]] = {}
    for task in stream:
        for s in task["startstops"]:
            if s["action"] == "compute" and str(task["key"]).startswith("case-"):
                spans.setdefault(task["worker"], []).append((s["start"], s["stop"]))
    gaps = []
    for worker_spans in spans.values():
        worker_spans.sort()
        gaps += [b[0] - a[1] for a, b in itertools.pairwise(worker_spans)]
    return gaps


def _busy(seconds: float) -> float:
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        pass
    return seconds


def _dask_floor(client: Any, tasks: int, seconds: float = 0.02) -> float:
    """Dask's own cost per task on this cluster: tasks of a fixed busy wait, one after the
    other on one worker [s]."""
    start = time.perf_counter()
    futures = [client.submit(_busy, seconds, pure=False) for _ in range(tasks)]
    for future in distributed.as_completed(futures):
        future.result()
    return (time.perf_counter() - start) / tasks - seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    walls: dict[str, list[float]] = {"inline": [], "1": [], "2": []}
    own: dict[str, list[float]] = {"1": [], "2": []}
    marginal: dict[str, list[float]] = {"1": [], "2": []}
    gaps: dict[str, list[float]] = {"1": [], "2": []}
    floor: list[float] = []
    cpu: dict[str, list[float]] = {"inline": [], "1w": [], "1c": [], "2w": [], "2c": []}
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        folder = Path(tmp)
        _inline(_sweep(folder, 2, 999))  # kernels loaded in this process too
        with (
            start_local_cluster(1) as one,
            distributed.Client(one) as client_1,
            start_local_cluster(2) as two,
            distributed.Client(two) as client_2,
        ):
            clients = {"1": client_1, "2": client_2}
            for name, client in clients.items():
                run_sweep(_sweep(folder, 4, 1000), folder / f"warm_{name}", client=client)
            for repeat in range(args.repeats):
                sweep = _sweep(folder, args.cases, repeat)
                wall, inline_cpu = _inline(sweep)
                walls["inline"].append(wall)
                cpu["inline"].append(inline_cpu / args.cases)
                floor.append(_dask_floor(client_1, args.cases))
                for name, client in clients.items():
                    with distributed.get_task_stream(client=client) as stream:
                        result, on_workers, here = _sweep_cpu(
                            client, sweep, folder / f"run_{name}_{repeat}"
                        )
                    walls[name].append(result.cases_s)
                    own[name].append(statistics.mean(r.runtime_s for r in result.results))
                    double = run_sweep(
                        _sweep(folder, 2 * args.cases, repeat),
                        folder / f"double_{name}_{repeat}",
                        client=client,
                    )
                    extra_own = sum(r.runtime_s for r in double.results) - sum(
                        r.runtime_s for r in result.results
                    )
                    extra_wall = (double.cases_s - result.cases_s) * int(name)
                    marginal[name].append((extra_wall - extra_own) / args.cases)
                    gaps[name] += _gaps(stream.data)
                    cpu[f"{name}w"].append(on_workers / args.cases)
                    cpu[f"{name}c"].append(here / args.cases)
    n = args.cases
    inline = statistics.median(walls["inline"]) / n
    print(
        f"sweep of {n} cases of the default job (one shared plan), {args.repeats} repeats, "
        "medians (worst)"
    )
    print(
        f"{'':>10} {'wall [s]':>9} {'cases/s':>8} {'wall x workers / case [ms]':>27} "
        f"{'overhead/case [ms]':>19} {'gap between cases [ms]':>23} "
        f"{'beyond own work [ms]':>21}"
    )
    print(f"{'inline':>10} {n * inline:>9.2f} {1 / inline:>8.2f} {1e3 * inline:>27.1f}")
    for name in ("1", "2"):
        per_case = [w * int(name) / n for w in walls[name]]
        overhead = [p - w / n for p, w in zip(per_case, walls["inline"], strict=True)]
        beyond = [p - o for p, o in zip(per_case, own[name], strict=True)]
        wall = statistics.median(walls[name])
        print(
            f"{name + ' worker':>10} {wall:>9.2f} {n / wall:>8.2f} "
            f"{1e3 * statistics.median(per_case):>27.1f} "
            f"{1e3 * statistics.median(overhead):>12.1f} ({1e3 * max(overhead):>4.1f}) "
            f"{1e3 * statistics.median(gaps[name]):>15.1f} ({1e3 * max(gaps[name]):>4.1f}) "
            f"{1e3 * statistics.median(beyond):>14.1f} ({1e3 * max(beyond):>4.1f})"
        )
    for name in ("1", "2"):
        print(
            f"marginal overhead per case, {name} worker(s): "
            f"{1e3 * statistics.median(marginal[name]):.1f} ms "
            f"(worst {1e3 * max(marginal[name]):.1f}; target 10 ms)"
        )
    print(
        f"Dask's own cost per task on 1 worker (tasks of 20 ms busy wait): "
        f"{1e3 * statistics.median(floor):.1f} ms (worst {1e3 * max(floor):.1f})"
    )
    ratio = statistics.median(walls["1"]) / statistics.median(walls["2"])
    print(f"throughput 2 workers / 1 worker: {ratio:.2f}x (target 1.7x)")
    # CPU time does not depend on what else runs on the machine (wall time does).
    work = statistics.median(cpu["inline"])
    print(f"CPU per case [ms]: its own work and its share of the plan (inline) {1e3 * work:.1f}")
    for name in ("1", "2"):
        on_workers = statistics.median(cpu[f"{name}w"])
        here = statistics.median(cpu[f"{name}c"])
        print(
            f"  {name} worker(s): on the workers {1e3 * on_workers:.1f} "
            f"(overhead {1e3 * (on_workers - work):+.1f}), "
            f"client and scheduler {1e3 * here:.1f}"
        )
    busy = statistics.median(cpu["2w"]) + statistics.median(cpu["2c"])
    one = max(statistics.median(cpu["1w"]), statistics.median(cpu["1c"]))
    print(
        f"  2 cores fully ours: 1 worker {1 / one:.2f} cases/s (a core each for the worker and "
        f"the client), 2 workers {2 / busy:.2f} cases/s = {2 * one / busy:.2f}x (from CPU)"
    )


if __name__ == "__main__":
    main()

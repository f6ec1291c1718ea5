"""Checks a plugin author runs on a policy: `arena check-policy SPEC` or `check_policy(spec)`.

Whole matches, determinism, alone as in a batch, a reused object, a fresh process, and speed;
what each catches: docs/policies.md#checking-a-policy (contract: docs/rules.md#4-policies)
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.base.rules import STAG_HUNT, Rules
from arena_cli.base.seeds import match_seed
from arena_cli.engine.lockstep import BatchResult, PolicyCrash, play_batch
from arena_cli.engine.policy import Policy
from arena_cli.engine.prepare import read_map
from arena_cli.engine.registry import make_policy
from arena_cli.jobs.settings import DEFAULT_MAP


@dataclass
class PolicyReport:
    spec: str
    problems: list[str] = field(default_factory=list)
    ms_per_step: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.problems


def check_policy(
    spec: str,
    map_name: str = DEFAULT_MAP,
    matches: int = 16,
    seed: int = 0,
    opponent: str = "random",
    timeout: float | None = DEFAULT_POLICY_TIMEOUT_S,
    rules: Rules = STAG_HUNT,
) -> PolicyReport:
    """Run the conformance checks on one policy spec (as blue, against `opponent`, under
    `rules`)."""
    report = PolicyReport(spec)
    arena = read_map(map_name).arena()
    seeds = [match_seed(seed, 0, m) for m in range(matches)]
    later = [match_seed(seed, 1, m) for m in range(matches)]

    def play(batch: list[int], policy: Policy | None = None) -> BatchResult:
        return play_batch(
            arena,
            policy or make_policy(spec, timeout),
            make_policy(opponent, timeout),
            batch,
            trace=True,
            timeout=timeout,
            rules=rules,
        )

    rows = (0, matches // 2, matches - 1)
    started_all = time.perf_counter()
    try:
        first = play(seeds)  # also builds the tables a policy asks for once per map
        start = time.perf_counter()
        again = play(seeds)
        elapsed = time.perf_counter() - start
        alone = [play([seeds[r]]) for r in rows]
        veteran = make_policy(spec, timeout)
        play(seeds, veteran)
        after_history = play(later, veteran)
        fresh = play(later)
        # as long as this process took for the same work, many times over, and a start
        spent = 60.0 + 20 * (time.perf_counter() - started_all)
        elsewhere = _in_a_fresh_process(spec, map_name, opponent, later, timeout, spent, rules)
    except PolicyCrash as crash:
        report.problems.append(f"a match stopped: the policy {crash.detail}")
        return report
    report.ms_per_step = 1e3 * elapsed / max(1, int(again.trace.shape[0] - 1))
    if not _same(first, again):
        report.problems.append("not deterministic: the same seeds gave different matches")
    for result, row in zip(alone, rows, strict=True):
        if not np.array_equal(result.positions(arena, 0), first.positions(arena, row)):
            report.problems.append(
                f"match {row} played alone differs from the same match in a batch: draw from "
                "rngs[row] (one generator per match) and keep no state shared across rows"
            )
            break
    if not _same(after_history, fresh):
        report.problems.append(
            "its play depends on what it played before: a batch played after another differs "
            "from the same batch played by a fresh policy; clear what you keep in reset()"
        )
    if isinstance(elsewhere, str):
        report.problems.append(f"a fresh process could not play the same batch: {elsewhere}")
    elif not (
        np.array_equal(elsewhere[0], after_history.trace)
        and np.array_equal(elsewhere[1], after_history.outcome)
    ):
        report.problems.append(
            "its play depends on the process: a batch played in a fresh process differs from "
            "the same batch played here after others; keep no state in the module or the "
            "class (every worker process would hold its own)"
        )
    return report


def _in_a_fresh_process(
    spec: str,
    map_name: str,
    opponent: str,
    seeds: list[int],
    timeout: float | None,
    limit_s: float,
    rules: Rules = STAG_HUNT,
) -> tuple[np.ndarray, np.ndarray] | str:
    """(trace, outcome) of `seeds` played in a new process that has not imported the policy,
    or why it could not play them.

    A spawned process, each time: it starts from this process's sys.path, environment and
    working directory as they are now (a forkserver would keep those of its first use). It
    gets `limit_s` seconds, and is killed when they run out or arena is stopped.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures import TimeoutError as Late
    from concurrent.futures.process import BrokenProcessPool

    pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
    try:
        future = pool.submit(_play_here, spec, map_name, opponent, seeds, timeout, rules)
        deadline = time.monotonic() + limit_s
        while True:
            try:
                return future.result(timeout=0.2)  # short waits: Ctrl-C and SIGTERM land
            except Late:
                if time.monotonic() > deadline:
                    return f"it took longer than {limit_s:g} s"
    except BrokenProcessPool:
        return "it died (a program that starts arena needs `if __name__ == '__main__':`)"
    except Exception as exc:  # the policy's own failure there, or arena's one-line error
        return " ".join(str(exc).split())[:200] or type(exc).__name__
    finally:
        for process in list(getattr(pool, "_processes", {}).values()):
            process.kill()  # it may ignore every signal but this one
        pool.shutdown(wait=False, cancel_futures=True)


def _play_here(
    spec: str,
    map_name: str,
    opponent: str,
    seeds: list[int],
    timeout: float | None,
    rules: Rules = STAG_HUNT,
) -> tuple[np.ndarray, np.ndarray]:
    arena = read_map(map_name).arena()
    result = play_batch(
        arena,
        make_policy(spec, timeout),
        make_policy(opponent, timeout),
        seeds,
        trace=True,
        timeout=timeout,
        rules=rules,
    )
    return result.trace, result.outcome


def _same(a: BatchResult, b: BatchResult) -> bool:
    return bool(np.array_equal(a.trace, b.trace) and np.array_equal(a.outcome, b.outcome))

"""`arena bench`: throughput and latency, as medians over repeats measured in one run."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from arena_cli.base.codes import Outcome
from arena_cli.engine.lockstep import play_batch
from arena_cli.engine.policy import Observation
from arena_cli.engine.registry import make_policy
from arena_cli.world.arena import build_arena
from arena_cli.world.mapfile import load_map


@dataclass
class Measure:
    name: str
    value: float  # the median
    unit: str
    repeats: int
    p95: float | None = None
    target: str = ""
    met: bool | None = None
    note: str = ""
    samples: list[float] = field(default_factory=list, repr=False)

    def to_json(self) -> dict:
        data = asdict(self)
        data.pop("samples")
        return data


def _samples(fn: Callable[[], float], repeats: int) -> list[float]:
    fn()  # warm up: tables, caches, imports
    return [fn() for _ in range(repeats)]


def engine_throughput(matches: int, repeats: int, map_name: str = "icra2019") -> Measure:
    """Robot-steps per second, random vs random, `matches` in lockstep in one process."""
    arena = build_arena(load_map(map_name))
    base = [0]

    def once() -> float:
        seeds = list(range(base[0], base[0] + matches))
        base[0] += matches
        blue, red = make_policy("random"), make_policy("random")
        t = time.perf_counter()
        result = play_batch(arena, blue, red, seeds)
        return 4 * int(result.steps.sum()) / (time.perf_counter() - t)

    samples = _samples(once, repeats)
    value = statistics.median(samples)
    name = f"engine, random vs random, {matches} in lockstep"
    return Measure(
        name,
        value,
        "robot-steps/s",
        repeats,
        target=">= 1e6" if matches >= 100 else "",
        met=(value >= 1e6) if matches >= 100 else None,
        samples=samples,
    )


def minigrid_throughput(repeats: int) -> Measure | None:
    """Farama Minigrid random actions on an empty grid of about arena's size, if installed."""
    try:
        import gymnasium as gym
        import minigrid  # noqa: F401
    except ImportError:
        return None
    from minigrid.envs import EmptyEnv

    del gym
    env = EmptyEnv(size=32, max_steps=10**9)  # 30 x 30 inside its walls, about arena's 32 x 20
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def once() -> float:
        n = 20_000
        actions = rng.integers(0, 3, size=n)
        t = time.perf_counter()
        for a in actions:
            env.step(int(a))
        return n / (time.perf_counter() - t)

    samples = _samples(once, repeats)
    return Measure(
        "minigrid EmptyEnv 32x32, random actions",
        statistics.median(samples),
        "steps/s",
        repeats,
        samples=samples,
    )


def plan_times(
    positions: int = 2000, map_name: str = "icra2019", spec: str = "astar"
) -> tuple[Measure, Measure]:
    """A* per-plan time: one position at a time (latency), and amortized over a batch."""
    arena = build_arena(load_map(map_name))
    rng = np.random.default_rng(2024)
    picks = np.stack([rng.choice(arena.n_cells, size=4, replace=False) for _ in range(positions)])
    policy = make_policy(spec)
    policy.reset(arena, "blue", [None] * positions)
    single = []
    for row in range(positions):
        obs = Observation(
            0, "blue", picks[row : row + 1, :2], picks[row : row + 1, 2:], np.ones(1, bool), arena
        )
        policy.stag[:] = -1  # every position a fresh decision
        t = time.perf_counter()
        policy.act(obs)
        single.append((time.perf_counter() - t) / 2 * 1e3)  # two plans per team decision
    batched = []
    for start in range(0, positions, 100):
        rows = slice(start, start + 100)
        n = len(picks[rows])
        obs = Observation(0, "blue", picks[rows, :2], picks[rows, 2:], np.ones(n, bool), arena)
        policy.stag[:] = -1
        t = time.perf_counter()
        policy.act(obs)
        batched.append((time.perf_counter() - t) / (2 * n) * 1e3)
    s = Measure(
        f"{spec} plan, one position a call",
        statistics.median(single),
        "ms/plan",
        positions,
        p95=float(np.percentile(single, 95)),
        target="<= 0.1",
        met=statistics.median(single) <= 0.1,
        samples=single,
    )
    b = Measure(
        f"{spec} plan, batches of 100 positions",
        statistics.median(batched),
        "ms/plan",
        len(batched),
        p95=float(np.percentile(batched, 95)),
        target="<= 0.1",
        met=statistics.median(batched) <= 0.1,
        samples=batched,
    )
    return s, b


def _round_seconds(
    blue: str,
    red: str,
    repeats: int,
    matches: int,
    map_name: str,
    first_seed: int,
    observability: str = "full",
) -> list[float]:
    """Seconds per `matches`-match round, over fresh seeds each repeat (policies loaded once)."""
    arena = build_arena(load_map(map_name))
    blue_p, red_p = make_policy(blue), make_policy(red)
    base = [first_seed]

    def once() -> float:
        seeds = list(range(base[0], base[0] + matches))
        base[0] += matches
        t = time.perf_counter()
        play_batch(arena, blue_p, red_p, seeds, observability=observability)
        return time.perf_counter() - t

    return _samples(once, repeats)


ROUND_BUDGET_S = 1.0  # a 100-match round of two built-in policies, on 2 cores
SEARCH_ROUND_BUDGET_S = 10.0  # the same with `search` at its default budget on one side


def round_time(
    blue: str,
    red: str,
    repeats: int,
    matches: int = 100,
    map_name: str = "icra2019",
    budget: float = ROUND_BUDGET_S,
) -> Measure:
    """Wall time of one round of `matches` matches in one process."""
    samples = _round_seconds(blue, red, repeats, matches, map_name, 10_000)
    value = statistics.median(samples)
    return Measure(
        f"{matches}-match round, {blue} vs {red}",
        value,
        "s",
        repeats,
        target=f"<= {budget:g}",
        met=value <= budget,
        samples=samples,
    )


def observability_cost(
    observability: str, repeats: int, matches: int = 100, map_name: str = "icra2019"
) -> Measure:
    """A round of astar vs scripted:focus under `observability` against the same round under
    full knowledge, alternated in one run: the median of the per-repeat ratios."""
    blue, red = "astar", "scripted:focus"
    _round_seconds(blue, red, 1, 4, map_name, 0, observability)  # the sensing tables, once
    ratios, times = [], []
    for k in range(repeats):
        first = 30_000 + k * matches
        full = _round_seconds(blue, red, 1, matches, map_name, first)[0]
        seen = _round_seconds(blue, red, 1, matches, map_name, first, observability)[0]
        ratios.append(seen / full)
        times.append(seen)
    value = statistics.median(ratios)
    return Measure(
        f"{matches}-match round {blue} vs {red} under {observability} / under full "
        f"(median of ratios; {statistics.median(times):.2f} s a round)",
        value,
        "x",
        repeats,
        target="<= 3" if observability == "lidar" else "",
        met=value <= 3 if observability == "lidar" else None,
        samples=ratios,
    )


def dqn_inference(
    spec: str, repeats: int, matches: int = 100, map_name: str = "icra2019"
) -> Measure:
    """Greedy DQN inference: matches per second against `stop`, one forward pass a step."""
    samples = [
        matches / t for t in _round_seconds(spec, "stop", repeats, matches, map_name, 20_000)
    ]
    return Measure(
        f"{spec} greedy inference vs stop, {matches} in lockstep",
        statistics.median(samples),
        "matches/s",
        repeats,
        samples=samples,
    )


def training_throughput(steps: int, repeats: int) -> tuple[Measure, Measure]:
    """A short fixed training run (model1, fast preset): env steps/s and updates/s."""
    import tempfile
    from pathlib import Path

    from arena_cli.learn.dqn.config import TrainConfig
    from arena_cli.learn.dqn.trainer import train

    env_rates, update_rates = [], []
    for r in range(repeats):
        cfg = TrainConfig(
            steps=steps,
            learning_starts=min(20_000, steps // 4),
            log_every=steps,
            eval_matches=1,
            seed=r,
        )
        with tempfile.TemporaryDirectory() as tmp:
            meta = train(cfg, Path(tmp) / "m.pt", Path(tmp) / "m.csv")
        env_rates.append(meta["env_steps_per_s"])
        update_rates.append(meta["updates"] / meta["wall_time_s"])
    return (
        Measure(
            f"training, model1 fast preset, {steps:,} steps",
            statistics.median(env_rates),
            "env steps/s",
            repeats,
            target=">= 20000",
            met=statistics.median(env_rates) >= 20_000,
            samples=env_rates,
        ),
        Measure(
            "training updates",
            statistics.median(update_rates),
            "updates/s",
            repeats,
            note=f"batch {cfg.batch_size}",
            samples=update_rates,
        ),
    )


PPO_POOL = "stop:1,scripted:focus:1,self:1"


def ppo_training_throughput(steps: int, repeats: int) -> tuple[Measure, Measure]:
    """A short PPO training at its defaults (2 x 64 MLP, tactical view, 256 rows in 16
    groups) on 10 training maps against stop, scripted:focus and itself: env steps/s, and
    the share of its time spent stepping the episodes (the rest is learning)."""
    import tempfile
    from pathlib import Path

    from arena_cli.learn.ppo.config import PPOConfig
    from arena_cli.learn.ppo.trainer import PPOTrainer, train_to_end

    rates, shares = [], []
    for r in range(repeats):
        cfg = PPOConfig(
            map="gen:1000..1009",
            opponents=PPO_POOL,
            steps=steps,
            seed=r,
            eval_every=10 * steps,
            eval_maps="gen:1990..1991",
            eval_matches=2,
            log_every=steps,
        )
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "m.pt"
            trainer = PPOTrainer(cfg, Path(tmp) / "m.csv", out)
            trainer.started = time.perf_counter()  # maps, tables and the first draw excluded
            meta = train_to_end(trainer)
        rates.append((meta["steps_trained"]) / (meta["step_s"] + meta["learn_s"]))
        shares.append(100 * meta["step_s"] / (meta["step_s"] + meta["learn_s"]))
    rate = statistics.median(rates)
    return (
        Measure(
            f"ppo training, 2 x 64 MLP, tactical, vs {PPO_POOL}, {steps:,} steps",
            rate,
            "env steps/s",
            repeats,
            target=">= 30000",
            met=rate >= 30_000,
            note="stepping and learning; the evaluation and snapshots left out",
            samples=rates,
        ),
        Measure(
            "ppo training, time stepping episodes",
            statistics.median(shares),
            "%",
            repeats,
            note="the rest is learning (GAE and the PPO epochs)",
            samples=shares,
        ),
    )


def tournament_overhead(specs: list[str], pairs: int, repeats: int) -> Measure:
    """A tournament's wall time (ratings, files and heat map included) over the time its
    matches take played plainly with play_batch, minus one; in one process, interleaved."""
    import tempfile
    from pathlib import Path

    from arena_cli.jobs.settings import Execution
    from arena_cli.jobs.tournament import Tournament, TournamentSettings
    from arena_cli.output.report_figures import heat_map

    settings = TournamentSettings(tuple(specs), pairs=pairs)
    execution = Execution()

    def full() -> float:
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            job = Tournament.start(settings, execution, Path(tmp) / "t", ["bench"])
            job.heat_map = heat_map
            job.play()
            return time.perf_counter() - t

    def plain() -> float:
        with tempfile.TemporaryDirectory() as tmp:
            job = Tournament.start(settings, execution, Path(tmp) / "t", ["bench"])
            t = time.perf_counter()
            for chunk in job.plan():
                m = job.job.matchups[chunk.matchup]
                play_batch(
                    job.job.arena(m),
                    make_policy(m.blue),
                    make_policy(m.red),
                    chunk.seeds(),
                    max_steps=m.max_steps,
                )
            return time.perf_counter() - t

    full(), plain()  # warm up: tables, checkpoints, imports
    ratios = []
    for _ in range(repeats):
        ratios.append(full() / plain() - 1)
    value = statistics.median(ratios)
    matches = settings.total
    return Measure(
        f"tournament overhead, {len(specs)} policies x {pairs} pairs ({matches:,} "
        "matches) over its plain matches",
        100 * value,
        "%",
        repeats,
        target="<= 10",
        met=100 * value <= 10,
        samples=ratios,
    )


def dask_overhead(repeats: int, workers: int = 2) -> Measure | None:
    """A run on a local Dask cluster over the same run on local worker processes, minus one
    (both with `workers` processes and their start-up; the dask extra, if installed)."""
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        return None
    import tempfile
    from pathlib import Path

    from arena_cli.jobs.run import Run
    from arena_cli.jobs.settings import Backend, Execution, RunSettings

    settings = RunSettings(blue="astar", red="scripted:focus", rounds=4, matches=100)

    def once(backend: Backend) -> float:
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            Run.start(
                settings, Execution(workers=workers, backend=backend), Path(tmp) / "r", ["bench"]
            ).play()
            return time.perf_counter() - t

    ratios = [once(Backend.DASK) / once(Backend.LOCAL) - 1 for _ in range(repeats)]
    return Measure(
        f"dask LocalCluster overhead over local processes ({workers} workers, "
        "astar vs scripted:focus, 4 x 100)",
        100 * statistics.median(ratios),
        "%",
        repeats,
        samples=ratios,
    )


def vector_env_speedup(n: int, steps: int, repeats: int) -> tuple[Measure, Measure] | None:
    """Steps/s of arena's batched vector env and of gymnasium's SyncVectorEnv over n single
    arena/Team-v0 envs (opponent stop, random actions), each measured in the same run."""
    try:
        import gymnasium

        import arena_cli.learn.envs  # noqa: F401 - registers arena/Team-v0
    except ImportError:
        return None

    def rate(mode: str) -> float:
        env = gymnasium.make_vec("arena/Team-v0", num_envs=n, vectorization_mode=mode)
        env.reset(seed=0)
        actions = np.random.default_rng(0).integers(0, 5, size=(steps, n, 2))
        t = time.perf_counter()
        for a in actions:
            env.step(a)
        elapsed = time.perf_counter() - t
        env.close()
        return n * steps / elapsed

    rate("vector_entry_point"), rate("sync")  # warm up
    batched, sync = [], []
    for _ in range(repeats):
        batched.append(rate("vector_entry_point"))
        sync.append(rate("sync"))
    ratios = [b / s for b, s in zip(batched, sync, strict=True)]
    value = statistics.median(ratios)
    return (
        Measure(
            f"vector env arena/Team-v0, N={n}, vs stop",
            statistics.median(batched),
            "steps/s",
            repeats,
            samples=batched,
        ),
        Measure(
            f"vector env / SyncVectorEnv of {n} single envs (median of ratios; sync "
            f"{statistics.median(sync):,.0f} steps/s)",
            value,
            "x",
            repeats,
            target=">= 20",
            met=value >= 20,
            samples=ratios,
        ),
    )


def single_env_speed(steps: int, repeats: int) -> tuple[Measure, Measure] | None:
    """Steps/s of one `arena/Team-v0` env (`gymnasium.make`'s defaults: vs stop, reward r2;
    random actions, reset when an episode ends), where SB3's DummyVecEnv and CleanRL's
    SyncVectorEnv users start, and of Minigrid's 32 x 32 EmptyEnv (random actions), each
    repeat measuring both in turn; the ratio is the median of the repeats' ratios."""
    try:
        import gymnasium
        from minigrid.envs import EmptyEnv

        import arena_cli.learn.envs  # noqa: F401 - registers arena/Team-v0
    except ImportError:
        return None
    arena_env = gymnasium.make("arena/Team-v0")
    arena_env.reset(seed=0)
    grid = EmptyEnv(size=32, max_steps=10**9)
    grid.reset(seed=0)
    rng = np.random.default_rng(0)

    def arena_rate() -> float:
        actions = rng.integers(0, 5, size=(steps, 2))
        t = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = arena_env.step(a)
            if terminated or truncated:
                arena_env.reset()
        return steps / (time.perf_counter() - t)

    def grid_rate() -> float:
        actions = rng.integers(0, 3, size=steps).tolist()
        t = time.perf_counter()
        for a in actions:
            grid.step(a)
        return steps / (time.perf_counter() - t)

    arena_rate(), grid_rate()  # warm up
    ours, theirs = [], []
    for _ in range(repeats):
        ours.append(arena_rate())
        theirs.append(grid_rate())
    ratios = [a / m for a, m in zip(ours, theirs, strict=True)]
    value = statistics.median(ratios)
    return (
        Measure(
            "single env arena/Team-v0 (gymnasium.make, vs stop), random actions",
            statistics.median(ours),
            "steps/s",
            repeats,
            samples=ours,
        ),
        Measure(
            f"single env arena/Team-v0 / minigrid single env (median of ratios; minigrid "
            f"{statistics.median(theirs):,.0f} steps/s)",
            value,
            "x",
            repeats,
            target=">= 1",
            met=value >= 1,
            samples=ratios,
        ),
    )


def gif_time(repeats: int, map_name: str = "icra2019") -> Measure:
    """Seconds `arena replay` spends writing the GIF of a 200-step match (201 frames)."""
    import tempfile
    from pathlib import Path

    from arena_cli.output.replay_facts import ReplayMatch
    from arena_cli.output.replay_gif import write_gif

    arena = build_arena(load_map(map_name))
    seeds = list(range(16))
    result = play_batch(arena, make_policy("random"), make_policy("random"), seeds, trace=True)
    row = int(np.argmax(result.steps))  # random against random: the longest is a timeout
    outcome = Outcome(int(result.outcome[row])).label
    match = ReplayMatch(result.positions(arena, row), outcome, "random", "random")

    def once() -> float:
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            write_gif(arena, match, Path(tmp) / "m.gif")
            return time.perf_counter() - t

    samples = _samples(once, repeats)
    value = statistics.median(samples)
    return Measure(
        f"replay GIF of a {match.steps}-step match",
        value,
        "s",
        repeats,
        target="<= 5",
        met=value <= 5,
        samples=samples,
    )


START_BUDGET = 2.0  # `arena --help` over the start-up every typer and rich app pays


def startup_ratio(repeats: int) -> Measure:
    """`arena --help` against `python -c "import typer, rich"` (the floor of any typer and rich
    command line), alternated in one run: the median of the per-repeat ratios. Each is a
    fresh interpreter, as a user's shell starts it."""
    import os
    import subprocess
    import sys

    floor = [sys.executable, "-c", "import typer, rich"]
    arena = [sys.executable, "-m", "arena_cli", "--help"]
    env = {**os.environ, "COLUMNS": "80"}

    def once(command: list[str]) -> float:
        t = time.perf_counter()
        subprocess.run(command, stdout=subprocess.DEVNULL, env=env, check=True)
        return time.perf_counter() - t

    once(floor), once(arena)  # warm up: the file cache, and bytecode where it is written
    pairs = [(once(arena), once(floor)) for _ in range(repeats)]
    ratios = [a / f for a, f in pairs]
    value = statistics.median(ratios)
    note = (
        f"{statistics.median(a for a, _ in pairs) * 1e3:.0f} ms against "
        f"{statistics.median(f for _, f in pairs) * 1e3:.0f} ms"
    )
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        note += "; PYTHONDONTWRITEBYTECODE is set, so every start compiles arena's modules"
    return Measure(
        "arena --help start-up / python -c 'import typer, rich'",
        value,
        "x",
        repeats,
        target=f"<= {START_BUDGET:g}",
        met=value <= START_BUDGET,
        note=note,
        samples=ratios,
    )


def run_all(quick: bool, progress=None) -> list[Measure]:
    """Every measurement of `arena bench`, in one run."""
    from arena_cli.policies.dqn import shipped_checkpoints

    reps = 3 if quick else 7
    done: list[Measure] = []

    def add(m: Measure | None) -> None:
        if m is not None:
            done.append(m)
            if progress:
                progress(m)

    add(startup_ratio(3 * reps))
    for n in (1, 100, 1000):
        add(engine_throughput(n, max(1, reps // (3 if n == 1000 else 1))))
    mini = minigrid_throughput(reps)
    if mini is not None:
        add(mini)
        arena100 = next(m for m in done if m.name.endswith(" 100 in lockstep"))
        ratio = arena100.value / mini.value
        add(
            Measure(
                "arena engine (100 in lockstep) / minigrid",
                ratio,
                "x",
                reps,
                target=">= 100",
                met=ratio >= 100,
            )
        )
    for m in single_env_speed(5_000 if quick else 10_000, reps) or ():
        add(m)
    single, batched = plan_times(500 if quick else 2000)
    add(single)
    add(batched)
    add(round_time("random", "random", reps))
    add(round_time("astar", "scripted:focus", reps))
    add(round_time("search", "astar", reps, budget=SEARCH_ROUND_BUDGET_S))
    add(observability_cost("lidar", reps))
    add(observability_cost("camera", reps))
    if "model1.pt" in shipped_checkpoints():
        add(dqn_inference("dqn:model1.pt", reps))
        add(round_time("astar", "dqn:model1.pt", reps))
    if "ppo-league.pt" in shipped_checkpoints():  # the learner's time in play, beside the planners'
        add(round_time("ppo:ppo-league.pt", "scripted:focus", reps))
    specs = ["astar", "astar:safe=0", "scripted:chase", "scripted:focus", "random", "stop"]
    if "model1.pt" in shipped_checkpoints():
        specs += ["dqn:model1.pt", "dqn:model2.pt"]
    add(tournament_overhead(specs, 20 if quick else 100, 1 if quick else 3))
    vector = vector_env_speedup(256, 50 if quick else 200, 1 if quick else 3)
    if vector is not None:
        add(vector[0])
        add(vector[1])
    add(dask_overhead(1 if quick else 3))
    add(gif_time(1 if quick else 5))
    env_rate, update_rate = training_throughput(60_000 if quick else 200_000, 1 if quick else 3)
    add(env_rate)
    add(update_rate)
    ppo_rate, ppo_share = ppo_training_throughput(100_000 if quick else 400_000, 1 if quick else 3)
    add(ppo_rate)
    add(ppo_share)
    return done

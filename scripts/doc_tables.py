"""The tables of measured figures in docs/, made from the project's committed result files.

    python scripts/doc_tables.py           # print every table
    python scripts/doc_tables.py --write   # rewrite them in docs/*.md

Each table sits in one page between `<!-- table NAME: made by scripts/doc_tables.py from
FILES -->` and `<!-- end of table NAME -->`; the marker names the files it is made from.
Those files are remade by scripts/reproduce-paper.sh (results/paper/), scripts/tournament.sh
(results/tournament/) and `arena train` (results/paper/training/), and the maps table by the
map files in maps/. tests/test_readme.py checks that every page holds exactly what this script
makes, so a remade result shows as a failing test until the pages are rewritten with --write,
and no figure can be quoted with a value its file does not hold. (The bench table has its own
script, scripts/bench_table.py.)
"""

from __future__ import annotations

import argparse
import csv
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import t as t_dist

from arena_cli.stats.intervals import wilson

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "results" / "paper"
RUNS = PAPER / "runs"
TOURNAMENT = ROOT / "results" / "tournament"
SEEDS = (0, 1, 2)


def pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def interval(low: float, high: float) -> str:
    return f"[{100 * low:.1f}, {100 * high:.1f}]"


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def rounds(run: str) -> list[dict[str, str]]:
    """The per-round rows of a run's summary.csv (the pooled row `all` left out)."""
    return [r for r in read_csv(RUNS / run / "summary.csv") if r["round"] != "all"]


def pooled(runs: list[str], team: str) -> tuple[int, int]:
    """A team's successes and matches over every round of `runs`."""
    rows = [r for run in runs for r in rounds(run)]
    return sum(int(r[f"{team}_successes"]) for r in rows), sum(int(r["matches"]) for r in rows)


def rate_with_interval(runs: list[str], team: str) -> str:
    successes, n = pooled(runs, team)
    return f"{pct(successes / n)} {interval(*wilson(successes, n))}"


def rate(runs: list[str], team: str) -> float:
    successes, n = pooled(runs, team)
    return successes / n


def timeouts(runs: list[str]) -> int:
    return sum(int(r["timeouts"]) for run in runs for r in rounds(run))


def mean_steps(runs: list[str]) -> float:
    rows = [r for run in runs for r in rounds(run)]
    total = sum(float(r["mean_steps"]) * int(r["matches"]) for r in rows)
    return total / sum(int(r["matches"]) for r in rows)


def round_range(runs: list[str], team: str) -> str:
    rates = [float(r[f"{team}_success_rate"]) for run in runs for r in rounds(run)]
    return f"{100 * min(rates):.0f}-{100 * max(rates):.0f}%"


def seeded(prefix: str) -> list[str]:
    return [f"{prefix}-seed{s}" for s in SEEDS]


def head_to_head() -> str:
    """The paper's Table II as arena plays it: 3 seeds x 5 rounds x 100 matches."""
    rows = [
        ("variant A* (`astar`, blue) against Model 1", "astar-vs-model1", "blue", "89-94%"),
        ("Model 1 (`dqn:model1.pt`, red), the same matches", "astar-vs-model1", "red", "13-24%"),
        ("variant A* without tactics (`astar:look=0`)", "astar-look0-vs-model1", "blue", ""),
        ("Model 1 (red) against it", "astar-look0-vs-model1", "red", ""),
        ("plain A* (`astar:safe=0`) against Model 1", "plain-astar-vs-model1", "blue", ""),
        ("Model 1 (red) against plain A*", "plain-astar-vs-model1", "red", ""),
        ("variant A* against `dqn:model1-terminal.pt`", "astar-vs-model1-terminal", "blue", ""),
        ("`model1-terminal` (red) against the variant A*", "astar-vs-model1-terminal", "red", ""),
    ]
    n = pooled(seeded("astar-vs-model1"), "blue")[1]
    lines = [
        "| | paper (range over rounds) | seed 0 | seed 1 | seed 2 "
        f"| pooled, {n:,} matches | rounds |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, prefix, team, paper in rows:
        runs = seeded(prefix)
        seeds = " | ".join(pct(rate([run], team)) for run in runs)
        lines.append(
            f"| {label} | {paper} | {seeds} | {rate_with_interval(runs, team)} "
            f"| {round_range(runs, team)} |"
        )
    return "\n".join(lines) + "\n"


TARGETS = (  # (opponent spec, the run names' opponent, its short name, the target, its text)
    ("dqn:model1.pt", "model1", "Model 1", 0.89, "at least 89%"),
    ("scripted:focus", "focus", "focus", 0.60, "at least 60%"),
    ("astar:safe=0", "plain-astar", "plain", 0.60, "at least 60%"),
    ("stop", "stop", "", 0.97, "at least 97%"),
)


def targets() -> str:
    """The tactics' targets on icra2019 and maze, 3 seeds x 5 x 100 each."""
    lines = ["| variant A* against | target | icra2019 | maze |", "|---|---|---|---|"]
    for spec, name, short, target, text in TARGETS:
        cells = []
        for map_name in ("icra2019", "maze"):
            if map_name == "icra2019" and name == "model1":
                runs = seeded("astar-vs-model1")  # the head-to-head runs are these matches
            else:
                runs = seeded(f"targets-{map_name}-astar-vs-{name}")
            met = "met" if rate(runs, "blue") >= target else "**missed**"
            extra = f"{short} {pct(rate(runs, 'red'))}" if short else f"{timeouts(runs)} timeouts"
            cells.append(f"{rate_with_interval(runs, 'blue')} ({extra}): {met}")
        lines.append(f"| `{spec}` | {text} | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


STATIC = (  # (blue spec, run name, what it is)
    ("astar", "astar-vs-stop", "the variant A*"),
    ("astar:safe=0", "plain-astar-vs-stop", "plain A*"),
    ("dqn:model1.pt", "model1-vs-stop", "the paper's Model 1 (`r2`, payoff every step)"),
    ("dqn:model2.pt", "model2-vs-stop", "the paper's Model 2"),
    ("dqn:model3.pt", "model3-vs-stop", "the paper's Model 3 (sparse)"),
    ("dqn:model1-terminal.pt", "model1-terminal-vs-stop", "Model 1, `r1`, terminal payoff"),
    ("dqn:model1-terminal-r2.pt", "model1-terminal-r2-vs-stop", "Model 1, `r2`, terminal payoff"),
    ("random", "random-vs-stop", "uniform random moves"),
)


def static_enemies() -> str:
    """Blue against `stop`, seed 0, 5 x 100, with the hare exposure of scripts/exposure.py."""
    exposure = {r["blue"]: r for r in read_csv(PAPER / "exposure.csv") if r["red"] == "stop"}
    lines = [
        "| blue against `stop` | what | 2 vs 1 rate | timeouts "
        "| share of blue robot-steps in the hare's range |",
        "|---|---|---|---|---|",
    ]
    for spec, run, what in STATIC:
        share = pct(float(exposure[spec]["hare_exposure"])) if spec in exposure else ""
        lines.append(
            f"| `{spec}` | {what} | {rate_with_interval([run], 'blue')} | {timeouts([run])} "
            f"| {share} |"
        )
    return "\n".join(lines) + "\n"


def perception_cost() -> str:
    """astar against Model 1 and against scripted:focus under every observability."""
    lines = [
        "| observability | astar vs `dqn:model1.pt` | Model 1 (red) | mean steps "
        "| astar vs `scripted:focus` | focus (red) | mean steps |",
        "|---|---|---|---|---|---|---|",
    ]
    what = {
        "full": "`full`",
        "fused": "`fused` (grid line of sight)",
        "lidar": "`lidar` (sensing and fusion)",
        "camera": "`camera` (90-degree cone)",
    }
    for obs, label in what.items():
        cells = []
        for red in ("model1", "focus"):
            runs = [f"perception-{obs}-astar-vs-{red}"]
            cells += [
                rate_with_interval(runs, "blue"),
                pct(rate(runs, "red")),
                f"{mean_steps(runs):.1f}",
            ]
        lines.append(f"| {label} | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


VARIANTS = (
    ("default", "default"),
    ("default-no-wall-filter", "default, no wall filter"),
    ("paper", "paper"),
    ("paper-no-filter", "paper, no wall filter"),
)


def sensing(map_name: str) -> dict:
    return json.loads((PAPER / f"sensing-{map_name}.json").read_text())


def detector() -> str:
    """`arena sense --eval --matches 1000` on icra2019 and pillars, four pipelines."""
    lines = [
        "| map | pipeline | one robot: precision / recall | fused pair: precision / recall "
        "| fused mean / p95 error (cells) |",
        "|---|---|---|---|---|",
    ]
    for map_name in ("icra2019", "pillars"):
        variants = sensing(map_name)["variants"]
        for key, label in VARIANTS:
            one, pair = variants[key]["single_robot"], variants[key]["fused_pair"]
            lines.append(
                f"| {map_name} | {label} | {one['precision']:.3f} / {one['recall']:.3f} "
                f"| {pair['precision']:.3f} / {pair['recall']:.3f} "
                f"| {pair['mean_error']:.3f} / {pair['p95_error']:.3f} |"
            )
    return "\n".join(lines) + "\n"


def detector_bands() -> str:
    """The default pipeline's fused pair by distance to the enemy."""
    maps = ("icra2019", "pillars")
    bands = {m: sensing(m)["variants"]["default"]["fused_pair"]["bands"] for m in maps}
    lines = [
        "| distance (cells) | icra2019: enemies in sight | recall | mean error "
        "| pillars: enemies in sight | recall | mean error |",
        "|---|---|---|---|---|---|---|",
    ]
    for k, band in enumerate(bands["icra2019"]):
        low, high = band["band"]
        cells = []
        for m in maps:
            b = bands[m][k]
            assert b["band"] == band["band"], "the two maps' bands differ"
            cells += [f"{b['enemies_in_sight']:,}", f"{b['recall']:.2f}", f"{b['mean_error']:.2f}"]
        lines.append(f"| {low:g}-{high:g} | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


def standings() -> str:
    """results/tournament/standings.csv, as scripts/tournament.sh left it."""
    info = json.loads((TOURNAMENT / "tournament.json").read_text())
    rows = read_csv(TOURNAMENT / "standings.csv")
    settings = info["settings"]
    matches = int(rows[0]["matches"])
    lines = [
        f"{len(settings['specs'])} policies, {settings['format']}, {settings['pairs']} spawn "
        f"pairs per pairing on {', '.join(settings['maps'])}: {info['matches_done']:,} matches "
        f"(tournament.json: {info['status']}).",
        "",
        f"| rank | policy | rating (Elo, 95% interval) | score of {matches:,} | 2 vs 1 rate "
        "| LOS next |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["rating"] == "":
            rating = "no rating"
        else:
            rating = f"{float(r['rating']):.0f}"
            if r["ci_low"] != "":
                rating += f" [{float(r['ci_low']):.0f}, {float(r['ci_high']):.0f}]"
            if r["bound"]:
                rating += f" ({r['bound']} bound)"
        los = f"{float(r['los_next']):.2f}" if r["los_next"] != "" else ""
        lines.append(
            f"| {r['rank']} | `{r['policy']}` | {rating} | {float(r['score']):g} "
            f"| {pct(float(r['2v1_rate']))} | {los} |"
        )
    return "\n".join(lines) + "\n"


CHECKPOINTS = (  # (checkpoint, the options after the common ones)
    ("model1.pt", "`--model model1`"),
    ("model2.pt", "`--model model2`"),
    ("model3.pt", "`--model model3`"),
    (
        "model1-terminal.pt",
        "`--model model1 --reward r1 --payoff terminal --eps-fraction 0.1 --steps 8000000 "
        "--log-every 1000000`",
    ),
    ("model1-terminal-r2.pt", "the same with `--reward r2`"),
)


def checkpoints() -> str:
    """The shipped checkpoints: their training logs' last rows."""
    lines = [
        "| checkpoint | options (all: `arena train --seed 0 --out policies/checkpoints/NAME "
        "--log results/paper/training/NAME.csv` plus) | env steps | wall time "
        "| greedy 2 vs 1 vs `stop` (the log's last evaluation) |",
        "|---|---|---|---|---|",
    ]
    for name, options in CHECKPOINTS:
        last = read_csv(PAPER / "training" / f"{name.removesuffix('.pt')}.csv")[-1]
        lines.append(
            f"| `{name}` | {options} | {int(last['steps']):,} | {float(last['elapsed_s']):.0f} s "
            f"| {pct(float(last['eval_2v1_rate']))} |"
        )
    return "\n".join(lines) + "\n"


def maps() -> str:
    """The shipped maps, read from their files as `arena maps` reads them."""
    from arena_cli.world.mapfile import load_map, shipped_maps

    lines = ["| map | size | free cells | spawn | what (the file's description) |"]
    lines.append("|---|---|---|---|---|")
    for name in shipped_maps():
        m = load_map(name)
        first = " ".join(m.description.split()).split(". ")[0].rstrip(".") + "."
        default = " (default)" if name == "icra2019" else ""
        lines.append(
            f"| `{m.name}`{default} | {m.width} x {m.height} | {m.free_cells:,} "
            f"| {m.spawn_rule} | {first} |"
        )
    return "\n".join(lines) + "\n"


LADDER = ROOT / "results" / "ladder"
# the planners and the learners of the paper's question, and what each is played against
LEARNING_PLAYERS = ("astar", "search", "ppo:ppo-league.pt", "dqn:model1-terminal.pt")
LEARNING_OPPONENTS = ("stop", "scripted:focus", "astar", "search", "ppo:ppo-league.pt")


def ladder_points(player: str, opponent: str, test_suite: bool) -> tuple[float, float, int]:
    """`player`'s share of the points against `opponent` in results/ladder/pairings.csv, on
    icra2019 or pooled over the test suite's maps, with the 95% t interval's half-width over
    spawn pairs (each pair scores 0, 0.5, 1, 1.5 or 2; zero where every pair scored the
    same), and the pairs."""
    counts = np.zeros(5)
    for r in read_csv(LADDER / "pairings.csv"):
        if (r["map"] != "icra2019") != test_suite or {r["a"], r["b"]} != {player, opponent}:
            continue
        row = np.array([float(r[f"pairs_{k}"]) for k in ("0", "0.5", "1", "1.5", "2")])
        counts += row if r["a"] == player else row[::-1]
    n = int(counts.sum())
    if n < 2:
        raise SystemExit(f"results/ladder/pairings.csv has no pairs of {player} and {opponent}")
    scores = np.arange(5) / 4  # a pair's points over its two matches
    mean = float((counts * scores).sum() / n)
    sd = float(np.sqrt((counts * (scores - mean) ** 2).sum() / (n - 1)))
    return mean, float(t_dist.ppf(0.975, n - 1)) * sd / np.sqrt(n), n


def ladder() -> str:
    """results/ladder/standings.csv, each policy's pooled rating and its worst and best map
    (standings-by-map.csv: each map's own fit)."""
    by_map: dict[str, list[tuple[float, str]]] = {}
    for r in read_csv(LADDER / "standings-by-map.csv"):
        if r["rating"]:
            by_map.setdefault(r["policy"], []).append((float(r["rating"]), r["map"]))
    lines = ["| rank | policy | Elo [95% CI] | worst map | best map |", "|---|---|---|---|---|"]
    for r in read_csv(LADDER / "standings.csv"):
        if r["policy"] not in by_map:
            raise SystemExit(f"results/ladder/standings-by-map.csv has no {r['policy']}")
        worst, best = min(by_map[r["policy"]]), max(by_map[r["policy"]])
        lines.append(
            f"| {r['rank']} | `{r['policy']}` | {float(r['rating']):+.0f} "
            f"[{float(r['ci_low']):+.0f}, {float(r['ci_high']):+.0f}] "
            f"| {worst[0]:+.0f} ({worst[1]}) | {best[0]:+.0f} ({best[1]}) |"
        )
    return "\n".join(lines) + "\n"


def points_with_interval(player: str, opponent: str, test_suite: bool) -> str:
    mean, half, _ = ladder_points(player, opponent, test_suite)
    return f"{pct(mean)} {interval(max(mean - half, 0.0), min(mean + half, 1.0))}"


def ladder_success(player: str, opponent: str, test_suite: bool) -> float:
    """`player`'s 2 vs 1 rate against `opponent` (results/ladder/pairings.csv)."""
    successes = matches = 0.0
    for r in read_csv(LADDER / "pairings.csv"):
        if (r["map"] != "icra2019") != test_suite or {r["a"], r["b"]} != {player, opponent}:
            continue
        side = "a" if r["a"] == player else "b"
        successes += float(r[f"{side}_2v1_rate"]) * int(r["matches"])
        matches += int(r["matches"])
    if not matches:
        raise SystemExit(f"results/ladder/pairings.csv has no matches of {player} and {opponent}")
    return successes / matches


def ppo_league() -> str:
    """The shipped PPO learner against every other policy of the ladder."""
    player = "ppo:ppo-league.pt"
    specs = [r["policy"] for r in read_csv(LADDER / "standings.csv") if r["policy"] != player]
    lines = [
        "| opponent | test suite: points (95% interval) | 2 vs 1 rate | icra2019: points "
        "| 2 vs 1 rate |",
        "|---|---|---|---|---|",
    ]
    for spec in specs:
        cells = []
        for test_suite in (True, False):
            rate = pct(ladder_success(player, spec, test_suite))
            cells += [points_with_interval(player, spec, test_suite), rate]
        lines.append(f"| `{spec}` | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


def learning_vs_planning() -> str:
    """The planners and the learners against the same opponents, on icra2019 and the test
    suite: results/ladder/pairings.csv, read by player and opponent."""
    names = " | ".join(f"`{o}`" for o in LEARNING_OPPONENTS)
    lines = [f"| player | maps | {names} |", "|---|---|" + "---|" * len(LEARNING_OPPONENTS)]
    for player in LEARNING_PLAYERS:
        for test_suite, label in ((False, "icra2019"), (True, "test suite")):
            cells = []
            for opponent in LEARNING_OPPONENTS:
                if opponent == player:
                    cells.append("")
                    continue
                cells.append(points_with_interval(player, opponent, test_suite))
            lines.append(f"| `{player}` | {label} | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


def bench_value(name: str) -> float:
    """A measure of the committed `arena bench` run (results/bench/bench.json), by name."""
    measures = json.loads((ROOT / "results" / "bench" / "bench.json").read_text())["measures"]
    return next(m["value"] for m in measures if m["name"] == name)


def learning_compute() -> str:
    """What each planner and learner costs: its training (the log's last row) and a
    100-match round in play (the committed bench run)."""
    rows = [
        ("astar", None, "100-match round, astar vs scripted:focus"),
        ("search", None, "100-match round, search vs astar"),
        (
            "ppo:ppo-league.pt",
            ("ppo-league-stop", "ppo-league"),  # its two stages (scripts/train-ppo-league.sh)
            "100-match round, ppo:ppo-league.pt vs scripted:focus",
        ),
        ("dqn:model1-terminal.pt", "model1-terminal", "100-match round, astar vs dqn:model1.pt"),
    ]
    lines = [
        "| policy | training: env steps, wall time (2 cores) | a 100-match round in play, both "
        "sides' time (`arena bench`) |",
        "|---|---|---|",
    ]
    for spec, log, measure in rows:
        trained = "none"
        if log:
            stages = [read_csv(PAPER / "training" / f"{name}.csv")[-1] for name in _names(log)]
            steps = sum(int(last["steps"]) for last in stages)
            seconds = sum(float(last["elapsed_s"]) for last in stages)
            trained = f"{steps:,} steps, {seconds:,.0f} s"
        played = measure.removeprefix("100-match round, ")
        lines.append(f"| `{spec}` | {trained} | {bench_value(measure):.2f} s ({played}) |")
    return "\n".join(lines) + "\n"


COMBAT = PAPER / "combat"
COMBAT_RUNS = (("combat", COMBAT), ("combat:hit=0.5", COMBAT / "hit50"))


def combat_proxy() -> str:
    """Does the 2 vs 1 predict winning? scripts/combat_proxy.py's summary of the ladder played
    under each rule set, per group of maps, for each combat variant measured."""
    lines = [
        "| rules | maps | pairings | Spearman: 2 vs 1 rate gap (stag-hunt) vs combat points "
        "[95% CI] | the same over the close pairings (gap < 0.3) | proxy names the winner | "
        "first 2 vs 1 (alone) won [95% CI] | had it told nothing | its draws | matches with "
        "no 2 vs 1 |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for rules, folder in COMBAT_RUNS:
        summary = json.loads((folder / "summary.json").read_text())
        for group in ("icra2019", "test suite"):
            g = summary[group]
            low, high = g["spearman_interval"]
            agree, decided = g["proxy_names_the_winner"]
            won, made = g["first_2v1_alone_won"], g["first_2v1_alone"]
            lo, hi = g["first_2v1_alone_win_interval"]
            close = f"{g['spearman_close_pairings']:.3f} ({g['close_pairings']} pairings)"
            lines.append(
                f"| `{rules}` | {group} | {g['pairings']} | "
                f"{g['spearman_proxy_vs_combat_points']:.3f} [{low:.3f}, {high:.3f}] | "
                f"{close} | {agree} of {decided} | {pct(won / made)} {interval(lo, hi)} "
                f"({won:,} of {made:,}) | "
                f"{pct(g['first_2v1_alone_win_rate_if_it_told_nothing'])} | "
                f"{pct(g['first_2v1_alone_drew'] / made)} | {pct(g['no_2v1'] / g['matches'])} |"
            )
    return "\n".join(lines) + "\n"


def combat_pairings() -> str:
    """Every ladder pairing: its 2 vs 1 rates under stag-hunt beside its win rates under
    combat, on the test suite and on icra2019 (results/paper/combat/pairings.csv)."""
    rows = read_csv(COMBAT / "pairings.csv")
    by = {(r["group"], r["a"], r["b"]): r for r in rows}
    lines = [
        "| A | B | test suite: 2 vs 1 A, B (stag-hunt) | wins A, B (combat) | icra2019: 2 vs 1 "
        "A, B (stag-hunt) | wins A, B (combat) |",
        "|---|---|---|---|---|---|",
    ]
    for r in (r for r in rows if r["group"] == "test suite"):
        cells = []
        for group in ("test suite", "icra2019"):
            g = by[(group, r["a"], r["b"])]
            cells.append(f"{pct(float(g['a_2v1_rate']))}, {pct(float(g['b_2v1_rate']))}")
            rates = (float(g["combat_a_win_rate"]), float(g["combat_b_win_rate"]))
            cells.append(f"{pct(rates[0])}, {pct(rates[1])}")
        lines.append(f"| `{r['a']}` | `{r['b']}` | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


def combat_ratings() -> str:
    """The ladder's pooled ratings under stag-hunt and under combat, in stag-hunt order."""
    runs = [json.loads((f / "summary.json").read_text())["ratings"] for _, f in COMBAT_RUNS]
    hunt = runs[0]["stag_hunt"]
    heads = " | ".join(f"`{r}`: rating (rank)" for r, _ in COMBAT_RUNS)
    lines = [f"| policy | stag-hunt: rating (rank) | {heads} |", "|---|---|" + "---|" * len(runs)]
    for k, name in enumerate(runs[0]["stag_hunt_order"]):
        cells = [f"{hunt[name]:+.0f} ({k + 1})"]
        for run in runs:
            cells.append(f"{run['combat'][name]:+.0f} ({run['combat_order'].index(name) + 1})")
        lines.append(f"| `{name}` | {' | '.join(cells)} |")
    spearman = " and ".join(
        f"{run['spearman']:.3f} (`{r}`)" for run, (r, _) in zip(runs, COMBAT_RUNS, strict=True)
    )
    return "\n".join(lines) + f"\n\nRank correlation of the two orders: {spearman}.\n"


def _names(log: str | tuple[str, ...]) -> tuple[str, ...]:
    """A training's logs: one, or a curriculum's stages in order."""
    return (log,) if isinstance(log, str) else log


@dataclass(frozen=True)
class Made:
    page: str  # under docs/
    sources: str  # named in the marker
    make: Callable[[], str]

    @property
    def path(self) -> Path:
        return ROOT / "docs" / self.page


RUN_FILES = "results/paper/runs/*/summary.csv"
TABLES: dict[str, Made] = {
    "head-to-head": Made("paper.md", RUN_FILES, head_to_head),
    "targets": Made("paper.md", RUN_FILES, targets),
    "static-enemies": Made(
        "paper.md", f"{RUN_FILES} and results/paper/exposure.csv", static_enemies
    ),
    "perception-cost": Made("perception.md", RUN_FILES, perception_cost),
    "detector": Made("perception.md", "results/paper/sensing-*.json", detector),
    "detector-bands": Made("perception.md", "results/paper/sensing-*.json", detector_bands),
    "standings": Made(
        "tournaments.md", "results/tournament/standings.csv and tournament.json", standings
    ),
    "checkpoints": Made("dqn.md", "results/paper/training/*.csv", checkpoints),
    "maps": Made("cli.md", "maps/*.yaml", maps),
    "ladder": Made("maps.md", "results/ladder/standings.csv and standings-by-map.csv", ladder),
    "ppo-league": Made("ppo.md", "results/ladder/pairings.csv and standings.csv", ppo_league),
    "learning-compute": Made(
        "paper.md",
        "results/paper/training/*.csv and results/bench/bench.json",
        learning_compute,
    ),
    "learning-vs-planning": Made("paper.md", "results/ladder/pairings.csv", learning_vs_planning),
    "combat-proxy": Made("paper.md", "results/paper/combat/**/summary.json", combat_proxy),
    "combat-ratings": Made("paper.md", "results/paper/combat/**/summary.json", combat_ratings),
    "combat-pairings": Made("paper.md", "results/paper/combat/pairings.csv", combat_pairings),
}


def begin(name: str) -> str:
    return f"<!-- table {name}: made by scripts/doc_tables.py from {TABLES[name].sources} -->"


def end(name: str) -> str:
    return f"<!-- end of table {name} -->"


def page_with(text: str, name: str, made: str) -> str:
    """`text` with table `name`'s block replaced by `made` (unchanged if it has no block)."""
    head, found, rest = text.partition(begin(name) + "\n")
    if not found:
        return text
    _, found, tail = rest.partition(end(name))
    if not found:
        raise SystemExit(f"{TABLES[name].page}: table {name} has no end marker")
    return f"{head}{begin(name)}\n{made}{end(name)}{tail}"


def pages() -> dict[Path, str]:
    """Every page with a table, as this script makes it."""
    out: dict[Path, str] = {}
    for name, table in TABLES.items():
        text = out.get(table.path) or table.path.read_text()
        if begin(name) not in text:
            raise SystemExit(f"docs/{table.page} has no block for table {name}")
        out[table.path] = page_with(text, name, table.make())
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="rewrite the tables in docs/")
    args = parser.parse_args()
    if args.write:
        for path, text in pages().items():
            path.write_text(text)
    else:
        for name, table in TABLES.items():
            print(f"{begin(name)}\n{table.make()}{end(name)}\n")


if __name__ == "__main__":
    main()

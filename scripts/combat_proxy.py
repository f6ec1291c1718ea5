"""Does the paper's proxy predict winning? Two tournaments of the same policies, maps, pairs and
seed (so the same spawns), one under the stag-hunt rules and one under combat, set side by side.

    python scripts/combat_proxy.py STAG_HUNT_FOLDER COMBAT_FOLDER --out results/paper/combat

For every pairing (A vs B) and every group of maps (icra2019, the test suite, both), it writes
`pairings.csv`: A's and B's 2 vs 1 rates under stag-hunt (a 2 vs 1 at the final step, the
paper's success), A's points under each rule set, A's and B's win rates under combat, and
under combat who made the first 2 vs 1 and who won. `summary.json` holds, per group: the
Spearman rank correlation across pairings between the proxy (A's 2 vs 1 rate minus B's under
stag-hunt) and A's share of the points under combat, with a 95% bootstrap interval (spawn
pairs resampled within each pairing); how often the proxy names the pairing's winner; how
often the team that made a match's first 2 vs 1 (alone) went on to win it, with a Wilson
interval; and the rank correlation of the two rule sets' Bradley-Terry ratings. `proxy.png`
draws the proxy against the combat points.
"""

from __future__ import annotations

import argparse
import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from arena_cli.stats.intervals import wilson

ICRA = "icra2019"
GROUPS = ("icra2019", "test suite", "both")
RESAMPLES = 1000
CLOSE = 0.3  # a pairing whose 2 vs 1 rates differ by less than this is a close one


def read(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def group_of(map_label: str) -> str:
    return "icra2019" if map_label == ICRA else "test suite"


def points(outcome: str, team: str) -> float:
    return 1.0 if outcome == team else 0.5 if outcome in ("draw", "timeout") else 0.0


def joined(hunt: Path, fight: Path) -> list[tuple[dict[str, str], dict[str, str]]]:
    """Every match of both tournaments, matched by (map, pairing, pair, swap); the same seed."""
    left = {(r["map"], r["pairing"], r["pair"], r["swap"]): r for r in read(hunt / "matches.csv")}
    out = []
    for r in read(fight / "matches.csv"):
        key = (r["map"], r["pairing"], r["pair"], r["swap"])
        other = left.get(key)
        if other is None or other["seed"] != r["seed"]:
            raise SystemExit(f"{fight}: match {key} is not in {hunt} with the same seed")
        out.append((other, r))
    if len(out) != len(left):
        raise SystemExit(f"{hunt} and {fight} do not hold the same matches")
    return out


class Tally:
    """One pairing in one group of maps: per spawn pair, A's figures (for the bootstrap)."""

    def __init__(self) -> None:
        self.pairs: dict[tuple[str, str], list[list[float]]] = defaultdict(list)
        self.first = {"a": 0, "b": 0, "both": 0, "none": 0}
        self.first_won = {"a": 0, "b": 0}  # the maker of the only first 2 vs 1 won
        self.first_drew = {"a": 0, "b": 0}
        self.both_drew = 0  # matches whose first 2 vs 1 was both teams' at once, drawn
        self.draws = 0

    def add(self, a: str, hunt: dict[str, str], fight: dict[str, str]) -> None:
        a_team = "blue" if hunt["blue"] == a else "red"
        b_team = "red" if a_team == "blue" else "blue"
        row = [
            float(hunt[f"{a_team}_success"] == "1"),
            float(hunt[f"{b_team}_success"] == "1"),
            points(hunt["outcome"], a_team),
            points(fight["outcome"], a_team),
            float(fight["outcome"] == a_team),
            float(fight["outcome"] == b_team),
        ]
        self.pairs[(fight["map"], fight["pair"])].append(row)
        first = fight["first_2v1"]
        who = {a_team: "a", b_team: "b"}.get(first, first)
        self.first[who] += 1
        if who in ("a", "b"):
            team = a_team if who == "a" else b_team
            self.first_won[who] += fight["outcome"] == team
            self.first_drew[who] += fight["outcome"] == "draw"
        self.draws += fight["outcome"] == "draw"
        self.both_drew += who == "both" and fight["outcome"] == "draw"

    def figures(self, pick: np.ndarray | None = None) -> np.ndarray:
        """(A's 2 vs 1 rate, B's, A's stag-hunt points share, A's combat points share, A's
        combat win rate, B's), over every spawn pair or the pairs `pick` indexes."""
        rows = list(self.pairs.values())
        chosen = rows if pick is None else [rows[k] for k in pick]
        return np.array([m for pair in chosen for m in pair]).mean(axis=0)


def analyse(hunt: Path, fight: Path) -> tuple[list[dict], dict]:
    matches = joined(hunt, fight)
    tallies: dict[tuple[str, str], Tally] = defaultdict(Tally)
    for h, f in matches:
        a, _, _ = f["pairing"].partition(" vs ")
        for group in (group_of(f["map"]), "both"):
            tallies[(group, f["pairing"])].add(a, h, f)
    rows, summary = [], {}
    rng = np.random.default_rng(0)
    for group in GROUPS:
        keys = sorted(k for k in tallies if k[0] == group)
        if not keys:
            continue
        table = {k: tallies[k] for k in keys}
        figs = np.array([t.figures() for t in table.values()])
        proxy, won = figs[:, 0] - figs[:, 1], figs[:, 3]
        rho = float(spearmanr(proxy, won).statistic)
        boot = []
        for _ in range(RESAMPLES):
            f = np.array(
                [t.figures(rng.integers(0, len(t.pairs), len(t.pairs))) for t in table.values()]
            )
            value = spearmanr(f[:, 0] - f[:, 1], f[:, 3]).statistic
            if np.isfinite(value):
                boot.append(value)
        low, high = np.percentile(boot, [2.5, 97.5]) if boot else (np.nan, np.nan)
        decided = [(p, w) for p, w in zip(proxy, won, strict=True) if p != 0 and w != 0.5]
        agree = int(sum((p > 0) == (w > 0.5) for p, w in decided))
        made = sum(t.first["a"] + t.first["b"] for t in table.values())
        won_after = sum(t.first_won["a"] + t.first_won["b"] for t in table.values())
        drew_after = sum(t.first_drew["a"] + t.first_drew["b"] for t in table.values())
        both = sum(t.first["both"] for t in table.values())
        none = sum(t.first["none"] for t in table.values())
        matches_n = sum(sum(len(p) for p in t.pairs.values()) for t in table.values())
        lo, hi = wilson(won_after, made)
        # what the makers of a first 2 vs 1 would have won had it told nothing: each at its
        # pairing's win rate (the stronger team makes more of them, and wins more anyway)
        expected = sum(
            t.first["a"] * f[4] + t.first["b"] * f[5]
            for t, f in zip(table.values(), figs, strict=True)
        )
        close = np.abs(proxy) < CLOSE
        rho_close = (
            float(spearmanr(proxy[close], won[close]).statistic) if close.sum() > 2 else None
        )
        summary[group] = {
            "pairings": len(keys),
            "matches": matches_n,
            "spearman_proxy_vs_combat_points": round(rho, 4),
            "spearman_interval": [round(float(low), 4), round(float(high), 4)],
            "proxy_names_the_winner": [agree, len(decided)],
            "first_2v1_alone": int(made),
            "first_2v1_alone_won": int(won_after),
            "first_2v1_alone_drew": int(drew_after),
            "first_2v1_alone_win_rate": round(won_after / made, 4) if made else None,
            "first_2v1_alone_win_interval": [round(lo, 4), round(hi, 4)],
            "first_2v1_alone_win_rate_if_it_told_nothing": round(expected / made, 4)
            if made
            else None,
            "first_2v1_both": both,
            "first_2v1_both_drew": int(sum(t.both_drew for t in table.values())),
            "no_2v1": none,
            "close_pairings": int(close.sum()),
            "spearman_close_pairings": None if rho_close is None else round(rho_close, 4),
        }
        for (g, pairing), t in table.items():
            a, _, b = pairing.partition(" vs ")
            f = t.figures()
            rows.append(
                {
                    "group": g,
                    "a": a,
                    "b": b,
                    "pairs": len(t.pairs),
                    "matches": sum(len(p) for p in t.pairs.values()),
                    "a_2v1_rate": f"{f[0]:.4f}",
                    "b_2v1_rate": f"{f[1]:.4f}",
                    "proxy": f"{f[0] - f[1]:.4f}",
                    "stag_hunt_a_points": f"{f[2]:.4f}",
                    "combat_a_points": f"{f[3]:.4f}",
                    "combat_a_win_rate": f"{f[4]:.4f}",
                    "combat_b_win_rate": f"{f[5]:.4f}",
                    "combat_draws": t.draws,
                    "a_first_2v1": t.first["a"],
                    "b_first_2v1": t.first["b"],
                    "both_first_2v1": t.first["both"],
                    "no_2v1": t.first["none"],
                    "a_first_won": t.first_won["a"],
                    "b_first_won": t.first_won["b"],
                }
            )
    summary["ratings"] = ratings(hunt, fight)
    return rows, summary


def ratings(hunt: Path, fight: Path) -> dict:
    """The two rule sets' standings (pooled Bradley-Terry ratings) and their rank correlation."""
    before = {r["policy"]: float(r["rating"]) for r in read(hunt / "standings.csv")}
    table = read(fight / "standings.csv")
    after = {r["policy"]: float(r["rating"]) for r in table}
    # likelihood that each is stronger than the next below it (1: certain)
    los = {r["policy"]: float(r["los_next"]) for r in table if r["los_next"] not in ("", None)}
    names = sorted(before)
    rho = spearmanr([before[n] for n in names], [after[n] for n in names]).statistic
    order = lambda table: sorted(table, key=lambda n: -table[n])  # noqa: E731
    return {
        "spearman": round(float(rho), 4),
        "stag_hunt_order": order(before),
        "combat_order": order(after),
        "stag_hunt": {n: before[n] for n in order(before)},
        "combat": {n: after[n] for n in order(after)},
        "combat_los_next": los,
    }


def plot(rows: list[dict], summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = [g for g in GROUPS[:2] if g in summary]
    fig, axes = plt.subplots(1, len(groups), figsize=(5.2 * len(groups), 4.4), squeeze=False)
    for ax, group in zip(axes[0], groups, strict=True):
        mine = [r for r in rows if r["group"] == group]
        x = [float(r["proxy"]) for r in mine]
        y = [float(r["combat_a_points"]) for r in mine]
        ax.scatter(x, y, s=18, color="#3b5bdb", alpha=0.8)
        ax.axhline(0.5, color="#999", lw=0.8)
        ax.axvline(0.0, color="#999", lw=0.8)
        s = summary[group]
        low, high = s["spearman_interval"]
        ax.set_title(
            f"{group}: Spearman {s['spearman_proxy_vs_combat_points']:.2f} [{low:.2f}, {high:.2f}]",
            fontsize=10,
        )
        ax.set_xlabel("stag-hunt 2 vs 1 rate, A minus B")
        ax.set_ylabel("A's share of the points under combat")
        ax.set_xlim(-1.05, 1.05)
        ax.set_ylim(-0.05, 1.05)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("stag_hunt", type=Path)
    parser.add_argument("combat", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    rows, summary = analyse(args.stag_hunt, args.combat)
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "pairings.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    plot(rows, summary, args.out / "proxy.png")
    print(json.dumps({g: v for g, v in summary.items() if g != "ratings"}, indent=2))
    print(json.dumps(summary["ratings"], indent=2))


if __name__ == "__main__":
    main()

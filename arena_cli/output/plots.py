"""Figures (matplotlib, imported only here): the trajectories policies take on a map (`arena
plot-paths`), and the training curves of `arena train`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from arena_cli.base import atomic, limits
from arena_cli.base.codes import ROBOT_TEAMS, Team
from arena_cli.base.palette import TEAM_COLOURS
from arena_cli.engine.lockstep import caught
from arena_cli.jobs.trajectories import Trajectory
from arena_cli.world.arena import Arena

# Paper's figure: green (r1), yellow (r2), red (variant A*); `--blue SPEC@COLOUR` picks them.
PALETTE = ("#2ca02c", "#e6a700", "#9467bd", "#17becf", "#8c564b", "#e377c2", "#7f7f7f")
BLUE, RED = TEAM_COLOURS[Team.BLUE], TEAM_COLOURS[Team.RED]
ENEMY_SPARES = ("#222222", "#8c564b", "#17becf")  # the enemy team's colour if red is taken


def _close(a: str, b: str) -> bool:
    from matplotlib.colors import to_rgb

    return sum((x - y) ** 2 for x, y in zip(to_rgb(a), to_rgb(b), strict=True)) < 0.12


def run_colours(runs: list[Trajectory]) -> tuple[list[str], str]:
    """Each run's colour (its own, else the palette's next unused) and the enemy team's: red,
    unless a path is drawn in a red, then a spare no path uses."""
    chosen = [r.colour for r in runs if r.colour]
    free = iter([c for c in PALETTE if not any(_close(c, k) for k in chosen)] or PALETTE)
    colours = [r.colour or next(free, PALETTE[i % len(PALETTE)]) for i, r in enumerate(runs)]
    enemy = RED
    if any(_close(c, RED) for c in colours):
        enemy = next(
            (e for e in ENEMY_SPARES if not any(_close(c, e) for c in colours)), ENEMY_SPARES[0]
        )
    return colours, enemy


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, out: Path) -> None:
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=130, bbox_inches="tight")
    atomic.write_bytes(out, buffer.getvalue())


def plot_trajectories(arena: Arena, runs: list[Trajectory], red_spec: str, out: Path) -> None:
    """The PNG of each blue policy's trajectory from one spawn against `red_spec`."""
    plt = _figure()
    w, h = arena.width, arena.height
    fig, ax = plt.subplots(figsize=(max(6.0, w * 0.32), max(4.5, h * 0.32 + 1.6)))
    _draw_map(ax, arena)
    handles, titles = [], []
    colours, enemy = run_colours(runs)
    for i, run in enumerate(runs):
        # a small offset per policy keeps trajectories that share cells side by side
        shift = 0.14 * (i - (len(runs) - 1) / 2)
        handles.append(_draw_run(ax, arena, run, shift, colours[i], enemy))
        titles.append(f"{run.spec}: {run.outcome} after {run.steps} steps")
    _draw_spawn(ax, runs[0].positions[0] + 0.5, enemy)
    ax.legend(
        handles=handles + _legend(enemy, red_spec),
        loc="upper center",
        bbox_to_anchor=(0.5, -0.06),
        ncol=4,
        fontsize=7,
        frameon=False,
    )
    ax.set_title(f"{arena.spec.name}: paths against {red_spec}\n" + "\n".join(titles), fontsize=9)
    save_figure(fig, out)
    plt.close(fig)


def _draw_map(ax, arena: Arena) -> None:
    """The grid and the walls, row 0 at the top as in the map file."""
    from matplotlib.patches import Rectangle

    w, h = arena.width, arena.height
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_xticks(range(0, w + 1, 2))
    ax.set_yticks(range(0, h + 1, 2))
    ax.set_xticks(range(w + 1), minor=True)
    ax.set_yticks(range(h + 1), minor=True)
    ax.grid(which="minor", color="#e5e5e5", linewidth=0.5)
    ax.tick_params(labelsize=7)
    ax.set_axisbelow(True)
    ys, xs = np.nonzero(arena.spec.walls)
    for x, y in zip(xs.tolist(), ys.tolist(), strict=True):
        ax.add_patch(Rectangle((x, y), 1, 1, facecolor="#8c8c8c", edgecolor="#6b6b6b", lw=0.5))


def _draw_run(ax, arena: Arena, run: Trajectory, shift: float, colour: str, enemy: str):
    """One policy's trajectory and its end; returns its legend entry."""
    from matplotlib.lines import Line2D

    pos = run.positions + 0.5
    for robot, style in zip(Team.BLUE.members, ("-", "--"), strict=True):
        ax.plot(
            pos[:, robot, 0] + shift,
            pos[:, robot, 1] + shift,
            style,
            color=colour,
            lw=2.2,
            alpha=0.9,
            solid_capstyle="round",
            zorder=3,
        )
    for robot in Team.RED.members:  # enemies that move leave a thin trail
        if (run.positions[:, robot] != run.positions[0, robot]).any():
            ax.plot(
                pos[:, robot, 0], pos[:, robot, 1], ":", color=enemy, lw=1.2, alpha=0.7, zorder=2
            )
    final = pos[-1]
    ax.scatter(
        final[Team.BLUE.robots, 0],
        final[Team.BLUE.robots, 1],
        s=70,
        facecolors="white",
        edgecolors=colour,
        linewidths=2,
        zorder=5,
        marker="o",
    )
    reds = final[Team.RED.robots]
    ax.scatter(reds[:, 0], reds[:, 1], s=40, color=enemy, alpha=0.5, zorder=4, marker="x")
    if not run.combat:  # a combat match went on after its 2 vs 1: its end marks no stag hunt
        _draw_end(ax, arena, run, final, colour, enemy)
    share = f"{100 * run.exposure.share:.0f}% of robot-steps in the hare's range"
    return Line2D([], [], color=colour, lw=2.2, label=f"{run.spec} ({share})")


def _draw_end(
    ax, arena: Arena, run: Trajectory, final: np.ndarray, colour: str, enemy: str
) -> None:
    """The stag's and the hare's attack ranges at the end, and a star on each 2 vs 1."""
    from matplotlib.patches import Circle

    stag = _stag(arena, run)
    if stag is not None:
        for robot, ec, ls, lw, alpha in (
            (stag, colour, (0, (4, 3)), 1.2, 0.8),
            (_ally(stag), enemy, (0, (1, 2)), 1.0, 0.6),  # the hare
        ):
            centre, radius = tuple(final[robot]), arena.spec.attack_range
            ax.add_patch(
                Circle(centre, radius, fill=False, ec=ec, ls=ls, lw=lw, alpha=alpha, zorder=2)
            )
    if run.outcome in ("blue", "draw"):
        target = _two_vs_one_target(arena, run, Team.BLUE)
        for robot in Team.BLUE.members:
            ax.plot(
                [final[robot, 0], final[target, 0]],
                [final[robot, 1], final[target, 1]],
                color=colour,
                lw=1,
                alpha=0.6,
                zorder=3,
            )
        ax.scatter(
            [final[target, 0]],
            [final[target, 1]],
            s=380,
            marker="*",
            color=colour,
            edgecolors="black",
            linewidths=0.8,
            zorder=6,
        )
    if run.outcome in ("red", "draw"):
        target = _two_vs_one_target(arena, run, Team.RED)
        ax.scatter(
            [final[target, 0]],
            [final[target, 1]],
            s=380,
            marker="*",
            color=enemy,
            edgecolors=colour,
            linewidths=1.5,
            zorder=6,
        )


def _draw_spawn(ax, spawn: np.ndarray, enemy: str) -> None:
    """Spawn markers: robot 1 a square, robot 2 a triangle."""
    for robot, team in enumerate(ROBOT_TEAMS):
        ax.scatter(
            [spawn[robot, 0]],
            [spawn[robot, 1]],
            marker="s" if robot == team.members[0] else "^",
            s=120,
            color=BLUE if team is Team.BLUE else enemy,
            edgecolors="black",
            linewidths=0.8,
            zorder=7,
        )


def _legend(enemy: str, red_spec: str) -> list:
    """The legend entries after the policies' own: what each mark means."""
    from matplotlib.lines import Line2D

    return [
        Line2D([], [], marker="s", ls="", color="grey", mec="black", label="robot 1 (spawn)"),
        Line2D([], [], marker="^", ls="", color="grey", mec="black", label="robot 2 (spawn)"),
        Line2D([], [], color="grey", ls="-", label="robot 1 path"),
        Line2D([], [], color="grey", ls="--", label="robot 2 path"),
        Line2D([], [], marker="o", ls="", mfc="white", mec="grey", label="blue at the end"),
        Line2D([], [], marker="x", ls=":", color=enemy, label="red's paths and ends"),
        Line2D([], [], marker="*", ls="", color="grey", ms=12, label="blue's 2 vs 1 on it"),
        Line2D([], [], marker="*", ls="", color=enemy, ms=12, label="red's 2 vs 1 on it"),
        Line2D([], [], color="grey", ls=(0, (4, 3)), label="stag's attack range"),
        Line2D([], [], color=enemy, ls=(0, (1, 2)), label="hare's attack range"),
        Line2D([], [], marker="s", ls="", color=BLUE, label="blue team"),
        Line2D([], [], marker="s", ls="", color=enemy, label=f"red team ({red_spec})"),
    ]


def _two_vs_one_target(arena: Arena, run: Trajectory, team: Team) -> int:
    """The robot (index 0-3) that `team` has 2 vs 1 on at the end (its first enemy if none)."""
    on = caught(arena.attack, arena.ids(run.positions[-1:]))[0]
    theirs = team.other.members
    return next((enemy for enemy in theirs if on[enemy]), theirs[0])


def _ally(robot: int) -> int:
    first, second = ROBOT_TEAMS[robot].members
    return second if robot == first else first


def _stag(arena: Arena, run: Trajectory) -> int | None:
    """The enemy blue hunted: the 2 vs 1 target, else the reach rule's stag at the end."""
    from arena_cli.world.goals import choose_stag

    if run.outcome in ("blue", "draw"):
        return _two_vs_one_target(arena, run, Team.BLUE)
    ids = arena.ids(run.positions[-1])
    own, enemies = ids[None, Team.BLUE.robots], ids[None, Team.RED.robots]
    return Team.RED.members[int(choose_stag(arena, own, enemies)[0])]


def read_log(path: Path) -> dict[str, np.ndarray]:
    """A training CSV log as columns of floats (empty and nan cells are NaN); UsageError if it
    is not one (not a regular text file, a short or long row, a non-number, too large, steps
    that are no step count). Values no axis can span are left out, with one warning."""
    import csv
    import io

    from arena_cli.base.errors import UsageError

    def refuse(why: str) -> UsageError:
        return UsageError(f"training log {path}: {why}")

    raw = _read_regular(path, limits.MAX_LOG_BYTES, refuse)
    try:
        rows = list(csv.reader(io.StringIO(raw.decode("utf-8"))))
    except (UnicodeDecodeError, csv.Error):
        raise refuse("not a text CSV, so not a log that arena train wrote") from None
    need = ("steps", "mean_episode_reward", "mean_loss", "mean_td_error")
    ppo = ("steps", "mean_episode_reward", "policy_loss", "value_loss", "entropy")
    if len(rows) < 2 or not any(all(k in rows[0] for k in keys) for keys in (need, ppo)):
        raise refuse(
            f"not a log that arena train wrote (it needs the columns {', '.join(need)}, or "
            f"PPO's {', '.join(ppo[2:])}, and at least one row)"
        )
    header = rows[0]
    columns: dict[str, list[float]] = {k: [] for k in header}
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise refuse(f"row {line} has {len(row)} cells, the header {len(header)}")
        for key, cell in zip(header, row, strict=True):
            try:
                columns[key].append(float(cell) if cell != "" else np.nan)
            except ValueError:
                raise refuse(f"row {line}, column {key} holds a non-number") from None
    data = {k: np.array(v) for k, v in columns.items()}
    _check_steps(data["steps"], refuse)
    _leave_out_unplottable(data, path)
    return data


def _read_regular(path: Path, limit: int, refuse) -> bytes:  # refuse(why)
    """The file's bytes, at most `limit`: a FIFO, a device or a folder is refused before it is
    opened (reading a FIFO waits for a writer forever; /dev/zero never ends)."""
    import os
    import stat

    not_regular = "not a regular file (a FIFO, a device or a folder); give a CSV log"
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            raise refuse(not_regular)
        # O_NONBLOCK: should a FIFO replace the file after the check, opening it does not wait
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with open(fd, "rb") as handle:
            if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
                raise refuse(not_regular)
            raw = handle.read(limit + 1)
    except OSError as exc:
        raise refuse(exc.strerror or "cannot be read") from None
    if len(raw) > limit:
        raise refuse(f"over the {limit:,}-byte limit, too large for a log that arena train wrote")
    return raw


def _check_steps(steps: np.ndarray, refuse) -> None:  # refuse(why)
    """The x axis: every row's step count, as arena train counts them."""
    bad = ~((steps >= 0) & (steps <= limits.MAX_TRAIN_STEPS))  # NaN is bad too
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise refuse(
            f"row {row + 2}, column steps holds {steps[row]:g}, not a step count of arena "
            f"train (0 to {limits.MAX_TRAIN_STEPS:,})"
        )


def _leave_out_unplottable(data: dict[str, np.ndarray], path: Path) -> None:
    """Infinite values and values past MAX_LOG_VALUE become gaps, with one warning: an axis
    that spans them overflows (matplotlib raises on -1e308 to 1e308)."""
    import warnings

    from arena_cli.base.errors import ArenaWarning

    first, count = None, 0
    for key, values in data.items():
        if key == "steps":
            continue
        with np.errstate(invalid="ignore"):
            bad = np.isinf(values) | (np.abs(values) > limits.MAX_LOG_VALUE)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            if first is None or row < first[0]:
                first = (row, key, values[row])
            count += int(bad.sum())
            values[bad] = np.nan
    if first is not None:
        row, key, value = first
        warnings.warn(
            f"training log {path}: {count:,} values beyond +-{limits.MAX_LOG_VALUE:g} or "
            f"infinite are left out of the plot (the first: row {row + 2}, column {key}, "
            f"{value:g})",
            ArenaWarning,
            stacklevel=2,
        )


DQN_PANELS = (
    ("mean_episode_reward", "mean episode reward (per robot)"),
    ("mean_loss", "loss (Huber, importance-weighted)"),
    ("mean_td_error", "mean |TD error|"),
    ("eval_2v1_rate", "greedy 2 vs 1 rate on fixed seeds"),
)
# PPO's: a prefix names one curve per opponent of the pool (`eval:stop`, `points:astar`, ...)
PPO_PANELS = (
    ("mean_episode_reward", "mean episode return (win 1, loss -1, with the shaping)"),
    ("eval:", "points on held-out maps, each opponent"),
    ("points:", "points in training, each opponent"),
    ("entropy", "entropy of the team's move (nats)"),
)


def plot_training(logs: list[Path], out: Path) -> None:
    """DQN logs: the paper's three curves (mean episode reward, loss, TD error) and the 2 vs 1
    rate; PPO logs: the return, the points against each opponent (held out and in training)
    and the entropy. UsageError for a mix of the two."""
    from arena_cli.base.errors import UsageError

    data = [(Path(p), read_log(Path(p))) for p in logs]
    kinds = {"policy_loss" in cols for _, cols in data}
    if len(kinds) > 1:
        raise UsageError("plot-training draws DQN logs or PPO logs, not both in one figure")
    ppo = kinds == {True}
    plt = _figure()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    labels = _labels([p for p, _ in data])
    # every opponent once, in the order the logs name them, for one colour each
    opponents = list(
        dict.fromkeys(k.split(":", 1)[1] for _, cols in data for k in cols if ":" in k)
    )
    for ax, (key, title) in zip(axes.flat, PPO_PANELS if ppo else DQN_PANELS, strict=True):
        for i, (_, cols) in enumerate(data):
            keys = [k for k in cols if k.startswith(key)] if key.endswith(":") else [key]
            for name in (k for k in keys if k in cols):
                steps, values = cols["steps"], cols[name]
                kept = ~np.isnan(values)  # evaluations are in some rows only
                curve = f"{labels[i]} {name[len(key) :]}" if key.endswith(":") else labels[i]
                ax.plot(
                    steps[kept],
                    values[kept],
                    marker="o",
                    ms=2.5,
                    lw=1.6,
                    # per opponent: its colour by name, its log by the line's style
                    color=PALETTE[
                        (opponents.index(name[len(key) :]) if key.endswith(":") else i)
                        % len(PALETTE)
                    ],
                    linestyle=("-", "--", ":", "-.")[i % 4] if key.endswith(":") else "-",
                    label=curve,
                )
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=8)
        if key.endswith(":") or key == "eval_2v1_rate":
            ax.set_ylim(-0.02, 1.02)
            if ax.get_legend_handles_labels()[0]:  # a log may hold no evaluations yet
                ax.legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("environment steps", fontsize=9)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("arena train: training curves", fontsize=11)
    fig.tight_layout()
    save_figure(fig, out)
    plt.close(fig)


def _labels(paths: list[Path]) -> list[str]:
    """Each log's name, with its folder when two logs share a name."""
    names = [p.stem for p in paths]
    if len(set(names)) < len(names):
        names = [f"{p.parent.name}/{p.stem}" for p in paths]
    return names

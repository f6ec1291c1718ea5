"""`arena train` and `arena plot-training`: options built from `TrainConfig`'s fields."""

from __future__ import annotations

import inspect
from dataclasses import MISSING, fields
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Any

import typer

from arena_cli.dqn.config import PRESETS, TrainConfig
from arena_cli.errors import UsageError


def _field_parameters() -> list[inspect.Parameter]:
    params = []
    for f in fields(TrainConfig):
        default = f.default if f.default is not MISSING else None
        flag = f"--{f.name.replace('_', '-')}"
        decls = [f"{flag}/--no-{f.name.replace('_', '-')}"] if f.type in (bool, "bool") else [flag]
        kind = {"int": int, "float": float, "bool": bool, "str": str}.get(str(f.type), f.type)
        text = f.metadata["help"]
        if "[default" not in text:
            text = f"{text} [default: {default}]"
        option = typer.Option(*decls, help=text, show_default=False)
        params.append(inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=None,
                                        annotation=Annotated[kind | None, option]))  # fmt: skip
    return params


def default_out(cfg: TrainConfig) -> Path:
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    name = Path(cfg.map).stem
    return Path("results") / "train" / f"{name}__{cfg.model}__{cfg.seed}__{stamp}" / "model.pt"


def train_command(
    *,
    preset: str = "fast",
    out: Path | None = None,
    resume: Path | None = None,
    log: Path | None = None,
    quiet: bool = False,
    **overrides: Any,
) -> None:
    """Train a DQN (the paper's Model 1, 2 or 3) and save a checkpoint with its CSV log."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from arena_cli.dqn.config import with_preset

    if preset not in PRESETS:
        raise UsageError(f"--preset must be one of {', '.join(PRESETS)}, got {preset!r}")
    given = {k: v for k, v in overrides.items() if v is not None}
    cfg = with_preset(preset, given)
    cfg.check()
    out = out or default_out(cfg)
    if out.suffix != ".pt":
        raise UsageError(f"--out {out}: a checkpoint file is named something.pt")
    if resume is not None and not resume.is_file():
        raise UsageError(f"--resume {resume}: no such checkpoint")
    log = log or out.with_suffix(".csv")
    from arena_cli.dqn.trainer import Trainer, TrainingInterrupted, train_to_end

    trainer = Trainer(cfg, log, resume)  # checks the map and the opponent before the bar

    err = Console(stderr=True)
    columns = (
        TextColumn("[bold]{task.description}"), BarColumn(),
        TextColumn("{task.completed:,.0f}/{task.total:,.0f} steps"),
        TextColumn("{task.fields[rate]:>7,.0f}/s"), TextColumn("reward {task.fields[reward]}"),
        TextColumn("eps {task.fields[eps]:.2f}"), TextColumn("2v1 {task.fields[eval]}"),
        TimeRemainingColumn(),
    )  # fmt: skip
    with Progress(*columns, console=err, disable=quiet, transient=True) as bar:
        task = bar.add_task(f"{cfg.model} {cfg.resolved_reward()}", total=cfg.steps, rate=0,
                            reward="-", eps=cfg.eps_start, eval="-")  # fmt: skip

        def progress(p: Any) -> None:
            elapsed = bar.tasks[task].elapsed or 0.0
            reward = "-" if p.mean_reward != p.mean_reward else f"{p.mean_reward:.2f}"
            bar.update(task, completed=p.steps, rate=p.steps / elapsed if elapsed else 0,
                       reward=reward, eps=p.epsilon,
                       eval="-" if p.eval_rate is None else f"{p.eval_rate:.0%}")  # fmt: skip

        try:
            meta = train_to_end(trainer, out, progress)
        except TrainingInterrupted as stop:
            typer.echo(f"error: interrupted after {stop.steps:,} steps; saved {stop.out}; "
                       f"continue with arena train --resume {stop.out} (and the same options)",
                       err=True)  # fmt: skip
            raise typer.Exit(130) from None
    typer.echo(
        f"{cfg.model} ({meta['reward']}) on {meta['map_name']}: {meta['steps_trained']:,} steps "
        f"in {meta['wall_time_s']:.1f} s ({meta['env_steps_per_s']:,.0f} env steps/s, "
        f"{meta['updates'] / meta['wall_time_s']:,.0f} updates/s); greedy 2 vs 1 rate "
        f"{meta['eval_2v1_rate']:.1%} against {cfg.opponent}"
    )
    typer.echo(f"wrote {out} and {log}")


train_command.__signature__ = inspect.Signature(  # type: ignore[attr-defined]
    [
        inspect.Parameter("preset", inspect.Parameter.KEYWORD_ONLY, default="fast",
                          annotation=Annotated[str, typer.Option(
                              help="paper: the paper's settings; fast: tuned on 2 cores.")]),
        inspect.Parameter("out", inspect.Parameter.KEYWORD_ONLY, default=None,
                          annotation=Annotated[Path | None, typer.Option(
                              help="Checkpoint to write [default: results/train/"
                                   "MAP__MODEL__SEED__TIME/model.pt].")]),
        inspect.Parameter("resume", inspect.Parameter.KEYWORD_ONLY, default=None,
                          annotation=Annotated[Path | None, typer.Option(
                              help="Continue training this checkpoint (weights and optimizer; "
                                   "the replay buffer starts empty).")]),
        inspect.Parameter("log", inspect.Parameter.KEYWORD_ONLY, default=None,
                          annotation=Annotated[Path | None, typer.Option(
                              help="CSV log [default: the checkpoint's name with .csv].")]),
        inspect.Parameter("quiet", inspect.Parameter.KEYWORD_ONLY, default=False,
                          annotation=Annotated[bool, typer.Option(
                              "--quiet", help="No progress bar.")]),
        *_field_parameters(),
    ]
)  # fmt: skip


def plot_training_command(
    logs: Annotated[list[Path], typer.Argument(help="Training CSV logs to overlay.",
                                               metavar="LOG.csv...")],
    out: Annotated[Path, typer.Option("--out", help="The PNG to write.")] = Path("curves.png"),
) -> None:  # fmt: skip
    """Plot training curves: mean episode reward, loss and TD error (and the 2 vs 1 rate)."""
    from arena_cli.plots import plot_training

    plot_training(logs, out)
    typer.echo(f"wrote {out}")

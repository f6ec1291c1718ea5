"""`arena train` and `arena plot-training`.

Every hyperparameter is an option whose default, help and limits come from its TrainConfig
field; only the options a user typed override the preset (typer's parameter source says).
"""

from dataclasses import fields
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Any

import typer

from arena_cli.base.codes import Observability
from arena_cli.cli.commands.options import (
    OverwriteOption,
    PolicyTimeoutOption,
    default,
    given_on_command_line,
)
from arena_cli.jobs.settings import Execution
from arena_cli.learn.dqn import Model, Payoff, Reward
from arena_cli.learn.dqn.config import Preset, TrainConfig


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import handled

    app.command("train")(handled(train_command))
    app.command("plot-training")(handled(plot_training_command))


def _opt(name: str, *decls: str) -> Any:
    meta = next(f.metadata for f in fields(TrainConfig) if f.name == name)
    limits = {k: meta[k] for k in ("min", "max") if meta[k] is not None}
    return typer.Option(*decls, help=meta["help"], **limits)


def _d(name: str) -> Any:
    return default(TrainConfig, name)


def train_command(
    ctx: typer.Context,
    preset: Annotated[
        Preset, typer.Option(help="paper: the paper's settings; fast: tuned on 2 cores.")
    ] = Preset.FAST,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Checkpoint to write [default: results/train/MAP__MODEL__SEED__TIME/model.pt]."
        ),
    ] = None,
    resume: Annotated[
        Path | None,
        typer.Option(
            help="Continue training this checkpoint (weights and optimizer; the replay "
            "buffer starts empty)."
        ),
    ] = None,
    log: Annotated[
        Path | None, typer.Option(help="CSV log [default: the checkpoint's name with .csv].")
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
    overwrite: OverwriteOption = False,
    policy_timeout: PolicyTimeoutOption = default(Execution, "policy_timeout"),
    model: Annotated[Model, _opt("model")] = _d("model"),
    reward: Annotated[Reward | None, _opt("reward")] = _d("reward"),
    payoff: Annotated[Payoff, _opt("payoff")] = _d("payoff"),
    map: Annotated[str, _opt("map")] = _d("map"),  # the option's name
    opponent: Annotated[str, _opt("opponent")] = _d("opponent"),
    observability: Annotated[Observability, _opt("observability")] = _d("observability"),
    lidar: Annotated[str, _opt("lidar")] = _d("lidar"),
    observation: Annotated[str, _opt("observation")] = _d("observation"),
    steps: Annotated[int, _opt("steps")] = _d("steps"),
    seed: Annotated[int, _opt("seed")] = _d("seed"),
    envs: Annotated[int, _opt("envs")] = _d("envs"),
    max_steps: Annotated[int, _opt("max_steps")] = _d("max_steps"),
    gamma: Annotated[float, _opt("gamma")] = _d("gamma"),
    lr: Annotated[float, _opt("lr")] = _d("lr"),
    batch_size: Annotated[int, _opt("batch_size")] = _d("batch_size"),
    train_every: Annotated[int, _opt("train_every")] = _d("train_every"),
    learning_starts: Annotated[int, _opt("learning_starts")] = _d("learning_starts"),
    buffer_size: Annotated[int, _opt("buffer_size")] = _d("buffer_size"),
    target_update: Annotated[int, _opt("target_update")] = _d("target_update"),
    alpha: Annotated[float, _opt("alpha")] = _d("alpha"),
    beta_start: Annotated[float, _opt("beta_start")] = _d("beta_start"),
    eps_start: Annotated[float, _opt("eps_start")] = _d("eps_start"),
    eps_end: Annotated[float, _opt("eps_end")] = _d("eps_end"),
    eps_fraction: Annotated[float, _opt("eps_fraction")] = _d("eps_fraction"),
    hidden: Annotated[str, _opt("hidden")] = _d("hidden"),
    double: Annotated[bool, _opt("double", "--double/--no-double")] = _d("double"),
    dueling: Annotated[bool, _opt("dueling", "--dueling/--no-dueling")] = _d("dueling"),
    grad_clip: Annotated[float, _opt("grad_clip")] = _d("grad_clip"),
    threads: Annotated[int, _opt("threads")] = _d("threads"),
    log_every: Annotated[int, _opt("log_every")] = _d("log_every"),
    eval_matches: Annotated[int, _opt("eval_matches")] = _d("eval_matches"),
) -> None:
    """Train a DQN (the paper's Model 1, 2 or 3) and save a checkpoint with its CSV log."""
    from arena_cli.base.console import say, tell
    from arena_cli.base.errors import UsageError
    from arena_cli.cli.outputs import check_outputs, map_files, spec_files
    from arena_cli.learn.dqn.config import with_preset
    from arena_cli.learn.dqn.log import is_training_log

    values = dict(locals())
    names = [f.name for f in fields(TrainConfig)]
    given = {n: values[n] for n in names if given_on_command_line(ctx, [n])}
    cfg = with_preset(preset, given)
    cfg.check()
    out = out or default_checkpoint(cfg)
    if out.suffix != ".pt":
        raise UsageError(f"--out {out}: a checkpoint file is named something.pt")
    if resume is not None and not resume.is_file():
        raise UsageError(f"--resume {resume}: no such checkpoint")
    log = log or out.with_suffix(".csv")
    own = []  # a resumed training goes on in its checkpoint, and in its log if that is one
    if resume is not None:
        own.append(("--out", resume))
        if is_training_log(log):
            own.append(("--log", log))
    check_outputs(
        [("--out", out), ("--log", log)],
        [*map_files([cfg.map]), *spec_files([cfg.opponent]), *([resume] if resume else [])],
        overwrite=overwrite,
        own=own,
    )
    from arena_cli.learn.dqn.trainer import Trainer, TrainingInterrupted, train_to_end

    trainer = Trainer(cfg, log, resume, policy_timeout)  # checks map and opponent first
    with _training_bar(cfg, quiet) as progress:
        try:
            meta = train_to_end(trainer, out, progress)
        except TrainingInterrupted as stop:
            tell(
                f"error: interrupted after {stop.steps:,} steps; saved {stop.out}; continue "
                f"with arena train --resume {stop.out} (and the same options)"
            )
            raise typer.Exit(130) from None
    say(
        f"{cfg.model} ({meta['reward']}) on {meta['map_name']}: {meta['steps_trained']:,} steps "
        f"in {meta['wall_time_s']:.1f} s ({meta['env_steps_per_s']:,.0f} env steps/s, "
        f"{meta['updates'] / max(meta['wall_time_s'], 1e-9):,.0f} updates/s); greedy 2 vs 1 "
        f"rate {meta['eval_2v1_rate']:.1%} against {cfg.opponent}"
    )
    say(f"wrote {out} and {log}")


def default_checkpoint(cfg: TrainConfig) -> Path:
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    name = Path(cfg.map).stem
    return Path("results") / "train" / f"{name}__{cfg.model}__{cfg.seed}__{stamp}" / "model.pt"


class _training_bar:  # used as a context manager, like open()
    """The training progress bar: steps, steps/s, mean episode reward, epsilon, 2 vs 1 rate."""

    def __init__(self, cfg: TrainConfig, quiet: bool) -> None:
        self.cfg, self.quiet = cfg, quiet

    def __enter__(self) -> Any:
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        from arena_cli.base.console import streams
        from arena_cli.cli.commands.progress import PlainLines, stderr_is_terminal

        self.plain = None
        if not self.quiet and not stderr_is_terminal():  # a log: plain lines, never silent
            self.plain = PlainLines(f"{self.cfg.model} {self.cfg.resolved_reward()}", "steps")
            return self.update

        columns = (
            TextColumn("{task.description}", markup=False, style="bold"),
            BarColumn(),
            TextColumn("{task.completed:,.0f}/{task.total:,.0f} steps"),
            TextColumn("{task.fields[rate]:>7,.0f}/s"),
            TextColumn("reward {task.fields[reward]}"),
            TextColumn("eps {task.fields[eps]:.2f}"),
            TextColumn("2v1 {task.fields[eval]}"),
            TimeRemainingColumn(),
        )
        self.bar = Progress(*columns, console=streams.err, disable=self.quiet, transient=True)
        self.bar.__enter__()
        cfg = self.cfg
        self.task = self.bar.add_task(
            f"{cfg.model} {cfg.resolved_reward()}",
            total=cfg.steps,
            rate=0,
            reward="-",
            eps=cfg.eps_start,
            eval="-",
        )
        return self.update

    def update(self, p: Any) -> None:
        reward = "-" if p.mean_reward != p.mean_reward else f"{p.mean_reward:.2f}"
        if self.plain is not None:
            rate = "-" if p.eval_rate is None else f"{p.eval_rate:.0%}"
            extra = f"reward {reward}, eps {p.epsilon:.2f}, 2v1 {rate}"
            self.plain.update(p.steps, self.cfg.steps, extra)
            return
        elapsed = self.bar.tasks[self.task].elapsed or 0.0
        self.bar.update(
            self.task,
            completed=p.steps,
            rate=p.steps / elapsed if elapsed else 0,
            reward=reward,
            eps=p.epsilon,
            eval="-" if p.eval_rate is None else f"{p.eval_rate:.0%}",
        )

    def __exit__(self, *exc: object) -> None:
        if self.plain is None:
            self.bar.__exit__(*exc)  # type: ignore[arg-type]


def plot_training_command(
    logs: Annotated[
        list[Path], typer.Argument(help="Training CSV logs to overlay.", metavar="LOG.csv...")
    ],
    out: Annotated[Path, typer.Option("--out", help="The PNG to write.")] = Path("curves.png"),
    overwrite: OverwriteOption = False,
) -> None:
    """Plot training curves: mean episode reward, loss and TD error (and the 2 vs 1 rate)."""
    from arena_cli.base.console import say
    from arena_cli.cli.outputs import check_outputs
    from arena_cli.output.plots import plot_training

    check_outputs([("--out", out)], logs, overwrite=overwrite)
    plot_training(logs, out)
    say(f"wrote {out}")

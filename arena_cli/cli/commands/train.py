"""`arena train` and `arena plot-training`.

Every hyperparameter is an option whose default, help and limits come from its TrainConfig
(DQN) or PPOConfig (PPO) field; a field both have is one option, shown with DQN's default
and PPO's in its help. Only the options a user typed override the defaults (and the DQN
preset): typer's parameter source says which.
"""

from dataclasses import fields
from datetime import UTC, datetime
from enum import StrEnum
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
from arena_cli.learn.ppo.config import Actor, PPOConfig, SelfPlay


def register(app: typer.Typer) -> None:
    from arena_cli.cli.commands.common import handled

    app.command("train")(handled(train_command))
    app.command("plot-training")(handled(plot_training_command))


_DQN = {f.name: f for f in fields(TrainConfig)}
_PPO = {f.name: f for f in fields(PPOConfig)}


def _opt(name: str, *decls: str) -> Any:
    """The option of a field: DQN's help and limits where DQN has it (with PPO's default
    where PPO's differs), else PPO's."""
    own = _DQN.get(name) or _PPO[name]
    meta = own.metadata
    help_text = meta["help"] if name in _DQN else f"(ppo) {meta['help']}"
    if name in _DQN and name in _PPO:
        theirs = _PPO[name].default
        if theirs != _DQN[name].default:
            help_text += f" [ppo: {getattr(theirs, 'value', theirs)}]"
    elif name in _DQN:
        help_text = f"(dqn) {help_text}"
    limits = {k: meta[k] for k in ("min", "max") if meta[k] is not None}
    if name in _PPO and name in _DQN:  # one option, either algorithm's limits
        other = _PPO[name].metadata
        if other["min"] is not None and "min" in limits:
            limits["min"] = min(limits["min"], other["min"])
            limits["max"] = max(limits["max"], other["max"])
    return typer.Option(*decls, help=help_text, **limits)


def _d(name: str) -> Any:
    return default(TrainConfig if name in _DQN else PPOConfig, name)


class Algo(StrEnum):
    DQN = "dqn"
    PPO = "ppo"


def train_command(
    ctx: typer.Context,
    algo: Annotated[
        Algo, typer.Option(help="dqn (the paper's Models 1-3) or ppo (an actor-critic).")
    ] = Algo.DQN,
    tensorboard: Annotated[
        bool,
        typer.Option(
            "--tensorboard/--no-tensorboard",
            help="(ppo) TensorBoard logs beside the checkpoint, in MODEL-tb/.",
        ),
    ] = True,
    preset: Annotated[
        Preset, typer.Option(help="paper: the paper's settings; fast: tuned on 2 cores.")
    ] = Preset.FAST,
    out: Annotated[
        Path | None,
        typer.Option(
            help="Checkpoint to write [default: results/train/MAP__MODEL__SEED__TIME/model.pt; "
            "ppo: results/train/ppo__SEED__TIME/model.pt]."
        ),
    ] = None,
    resume: Annotated[
        Path | None,
        typer.Option(
            help="Continue training this checkpoint (weights and optimizer; DQN's replay "
            "buffer starts empty, PPO's pool and generators go on)."
        ),
    ] = None,
    init: Annotated[
        Path | None,
        typer.Option(
            help="(ppo) Start from this PPO checkpoint's weights (the same inputs and "
            "network), as a new training: its own pool, steps, optimizer and seed."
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
    rules: Annotated[str, _opt("rules")] = _d("rules"),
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
    opponents: Annotated[str, _opt("opponents")] = _d("opponents"),
    self_play: Annotated[SelfPlay, _opt("self_play")] = _d("self_play"),
    actor: Annotated[Actor, _opt("actor")] = _d("actor"),
    shaping: Annotated[float, _opt("shaping")] = _d("shaping"),
    frames: Annotated[int, _opt("frames")] = _d("frames"),
    still: Annotated[bool, _opt("still", "--still/--no-still")] = _d("still"),
    clock: Annotated[bool, _opt("clock", "--clock/--no-clock")] = _d("clock"),
    unmoved: Annotated[bool, _opt("unmoved", "--unmoved/--no-unmoved")] = _d("unmoved"),
    snapshot_every: Annotated[int, _opt("snapshot_every")] = _d("snapshot_every"),
    groups: Annotated[int, _opt("groups")] = _d("groups"),
    rollout: Annotated[int, _opt("rollout")] = _d("rollout"),
    switch_every: Annotated[int, _opt("switch_every")] = _d("switch_every"),
    gae_lambda: Annotated[float, _opt("gae_lambda")] = _d("gae_lambda"),
    epochs: Annotated[int, _opt("epochs")] = _d("epochs"),
    minibatches: Annotated[int, _opt("minibatches")] = _d("minibatches"),
    clip: Annotated[float, _opt("clip")] = _d("clip"),
    ent_coef: Annotated[float, _opt("ent_coef")] = _d("ent_coef"),
    vf_coef: Annotated[float, _opt("vf_coef")] = _d("vf_coef"),
    max_grad_norm: Annotated[float, _opt("max_grad_norm")] = _d("max_grad_norm"),
    eval_every: Annotated[int, _opt("eval_every")] = _d("eval_every"),
    eval_maps: Annotated[str, _opt("eval_maps")] = _d("eval_maps"),
) -> None:
    """Train a DQN (the paper's Model 1, 2 or 3) or, with --algo ppo, a PPO actor-critic on
    a suite of maps against a pool of opponents; save a checkpoint with its CSV log."""
    from arena_cli.base.console import say, tell
    from arena_cli.base.errors import UsageError
    from arena_cli.cli.outputs import check_outputs, map_files, spec_files
    from arena_cli.learn.dqn.config import with_preset
    from arena_cli.learn.dqn.log import is_training_log

    values = dict(locals())
    if algo is Algo.PPO:
        _train_ppo(ctx, values)
        return
    wrong = given_on_command_line(ctx, [n for n in _PPO if n not in _DQN] + ["tensorboard", "init"])
    if wrong:
        raise UsageError(f"{wrong[0]} is a PPO option: give it with --algo ppo")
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
    with _training_bar(cfg, quiet, cfg.model, cfg.resolved_reward(), "eps") as progress:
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


def _train_ppo(ctx: typer.Context, values: dict[str, Any]) -> None:
    """`arena train --algo ppo`: the options PPO has, checked, then the training."""
    from arena_cli.base.console import say, tell
    from arena_cli.base.errors import UsageError
    from arena_cli.cli.outputs import check_outputs, map_files, spec_files
    from arena_cli.learn.dqn.log import is_training_log
    from arena_cli.learn.ppo.pool import SELF, Pool, parse_pool
    from arena_cli.learn.ppo.trainer import log_columns

    wrong = given_on_command_line(ctx, [n for n in _DQN if n not in _PPO] + ["preset"])
    if wrong:
        raise UsageError(f"{wrong[0]} is a DQN option: --algo ppo does not take it")
    given = {n: values[n] for n in _PPO if given_on_command_line(ctx, [n])}
    if "reward" in given and given["reward"] is None:
        given.pop("reward")
    cfg = PPOConfig(**given)
    cfg.check()
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    out = values["out"] or Path("results") / "train" / f"ppo__{cfg.seed}__{stamp}" / "model.pt"
    if out.suffix != ".pt":
        raise UsageError(f"--out {out}: a checkpoint file is named something.pt")
    resume, init = values["resume"], values["init"]
    if resume is not None and not resume.is_file():
        raise UsageError(f"--resume {resume}: no such checkpoint")
    if init is not None and resume is not None:
        raise UsageError("--init starts a new training from weights; --resume goes on: give one")
    if init is not None and not init.is_file():
        raise UsageError(f"--init {init}: no such checkpoint")
    log = values["log"] or out.with_suffix(".csv")
    pool = parse_pool(cfg.opponents)
    own = []  # a resumed training goes on in its checkpoint, and in its log if that is one
    if resume is not None:
        own.append(("--out", resume))
        if is_training_log(log, log_columns(Pool(pool, cfg.self_play))):
            own.append(("--log", log))
    named = [e.spec for e in pool if e.spec != SELF]
    check_outputs(
        [("--out", out), ("--log", log)],
        [
            *map_files([cfg.map, cfg.eval_maps]),
            *spec_files(named),
            *([resume] if resume else []),
            *([init] if init else []),
        ],
        overwrite=values["overwrite"],
        own=own,
    )
    from arena_cli.learn.dqn.trainer import TrainingInterrupted
    from arena_cli.learn.ppo.trainer import PPOTrainer, train_to_end

    board = out.with_name(out.stem + "-tb") if values["tensorboard"] else None
    trainer = PPOTrainer(cfg, log, out, resume, values["policy_timeout"], board, init)
    with _training_bar(cfg, values["quiet"], "ppo", cfg.reward, "ent") as progress:
        try:
            meta = train_to_end(trainer, progress)
        except TrainingInterrupted as stop:
            tell(
                f"error: interrupted after {stop.steps:,} steps; saved {stop.out}; continue "
                f"with arena train --algo ppo --resume {stop.out} (and the same options)"
            )
            raise typer.Exit(130) from None
    scores = ", ".join(
        f"{k} {points / max(matches, 1):.1%}" for k, (points, matches, _) in meta["eval"].items()
    )
    say(
        f"ppo ({cfg.reward}, {cfg.observation}) on {meta['maps']} maps: "
        f"{meta['steps_trained']:,} steps in {meta['wall_time_s']:.1f} s "
        f"({meta['env_steps_per_s']:,.0f} env steps/s); held-out points: {scores or 'none'}"
    )
    say(f"wrote {out} and {log}" + (f" (TensorBoard: {board})" if board else ""))


def default_checkpoint(cfg: TrainConfig) -> Path:
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    name = Path(cfg.map).stem
    return Path("results") / "train" / f"{name}__{cfg.model}__{cfg.seed}__{stamp}" / "model.pt"


class _training_bar:  # used as a context manager, like open()
    """The training progress bar: steps, steps/s, mean episode reward, epsilon, 2 vs 1 rate."""

    def __init__(self, cfg: Any, quiet: bool, what: str, reward: str, third: str) -> None:
        self.cfg, self.quiet = cfg, quiet
        self.name, self.third = f"{what} {reward}", third

    def __enter__(self) -> Any:
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        from arena_cli.base.console import streams
        from arena_cli.cli.commands.progress import PlainLines, stderr_is_terminal

        self.plain = None
        if not self.quiet and not stderr_is_terminal():  # a log: plain lines, never silent
            self.plain = PlainLines(self.name, "steps")
            return self.update

        columns = (
            TextColumn("{task.description}", markup=False, style="bold"),
            BarColumn(),
            TextColumn("{task.completed:,.0f}/{task.total:,.0f} steps"),
            TextColumn("{task.fields[rate]:>7,.0f}/s"),
            TextColumn("reward {task.fields[reward]}"),
            TextColumn(f"{self.third} {{task.fields[eps]}}"),
            TextColumn("2v1 {task.fields[eval]}"),
            TimeRemainingColumn(),
        )
        self.bar = Progress(*columns, console=streams.err, disable=self.quiet, transient=True)
        self.bar.__enter__()
        cfg = self.cfg
        self.task = self.bar.add_task(
            self.name, total=cfg.steps, rate=0, reward="-", eps="-", eval="-"
        )
        return self.update

    def update(self, p: Any) -> None:
        reward = "-" if p.mean_reward != p.mean_reward else f"{p.mean_reward:.2f}"
        if self.plain is not None:
            rate = "-" if p.eval_rate is None else f"{p.eval_rate:.0%}"
            extra = f"reward {reward}, {self.third} {_two(p.epsilon)}, 2v1 {rate}"
            self.plain.update(p.steps, self.cfg.steps, extra)
            return
        elapsed = self.bar.tasks[self.task].elapsed or 0.0
        self.bar.update(
            self.task,
            completed=p.steps,
            rate=p.steps / elapsed if elapsed else 0,
            reward=reward,
            eps=_two(p.epsilon),
            eval="-" if p.eval_rate is None else f"{p.eval_rate:.0%}",
        )

    def __exit__(self, *exc: object) -> None:
        if self.plain is None:
            self.bar.__exit__(*exc)  # type: ignore[arg-type]


def _two(x: float) -> str:
    return "-" if x != x else f"{x:.2f}"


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

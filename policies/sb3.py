"""`sb3:PATH.zip`: plays a Stable-Baselines3 model (PPO, A2C or DQN) trained on `arena/Team-v0`,
loaded without unpickling.

Design (the spaces it needs, how and why it loads): docs/policies.md#stable-baselines3-models-sb3
"""

from __future__ import annotations

import itertools
import json
import math
import re
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from arena_cli.base.actions import split_joint
from arena_cli.base.errors import CheckpointError, SpecError
from arena_cli.base.limits import MAX_FILE_BYTES, MAX_HIDDEN_LAYERS, MAX_LAYER_UNITS
from arena_cli.engine.policy import Observation
from arena_cli.learn.views import (
    GRID_CHANNELS,
    HEALTH_SIZE,
    POSITIONS,
    TACTICAL_SIZE,
    View,
    ViewKind,
    observed_views,
)

MAX_MODEL_BYTES = 512 * MAX_FILE_BYTES
MAX_DATA_BYTES = 16 * MAX_FILE_BYTES


def _read_capped(z: zipfile.ZipFile, name: str, limit: int, where: str) -> bytes:
    """A member's bytes, stopping past `limit` whatever its header claims."""
    with z.open(name) as handle:
        data = handle.read(limit + 1)
    if len(data) > limit:
        raise CheckpointError(f"{where}: its {name} unpacks to over {limit:,} bytes")
    return data


POLICIES = {
    "ActorCriticPolicy": "stable_baselines3.common.policies",
    "DQNPolicy": "stable_baselines3.dqn.policies",
}


def resolve_model(arg: str) -> Path:
    from importlib import resources

    root = resources.files("arena_cli.policies") / "checkpoints"
    shipped = (
        {e.name: Path(str(e)) for e in root.iterdir() if e.name.endswith(".zip")}
        if (root.is_dir())
        else {}
    )
    name = arg if arg in shipped else f"{arg}.zip" if f"{arg}.zip" in shipped else None
    if name is not None and not Path(arg).exists():
        return shipped[name]
    if Path(arg).is_file():
        return Path(arg)
    names = ", ".join(sorted(shipped)) or "none"
    raise CheckpointError(f"model {arg} not found (shipped models: {names})")


def load_model(path: Path) -> tuple[Any, bool, View]:
    """(the SB3 policy, in eval mode; True if it acts with the joint Discrete(25); the view
    it was trained on, read from its observation space)."""
    where = f"sb3 model {path}"
    try:
        if path.stat().st_size > MAX_MODEL_BYTES:
            raise CheckpointError(f"{where} is over {MAX_MODEL_BYTES:,} bytes")
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            if not {"data", "policy.pth"} <= names:
                raise CheckpointError(
                    f"{where} is not a Stable-Baselines3 model (no data and policy.pth in the zip)"
                )
            # sizes as the zip states them, checked before anything is unpacked (a zip bomb)
            for name, limit in (("data", MAX_DATA_BYTES), ("policy.pth", MAX_MODEL_BYTES)):
                if z.getinfo(name).file_size > limit:
                    raise CheckpointError(f"{where}: its {name} unpacks to over {limit:,} bytes")
            data = json.loads(_read_capped(z, "data", MAX_DATA_BYTES, where).decode("utf-8"))
            weights = _read_capped(z, "policy.pth", MAX_MODEL_BYTES, where)
    except (zipfile.BadZipFile, OSError, UnicodeDecodeError, ValueError) as exc:
        if isinstance(exc, CheckpointError):
            raise
        raise CheckpointError(
            f"{where} is not a Stable-Baselines3 model ({type(exc).__name__})"
        ) from None
    if not isinstance(data, dict):
        raise CheckpointError(f"{where} is not a Stable-Baselines3 model")
    joint, view = _check_spaces(data, where)
    policy_class = _policy_class(data, where)
    kwargs = data.get("policy_kwargs") or {}
    if not isinstance(kwargs, dict) or ":serialized:" in json.dumps(kwargs):
        raise CheckpointError(
            f"{where}: its policy_kwargs are pickled objects (refused for "
            "safety): train it with plain policy_kwargs such as net_arch"
        )
    arch = _net_arch(kwargs, policy_class, where)
    import torch
    from gymnasium import spaces

    from arena_cli.learn.dqn.checkpoint import load_weights, stored_shapes

    torch.set_num_threads(1)
    state = load_weights(weights, f"{where}: its policy.pth")
    width = math.prod(view.team_shape)
    _check_arch_fits(kwargs.get("net_arch"), arch, stored_shapes(state, where), width, where)
    obs_space = spaces.Box(0.0, 1.0, view.team_shape, np.float32)
    act_space = spaces.Discrete(25) if joint else spaces.MultiDiscrete([5, 5])
    module = __import__(POLICIES[policy_class], fromlist=[policy_class])
    try:
        policy = getattr(module, policy_class)(obs_space, act_space, lambda _: 0.0, **kwargs)
        policy.load_state_dict(state)
    except Exception as exc:
        reason = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise CheckpointError(f"{where}: its weights do not fit its policy ({reason})") from None
    policy.set_training_mode(False)
    return policy, joint, view


def _net_arch(kwargs: dict[str, Any], policy_class: str, where: str) -> list[list[int]]:
    """The hidden layer lists `net_arch` asks for (SB3's default when absent), each within
    arena's limits: checked before SB3 builds a layer."""
    arch = kwargs.get("net_arch")
    if arch is None:
        return [[64, 64]]
    lists = [arch] if isinstance(arch, list) else None
    if isinstance(arch, dict) and policy_class == "ActorCriticPolicy" and set(arch) <= {"pi", "vf"}:
        lists = list(arch.values())
    if lists is None or not all(_layers_within_limits(x) for x in lists):
        raise CheckpointError(
            f"{where}: its policy_kwargs net_arch must be at most {MAX_HIDDEN_LAYERS} layers "
            f"of 1 to {MAX_LAYER_UNITS:,} units (a list, or for PPO and A2C a mapping of pi "
            f"and vf to lists), got {json.dumps(arch)[:60]}"
        )
    return lists


def _layers_within_limits(layers: Any) -> bool:
    return (
        isinstance(layers, list)
        and len(layers) <= MAX_HIDDEN_LAYERS
        and all(type(n) is int and 1 <= n <= MAX_LAYER_UNITS for n in layers)
    )


def _check_arch_fits(
    arch: Any, lists: list[list[int]], shapes: dict[str, tuple[int, ...]], width: int, where: str
) -> None:
    """The weights `net_arch`'s layers need (a lower bound whatever SB3's version adds) are
    stored in the zip: a small zip that claims a huge network is refused unbuilt."""
    need = max((sum(a * b for a, b in itertools.pairwise([width, *x])) for x in lists), default=0)
    have = sum(math.prod(shape) for shape in shapes.values())
    if need > have:
        raise CheckpointError(
            f"{where}: its policy_kwargs net_arch {json.dumps(arch)[:60]} needs at least "
            f"{need:,} weights and the file stores {have:,} (refused before building it)"
        )


def _view_of_shape(shape: Any) -> View | None:
    """The view whose team observation has this shape (each view's is its own)."""
    for health in (False, True):  # trained under combat: with health (+4 numbers, +1 channel)
        if shape == [2 * (TACTICAL_SIZE + HEALTH_SIZE * health)]:
            return View(ViewKind.TACTICAL, health=health)
        channels = 2 * (GRID_CHANNELS + health)
        grid = isinstance(shape, list) and len(shape) == 3 and shape[0] == channels
        if grid and shape[1] == shape[2] and type(shape[1]) is int:
            try:
                return View(ViewKind.GRID, View.parse(f"grid:{shape[1]}").size, health)
            except ValueError:
                return None
    return POSITIONS if shape == [16] else None


def _check_spaces(data: dict[str, Any], where: str) -> tuple[bool, View]:
    obs, act = data.get("observation_space"), data.get("action_space")
    if not isinstance(obs, dict) or not isinstance(act, dict):
        raise CheckpointError(f"{where} is not a Stable-Baselines3 model (no spaces)")
    view = _view_of_shape(obs.get("_shape"))
    box = (
        view is not None
        and "spaces.box.Box" in str(obs.get(":type:"))
        and obs.get("dtype") == "float32"
        and _bounds(obs.get("low")) == {0.0}
        and _bounds(obs.get("high")) == {1.0}
    )
    if not box or view is None:
        raise CheckpointError(
            f"{where} expects another observation than arena's team views, "
            f"Box(0, 1, float32) of shape (16,) (positions), ({2 * TACTICAL_SIZE},) (tactical), "
            f"({2 * (TACTICAL_SIZE + HEALTH_SIZE)},) (tactical+health), (6, K, K) (grid:K) or "
            "(8, K, K) (grid:K+health)"
        )
    kind = str(act.get(":type:"))
    if "multi_discrete.MultiDiscrete" in kind and _numbers(act.get("nvec")) == [5.0, 5.0]:
        return False, view
    if "discrete.Discrete" in kind and "Multi" not in kind and act.get("n") in (25, "25"):
        return True, view
    raise CheckpointError(
        f"{where} expects another action space than arena's team actions, "
        "MultiDiscrete([5, 5]) or the joint Discrete(25)"
    )


def _policy_class(data: dict[str, Any], where: str) -> str:
    entry = data.get("policy_class")
    init = entry.get("__init__") if isinstance(entry, dict) else None
    found = re.match(r"<function (\w+)\.__init__", str(init))
    name = found.group(1) if found else ""
    if name not in POLICIES or entry.get("__module__") != POLICIES[name]:
        raise CheckpointError(
            f"{where}: policy {name or '?'} is not one arena plays (PPO and A2C's "
            "ActorCriticPolicy, DQN's DQNPolicy)"
        )
    return name


def _bounds(text: Any) -> set[float] | None:
    """The distinct values of a space's printed bound, numpy's elided form ("[0. 0. ... 0.]"
    for a large one) read too."""
    if isinstance(text, str):
        text = text.replace("...", " ").replace("[", " ").replace("]", " ")
    numbers = _numbers(text)
    return set(numbers) if numbers else None


def _numbers(text: Any) -> list[float] | None:
    """A numpy array's printed form ("[0. 0. 1.]") as floats, read without eval."""
    if isinstance(text, list):
        ok = all(isinstance(x, int | float) and not isinstance(x, bool) for x in text)
        return [float(x) for x in text] if ok else None
    if not isinstance(text, str):
        return None
    try:
        return [float(x) for x in text.strip("[] \n").split()]
    except ValueError:
        return None


class SB3Policy:
    """a Stable-Baselines3 model (PPO, A2C, DQN) trained on arena/Team-v0, deterministic"""

    help = "Stable-Baselines3 model trained on arena/Team-v0: sb3:FILE.zip (the rl extra)"

    def __init__(self, arg: str | None = None) -> None:
        if not arg:
            raise SpecError("policy sb3 needs a model: sb3:FILE.zip")
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            raise SpecError("policy sb3 needs the rl extra: pip install 'arena-cli[rl]'") from None
        self.path = resolve_model(arg)
        self.model, self.joint, self.view = load_model(self.path)

    def reset(self, arena: Any, team: str, rngs: Sequence[np.random.Generator]) -> None:
        self.arena = arena

    def reset_rows(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        pass  # it keeps nothing between steps

    def act(self, obs: Observation) -> np.ndarray:
        import torch

        actions = np.zeros((obs.batch, 2), dtype=np.int64)
        rows = np.flatnonzero(obs.active)
        if not len(rows):
            return actions
        x = observed_views(self.view, obs, rows)
        with torch.inference_mode():
            chosen = self.model._predict(
                torch.from_numpy(x.reshape(len(rows), *self.view.team_shape)), deterministic=True
            ).numpy()
        if self.joint:
            actions[rows] = split_joint(chosen)
        else:
            actions[rows] = chosen.reshape(len(rows), 2)
        return actions

    def describe(self) -> dict[str, Any]:
        import hashlib

        return {
            "model": str(self.path.resolve()),
            "sha256": hashlib.sha256(self.path.read_bytes()).hexdigest(),
            "observation": str(self.view),
        }

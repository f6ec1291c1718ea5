"""PPO checkpoints: one torch file with the actor-critic's weights and what rebuilds and checks
it, loaded as DQN checkpoints are (`torch.load(weights_only=True)`, its zip and tensors checked
before memory is spent: arena_cli.learn.dqn.checkpoint)."""

from __future__ import annotations

import hashlib
import io
from pathlib import Path
from typing import Any

import torch

from arena_cli.base import atomic
from arena_cli.base.errors import CheckpointError
from arena_cli.learn.dqn.checkpoint import (
    check_finite,
    envelope,
    hidden_layers,
    read_bytes,
    stored_shapes,
)
from arena_cli.learn.ppo.memory import Inputs
from arena_cli.learn.ppo.network import ActorCritic, build, parameter_shapes
from arena_cli.learn.views import MOVE_FEATURES, View, move_features

FORMAT = "arena-ppo"
FORMAT_VERSION = 1
MAX_FRAMES = 8
REQUIRED = ("observation", "obs_dim", "hidden", "steps_trained", "seed", "arena_version")


def save(path: Path, meta: dict[str, Any], network: ActorCritic, extra: dict | None = None) -> str:
    """Write the checkpoint atomically (with `extra`: the optimizer and what resumes a
    training) and return its sha256."""
    data = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "meta": meta,
        "state_dict": network.state_dict(),
        **(extra or {}),
    }
    buffer = io.BytesIO()
    torch.save(data, buffer)
    raw = buffer.getvalue()
    atomic.write_bytes(Path(path), raw)
    return hashlib.sha256(raw).hexdigest()


def load(path: Path) -> tuple[dict[str, Any], ActorCritic, dict[str, Any], str]:
    """(meta, network in eval mode, the raw data, sha256), or CheckpointError with one line."""
    path = Path(path)
    raw = read_bytes(path)
    meta, network, data = _parse(raw, path)
    return meta, network, data, hashlib.sha256(raw).hexdigest()


def _parse(raw: bytes, path: Path) -> tuple[dict[str, Any], ActorCritic, dict[str, Any]]:
    where = f"checkpoint {path}"
    data, meta = envelope(raw, path, FORMAT, REQUIRED, " (arena train --algo ppo)")
    try:
        view = View.parse(meta["observation"])
    except ValueError as exc:
        raise CheckpointError(f"{where}: its metadata's {exc}") from None
    frames = meta.get("frames", 1)
    if type(frames) is not int or not 1 <= frames <= MAX_FRAMES:
        raise CheckpointError(f"{where}: its metadata's frames must be 1 to {MAX_FRAMES}")
    still = meta.get("still", False)  # checkpoints from before --still: without
    if type(still) is not bool:
        raise CheckpointError(f"{where}: its metadata's still must be true or false")
    clock = meta.get("clock", False)  # checkpoints from before --clock: without
    if type(clock) is not bool:
        raise CheckpointError(f"{where}: its metadata's clock must be true or false")
    unmoved = meta.get("unmoved", False)  # checkpoints from before --unmoved: without
    if type(unmoved) is not bool:
        raise CheckpointError(f"{where}: its metadata's unmoved must be true or false")
    inputs = Inputs(view, frames, still, clock, unmoved)
    width = inputs.width
    hidden = hidden_layers(meta, width, where)
    actor = meta.get("actor", "mlp")  # checkpoints from before --actor: mlp
    if actor not in ("mlp", "moves") or (actor == "moves" and move_features(view) is None):
        raise CheckpointError(
            f"{where}: its metadata's actor must be mlp, or moves with a tactical view, "
            f"got {str(actor)[:20]!r}"
        )
    scored = actor == "moves"
    stored = stored_shapes(data.get("state_dict"), where)
    claimed = parameter_shapes(width, hidden, MOVE_FEATURES if scored else 0)
    if claimed != stored:
        wrong = next(n for n in [*claimed, *stored] if claimed.get(n) != stored.get(n))
        raise CheckpointError(
            f"{where}: its metadata (observation {view} x {frames}, still {still}, clock "
            f"{clock}, unmoved {unmoved}, hidden "
            f"{','.join(map(str, hidden))}, actor {actor}) "
            f"does not match its stored weights ({wrong[:60]})"
        )
    try:
        network = build(inputs, hidden, scored)
        network.load_state_dict(data["state_dict"])
    except Exception as exc:
        reason = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise CheckpointError(f"{where}: weights do not fit its metadata ({reason})") from None
    check_finite(network, where)
    network.eval()
    return meta, network, data


def inputs_of(meta: dict[str, Any]) -> Inputs:
    """What a loaded checkpoint's network reads (its metadata, checked by `load`)."""
    view = View.parse(meta["observation"])
    frames, still, clock, unmoved = (
        meta.get(k, d)
        for k, d in (("frames", 1), ("still", False), ("clock", False), ("unmoved", False))
    )
    return Inputs(view, int(frames), bool(still), bool(clock), bool(unmoved))


_LOADED: dict[str, tuple[dict[str, Any], ActorCritic]] = {}


def load_cached(path: Path) -> tuple[dict[str, Any], ActorCritic, str]:
    """(meta, network, sha256), loaded once per process and file content: many groups of a
    training play the same snapshot, and playing never changes it."""
    raw = read_bytes(Path(path))
    sha = hashlib.sha256(raw).hexdigest()
    if sha not in _LOADED:
        meta, network, _ = _parse(raw, Path(path))
        if len(_LOADED) > 256:
            _LOADED.clear()
        _LOADED[sha] = (meta, network)
    meta, network = _LOADED[sha]
    return meta, network, sha

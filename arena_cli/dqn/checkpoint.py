"""Checkpoints: one file with the weights and everything needed to rebuild and check the model.

Saved with torch.save (atomically), loaded with torch.load(weights_only=True), so a file can
hold tensors and plain data but never code: a pickled object is refused with one line.
"""

from __future__ import annotations

import hashlib
import io
from pathlib import Path
from typing import Any

import torch

from arena_cli import atomic
from arena_cli.dqn import MODELS, N_ACTIONS
from arena_cli.dqn.network import QNetwork
from arena_cli.errors import CheckpointError

FORMAT = "arena-dqn"
FORMAT_VERSION = 1
REQUIRED = ("model", "obs_dim", "n_actions", "hidden", "dueling", "reward", "map_name",
            "map_sha256", "steps_trained", "seed", "config", "arena_version",
            "obs_layout")  # fmt: skip


def save(path: Path, meta: dict[str, Any], network: QNetwork,
         optimizer: torch.optim.Optimizer | None = None) -> str:  # fmt: skip
    """Write the checkpoint atomically and return its sha256."""
    data = {"format": FORMAT, "format_version": FORMAT_VERSION, "meta": meta,
            "state_dict": network.state_dict()}  # fmt: skip
    if optimizer is not None:
        data["optimizer"] = optimizer.state_dict()
    buffer = io.BytesIO()
    torch.save(data, buffer)
    raw = buffer.getvalue()
    atomic.write_bytes(Path(path), raw)
    return hashlib.sha256(raw).hexdigest()


def load(path: Path) -> tuple[dict[str, Any], QNetwork, dict[str, Any]]:
    """(meta, network in eval mode, the raw data) or CheckpointError with one line."""
    path = Path(path)
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint {path} not found") from None
    except Exception as exc:  # unpickling refused, a truncated zip, not a torch file...
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if "weights_only" in str(exc) or "Unsupported global" in str(exc):
            reason = "it holds pickled objects, not only weights and data (refused for safety)"
        raise CheckpointError(f"checkpoint {path} cannot be loaded: {reason[:200]}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path} is not an arena DQN checkpoint")
    meta = data.get("meta")
    if not isinstance(meta, dict) or any(k not in meta for k in REQUIRED):
        missing = [k for k in REQUIRED if not isinstance(meta, dict) or k not in meta]
        raise CheckpointError(f"checkpoint {path} lacks metadata: {', '.join(missing)}")
    if meta["model"] not in MODELS or meta["n_actions"] != N_ACTIONS[meta["model"]]:
        raise CheckpointError(f"checkpoint {path}: unknown model {meta['model']!r}")
    try:
        hidden = tuple(int(h) for h in meta["hidden"])
        network = QNetwork(int(meta["obs_dim"]), int(meta["n_actions"]), hidden,
                           bool(meta["dueling"]))  # fmt: skip
        network.load_state_dict(data["state_dict"])
    except Exception as exc:
        reason = str(exc).strip().splitlines()[0]
        raise CheckpointError(f"checkpoint {path}: weights do not fit its metadata ({reason})"
                              ) from None  # fmt: skip
    network.eval()
    return meta, network, data


def sha256_of(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()

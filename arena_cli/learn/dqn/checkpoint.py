"""Checkpoints: one file with the weights and everything needed to rebuild and check the model.

Saved with torch.save (atomically), loaded with torch.load(weights_only=True), so a file can
hold tensors and plain data but never code: a pickled object is refused with one line. What a
file claims is checked before memory is spent on it: its zip members against its size, its
tensors against the values it stores, its metadata's layer sizes against its tensors.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import pickletools
import zipfile
from pathlib import Path
from typing import Any

import torch

from arena_cli.base import atomic
from arena_cli.base.errors import CheckpointError
from arena_cli.base.limits import GIB, MAX_HIDDEN_LAYERS, MAX_LAYER_UNITS, gib
from arena_cli.learn.dqn import ACTIONS_PER_MODEL, MODELS
from arena_cli.learn.dqn.features import obs_dim
from arena_cli.learn.dqn.network import QNetwork, parameter_shapes
from arena_cli.learn.views import POSITIONS, View, ViewKind, layout

FORMAT = "arena-dqn"
FORMAT_VERSION = 1
REQUIRED = (
    "model",
    "obs_dim",
    "n_actions",
    "hidden",
    "dueling",
    "reward",
    "map_name",
    "map_sha256",
    "steps_trained",
    "seed",
    "config",
    "arena_version",
    "obs_layout",
)


def save(
    path: Path,
    meta: dict[str, Any],
    network: QNetwork,
    optimizer: torch.optim.Optimizer | None = None,
) -> str:
    """Write the checkpoint atomically and return its sha256."""
    data = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "meta": meta,
        "state_dict": network.state_dict(),
    }
    if optimizer is not None:
        data["optimizer"] = optimizer.state_dict()
    buffer = io.BytesIO()
    torch.save(data, buffer)
    raw = buffer.getvalue()
    atomic.write_bytes(Path(path), raw)
    return hashlib.sha256(raw).hexdigest()


MAX_CHECKPOINT_BYTES = 2 * GIB
_CODE_OPCODES = {"GLOBAL", "STACK_GLOBAL", "INST", "OBJ", "REDUCE", "NEWOBJ", "NEWOBJ_EX"}
# torch.save pickles with protocol 2 and only GLOBALs torch allows: these opcodes in its
# data.pkl can only be someone's code
_FOREIGN_OPCODES = {"STACK_GLOBAL", "INST", "OBJ", "NEWOBJ_EX"}
# how torch's weights-only unpickler words a refused global, call or object (lowercased)
_REFUSAL_WORDS = ("unsupported global", "call reduce for", "can only create new", "can only build")


def load(path: Path) -> tuple[dict[str, Any], QNetwork, dict[str, Any]]:
    """(meta, network in eval mode, the raw data) or CheckpointError with one line."""
    path = Path(path)
    raw = read_bytes(path)
    return _parse(raw, path)


def load_cached(path: Path) -> tuple[dict[str, Any], QNetwork, str]:
    """(meta, network, sha256): loaded once per process and file content (the network is
    shared by every policy object made from the same file; playing never changes it)."""
    raw = read_bytes(Path(path))
    sha = hashlib.sha256(raw).hexdigest()
    if sha not in _LOADED:
        meta, network, _ = _parse(raw, Path(path))
        _LOADED[sha] = (meta, network)
    meta, network = _LOADED[sha]
    return meta, network, sha


_LOADED: dict[str, tuple[dict[str, Any], QNetwork]] = {}


def check_steps_left(resume: Path, trained: int, steps: int) -> None:
    """UsageError where a resumed training has nothing left to train (`--steps` at or below
    the steps its checkpoint has trained), before anything is written."""
    from arena_cli.base.errors import UsageError

    if trained >= steps:
        raise UsageError(
            f"--resume {resume}: it has trained {trained:,} steps already; give --steps "
            "above that to train on"
        )


def read_bytes(path: Path) -> bytes:
    """A checkpoint file's bytes, its size checked first, or CheckpointError with one line."""
    try:
        size = path.stat().st_size
        if size > MAX_CHECKPOINT_BYTES:
            raise CheckpointError(
                f"checkpoint {path} is {gib(size)}, over the {gib(MAX_CHECKPOINT_BYTES)} limit"
            )
        return path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint {path} not found") from None
    except OSError as exc:
        raise CheckpointError(f"checkpoint {path} cannot be read ({exc.strerror})") from None


# each algorithm's checkpoint format, its name and the policy door that plays it
DOORS = {"arena-dqn": ("DQN", "dqn"), "arena-ppo": ("PPO", "ppo")}


def envelope(
    raw: bytes, path: Path, fmt: str, required: tuple[str, ...], hint: str = ""
) -> tuple[dict[str, Any], dict[str, Any]]:
    """(data, meta) of a checkpoint in format `fmt` whose metadata holds `required`; one
    CheckpointError line otherwise, naming the door of another algorithm's checkpoint."""
    where = f"checkpoint {path}"
    data = load_weights(raw, where)
    found = data.get("format") if isinstance(data, dict) else None
    if found != fmt and found in DOORS:
        name, door = DOORS[str(found)]
        raise CheckpointError(f"{where} is a {name} checkpoint: play it as {door}:{path}")
    if found != fmt:
        raise CheckpointError(f"{where} is not an arena {DOORS[fmt][0]} checkpoint{hint}")
    meta = data.get("meta")
    if not isinstance(meta, dict) or any(k not in meta for k in required):
        missing = [k for k in required if not isinstance(meta, dict) or k not in meta]
        raise CheckpointError(f"{where} lacks metadata: {', '.join(missing)}")
    for key in COUNTS:
        if key in meta and (type(meta[key]) is not int or meta[key] < 0):
            raise CheckpointError(f"{where}: its {key} is not a count (was it edited?)")
    return data, meta


def check_finite(network: torch.nn.Module, where: str) -> None:
    """CheckpointError if a loaded network's weights hold NaN or infinity: it would play
    (from NaN every action is the first) and pass every check. Asked of the network built,
    never of the file's tensors, which may claim more values than the file stores."""
    if not all(bool(torch.isfinite(p).all()) for p in network.state_dict().values()):
        raise CheckpointError(f"{where}: its weights hold NaN or infinity")


COUNTS = ("steps_trained", "episodes", "updates")  # what a checkpoint counts of its training


def _parse(raw: bytes, path: Path) -> tuple[dict[str, Any], QNetwork, dict[str, Any]]:
    where = f"checkpoint {path}"
    data, meta = envelope(raw, path, FORMAT, REQUIRED)
    if meta["model"] not in MODELS or meta["n_actions"] != ACTIONS_PER_MODEL.get(meta["model"]):
        raise CheckpointError(f"checkpoint {path}: unknown model {str(meta['model'])[:40]!r}")
    width = obs_dim(meta["model"], view_of(meta, where))
    hidden = hidden_layers(meta, width, where)
    state = data.get("state_dict")
    stored = stored_shapes(state, where)
    claimed = parameter_shapes(width, int(meta["n_actions"]), hidden, bool(meta["dueling"]))
    _check_fits(claimed, stored, hidden, where)
    try:  # every size is now the stored tensors' own: building costs what the file holds
        network = QNetwork(width, int(meta["n_actions"]), hidden, bool(meta["dueling"]))
        network.load_state_dict(state)
    except Exception as exc:
        reason = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise CheckpointError(
            f"checkpoint {path}: weights do not fit its metadata ({reason})"
        ) from None
    check_finite(network, where)
    network.eval()
    return meta, network, data


def load_weights(raw: bytes, where: str) -> Any:
    """torch.load(weights_only=True) of a file's bytes, its zip directory checked first, or
    CheckpointError with one line saying why (pickled code, damaged, not a checkpoint)."""
    _check_members(raw, where)
    try:
        return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as exc:  # unpickling refused, a truncated zip, not a torch file...
        raise CheckpointError(f"{where} cannot be loaded: {_why(raw, exc)}") from None


def _check_members(raw: bytes, where: str) -> None:
    """torch.save stores every zip member uncompressed: a compressed member is how a 1 MB
    file unpacks to gigabytes inside torch.load, so it is refused unread."""
    if raw[:4] != b"PK\x03\x04":
        return  # not a zip: torch refuses it and _why says why
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            members = z.infolist()
    except (zipfile.BadZipFile, ValueError, OSError, EOFError):
        return  # a damaged archive, that torch cannot read either
    packed = [m.filename for m in members if m.compress_type != zipfile.ZIP_STORED]
    unpacked = sum(m.file_size for m in members)
    if packed or unpacked > len(raw):
        what = f"its member {packed[0][:80]} is compressed and" if packed else "its members"
        raise CheckpointError(
            f"{where}: {what} would unpack to {unpacked:,} bytes from a file of {len(raw):,} "
            "(torch.save never compresses; refused unread)"
        )


def stored_shapes(state: Any, where: str) -> dict[str, tuple[int, ...]]:
    """Each tensor's shape, once the file is known to store every value its tensors claim: a
    huge tensor viewing one stored number (stride 0) would cost gigabytes once copied into a
    network, from a file of kilobytes."""
    try:
        if not isinstance(state, dict):
            raise TypeError
        claimed = sum(t.numel() * t.element_size() for t in state.values())
        # tensors that share a storage count it once
        storages = {s.data_ptr(): s.nbytes() for s in (t.untyped_storage() for t in state.values())}
        shapes = {str(k): tuple(t.shape) for k, t in state.items()}
    except (TypeError, AttributeError, RuntimeError, NotImplementedError):
        raise CheckpointError(
            f"{where}: its weights are not a mapping of names to tensors"
        ) from None
    stored = sum(storages.values())
    if claimed > stored:
        raise CheckpointError(
            f"{where}: its tensors claim {claimed:,} bytes of values and the file stores "
            f"{stored:,} (a damaged or hostile file; refused before building a network)"
        )
    return shapes


def view_of(meta: dict[str, Any], where: str = "checkpoint") -> View:
    """The view a checkpoint's network was trained on (`observation`; positions before the
    option existed)."""
    try:
        return View.parse(meta.get("observation", str(POSITIONS)))
    except ValueError as exc:
        raise CheckpointError(f"{where}: its metadata's {exc}") from None


def hidden_layers(meta: dict[str, Any], width: int, where: str) -> tuple[int, ...]:
    """A checkpoint's hidden layer sizes, within the limits, and its obs_dim `width`."""
    try:
        hidden = tuple(int(h) for h in meta["hidden"])
        claimed = int(meta["obs_dim"])
    except (TypeError, ValueError, OverflowError):
        hidden, claimed = (), 0
    if claimed != width and _older_tactical(meta):
        raise CheckpointError(
            f"{where} was trained on the tactical view of an earlier arena "
            f"({claimed} inputs, not {width}: the view has grown since): retrain it"
        )
    if (
        claimed != width
        or not 1 <= len(hidden) <= MAX_HIDDEN_LAYERS
        or not all(1 <= h <= MAX_LAYER_UNITS for h in hidden)
    ):
        raise CheckpointError(
            f"{where}: its metadata's hidden layers must be 1 to {MAX_HIDDEN_LAYERS} sizes of "
            f"1 to {MAX_LAYER_UNITS:,} units (and obs_dim {width}, its observation's): "
            "a damaged checkpoint"
        )
    return hidden


def _older_tactical(meta: dict[str, Any]) -> bool:
    """A tactical view's checkpoint whose recorded layout is not this arena's."""
    recorded = meta.get("obs_layout")
    if meta.get("observation") != "tactical" or not isinstance(recorded, str):
        return False
    return recorded != layout(View(ViewKind.TACTICAL))


def _check_fits(
    claimed: dict[str, tuple[int, ...]],
    stored: dict[str, tuple[int, ...]],
    hidden: tuple[int, ...],
    where: str,
) -> None:
    """The network the metadata describes has exactly the stored tensors' names and shapes."""
    sizes = ",".join(map(str, hidden))
    sizes = sizes if len(sizes) <= 60 else f"{sizes[:50]}... ({len(hidden)} layers)"
    for name in [*claimed, *(k for k in stored if k not in claimed)]:  # the network's order
        if claimed.get(name) != stored.get(name):
            raise CheckpointError(
                f"{where}: its metadata (hidden {sizes}) does not match "
                f"its stored weights ({name[:60]}: {_shape(claimed.get(name))} in the "
                f"metadata, {_shape(stored.get(name))} stored)"
            )


def _shape(shape: tuple[int, ...] | None) -> str:
    return "absent" if shape is None else " x ".join(map(str, shape))


def _why(raw: bytes, exc: Exception) -> str:
    """Why torch refused a file, in one line: code in a pickle, a damaged archive, or junk."""
    text = " ".join(str(exc).split()).lower()
    code = _pickled_code(raw)
    if code or any(words in text for words in _REFUSAL_WORDS):
        named = f" ({', '.join(sorted(code)[:3])[:120]})" if code else ""
        return (
            f"refused for safety: it holds pickled code{named}, not only weights and data, "
            "and loading it would run that code"
        )
    if raw[:4] == b"PK\x03\x04":
        return "a damaged or truncated checkpoint (its zip archive cannot be read)"
    return "not a checkpoint (torch.save writes a zip archive, and this file is not one)"


def _pickled_code(raw: bytes) -> set[str]:
    """The functions and classes a file's pickle names that torch does not allow, found by
    reading its opcodes (never by running them); empty for a file that is not a pickle."""
    found: set[str] = set()
    if raw[:4] == b"PK\x03\x04":
        with contextlib.suppress(Exception):  # a damaged archive: nothing to read
            found.update(torch.serialization.get_unsafe_globals_in_checkpoint(io.BytesIO(raw)))
        pickle, suspects = _data_pkl(raw), _FOREIGN_OPCODES
    else:  # a bare pickle: any global or call in it is code
        pickle, suspects = raw, _CODE_OPCODES
    try:  # only a whole pickle counts: junk bytes read as opcodes too
        ops = list(pickletools.genops(pickle))
    except Exception:
        return found
    for op, arg, _ in ops:
        if op.name in suspects:
            found.add(str(arg).replace(" ", ".") if isinstance(arg, str) else op.name)
    return found


def _data_pkl(raw: bytes) -> bytes:
    """A torch zip's pickle (its member named .../data.pkl), read no further than the file's
    own size; b"" when there is none."""
    with contextlib.suppress(Exception), zipfile.ZipFile(io.BytesIO(raw)) as z:
        name = next(n for n in z.namelist() if n.endswith("data.pkl"))
        with z.open(name) as handle:
            return handle.read(len(raw))
    return b""


def sha256_of(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def recorded_config(config: dict[str, Any]) -> dict[str, Any]:
    """A training's config as its checkpoint records it: without `rules` under stag-hunt, so
    that a stag-hunt training writes the checkpoint it wrote before the option existed."""
    if config.get("rules") == "stag-hunt":
        config = {k: v for k, v in config.items() if k != "rules"}
    return config

"""The policy registry: every policy, built-in or not, comes from the `arena.policies` group.

Entry points are read lazily, on the first lookup. Set ARENA_PLUGINS to a comma-separated list
of distribution names to pin which third-party packages load (empty: only arena's own).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from typing import Any

from arena_cli.errors import ArenaError, SpecError, UnknownPolicyError
from arena_cli.policy import Policy

GROUP = "arena.policies"
ENV_PLUGINS = "ARENA_PLUGINS"
OWN_DISTRIBUTION = "arena-cli"
# A whole spec that names an existing file goes to the policy that reads such files.
FILE_POLICIES = {".pt": "dqn"}


@dataclass(frozen=True)
class PolicyEntry:
    name: str
    target: str  # "module:attribute"
    package: str
    version: str
    entry_point: EntryPoint

    @property
    def builtin(self) -> bool:
        return self.package == OWN_DISTRIBUTION

    def load(self) -> Any:
        try:
            return self.entry_point.load()
        except Exception as exc:
            raise SpecError(
                f"policy {self.name} (from {self.package} {self.version}) failed to import: "
                f"{type(exc).__name__}: {exc}"
            ) from None

    def help(self) -> str:
        factory = self.load()
        text = getattr(factory, "help", "") or (factory.__doc__ or "").strip()
        return text.splitlines()[0] if text else ""


_entries: dict[str, PolicyEntry] | None = None


def entries(refresh: bool = False) -> dict[str, PolicyEntry]:
    """Registered policies by name; arena's own first, a third-party name never shadows one."""
    global _entries
    if _entries is None or refresh:
        pinned = os.environ.get(ENV_PLUGINS)
        allowed = None if pinned is None else {p.strip() for p in pinned.split(",") if p.strip()}
        found: dict[str, PolicyEntry] = {}
        for ep in sorted(entry_points(group=GROUP), key=lambda e: _dist(e)[0] != OWN_DISTRIBUTION):
            package, version = _dist(ep)
            if package != OWN_DISTRIBUTION and allowed is not None and package not in allowed:
                continue
            found.setdefault(ep.name, PolicyEntry(ep.name, ep.value, package, version, ep))
        _entries = found
    return _entries


def _dist(ep: EntryPoint) -> tuple[str, str]:
    dist = ep.dist
    if dist is None:
        return "unknown", ""
    return dist.metadata["Name"] or "unknown", dist.version


def parse_spec(spec: str) -> tuple[str, str | None]:
    """Split `NAME[:ARG]` once on the first ':', unless the whole spec is an existing file."""
    if not spec or not spec.strip():
        raise SpecError("empty policy spec: give NAME or NAME:ARG, such as astar or random")
    path = Path(spec)
    if path.is_file():
        name = FILE_POLICIES.get(path.suffix)
        if name is None:
            raise SpecError(f"policy spec {spec!r} is a file; name the policy that reads it")
        return name, spec
    name, sep, arg = spec.partition(":")
    if not name:
        raise SpecError(f"policy spec {spec!r} has no name before ':'")
    return name, (arg if sep else None)


def make_policy(spec: str) -> Policy:
    """Create the policy a spec names; an unknown name lists the known ones."""
    name, arg = parse_spec(spec)
    known = entries()
    if name not in known:
        raise UnknownPolicyError(
            f"unknown policy {name!r} in spec {spec!r}: known policies are "
            f"{', '.join(sorted(known)) or 'none (is arena-cli installed?)'}"
        )
    factory = known[name].load()
    try:
        policy = factory(arg)
    except ArenaError:  # already one line of ours (a bad option, a missing checkpoint)
        raise
    except Exception as exc:
        raise SpecError(f"policy {spec}: {type(exc).__name__}: {exc}") from None
    if not (callable(getattr(policy, "reset", None)) and callable(getattr(policy, "act", None))):
        raise SpecError(f"policy {spec}: its factory did not return an object with reset and act")
    return policy


def describe_policy(spec: str, policy: Policy) -> dict[str, Any]:
    """What run.json records about a policy: its spec, origin and own metadata."""
    name, _ = parse_spec(spec)
    entry = entries()[name]
    info: dict[str, Any] = {"spec": spec, "package": entry.package, "version": entry.version}
    describe = getattr(policy, "describe", None)
    if callable(describe):
        info.update(describe())
    return info

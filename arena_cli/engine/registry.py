"""The policy registry: every policy, built-in or not, comes from the `arena.policies` group.

Entry points are read lazily, on the first lookup. Set ARENA_PLUGINS to a comma-separated list
of distribution names to pin which third-party packages load (empty: only arena's own).
"""

from __future__ import annotations

import json
import os
import unicodedata
import warnings
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from typing import Any

from arena_cli.base.errors import ArenaError, ArenaWarning, SpecError, UnknownPolicyError
from arena_cli.base.limits import DEFAULT_POLICY_TIMEOUT_S
from arena_cli.engine import guard
from arena_cli.engine.policy import Policy

GROUP = "arena.policies"
ENV_PLUGINS = "ARENA_PLUGINS"
OWN_DISTRIBUTION = "arena-cli"
# A whole spec that names an existing file goes to the policy that reads such files.
FILE_POLICIES = {".pt": "dqn", ".zip": "sb3"}
# control characters, line and paragraph separators, and the invisible format characters (a
# zero-width space would make two specs that look alike)
CONTROL_CATEGORIES = ("Cc", "Cf", "Zl", "Zp")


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
        """The factory (importing a plugin runs its code: guarded like any call into it)."""
        try:
            return guard.call(self.entry_point.load, timeout=DEFAULT_POLICY_TIMEOUT_S)
        except guard.PolicyCallError as exc:
            from arena_cli.engine.moved import moved_hint

            detail = exc.detail.removeprefix("raised ")
            raise SpecError(
                f"policy {self.name} (from {self.package} {self.version}) failed to import: "
                f"{detail}{moved_hint(detail)}"
            ) from None

    def help(self) -> str:
        factory = self.load()

        def text() -> str:
            found = getattr(factory, "help", "") or (factory.__doc__ or "")
            return str(found).strip()

        try:
            found = guard.call(text, timeout=DEFAULT_POLICY_TIMEOUT_S)
        except guard.PolicyCallError as exc:
            raise SpecError(f"policy {self.name}: its help {exc.detail}") from None
        return found.splitlines()[0] if found else ""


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
            if ep.name in found and found[ep.name].package == package:
                continue  # one distribution seen twice (a stale copy of its metadata)
            if ep.name in found or not _nameable(ep.name):
                why = (
                    f"the name of {found[ep.name].package}'s policy, which comes first"
                    if ep.name in found
                    else "no name a spec can give (it is empty, or holds a ':' or a control "
                    "character)"
                )
                warnings.warn(
                    f"policy {ep.name!r} of {package} {version} is left out: {why}",
                    ArenaWarning,
                    stacklevel=2,
                )
                continue
            found[ep.name] = PolicyEntry(ep.name, ep.value, package, version, ep)
        _entries = found
    return _entries


def _nameable(name: str) -> bool:
    """A policy name a spec can give: NAME before the first ':', no character a spec refuses."""
    return (
        bool(name.strip())
        and ":" not in name
        and not any(unicodedata.category(c) in CONTROL_CATEGORIES for c in name)
    )


def _dist(ep: EntryPoint) -> tuple[str, str]:
    dist = ep.dist
    if dist is None:
        return "unknown", ""
    return dist.metadata["Name"] or "unknown", dist.version


def parse_spec(spec: str) -> tuple[str, str | None]:
    """Split `NAME[:ARG]` once on the first ':'.

    A registered NAME always wins, even when a file of that name lies in the working
    directory (a warning says how to choose the file: `./NAME`). Otherwise a whole spec that
    names an existing file goes to the policy that reads such files (`runs/a:b.pt`: dqn).
    """
    if not isinstance(spec, str) or not spec.strip():
        raise SpecError("empty policy spec: give NAME or NAME:ARG, such as astar or random")
    bad = next((c for c in spec if unicodedata.category(c) in CONTROL_CATEGORIES), None)
    if bad is not None:  # it would break every line and CSV row that names the policy
        raise SpecError(
            f"policy spec {ascii(spec)} holds an invisible or control character ({ascii(bad)})"
        )
    name, sep, arg = spec.partition(":")
    if name in entries():
        if Path(spec).exists():
            warnings.warn(
                f"policy spec {spec}: using the registered policy {name}; write "
                f"./{spec} for the file in this folder",
                ArenaWarning,
                stacklevel=2,
            )
        return name, (arg if sep else None)
    path = Path(spec)
    if path.is_file():
        file_policy = FILE_POLICIES.get(path.suffix)
        if file_policy is None:
            raise SpecError(f"policy spec {spec!r} is a file; name the policy that reads it")
        return file_policy, spec
    if not name:
        raise SpecError(f"policy spec {spec!r} has no name before ':'")
    return name, (arg if sep else None)


def make_policy(spec: str, timeout: float | None = DEFAULT_POLICY_TIMEOUT_S) -> Policy:
    """A fresh policy that the spec names; an unknown name lists the known ones.

    Creating it is a call into the policy's code: guarded, as every call is (guard.call).
    """
    name, arg = parse_spec(spec)
    known = entries()
    if name not in known:
        raise UnknownPolicyError(
            f"unknown policy {name!r} in spec {spec!r}: known policies are "
            f"{', '.join(sorted(known)) or 'none (is arena-cli installed?)'}"
        )
    factory = known[name].load()
    try:
        # arena's own one-line errors (a bad option, a missing checkpoint) pass through
        policy = guard.call(factory, arg, timeout=timeout, passthrough=(ArenaError,))
    except guard.PolicyCallError as exc:
        raise SpecError(f"policy {spec}: {exc.detail} while being created") from None
    if not (callable(getattr(policy, "reset", None)) and callable(getattr(policy, "act", None))):
        raise SpecError(f"policy {spec}: its factory did not return an object with reset and act")
    return policy


def describe_policy(
    spec: str, policy: Policy, timeout: float | None = DEFAULT_POLICY_TIMEOUT_S
) -> dict[str, Any]:
    """What run.json records about a policy: its spec, origin and own (JSON-safe) metadata."""
    name, _ = parse_spec(spec)
    entry = entries()[name]
    info: dict[str, Any] = {"spec": spec, "package": entry.package, "version": entry.version}
    describe = getattr(policy, "describe", None)
    if callable(describe):
        try:
            own = guard.call(describe, timeout=timeout)
        except guard.PolicyCallError as exc:
            raise SpecError(f"policy {spec}: describe() {exc.detail}") from None
        if not isinstance(own, dict):
            raise SpecError(
                f"policy {spec}: describe() returned a {type(own).__name__}, not a dict"
            )
        try:
            own = json.loads(json.dumps(own, allow_nan=False))
        except (TypeError, ValueError, RecursionError) as exc:
            raise SpecError(
                f"policy {spec}: describe() returned data that is not plain "
                f"JSON ({type(exc).__name__})"
            ) from None
        info.update({k: v for k, v in own.items() if k not in info})
    return info

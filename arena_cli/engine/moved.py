"""Where arena's flat modules of version 0.1 went when the package became layers: a plugin
that imports an old path is told the new one (arena_cli.engine.registry)."""

from __future__ import annotations

import re

MOVED = {
    "arena_cli.codes": "arena_cli.base.codes",
    "arena_cli.limits": "arena_cli.base.limits",
    "arena_cli.errors": "arena_cli.base.errors",
    "arena_cli.seeds": "arena_cli.base.seeds",
    "arena_cli.readonly": "arena_cli.base.readonly",
    "arena_cli.safeyaml": "arena_cli.base.safeyaml",
    "arena_cli.atomic": "arena_cli.base.atomic",
    "arena_cli.console": "arena_cli.base.console",
    "arena_cli.stats": "arena_cli.stats.intervals",
    "arena_cli.ratings": "arena_cli.stats.ratings",
    "arena_cli.sprt": "arena_cli.stats.sprt",
    "arena_cli.arena": "arena_cli.world.arena",
    "arena_cli.mapfile": "arena_cli.world.mapfile",
    "arena_cli.lidar_options": "arena_cli.world.lidar_options",
    "arena_cli.goals": "arena_cli.world.goals",
    "arena_cli.exposure": "arena_cli.world.exposure",
    "arena_cli.sensing.figure": "arena_cli.output.scan",
    "arena_cli.sensing.lidar": "arena_cli.world.sensing.lidar",
    "arena_cli.sensing.detect": "arena_cli.world.sensing.detect",
    "arena_cli.sensing.fusion": "arena_cli.world.sensing.fusion",
    "arena_cli.sensing.evaluate": "arena_cli.world.sensing.evaluate",
    "arena_cli.sensing": "arena_cli.world.sensing",
    "arena_cli.policy": "arena_cli.engine.policy",
    "arena_cli.guard": "arena_cli.engine.guard",
    "arena_cli.observers": "arena_cli.engine.observers",
    "arena_cli.engine": "arena_cli.engine.lockstep",
    "arena_cli.opponent": "arena_cli.engine.opponent",
    "arena_cli.registry": "arena_cli.engine.registry",
    "arena_cli.prepare": "arena_cli.engine.prepare",
    "arena_cli.search": "arena_cli.engine.search",
    "arena_cli.tactics": "arena_cli.engine.tactics",
    "arena_cli.settings": "arena_cli.jobs.settings",
    "arena_cli.chunks": "arena_cli.jobs.chunks",
    "arena_cli.backends": "arena_cli.jobs.backends",
    "arena_cli.runner": "arena_cli.jobs.runner",
    "arena_cli.rundir": "arena_cli.jobs.rundir",
    "arena_cli.results": "arena_cli.jobs.results",
    "arena_cli.runs": "arena_cli.jobs.run",
    "arena_cli.tournament": "arena_cli.jobs.tournament, settings and standings",
    "arena_cli.duel": "arena_cli.jobs.duel (its settings: arena_cli.jobs.settings)",
    "arena_cli.check": "arena_cli.jobs.check",
    "arena_cli.conformance": "arena_cli.jobs.conformance",
    "arena_cli.paths": "arena_cli.jobs.trajectories",
    "arena_cli.stops": "arena_cli.jobs.stops",
    "arena_cli.replay": "arena_cli.output.replay_facts, replay_gif and replay_player",
    "arena_cli.report": "arena_cli.output.report_models, report_pages and report_figures",
    "arena_cli.plots": "arena_cli.output.plots",
    "arena_cli.dqn.replay": "arena_cli.learn.dqn.memory",
    "arena_cli.dqn.checkpoint": "arena_cli.learn.dqn.checkpoint",
    "arena_cli.dqn.config": "arena_cli.learn.dqn.config",
    "arena_cli.dqn.features": "arena_cli.learn.dqn.features",
    "arena_cli.dqn.greedy": "arena_cli.learn.dqn.greedy",
    "arena_cli.dqn.log": "arena_cli.learn.dqn.log",
    "arena_cli.dqn.network": "arena_cli.learn.dqn.network",
    "arena_cli.dqn.rewards": "arena_cli.learn.dqn.rewards",
    "arena_cli.dqn.trainer": "arena_cli.learn.dqn.trainer",
    "arena_cli.dqn": "arena_cli.learn.dqn",
    "arena_cli.envs.checks": "arena_cli.learn.envs.checks",
    "arena_cli.envs.core": "arena_cli.learn.envs.core",
    "arena_cli.envs.parallel": "arena_cli.learn.envs.parallel",
    "arena_cli.envs.render": "arena_cli.learn.envs.render",
    "arena_cli.envs.sb3": "arena_cli.learn.envs.sb3",
    "arena_cli.envs.team": "arena_cli.learn.envs.team",
    "arena_cli.envs.vector": "arena_cli.learn.envs.vector",
    "arena_cli.envs": "arena_cli.learn.envs",
    "arena_cli.cli": "arena_cli.cli.app",
    "arena_cli.tables": "arena_cli.cli.tables",
    "arena_cli.outputs": "arena_cli.cli.outputs",
    "arena_cli.commands.bench": "arena_cli.cli.commands.bench",
    "arena_cli.commands.check": "arena_cli.cli.commands.check",
    "arena_cli.commands.common": "arena_cli.cli.commands.common",
    "arena_cli.commands.maps": "arena_cli.cli.commands.maps",
    "arena_cli.commands.options": "arena_cli.cli.commands.options",
    "arena_cli.commands.paths": "arena_cli.cli.commands.plot_paths",
    "arena_cli.commands.policies": "arena_cli.cli.commands.policies",
    "arena_cli.commands.progress": "arena_cli.cli.commands.progress",
    "arena_cli.commands.replay": "arena_cli.cli.commands.watch",
    "arena_cli.commands.run": "arena_cli.cli.commands.run",
    "arena_cli.commands.sense": "arena_cli.cli.commands.sense",
    "arena_cli.commands.tournament": "arena_cli.cli.commands.tournament",
    "arena_cli.commands.train": "arena_cli.cli.commands.train",
    "arena_cli.commands": "arena_cli.cli.commands",
}
_NAMED = re.compile(r"(?:No module named|from) '(arena_cli(?:\.\w+)+)'")


def moved_hint(detail: str) -> str:
    """ " (arena_cli.policy is now arena_cli.engine.policy)" for an import error's text that
    names a moved module; "" otherwise."""
    found = _NAMED.search(detail)
    old = found.group(1) if found else None
    if old not in MOVED:
        return ""
    return f" ({old} is now {MOVED[old]}; docs/architecture.md lists the layers)"

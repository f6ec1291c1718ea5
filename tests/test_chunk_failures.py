"""A chunk that cannot be played is that chunk's failure, not a crash: a checkpoint replaced
while its job plays, a map where no spawn draw fits."""

from __future__ import annotations

import shutil
from pathlib import Path


def test_a_checkpoint_replaced_while_a_job_plays_fails_its_next_chunk(tmp_path):
    from arena_cli.engine.prepare import describe_specs, read_map
    from arena_cli.jobs import chunks
    from arena_cli.jobs.chunks import Chunk, Job, Matchup
    from arena_cli.jobs.runner import pinned

    checkpoints = Path(__file__).parents[1] / "policies" / "checkpoints"
    model = tmp_path / "m.pt"
    shutil.copy(checkpoints / "model1.pt", model)
    source = read_map("icra2019")
    spec = f"dqn:{model}"
    described = describe_specs([spec, "stop"], [source], None)
    matchup = Matchup(spec, "stop", source.sha256, 50)
    job = Job({source.sha256: source}, (matchup,), None, pinned(described))
    assert chunks.play_chunk(job, Chunk(0, 0, 0, 4, 1)).failure is None
    shutil.copy(checkpoints / "model2.pt", model)  # a new training run saved over it
    failure = chunks.play_chunk(job, Chunk(0, 0, 4, 8, 1)).failure
    assert failure is not None and "its file changed while the job was played" in failure


def test_a_spawn_no_draw_finds_is_a_chunk_failure_not_a_crash(monkeypatch):
    from arena_cli.engine import lockstep as engine
    from arena_cli.engine.prepare import read_map
    from arena_cli.jobs import chunks
    from arena_cli.jobs.chunks import Chunk, Job, Matchup

    source = read_map("icra2019")
    job = Job({source.sha256: source}, (Matchup("stop", "stop", source.sha256, 50),), None)
    monkeypatch.setattr(engine, "MAX_SPAWN_TRIES", 0)  # as on a map where draws rarely fit
    failure = chunks.play_chunk(job, Chunk(0, 0, 0, 4, 1)).failure
    assert failure is not None and "no spawn without a 2 vs 1 found" in failure
    assert "round 0, match 0" in failure

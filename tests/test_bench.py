"""arena bench's measurements return real, positive figures (speed itself is not asserted)."""

from __future__ import annotations

from arena_cli.bench import engine_throughput, plan_times, round_time


def test_engine_throughput_counts_robot_steps():
    m = engine_throughput(10, repeats=2)
    assert m.unit == "robot-steps/s" and m.value > 0 and len(m.samples) == 2


def test_plan_times_cover_every_position():
    single, batched = plan_times(positions=40)
    assert len(single.samples) == 40 and single.p95 >= single.value > 0
    assert batched.value > 0


def test_round_time_plays_a_round():
    assert round_time("random", "stop", repeats=1, matches=10).value > 0


def test_observability_cost_is_a_ratio_of_real_rounds():
    from arena_cli.bench import observability_cost

    m = observability_cost("lidar", repeats=2, matches=10)
    assert m.unit == "x" and len(m.samples) == 2 and all(r > 0 for r in m.samples)
    assert m.target == "<= 3" and m.met == (m.value <= 3)


def test_gif_time_writes_the_gif_of_a_200_step_match():
    from arena_cli.bench import gif_time

    m = gif_time(repeats=1)
    assert m.name == "replay GIF of a 200-step match" and m.unit == "s" and m.value > 0
    assert m.met == (m.value <= 5)

"""The lidar sensing pipeline (arena_cli.world.sensing): ray ranges, circles, filters, fusion."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from arena_cli.world.arena import build_arena
from arena_cli.world.mapfile import load_map
from arena_cli.world.sensing.detect import (
    KEPT,
    WALL,
    Detections,
    Detector,
    DetectSettings,
    _refine,
    in_wall,
    secant_centre,
)
from arena_cli.world.sensing.fusion import (
    FusionSettings,
    MatchSensing,
    TrackState,
    fuse,
    nearest_free_cell,
    team_candidates,
)
from arena_cli.world.sensing.lidar import (
    LidarSettings,
    ScanNoise,
    disc_ranges,
    lidar_tables,
    match_noise_key,
    scan,
    scan_keys,
    static_ranges,
    true_ranges,
)
from tests.conftest import cells, make_arena

OTHERS = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])


@pytest.fixture(scope="module")
def icra():
    arena = build_arena(load_map("icra2019"))
    return arena, Detector(lidar_tables(arena))


# --- ray ranges ------------------------------------------------------------------------------
def slab_range(walls: np.ndarray, origin, angle: float, max_range: float) -> float:
    """First entry into a closed wall square or out of the layout, by the slab method."""
    h, w = walls.shape
    ox, oy = origin
    dx, dy = np.cos(angle), np.sin(angle)
    # leaving the layout [0, w] x [0, h]: the nearest positive exit parameter
    exits = [t for t in ((0 - ox) / dx, (w - ox) / dx, (0 - oy) / dy, (h - oy) / dy) if t > 0]
    best = min(exits)
    for y, x in zip(*np.nonzero(walls), strict=True):
        tx = sorted(((x - ox) / dx, (x + 1 - ox) / dx))
        ty = sorted(((y - oy) / dy, (y + 1 - oy) / dy))
        t_in, t_out = max(tx[0], ty[0]), min(tx[1], ty[1])
        if t_in <= t_out and t_out > 0:
            best = min(best, max(t_in, 0.0))
    return best if best <= max_range else np.inf


@st.composite
def small_maps(draw):
    w, h = draw(st.integers(2, 7)), draw(st.integers(2, 6))
    walls = np.array(draw(st.lists(st.booleans(), min_size=w * h, max_size=w * h))).reshape(h, w)
    free = np.argwhere(~walls)
    if not len(free):
        walls[0, 0] = False
        free = np.array([[0, 0]])
    y, x = free[draw(st.integers(0, len(free) - 1))]
    return walls, (x + 0.5, y + 0.5)


@settings(max_examples=60, deadline=None)
@given(
    small_maps(),
    st.lists(st.floats(0.0, 2 * np.pi, exclude_max=True), min_size=1, max_size=8),
    st.floats(1.0, 12.0),
)
def test_static_ranges_match_the_slab_method(world, angles, max_range):
    walls, origin = world
    # a ray exactly along a grid line or through a lattice corner is a tie both methods may
    # break differently; the lidar's beams never do that (half-beam offset)
    angles = [a for a in angles if min(abs(np.cos(a)), abs(np.sin(a))) > 1e-6]
    assume(angles)
    got = static_ranges(walls, np.array([origin]), np.array(angles), max_range)[0]
    want = [slab_range(walls, origin, a, max_range) for a in angles]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(0.1, 2.0),
    st.floats(0, 2 * np.pi),
    st.floats(-0.99, 0.99),
)
def test_disc_ranges_match_the_analytic_formula(cx, cy, radius, phi, offset):
    d = np.hypot(cx, cy)
    assume(d > radius * 1.001)
    # a ray at angle theta from the disc's direction hits where the line enters the disc:
    # t = d cos(a) - sqrt(R^2 - d^2 sin^2(a)), a = theta - atan2(cy, cx)
    alpha = np.arcsin(radius / d) * offset
    theta = np.arctan2(cy, cx) + alpha
    got = disc_ranges(
        np.zeros((1, 2)), np.array([theta, theta + np.pi]), np.array([[cx, cy]]), radius
    )[0]
    want = d * np.cos(alpha) - np.sqrt(radius**2 - (d * np.sin(alpha)) ** 2)
    assert got[0] == pytest.approx(want, abs=1e-9)
    assert got[1] == np.inf  # pointing away


def test_true_ranges_are_walls_and_the_nearest_disc(icra):
    arena, det = icra
    tb = det.tables
    rng = np.random.default_rng(1)
    obs = rng.choice(arena.n_cells, 6, replace=False)
    others = np.stack(
        [rng.choice(np.setdiff1d(np.arange(arena.n_cells), [o]), 3, replace=False) for o in obs]
    )
    got = true_ranges(tb, obs, others)
    for i, o in enumerate(obs):
        origin = tb.centres[[o]]
        discs = [
            disc_ranges(origin, tb.angles, tb.centres[[c]], tb.settings.robot_radius)[0]
            for c in others[i]
        ]
        want = np.minimum.reduce([tb.static[o].astype(np.float64), *discs])
        want = np.where(want <= tb.settings.max_range, want, np.inf)
        np.testing.assert_allclose(got[i], want, rtol=1e-6)


def test_a_robot_never_sees_itself_and_every_beam_ends_at_the_border():
    arena = make_arena("""
        ....
        ....
    """)
    tb = lidar_tables(arena, LidarSettings.for_map(arena.spec, beams=64))
    r = true_ranges(tb, cells(arena, (1, 0)), np.full((1, 1), -1))
    assert np.isfinite(r).all() and (r > 0.49).all()  # the border, never its own disc


def test_noise_and_dropouts_come_from_the_given_arrays(icra):
    arena, det = icra
    tb = det.tables
    obs, others = cells(arena, (3, 3)), cells(arena, (8, 3))[None, :]
    exact = scan(tb, obs, others, ScanNoise.none(1, tb.settings))
    np.testing.assert_array_equal(exact, true_ranges(tb, obs, others))
    noise = ScanNoise(np.ones((1, tb.beams), np.float32), np.zeros((1, tb.beams), bool))
    noise.dropout[0, :10] = True
    noisy = scan(tb, obs, others, noise)
    assert np.isinf(noisy[0, :10]).all()
    ok = np.isfinite(noisy[0, 10:])
    sigma = tb.settings.sigma(exact[0, 10:][ok])
    np.testing.assert_allclose(noisy[0, 10:][ok], exact[0, 10:][ok] + sigma, rtol=1e-6)


def test_per_scan_generators_give_per_scan_noise():
    s = LidarSettings(beams=64)
    a = ScanNoise.draw([np.random.default_rng(i) for i in (4, 5)], s)
    b = ScanNoise.draw([np.random.default_rng(5)], s)
    np.testing.assert_array_equal(a.normal[1:], b.normal)
    np.testing.assert_array_equal(a.dropout[1:], b.dropout)
    assert a.normal.shape == (2, 64) and a.dropout.dtype == bool


def test_default_settings_follow_the_datasheet_and_the_map():
    spec = load_map("icra2019")
    s = LidarSettings.for_map(spec)
    assert s.max_range == spec.vision_range == 32.0
    assert s.min_range == pytest.approx(0.8)  # 0.2 m
    assert s.robot_radius == pytest.approx(0.9)  # 0.225 m, half a 450 mm wide chassis
    assert 1600 % s.beams == 0  # a submultiple of the A3's 1600 samples a turn
    # 1 % of range up to 3 m (12 cells), read as a 2-sigma bound
    assert s.sigma(np.float32(10.0)) == pytest.approx(0.5 * 0.01 * 10.0)
    assert s.sigma(np.float32(30.0)) == pytest.approx(0.5 * 0.025 * 30.0)


# --- circles and filters ---------------------------------------------------------------------
@settings(max_examples=50, deadline=None)
@given(st.floats(3, 25), st.floats(0, 2 * np.pi), st.floats(0.5, 1.2), st.floats(0.2, 0.95))
def test_a_circle_from_points_on_a_known_disc_recovers_its_centre(dist, bearing, radius, span):
    centre = dist * np.array([np.cos(bearing), np.sin(bearing)])
    # the near side of the disc as the sensor at the origin sees it, `span` of its half-width
    alpha = np.arcsin(radius / dist) * span
    theta = bearing + np.linspace(-alpha, alpha, 15)
    t = disc_ranges(np.zeros((1, 2)), theta, centre[None, :], radius)[0]
    x, y = t * np.cos(theta), t * np.sin(theta)
    cx, cy = secant_centre(x[:1], y[:1], x[-1:], y[-1:], 0.0, 0.0, radius)
    assert np.hypot(cx[0] - centre[0], cy[0] - centre[1]) < 1e-6
    ss, se = np.array([0]), np.array([14])
    fx, fy = _refine(x, y, ss, se, cx, cy, radius, 3)  # an exact start stays exact
    assert np.hypot(fx[0] - centre[0], fy[0] - centre[1]) < 1e-6
    # from a displaced start it comes back, where the arc is wide enough to say where
    fx, fy = _refine(x, y, ss, se, cx + 0.05, cy - 0.05, radius, 8)
    if span >= 0.5:
        assert np.hypot(fx[0] - centre[0], fy[0] - centre[1]) < 0.02


def test_fitting_all_points_beats_the_two_end_points_under_noise():
    rng = np.random.default_rng(3)
    radius, centre = 0.9, np.array([10.0, 0.0])
    alpha = np.arcsin(radius / 10.0) * 0.9
    theta = np.linspace(-alpha, alpha, 15)
    t = disc_ranges(np.zeros((1, 2)), theta, centre[None, :], radius)[0]
    noisy = t[None, :] + 0.05 * rng.standard_normal((200, 15))  # 200 scans in one batch
    x, y = (noisy * np.cos(theta)).ravel(), (noisy * np.sin(theta)).ravel()
    ss, se = np.arange(200) * 15, np.arange(200) * 15 + 14
    sx, sy = secant_centre(x[ss], y[ss], x[se], y[se], 0.0, 0.0, radius)
    rx, ry = _refine(x, y, ss, se, sx, sy, radius, 3)
    secant_err = np.hypot(sx - centre[0], sy - centre[1]).mean()
    fit_err = np.hypot(rx - centre[0], ry - centre[1]).mean()
    assert fit_err < 0.8 * secant_err


def test_the_detector_finds_a_robot_in_the_open():
    arena = build_arena(load_map("open"))
    det = Detector(lidar_tables(arena))
    obs, enemy = cells(arena, (4, 10)), cells(arena, (20, 6))
    noise = ScanNoise.none(1, det.tables.settings)
    stages = det.detect_ranges(obs, scan(det.tables, obs, enemy[None, :], noise))
    kept = stages.detections.only_kept()
    assert len(kept) == 1
    np.testing.assert_allclose(kept.xy[0], [20.5, 6.5], atol=0.05)


def test_a_robot_straddling_the_first_beam_is_one_detection():
    arena = build_arena(load_map("open"))
    det = Detector(lidar_tables(arena))
    # beam 0 points along +x: a robot straight to the right spans the end of the turn
    obs, enemy = cells(arena, (4, 10)), cells(arena, (12, 10))
    keys = np.array([7], dtype=np.uint64)
    d = det.sense(obs, enemy[None, :], keys).only_kept()
    assert len(d) == 1
    np.testing.assert_allclose(d.xy[0], [12.5, 10.5], atol=0.2)


def test_two_touching_robots_are_two_detections():
    arena = build_arena(load_map("open"))
    det = Detector(lidar_tables(arena))
    # 2 cells apart side by side, 10 away: one cluster whose two arcs meet in a shallow notch
    obs, enemies = cells(arena, (10, 4)), cells(arena, (9, 14), (11, 14))[None, :]
    ranges = scan(det.tables, obs, enemies, ScanNoise.none(1, det.tables.settings))
    kept = det.detect_ranges(obs, ranges).detections.only_kept()
    assert len(kept) == 2
    np.testing.assert_allclose(
        kept.xy[np.argsort(kept.xy[:, 0])], [[9.5, 14.5], [11.5, 14.5]], atol=0.1
    )
    # the end-point fit alone leaves one segment too long for a robot: no circle at all
    alone = det.with_settings(split_robots=False).detect_ranges(obs, ranges).detections
    assert not alone.kept.any()


def test_background_between_two_points_separates_their_clusters():
    from arena_cli.world.sensing.detect import Points, _breaks

    beams = np.array([10, 11, 13, 20, 21])
    x = 0.01 * np.arange(5.0)  # all close together in space
    pts = Points(np.zeros(5, np.int64), beams, np.ones(5), x, np.zeros(5), np.zeros(5))
    link = np.full(5, 1.0)
    assert _breaks(pts, link, 800, 2).tolist() == [True, False, False, True, False]
    assert _breaks(pts, link, 800, 0).tolist() == [True, False, False, False, False]


def test_wall_filter_drops_a_circle_centred_in_a_wall_and_keeps_one_in_free_space():
    walls = np.zeros((5, 6), bool)
    walls[2, 3] = True
    pts = np.array([[3.5, 2.5], [1.5, 1.5], [-0.5, 2.0], [3.05, 2.5], [2.9, 2.5]])
    np.testing.assert_array_equal(in_wall(walls, pts), [True, False, True, True, False])
    # a margin asks for depth (> 0) or allows a band around the wall (< 0)
    np.testing.assert_array_equal(in_wall(walls, pts, 0.2), [True, False, True, False, False])
    np.testing.assert_array_equal(in_wall(walls, pts, -0.2), [True, False, True, True, True])


def test_the_paper_pipeline_turns_a_pillar_face_into_a_circle_the_wall_filter_drops():
    arena = make_arena("""
        ............
        ............
        ........#...
        ............
        ............
    """)
    tables = lidar_tables(arena, LidarSettings.for_map(arena.spec, dropout=0.0))
    obs = cells(arena, (2, 2))
    noise = ScanNoise.none(1, tables.settings)
    ranges = scan(tables, obs, np.full((1, 1), -1), noise)
    paper = Detector(tables, DetectSettings.paper())
    det = paper.detect_ranges(obs, ranges).detections
    near_pillar = np.hypot(*(det.xy - [8.5, 2.5]).T) < 1.0
    assert near_pillar.any() and (det.status[near_pillar] == WALL).all()
    unfiltered = paper.with_settings(wall_filter=False).detect_ranges(obs, ranges).detections
    assert (unfiltered.status[np.hypot(*(unfiltered.xy - [8.5, 2.5]).T) < 1.0] == KEPT).any()
    # with the known-map background removed there is nothing to detect at all
    assert not len(Detector(tables).detect_ranges(obs, ranges).detections)


# --- determinism and batching ----------------------------------------------------------------
def _batch(arena, seeds, step=0):
    from arena_cli.engine.lockstep import match_spawn

    c = np.array([match_spawn(arena, s) for s in seeds])
    keys = scan_keys(np.array([match_noise_key(s) for s in seeds], dtype=np.uint64), step)
    return c, c.reshape(-1), c[:, OTHERS].reshape(-1, 3), keys


def _same(a: Detections, b: Detections) -> None:
    for f in ("scan", "xy", "points", "status"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def test_sensing_is_deterministic_and_independent_of_the_batch(icra):
    arena, det = icra
    c, obs, others, keys = _batch(arena, range(12))
    first = det.sense(obs, others, keys)
    _same(first, det.sense(obs, others, keys))
    # one scan alone senses what it senses in the batch
    for s in range(len(obs)):
        alone = det.sense(obs[[s]], others[[s]], keys[[s]])
        mine = first.scan == s
        np.testing.assert_array_equal(alone.xy, first.xy[mine])


def test_the_sparse_path_equals_the_dense_one(icra):
    arena, det = icra
    for step in range(3):
        _, obs, others, keys = _batch(arena, range(20, 45), step)
        sparse = det.sense(obs, others, keys)
        noise = det.tables.noise_from_keys(keys)
        dense = det.detect_ranges(obs, scan(det.tables, obs, others, noise)).detections
        _same(sparse, dense)


def test_scan_keys_depend_on_match_step_and_robot_only():
    mk = np.array([match_noise_key(s) for s in (1, 2, 3)], dtype=np.uint64)
    k = scan_keys(mk, 5)
    assert len(set(k.tolist())) == 12
    np.testing.assert_array_equal(scan_keys(mk[1:2], 5), k[4:8])
    assert not np.array_equal(scan_keys(mk, 6), k)
    assert match_noise_key(1) == match_noise_key(1) != match_noise_key(2)


# --- fusion and tracking ---------------------------------------------------------------------
ARENA = make_arena("\n".join(["." * 20] * 12))


def _det(rows):
    """Detections from (scan, x, y, points) rows, all kept."""
    rows = np.array(rows, dtype=float).reshape(-1, 4)
    n = len(rows)
    return Detections(
        rows[:, 0].astype(np.int64),
        rows[:, 1:3],
        rows[:, 3].astype(np.int64),
        np.zeros(n, np.int64),
        np.zeros(n, np.int64),
    )


OWN = cells(ARENA, (2, 2), (2, 8))[None, :]  # one team: robots at (2, 2) and (2, 8)
TEAM = np.array([0, 0])  # scans 0 and 1 are the team's two robots


def test_fusion_merges_both_robots_views_of_one_enemy_and_drops_the_ally():
    det = _det(
        [
            (0, 10.4, 5.5, 10),
            (1, 10.6, 5.6, 30),  # one enemy, seen by both robots
            (0, 2.5, 8.4, 20),  # robot 0 sees its ally
        ]
    )
    cand, w = team_candidates(det, TEAM, ARENA.cells[OWN] + 0.5, FusionSettings())
    valid = w[0] > 0
    assert valid.sum() == 1
    np.testing.assert_allclose(cand[0, valid][0], [10.55, 5.575])  # weighted by points
    est, state = fuse(ARENA, det, TEAM, OWN, TrackState.new(1))
    assert est.known[0].tolist() == [True, False]
    assert est.cells[0, 0] == ARENA.cell_id[5, 10] and est.cells[0, 1] == -1


def test_one_robots_two_nearby_detections_are_two_enemies():
    det = _det([(0, 10.5, 5.5, 10), (0, 11.4, 5.5, 10)])
    cand, w = team_candidates(det, TEAM, ARENA.cells[OWN] + 0.5, FusionSettings())
    assert (w[0] > 0).sum() == 2


def test_unknown_slots_stay_unknown_until_detected_and_known_ones_are_kept():
    state = TrackState.new(1)
    est, state = fuse(ARENA, _det([]), TEAM, OWN, state)
    assert not est.known.any() and (est.cells == -1).all() and np.isnan(est.xy).all()
    est, state = fuse(ARENA, _det([(0, 12.5, 3.5, 9)]), TEAM, OWN, state)
    assert est.known[0].tolist() == [True, False]
    for _ in range(3):  # not seen: the last estimate stays, and ages
        est, state = fuse(ARENA, _det([]), TEAM, OWN, state)
    assert est.known[0].tolist() == [True, False] and not est.seen.any()
    np.testing.assert_allclose(est.xy[0, 0], [12.5, 3.5])
    assert state.age[0, 0] == 3
    # a detection far from slot 0 starts slot 1
    est, state = fuse(ARENA, _det([(1, 5.5, 10.5, 9)]), TEAM, OWN, state)
    assert est.known[0].all()
    np.testing.assert_allclose(est.xy[0, 1], [5.5, 10.5])


def test_identities_stay_with_their_enemies_as_they_move():
    state = TrackState.new(1)
    a, b = np.array([6.5, 5.5]), np.array([14.5, 7.5])
    est, state = fuse(ARENA, _det([(0, *a, 10), (1, *b, 12)]), TEAM, OWN, state)
    slot_a = int(np.argmin(np.hypot(*(est.xy[0] - a).T)))
    for step in range(6):  # they walk towards each other and pass 2 cells apart
        a, b = a + [1, 0.0], b - [1, 0.0]
        rows = [(1, *b + [0.1, 0.1], 12), (0, *a - [0.1, 0], 10)]
        if step == 2:
            rows = rows[:1]  # enemy a is missed for a step
        est, state = fuse(ARENA, _det(rows), TEAM, OWN, state)
    np.testing.assert_allclose(est.xy[0, slot_a], a - [0.1, 0], atol=1e-9)
    np.testing.assert_allclose(est.xy[0, 1 - slot_a], b + [0.1, 0.1], atol=1e-9)


def test_a_track_gate_grows_while_the_enemy_is_unseen():
    fs = FusionSettings(track_gate=1.0, max_speed=1.0)
    state = TrackState.new(1)
    _, state = fuse(ARENA, _det([(0, 10.5, 5.5, 9)]), TEAM, OWN, state, fs)
    _, state = fuse(ARENA, _det([(0, 4.5, 2.5, 9)]), TEAM, OWN, state, fs)  # far: slot 1
    for _ in range(4):
        _, state = fuse(ARENA, _det([]), TEAM, OWN, state, fs)
    # 5 cells away after 4 unseen steps: inside 1 + 1 * (4 + 1)
    est, state = fuse(ARENA, _det([(0, 15.5, 5.5, 9)]), TEAM, OWN, state, fs)
    np.testing.assert_allclose(est.xy[0, 0], [15.5, 5.5])


def test_nearest_free_cell_of_points_in_walls():
    arena = make_arena("""
        ...
        .#.
        ...
    """)
    got = nearest_free_cell(arena, np.array([[0.2, 0.3], [1.4, 1.5], [1.5, 1.9], [-3.0, 0.5]]))
    want = [arena.cell_id[0, 0], arena.cell_id[1, 0], arena.cell_id[2, 1], arena.cell_id[0, 0]]
    assert got.tolist() == want


def test_match_sensing_steps_all_matches_at_once(icra):
    arena, det = icra
    c, *_ = _batch(arena, range(6))
    keys = np.array([match_noise_key(s) for s in range(6)], dtype=np.uint64)
    ms = MatchSensing(det, keys)
    blue, red, raw = ms.step(c, 0)
    assert blue.xy.shape == (6, 2, 2) and red.cells.shape == (6, 2)
    # each team's known enemies are near true enemies
    centres = arena.cells + 0.5
    for est, enemy in ((blue, c[:, 2:]), (red, c[:, :2])):
        for m in range(6):
            for k in np.flatnonzero(est.known[m]):
                assert np.hypot(*(centres[enemy[m]] - est.xy[m, k]).T).min() < 1.0
    # a second MatchSensing replays the same step identically
    again = MatchSensing(det, keys).step(c, 0)
    np.testing.assert_array_equal(again[0].xy, blue.xy)
    ms.restart(np.array([0]))
    assert not ms.state.known[[0, 1]].any()
    # a finished match neither scans nor changes; the others go on as in a full step
    ms2 = MatchSensing(det, keys)
    ms2.step(c, 0)
    active = np.array([True, False, True, True, False, True])
    b2, r2, _ = ms2.step(c, 1, active)
    full = MatchSensing(det, keys)
    full.step(c, 0)
    b3, _, _ = full.step(c, 1)
    np.testing.assert_array_equal(b2.xy[active], b3.xy[active])
    np.testing.assert_array_equal(b2.xy[~active], blue.xy[~active])


# --- the pillar map ----------------------------------------------------------------------------
def test_the_pillar_map_loads_with_many_small_pillars():
    from scipy.ndimage import label

    spec = load_map("maps/pillars.yaml")
    assert (spec.name, spec.width, spec.height) == ("pillars", 32, 20)
    pieces, count = label(spec.walls)
    sizes = np.bincount(pieces.ravel())[1:]
    assert count >= 30 and sizes.max() <= 2
    assert label(~spec.walls)[1] == 1


def test_settings_replace_keeps_frozen_dataclasses_hashable():
    s = LidarSettings()
    assert hash(replace(s, beams=400)) != hash(s) or replace(s, beams=400) != s


def test_evaluation_reports_json_figures(icra):
    import json

    from arena_cli.engine.lockstep import match_spawn
    from arena_cli.world.sensing.evaluate import evaluate

    arena, det = icra
    cells = np.array([match_spawn(arena, s) for s in range(40)])
    report = json.loads(json.dumps(evaluate(arena, det, range(40), cells)))
    for who in ("single_robot", "fused_pair"):
        r = report[who]
        assert 0.9 <= r["precision"] <= 1 and 0.8 <= r["recall"] <= 1
        assert r["recall_exposed"] >= r["recall"] and r["mean_error"] < 0.3
        assert sum(b["enemies_in_sight"] for b in r["bands"]) == r["enemies_in_sight"]

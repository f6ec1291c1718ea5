"""Detector evaluation over random spawns: precision, recall and position error.

Design (what each measure counts): docs/perception.md#the-detector
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict

import numpy as np

from arena_cli.base.codes import ROBOT_TEAMS, ROBOTS
from arena_cli.world.arena import Arena
from arena_cli.world.sensing.detect import Detector
from arena_cli.world.sensing.fusion import FusionSettings, team_candidates
from arena_cli.world.sensing.lidar import (
    match_noise_key,
    scan_keys,
    true_ranges,
)

BANDS = (0.0, 4.0, 8.0, 16.0, 24.0, 32.0)
# for each robot (ROBOTS order): the three others, its ally, its two enemies
_OTHERS = np.array([[j for j in range(len(ROBOTS)) if j != i] for i in range(len(ROBOTS))])
_ALLY = np.array([next(j for j in team.members if j != i) for i, team in enumerate(ROBOT_TEAMS)])
_ENEMIES = np.array([team.other.members for team in ROBOT_TEAMS])


def _match(pred: np.ndarray, truth: np.ndarray, radius: float):
    """Greedy one-to-one matching: (pred matched mask, truth -> pred index or -1, errors)."""
    pred_ok = np.zeros(len(pred), bool)
    truth_to = np.full(len(truth), -1)
    err = np.full(len(truth), np.nan)
    if len(pred) == 0:
        return pred_ok, truth_to, err
    d = np.linalg.norm(pred[:, None, :] - truth[None, :, :], axis=2)
    for _ in range(min(len(pred), len(truth))):
        i, j = np.unravel_index(np.argmin(d), d.shape)
        if not d[i, j] <= radius:
            break
        pred_ok[i], truth_to[j], err[j] = True, i, d[i, j]
        d[i, :] = np.inf
        d[:, j] = np.inf
    return pred_ok, truth_to, err


class _Tally:
    def __init__(self, bands: Sequence[float]) -> None:
        self.bands = np.asarray(bands, float)
        nb = len(bands) - 1
        self.tp = self.fp = 0
        self.vis = self.hit = 0
        self.exp = self.exp_hit = 0
        self.errors: list[float] = []
        self.b_vis = np.zeros(nb, int)
        self.b_hit = np.zeros(nb, int)
        self.b_tp = np.zeros(nb, int)
        self.b_pred = np.zeros(nb, int)
        self.b_err: list[list[float]] = [[] for _ in range(nb)]

    def band(self, dist: float) -> int:
        return int(
            np.clip(np.searchsorted(self.bands, dist, side="right") - 1, 0, len(self.bands) - 2)
        )

    def add(self, pred, pred_dist, truth, truth_dist, visible, radius, exposed):
        ok, to, err = _match(pred, truth, radius)
        self.tp += int(ok.sum())
        self.fp += int((~ok).sum())
        for p, good in zip(pred_dist, ok, strict=True):
            b = self.band(p)
            self.b_pred[b] += 1
            self.b_tp[b] += int(good)
        for j in range(len(truth)):
            if not visible[j]:
                continue
            if exposed[j]:
                self.exp += 1
                self.exp_hit += int(to[j] >= 0)
            b = self.band(truth_dist[j])
            self.vis += 1
            self.b_vis[b] += 1
            if to[j] >= 0:
                self.hit += 1
                self.b_hit[b] += 1
                self.errors.append(float(err[j]))
                self.b_err[b].append(float(err[j]))

    def report(self) -> dict:
        def stats(errs):
            if not errs:
                return {"mean_error": None, "p95_error": None}
            e = np.asarray(errs)
            return {
                "mean_error": round(float(e.mean()), 4),
                "p95_error": round(float(np.percentile(e, 95)), 4),
            }

        def ratio(a, b):
            return round(a / b, 4) if b else None

        bands = []
        for i in range(len(self.bands) - 1):
            bands.append(
                {
                    "band": [float(self.bands[i]), float(self.bands[i + 1])],
                    "enemies_in_sight": int(self.b_vis[i]),
                    "recall": ratio(int(self.b_hit[i]), int(self.b_vis[i])),
                    "predictions": int(self.b_pred[i]),
                    "precision": ratio(int(self.b_tp[i]), int(self.b_pred[i])),
                    **stats(self.b_err[i]),
                }
            )
        return {
            "predictions": self.tp + self.fp,
            "precision": ratio(self.tp, self.tp + self.fp),
            "enemies_in_sight": self.vis,
            "recall": ratio(self.hit, self.vis),
            "enemies_in_sight_and_exposed": self.exp,
            "recall_exposed": ratio(self.exp_hit, self.exp),
            **stats(self.errors),
            "bands": bands,
        }


def evaluate(
    arena: Arena,
    detector: Detector,
    seeds: Sequence[int],
    cells: np.ndarray,
    *,
    fusion: FusionSettings | None = None,
    match_radius: float = 1.0,
    bands: Sequence[float] = BANDS,
    step: int = 0,
) -> dict:
    """Precision, recall and error of one robot and of the fused pair (JSON-able dict), over
    the (S, 4) spawn `cells` of the matches with these seeds (whose noise the scans take)."""
    fusion = FusionSettings() if fusion is None else fusion
    cells = np.asarray(cells, dtype=np.int64)
    b = len(cells)
    keys = scan_keys(np.array([match_noise_key(s) for s in seeds], dtype=np.uint64), step)
    observer = cells.reshape(-1)
    others = cells[:, _OTHERS].reshape(4 * b, 3)
    det = detector.sense(observer, others, keys)
    exposed = _exposed(detector, observer, others, cells[:, _ENEMIES].reshape(4 * b, 2))
    centres = arena.cells + 0.5
    kept = det.only_kept()
    single, fused = _Tally(bands), _Tally(bands)
    order = np.argsort(kept.scan, kind="stable")
    bounds = np.searchsorted(kept.scan[order], np.arange(4 * b + 1))
    for s in range(4 * b):
        m, i = divmod(s, 4)
        idx = order[bounds[s] : bounds[s + 1]]
        pred = kept.xy[idx]
        me, ally = centres[cells[m, i]], centres[cells[m, _ALLY[i]]]
        pred = pred[np.linalg.norm(pred - ally, axis=1) >= fusion.ally_gate]
        truth = centres[cells[m, _ENEMIES[i]]]
        vis = arena.vision[cells[m, i], cells[m, _ENEMIES[i]]]
        single.add(
            pred,
            np.linalg.norm(pred - me, axis=1),
            truth,
            np.linalg.norm(truth - me, axis=1),
            vis,
            match_radius,
            exposed[s],
        )
    own = cells.reshape(2 * b, 2)
    cand, _ = team_candidates(det, np.arange(4 * b) // 2, centres[own], fusion)
    for t in range(2 * b):
        m, team = divmod(t, 2)
        pred = cand[t][~np.isnan(cand[t, :, 0])]
        mine = centres[own[t]]
        enemy_cells = cells[m, 2:] if team == 0 else cells[m, :2]
        truth = centres[enemy_cells]
        vis = arena.vision[own[t][:, None], enemy_cells[None, :]].any(axis=0)
        near = np.linalg.norm(truth[:, None] - mine[None], axis=2).min(axis=1)
        pd = np.linalg.norm(pred[:, None] - mine[None], axis=2).min(axis=1) if len(pred) else []
        exp = exposed[4 * m + 2 * team] | exposed[4 * m + 2 * team + 1]
        fused.add(pred, pd, truth, near, vis, match_radius, exp)
    return {
        "map": arena.spec.name,
        "spawns": b,
        "match_radius": match_radius,
        "lidar": _jsonable(asdict(detector.tables.settings)),
        "detector": asdict(detector.settings),
        "single_robot": single.report(),
        "fused_pair": fused.report(),
    }


def _exposed(
    detector: Detector, observer: np.ndarray, others: np.ndarray, enemies: np.ndarray
) -> np.ndarray:
    """(S, 2) whether each enemy shows on at least `min_points` beams of the noise-free scan.

    Grid line of sight ignores robots; this says whether the lidar could see the enemy at
    all (not hidden behind another robot, nor inside the minimum range).
    """
    tb = detector.tables
    r_all = true_ranges(tb, observer, others).reshape(-1)
    n = len(observer)
    pair_scan = np.repeat(np.arange(n), 2)
    idx, vals = tb.disc_runs(pair_scan, observer[pair_scan], enemies.reshape(-1))
    lens = tb.win_len[tb.offset_ids(observer[pair_scan], enemies.reshape(-1))]
    pair = np.repeat(np.arange(2 * n), lens)
    first = (vals <= r_all[idx]) & (vals >= tb.settings.min_range)
    count = np.bincount(pair[first], minlength=2 * n)
    return (count >= detector.settings.min_points).reshape(n, 2)


def _jsonable(d: dict) -> dict:
    def fix(v):
        if isinstance(v, float) and not np.isfinite(v):
            return str(v)
        if isinstance(v, tuple | list):
            return [fix(x) for x in v]
        return v

    return {k: fix(v) for k, v in d.items()}


VARIANTS = {
    "default": {},
    "default-no-wall-filter": {"wall_filter": False},
    "paper": {"background": False, "wall_filter": True},
    "paper-no-filter": {"background": False, "wall_filter": False},
    "paper-wall-and-map-filter": {"background": False, "wall_filter": True, "map_filter": True},
    "paper-grown-wall-filter": {"background": False, "wall_filter": True, "wall_margin": -0.25},
    "grown-wall-filter": {"wall_margin": -0.25},
}

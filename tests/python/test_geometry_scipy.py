"""Graham scan and rotating calipers (paper §3.2) against SciPy.

Oracles: ``scipy.spatial.ConvexHull`` (Qhull) for the hull and its area, and a brute-force
all-pairs maximum (``scipy.spatial.distance.pdist``) for the diameter d_max. The subject is the
real ``agrinav`` binary: ``inspect hull`` on point sets, and ``inspect scan`` on ray-cast scans
whose clusters' hulls and diameters are checked the same way.
"""

import json

import numpy as np
import pytest
from scipy.spatial import ConvexHull
from scipy.spatial.distance import pdist

from conftest import run_json


def agrinav_hull(tmp_path, pts):
    f = tmp_path / "points.json"
    f.write_text(json.dumps({"points": [[float(x), float(y)] for x, y in pts]}))
    return run_json("inspect", "hull", f)


def polygon_area(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def check_against_scipy(pts, hull, diameter, tol=1e-9):
    pts = np.asarray(pts, dtype=float)
    hull = np.asarray(hull, dtype=float)
    scale = max(1.0, float(np.abs(pts).max()))
    qh = ConvexHull(pts)
    theirs = pts[qh.vertices]
    # Same vertex set (Qhull also leaves out points on edges), same area, counter-clockwise.
    assert len(hull) == len(theirs), (hull, theirs)
    for v in theirs:
        assert np.min(np.linalg.norm(hull - v, axis=1)) < tol * scale
    area = polygon_area(hull)
    assert area > 0, "hull must be counter-clockwise"
    assert area == pytest.approx(qh.volume, rel=1e-9)
    assert diameter == pytest.approx(float(pdist(pts).max()), rel=1e-12)


def point_sets():
    rng = np.random.default_rng(20231115)
    sets = []
    for n in (3, 5, 10, 50, 200, 1000):
        sets.append(rng.uniform(-10, 10, size=(n, 2)))
    for n in (20, 100):
        sets.append(rng.normal(0, 1, size=(n, 2)))
    # Arcs of a 20 cm tube with 3 mm noise, like one LiDAR cluster.
    a = rng.uniform(0.5, 0.5 + np.pi, size=60)
    r = 0.1 + rng.uniform(-0.003, 0.003, size=60)
    sets.append(np.c_[2 + r * np.cos(a), 1 + r * np.sin(a)])
    # Integer lattice: duplicates and many collinear boundary points.
    sets.append(rng.integers(-3, 4, size=(80, 2)).astype(float))
    # Square with its edges densely sampled and repeated corners.
    t = np.linspace(0, 1, 11)
    sq = np.concatenate([np.c_[t, 0 * t], np.c_[1 + 0 * t, t], np.c_[t, 1 + 0 * t], np.c_[0 * t, t]])
    sets.append(np.concatenate([sq, sq[:5]]))
    return sets


@pytest.mark.parametrize("idx", range(len(point_sets())))
def test_hull_and_diameter_match_scipy(tmp_path, idx):
    pts = point_sets()[idx]
    out = agrinav_hull(tmp_path, pts)
    check_against_scipy(pts, out["hull"], out["diameter_m"])
    # The reported pair really is that far apart.
    (ax, ay), (bx, by) = out["pair"]
    assert np.hypot(ax - bx, ay - by) == pytest.approx(out["diameter_m"], rel=1e-15)


def test_degenerate_sets_have_defined_answers(tmp_path):
    # Qhull refuses these (QhullError), so the oracle is numpy directly.
    one = agrinav_hull(tmp_path, [[1.5, -2.0]])
    assert one["hull"] == [[1.5, -2.0]] and one["diameter_m"] == 0.0
    same = agrinav_hull(tmp_path, [[1.0, 1.0]] * 7)
    assert same["hull"] == [[1.0, 1.0]] and same["diameter_m"] == 0.0
    two = agrinav_hull(tmp_path, [[0.0, 0.0], [3.0, 4.0]])
    assert two["diameter_m"] == 5.0 and len(two["hull"]) == 2
    rng = np.random.default_rng(7)
    t = rng.uniform(-5, 5, size=40)
    line = np.c_[t, 0.5 * t + 1.0]
    out = agrinav_hull(tmp_path, line)
    ends = line[[np.argmin(t), np.argmax(t)]]
    assert len(out["hull"]) == 2
    for e in ends:
        assert min(np.hypot(*(np.array(h) - e)) for h in out["hull"]) < 1e-12
    assert out["diameter_m"] == pytest.approx(float(pdist(line).max()), rel=1e-12)
    empty = agrinav_hull(tmp_path, [])
    assert empty["hull"] == [] and empty["diameter_m"] is None


def ray_cast_scan(circles, boxes, beams=3200, noise=0.002, seed=3):
    """A full-turn scan (rplidar_ros convention) of circles and rotated rectangles, origin at 0."""
    rng = np.random.default_rng(seed)
    inc = 2 * np.pi / (beams - 1)
    ang = -np.pi + inc * np.arange(beams)
    d = np.c_[np.cos(ang), np.sin(ang)]
    best = np.full(beams, np.inf)
    for (cx, cy, r) in circles:
        b = d @ np.array([-cx, -cy])
        cc = cx * cx + cy * cy - r * r
        disc = b * b - cc
        t = -b - np.sqrt(np.where(disc >= 0, disc, np.nan))
        best = np.where((disc >= 0) & (t > 0) & (t < best), t, best)
    for (cx, cy, w, h, yaw) in boxes:
        c, s = np.cos(yaw), np.sin(yaw)
        corners = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])
        corners = corners @ np.array([[c, s], [-s, c]]) + [cx, cy]
        for k in range(4):
            p, q = corners[k], corners[(k + 1) % 4]
            e = q - p
            den = d[:, 0] * e[1] - d[:, 1] * e[0]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (p[0] * e[1] - p[1] * e[0]) / den
                u = (p[0] * d[:, 1] - p[1] * d[:, 0]) / den
            hit = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1) & (t < best)
            best = np.where(hit, t, best)
    ranges = best + rng.uniform(-noise, noise, size=beams)
    return {
        "angle_min": -np.pi,
        "angle_increment": inc,
        "range_min": 0.15,
        "range_max": 30.0,
        "ranges": [float(r) if np.isfinite(r) else None for r in ranges],
    }


def test_scan_clusters_match_scipy(tmp_path):
    circles = [(1.2, 0.35, 0.1), (1.6, -0.45, 0.1), (-1.0, 1.2, 0.15)]
    boxes = [(2.2, 0.9, 0.5, 0.3, 0.4), (-1.5, -1.0, 0.4, 0.4, 0.0), (0.3, -2.0, 0.8, 0.2, -0.3)]
    scan = ray_cast_scan(circles, boxes)
    f = tmp_path / "scan.json"
    f.write_text(json.dumps(scan))
    doc = run_json("inspect", "scan", f)
    pts = {p["index"]: (p["x"], p["y"]) for p in doc["points"]}
    clusters = doc["clusters"]
    assert len(clusters) == len(circles) + len(boxes)
    for c in clusters:
        members = np.array([pts[i] for i in c["members"]])
        assert len(members) == c["point_count"] >= 5
        check_against_scipy(members, c["hull"], c["diameter_m"])
        # The danger circle contains every member and is at least d_max across.
        centre = np.array(c["center"])
        assert np.linalg.norm(members - centre, axis=1).max() <= c["danger_radius_m"] + 1e-12
        assert 2 * c["danger_radius_m"] >= c["diameter_m"] - 1e-12

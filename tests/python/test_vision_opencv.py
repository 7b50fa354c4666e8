"""The vision pipeline's stages against OpenCV (real peer: opencv-python-headless).

Each test generates an image with numpy, runs `agrinav inspect image --dump-dir`, and checks the
dumped stages: H against cv2.cvtColor (float RGB -> HSV), the mean filter against cv2.blur with
BORDER_REPLICATE, Otsu against cv2.threshold(THRESH_OTSU) on our own mean.png, the binary mask
against cv2.threshold's output, and the eroded mask against cv2.erode with a diamond kernel applied
to our own binary.png.
"""

import cv2
import numpy as np
import pytest

from conftest import run_agrinav, run_json

ROAD = (150, 110, 80)
TRACK = (180, 200, 60)


def scene(w, h, kind="straight", seed=0, noise=8.0, lighting=None, centre=0.5, half_width=0.2):
    """RGB uint8 image: a road with a track band, optional noise and lighting."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    fy = yy / max(h - 1, 1)
    if kind == "straight":
        c = np.full_like(fy, centre * w)
        mask = np.abs(xx - c) <= half_width * w
    elif kind == "slant":
        c = (centre + 0.25 * (0.5 - fy)) * w
        mask = np.abs(xx - c) <= half_width * w
    elif kind == "curve":
        c = (centre + 0.3 * (1 - fy) ** 2) * w
        mask = np.abs(xx - c) <= half_width * w * (0.6 + 0.4 * fy)
    elif kind == "y":
        a = (centre + 0.35 * (1 - fy)) * w
        b = (centre - 0.35 * (1 - fy)) * w
        mask = (np.abs(xx - a) <= half_width * 0.6 * w) | (np.abs(xx - b) <= half_width * 0.6 * w)
    elif kind == "none":
        mask = np.zeros_like(fy, dtype=bool)
    else:
        raise ValueError(kind)
    img = np.where(mask[..., None], np.array(TRACK, float), np.array(ROAD, float))
    img = img + rng.normal(0.0, noise, img.shape)
    if lighting == "gradient":
        img = img * (0.35 + 0.65 * (xx / max(w - 1, 1)))[..., None]
    elif lighting == "shadow":
        img[:, : w // 3] *= 0.4
    elif lighting == "bright":
        img = img * 1.25 + 20
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def inspect(tmp_path, rgb, *sets, ext="png"):
    path = tmp_path / f"in.{ext}"
    assert cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    dump = tmp_path / "dump"
    args = ["inspect", "image", path, "--dump-dir", dump]
    for s in sets:
        args += ["--set", s]
    doc = run_json(*args)
    stages = {
        name: cv2.imread(str(dump / f"{name}.png"), cv2.IMREAD_UNCHANGED)
        for name in ("hue", "mean", "binary", "eroded")
    }
    for name, st in stages.items():
        assert st is not None and st.dtype == np.uint8, name
        assert st.shape == rgb.shape[:2], name
    return doc, stages


def opencv_hue(rgb):
    """H in [0, 1) from OpenCV's float conversion (H in degrees)."""
    hsv = cv2.cvtColor(rgb.astype(np.float32) / 255.0, cv2.COLOR_RGB2HSV)
    return hsv[..., 0].astype(np.float64) / 360.0


def diamond(r):
    k = 2 * r + 1
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    return (np.abs(yy) + np.abs(xx) <= r).astype(np.uint8).reshape(k, k)


def between_class_variance(hist):
    p = hist.astype(np.float64) / hist.sum()
    omega = np.cumsum(p)
    mu = np.cumsum(p * np.arange(256))
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (mu[-1] * omega - mu) ** 2 / (omega * (1 - omega))
    return np.where(np.isfinite(s), s, -1.0)


SIZES = [(64, 48), (161, 131), (97, 33), (320, 240), (33, 200)]
KINDS = ["straight", "slant", "curve", "y"]
LIGHTS = [None, "gradient", "shadow", "bright"]


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("kind", KINDS)
def test_hue_and_mean_match_opencv(tmp_path, size, kind):
    w, h = size
    rgb = scene(w, h, kind, seed=w * h, lighting=LIGHTS[(w + len(kind)) % len(LIGHTS)])
    doc, st = inspect(tmp_path, rgb, "vision.mean_window_px=5")
    ours = st["hue"].astype(np.float64) / 255.0
    ref = opencv_hue(rgb)
    diff = np.abs(ours - ref)
    diff = np.minimum(diff, 1.0 - diff)  # hue is circular: 0 and 1 are both red
    assert diff.max() <= 1.0 / 255.0 + 1e-6, f"max H error {diff.max() * 255:.3f}/255"
    # The mean filter against cv2.blur on our own hue.png, replicate border; away from the border.
    k = doc["parameters"]["mean_window_px"]
    assert k == 5
    ref_mean = cv2.blur(st["hue"], (k, k), borderType=cv2.BORDER_REPLICATE).astype(int)
    r = k // 2
    inner = (slice(r, h - r), slice(r, w - r))
    d = np.abs(st["mean"].astype(int) - ref_mean)[inner]
    assert d.size == 0 or d.max() <= 1
    # Against the true mean of the float H (not of the 8-bit codes): still within 1/255.
    true_mean = cv2.blur(ref.astype(np.float64), (k, k), borderType=cv2.BORDER_REPLICATE)
    no_wrap = cv2.blur((np.minimum(ref, 1 - ref) < 0.02).astype(np.float64), (k, k)) == 0
    d = np.abs(st["mean"] / 255.0 - true_mean)[inner][no_wrap[inner]]
    assert d.size == 0 or d.max() <= 1.0 / 255.0 + 1e-9


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("light", LIGHTS)
def test_otsu_and_binary_match_opencv(tmp_path, size, light):
    w, h = size
    rgb = scene(w, h, "slant", seed=7 + w, lighting=light, noise=12.0)
    doc, st = inspect(tmp_path, rgb, "vision.otsu_tie=first", "vision.track_polarity=above")
    t_cv, bin_cv = cv2.threshold(st["mean"], 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    assert abs(doc["hue_threshold"] * 255.0 - t_cv) <= 1.0 + 1e-9, (doc["hue_threshold"] * 255, t_cv)
    assert doc["track_above"] is True
    if abs(doc["hue_threshold"] * 255.0 - t_cv) < 1e-9:
        assert np.array_equal(st["binary"], bin_cv)
    # The default (graythresh's mean-of-ties rule) reaches the same between-class variance.
    doc2, st2 = inspect(tmp_path, rgb, "vision.track_polarity=above")
    hist = np.bincount(st2["mean"].ravel(), minlength=256)
    s = between_class_variance(hist)
    ours = int(np.floor(doc2["hue_threshold"] * 255.0 + 1e-9))
    assert s[ours] == pytest.approx(s.max(), rel=1e-9)
    assert s[int(t_cv)] == pytest.approx(s.max(), rel=1e-9)


def test_otsu_tie_rule_on_a_gap(tmp_path):
    # Two flat colours, no noise: every threshold in the gap ties. OpenCV takes the lowest,
    # graythresh (our default) the middle.
    rgb = scene(80, 60, "straight", noise=0.0)
    doc, st = inspect(tmp_path, rgb, "vision.mean_window_px=1")
    t_cv, _ = cv2.threshold(st["mean"], 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    lo, hi = int(st["mean"].min()), int(st["mean"].max())
    assert t_cv == lo
    assert doc["hue_threshold"] * 255.0 == pytest.approx((lo + hi - 1) / 2.0)
    first = run_json_first(tmp_path, rgb)
    assert first["hue_threshold"] * 255.0 == pytest.approx(t_cv)


def run_json_first(tmp_path, rgb):
    doc, _ = inspect(tmp_path, rgb, "vision.mean_window_px=1", "vision.otsu_tie=first")
    return doc


@pytest.mark.parametrize("radius", [1, 2, 5, 10, 25])
@pytest.mark.parametrize("size", [(64, 48), (161, 131), (320, 240), (17, 90)])
def test_erosion_matches_cv2_erode_with_a_diamond(tmp_path, radius, size):
    w, h = size
    rgb = scene(w, h, "curve", seed=radius, noise=25.0, lighting="gradient")
    doc, st = inspect(tmp_path, rgb, f"vision.diamond_radius_px={radius}")
    assert doc["parameters"]["diamond_radius_px"] == radius
    ref = cv2.erode(st["binary"], diamond(radius), borderType=cv2.BORDER_CONSTANT, borderValue=255)
    assert np.array_equal(st["eroded"], ref), f"{(st['eroded'] != ref).sum()} pixels differ"
    assert doc["track_pixels"] == int((st["eroded"] > 0).sum())


def test_default_radius_scales_and_outputs_are_present(tmp_path):
    doc, st = inspect(tmp_path, scene(320, 260, "straight"))
    assert doc["parameters"]["diamond_radius_px"] == 5  # 25 at 1600x1300, scaled by 0.2
    for key in ("hue_threshold", "track_pixels", "pc_left", "pc_right", "v_vis", "theta_vis_deg",
                "lateral_offset_m", "track_angle_rad"):
        assert key in doc
    assert doc["track_found"] is True
    ref = cv2.erode(st["binary"], diamond(5), borderType=cv2.BORDER_CONSTANT, borderValue=255)
    assert np.array_equal(st["eroded"], ref)
    # Centred straight track: the scan lines see it symmetric.
    assert abs(doc["pc_left"] - doc["pc_right"]) <= 1.0
    assert doc["theta_vis_deg"] == pytest.approx(90.0, abs=1.0)


def test_track_shifted_left_steers_left_and_mirror_steers_right(tmp_path):
    rgb = scene(200, 160, "straight", centre=0.4, noise=4.0)
    a, _ = inspect(tmp_path, rgb)
    b, _ = inspect(tmp_path, np.ascontiguousarray(rgb[:, ::-1]))
    assert a["pc_left"] > a["pc_right"] and a["theta_vis_deg"] > 90.0
    assert (a["pc_left"], a["pc_right"]) == (b["pc_right"], b["pc_left"])
    assert a["theta_vis_deg"] == pytest.approx(180.0 - b["theta_vis_deg"], abs=1e-9)
    assert a["lateral_offset_m"] > 0.0


def test_no_track_and_tiny_images(tmp_path):
    doc, _ = inspect(tmp_path, scene(50, 40, "none", noise=0.0))
    assert doc["track_found"] is False and doc["status"] == "uniform_image"
    assert doc["v_vis"] == 0.0
    for w, h in [(1, 1), (2, 1), (1, 3), (3, 3)]:
        doc, st = inspect(tmp_path, scene(w, h, "straight"))
        assert st["hue"].shape == (h, w)


def test_gray_and_jpeg_inputs(tmp_path):
    gray = tmp_path / "gray.png"
    cv2.imwrite(str(gray), np.full((30, 40), 120, np.uint8))
    doc = run_json("inspect", "image", gray)
    assert doc["pixel_format"] == "gray8" and doc["track_found"] is False
    rgb = scene(160, 120, "straight", noise=3.0)
    doc, st = inspect(tmp_path, rgb, ext="jpg")
    assert doc["track_found"] is True
    decoded = cv2.cvtColor(cv2.imread(str(tmp_path / "in.jpg")), cv2.COLOR_BGR2RGB)
    # JPEG decoders may differ by a level or two; the hue of the track area still agrees.
    ref = opencv_hue(decoded)
    assert np.median(np.abs(st["hue"] / 255.0 - ref)) <= 2.0 / 255.0


def test_bad_input_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    proc = run_agrinav("inspect", "image", bad, check=False)
    assert proc.returncode == 2 and "decoding" in proc.stderr
    proc = run_agrinav("inspect", "image", bad, "--set", "vision.mean_window_px=4", check=False)
    assert proc.returncode == 2 and "vision.mean_window_px" in proc.stderr

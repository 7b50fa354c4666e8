"""OpenCV side of the vision benchmark (run by benches/vision.rs on the same pixels).

argv: raw_rgb_path width height mean_window radius iterations our_otsu_cut
Prints one JSON object of median times (ms), single-threaded, and whether cv2.erode of our
binary mask equals our eroded mask (so both sides did the same work).
"""

import json
import sys
import time

import cv2
import numpy as np


def median_ms(iters, f):
    """Median thread CPU time (ms), as the Rust side measures (see benches/vision.rs)."""
    f()
    ts = []
    for _ in range(iters):
        s = time.thread_time()
        f()
        ts.append((time.thread_time() - s) * 1e3)
    return float(np.median(ts))


def main():
    path, w, h, win, r, iters, cut = sys.argv[1:8]
    w, h, win, r, iters, cut = map(int, (w, h, win, r, iters, cut))
    cv2.setNumThreads(1)
    rgb = np.fromfile(path, np.uint8).reshape(h, w, 3)
    f32 = rgb.astype(np.float32) / 255.0
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    kernel = (np.abs(yy) + np.abs(xx) <= r).astype(np.uint8)
    hsv8 = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    hue = hsv8[..., 0].copy()
    mean = cv2.blur(hue, (win, win), borderType=cv2.BORDER_REPLICATE)
    _, binary = cv2.threshold(mean, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    out = {
        "cvtColor_hsv8_ms": median_ms(iters, lambda: cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)),
        "cvtColor_hsv_float_ms": median_ms(iters, lambda: cv2.cvtColor(f32, cv2.COLOR_RGB2HSV)),
        "blur_ms": median_ms(
            iters, lambda: cv2.blur(hue, (win, win), borderType=cv2.BORDER_REPLICATE)
        ),
        "otsu_ms": median_ms(
            iters, lambda: cv2.threshold(mean, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        ),
        "erode_ms": median_ms(
            max(iters // 10, 5),
            lambda: cv2.erode(binary, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=255),
        ),
    }
    out["stages_sum_ms"] = (
        out["cvtColor_hsv8_ms"] + out["blur_ms"] + out["otsu_ms"] + out["erode_ms"]
    )
    # Same work, same answer: cv2.erode of *our* binary mask must equal our eroded mask.
    masks = np.fromfile(path.rsplit(".", 1)[0] + ".masks", np.uint8).reshape(2, h, w)
    ref = cv2.erode(masks[0], kernel, borderType=cv2.BORDER_CONSTANT, borderValue=255)
    out["erode_equal"] = bool(np.array_equal(ref, masks[1]))
    out["our_cut"] = cut
    print(json.dumps(out))


if __name__ == "__main__":
    main()

"""Draw docs/img/guidance.png: the definitions of bvs.guide on an analytic scene.

    .venv/bin/python docs/img/guidance_figure.py
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bvs.guide import advise  # noqa: E402
from bvs.guide.advice import OBSTACLE_MAX_HEIGHT, OBSTACLE_MIN_HEIGHT  # noqa: E402
from bvs.guide.draw import draw_advice  # noqa: E402
from bvs.testing import guide_scenes as gs  # noqa: E402

OUT = Path(__file__).with_name("guidance.png")


def main() -> None:
    scene = gs.GuideScene(boxes=(gs.Box(-2.0, 0.1, 2.5, 3.1, 1.2), gs.Box(1.2, 1.7, 5.0, 5.4, 2.0)),
                          pitch_deg=22.0, roll_deg=4.0)
    r = gs.render_scene(scene)
    a = advise(r.disparity, r.accessible, r.camera)
    cam = r.camera
    # the reconstruction, as advise() sees it
    v, u = np.mgrid[0:r.disparity.shape[0]:2, 0:r.disparity.shape[1]:2]
    d = r.disparity[v, u]
    ok = d > 0
    Z = cam.focal_px * cam.baseline_m / d[ok]
    P = np.stack([(u[ok] - cam.cx) / cam.focal_px * Z, (v[ok] - cam.cy) / cam.focal_px * Z, Z], 1)
    g, fwd, right = a.plane.axes
    x, z, hgt = P @ right, P @ fwd, a.plane.height_m - P @ g
    acc = r.accessible[v, u][ok]
    obst = ~acc & (hgt > OBSTACLE_MIN_HEIGHT) & (hgt < OBSTACLE_MAX_HEIGHT)

    img = draw_advice(a, cam, (np.clip(r.disparity, 0, None) * 4).clip(0, 255).astype(np.uint8))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.6), gridspec_kw={"width_ratios": [1.25, 1]})
    ax1.imshow(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))
    ax1.set_title("disparity with the advice drawn (Guide.out1)")
    ax1.axis("off")
    ax2.scatter(x[acc], z[acc], s=0.2, c="#55aa55", label="accessible (walkable)")
    ax2.scatter(x[obst], z[obst], s=0.4, c="#cc3333", label="obstacle (0.1-2 m high)")
    for th, reach in zip(a.headings_deg, a.reach_m):
        t = math.radians(th)
        ax2.plot([0, reach * math.sin(t)], [0, reach * math.cos(t)], c="0.75", lw=0.5, zorder=1)
    for th, reach, style, lab in ((0.0, a.free_distance_m, "-", "free_distance_m"),
                                  (a.heading_deg, a.reach_at(a.heading_deg), "--",
                                   f"heading_deg = {a.heading_deg:+.1f}")):
        t, hw = math.radians(th), a.corridor_width / 2
        dx, dz = math.sin(t), math.cos(t)
        xs = [-hw * dz, reach * dx - hw * dz, reach * dx + hw * dz, hw * dz, -hw * dz]
        zs = [hw * dx, reach * dz + hw * dx, reach * dz - hw * dx, -hw * dx, hw * dx]
        ax2.plot(xs, zs, style, c="k", lw=1.2, label=f"{lab} ({reach:.1f} m)")
    for b, dist, w in a.obstacles:
        t = math.radians(b)
        ax2.annotate(f"({b:+.0f}°, {dist:.1f} m, {w:.1f} m)", (dist * math.sin(t),
                     dist * math.cos(t)), fontsize=7, color="#aa0000",
                     xytext=(4, -10), textcoords="offset points")
    ax2.plot([0], [0], "k^", ms=8)
    ax2.set_xlim(-5, 5)
    ax2.set_ylim(0, 10.5)
    ax2.set_aspect("equal")
    ax2.set_xlabel("right (m)")
    ax2.set_ylabel("forward on the ground plane (m)")
    ax2.set_title("top view: corridors within ±45°, their reach (grey)")
    ax2.legend(fontsize=7, loc="upper left", markerscale=8)
    fig.tight_layout()
    fig.savefig(OUT, dpi=110)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()

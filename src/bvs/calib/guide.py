"""The calibration guide (thesis 3.4.2; reference/bvs-original.md).

The image is split into a 3x3 grid of sectors, visited in serpentine order
(row 0 left to right, row 1 right to left, row 2 left to right). A shot counts only
when the pattern centre lies in the current sector; after ``per_sector`` accepted
shots the guide moves on. So detections spread over the whole image and the
distortion estimate does not overfit the centre.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = ["CalibrationGuide", "serpentine_order"]


def serpentine_order(rows: int = 3, cols: int = 3) -> list[tuple[int, int]]:
    """Sectors ``(row, col)`` in serpentine (boustrophedon) order.

    Examples
    --------
    >>> serpentine_order(2, 3)
    [(0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (1, 0)]
    """
    out = []
    for r in range(rows):
        cs = range(cols) if r % 2 == 0 else range(cols - 1, -1, -1)
        out += [(r, c) for c in cs]
    return out


@dataclass
class CalibrationGuide:
    """State of the guide: current sector and accepted shots per sector.

    Examples
    --------
    >>> g = CalibrationGuide(per_sector=1, image_size=(300, 300))
    >>> g.offer((250, 50))        # centre in sector (0, 2), but (0, 0) is wanted
    False
    >>> g.offer((50, 50)), g.current
    (True, (0, 1))
    """

    per_sector: int = 3
    image_size: tuple[int, int] = (640, 480)
    rows: int = 3
    cols: int = 3
    index: int = 0
    counts: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.order = serpentine_order(self.rows, self.cols)
        if not self.counts:
            self.counts = [0] * len(self.order)

    @property
    def total(self) -> int:
        """Shots needed in all."""
        return self.per_sector * len(self.order)

    @property
    def accepted(self) -> int:
        return sum(self.counts)

    @property
    def done(self) -> bool:
        return self.index >= len(self.order)

    @property
    def current(self) -> tuple[int, int] | None:
        """``(row, col)`` of the sector wanted now, ``None`` when done."""
        return None if self.done else self.order[self.index]

    def sector_of(self, point: tuple[float, float]) -> tuple[int, int]:
        """Sector ``(row, col)`` containing pixel ``point = (x, y)`` (clipped to the image)."""
        w, h = self.image_size
        c = int(np.clip(point[0] * self.cols // w, 0, self.cols - 1))
        r = int(np.clip(point[1] * self.rows // h, 0, self.rows - 1))
        return r, c

    def sector_rect(self, sector: tuple[int, int]) -> tuple[int, int, int, int]:
        """Pixel rectangle ``(x0, y0, x1, y1)`` of a sector."""
        w, h = self.image_size
        r, c = sector
        return (c * w // self.cols, r * h // self.rows, (c + 1) * w // self.cols,
                (r + 1) * h // self.rows)

    def wants(self, centre: tuple[float, float]) -> bool:
        """Whether a pattern centred at ``centre`` would count now."""
        return not self.done and self.sector_of(centre) == self.current

    def offer(self, centre: tuple[float, float]) -> bool:
        """Count a shot centred at ``centre`` if it lies in the current sector."""
        if not self.wants(centre):
            return False
        self.counts[self.index] += 1
        if self.counts[self.index] >= self.per_sector:
            self.index += 1
        return True

    def draw(self, image: np.ndarray, centre: tuple[float, float] | None = None) -> np.ndarray:
        """Preview: a BGR copy of ``image`` (scaled to the guide's size if needed) with the
        grid, the target sector (green), done sectors (grey), the pattern centre and the
        progress ``accepted/total``."""
        img = np.asarray(image)
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        else:
            img = img[:, :, :3].copy()
        w, h = self.image_size
        if img.shape[1] != w or img.shape[0] != h:
            img = cv2.resize(img, (w, h))
        for k, sec in enumerate(self.order):
            x0, y0, x1, y1 = self.sector_rect(sec)
            if k < self.index:
                sub = img[y0:y1, x0:x1]
                sub[:] = (sub * 0.5 + 64).astype(np.uint8)
            cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), (128, 128, 128), 1)
        if not self.done:
            x0, y0, x1, y1 = self.sector_rect(self.current)
            cv2.rectangle(img, (x0 + 2, y0 + 2), (x1 - 3, y1 - 3), (0, 255, 0), 3)
            cv2.putText(img, f"{self.counts[self.index]}/{self.per_sector}", (x0 + 8, y0 + 28),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.8, (0, 255, 0), 2)
        if centre is not None:
            cv2.drawMarker(img, (int(centre[0]), int(centre[1])),
                           (0, 255, 0) if self.wants(centre) else (0, 0, 255),
                           cv2.MARKER_CROSS, 20, 2)
        cv2.putText(img, f"shots {self.accepted}/{self.total}", (8, h - 10),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2)
        return img

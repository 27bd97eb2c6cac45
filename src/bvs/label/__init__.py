"""Browser-based labelling of accessible sections (thesis section 4.2.2).

``bvs label DATASET`` serves a small web UI on 127.0.0.1 where include and exclude polygons
are clicked per frame; saving writes ``meta/section/VIDEO/frame_%05d.png`` (the mask, only
the part connected to the bottom border) and ``frame_%05d.json`` (the polygons) as one
unit (:mod:`bvs.label.store`). The server runs behind :mod:`bvs.web`'s security layer.
"""

from .dataset import Frame, list_frames
from .mask import LabelError, connected_to_bottom, label_mask, rasterize_polygons
from .server import LabelApp, LabelServer, serve
from .store import ForeignMask, StaleLabel

__all__ = ["ForeignMask", "Frame", "LabelApp", "LabelError", "LabelServer", "StaleLabel",
           "connected_to_bottom", "label_mask", "list_frames", "rasterize_polygons", "serve"]

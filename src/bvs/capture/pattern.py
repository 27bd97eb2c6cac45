"""File-name patterns with ``{FRAME}``, ``{NODE}`` and ``{FOLDER}`` placeholders.

The syntax of the original CaptureCV (reference/bvs-original.md): ``{FRAME}`` is the
frame counter zero-padded to ``padding`` digits, ``{NODE}`` the 1-based node number,
``{FOLDER}`` a folder given separately. Anything else in braces is kept literally.
"""

from __future__ import annotations

from ..errors import BVSError

__all__ = ["expand_pattern", "node_patterns"]


def expand_pattern(pattern: str, frame: int | None = None, node: int | None = None,
                   padding: int = 5, folder: str = "") -> str:
    """Fill in the placeholders of ``pattern``.

    Parameters
    ----------
    pattern : str
        A path such as ``"{FOLDER}/frame_{FRAME}_{NODE}.png"``.
    frame : int, optional
        Frame counter for ``{FRAME}``, written with at least ``padding`` digits.
    node : int, optional
        1-based node number for ``{NODE}``.
    padding : int
        Minimum number of digits of ``{FRAME}``.
    folder : str
        Replacement of ``{FOLDER}``.

    Examples
    --------
    >>> expand_pattern("{FOLDER}/frame_{FRAME}_{NODE}.png", 7, 2, padding=5, folder="data")
    'data/frame_00007_2.png'
    """
    out = pattern
    if "{FRAME}" in out:
        if frame is None:
            raise BVSError(f"pattern {pattern!r} has {{FRAME}} but no frame number is known")
        out = out.replace("{FRAME}", f"{int(frame):0{max(0, int(padding))}d}")
    if "{NODE}" in out:
        if node is None:
            raise BVSError(f"pattern {pattern!r} has {{NODE}} but no node number is known")
        out = out.replace("{NODE}", str(int(node)))
    return out.replace("{FOLDER}", folder)


def node_patterns(patterns: list[str] | str, num_nodes: int, what: str) -> list[str]:
    """One pattern per node: a single pattern (with ``{NODE}`` when ``num_nodes > 1``) is
    shared by all nodes, a list must have one entry per node.

    Examples
    --------
    >>> node_patterns(["cam{NODE}.avi"], 2, "videoFiles")
    ['cam{NODE}.avi', 'cam{NODE}.avi']
    >>> node_patterns(["frame_{FRAME}.png", "frame_{FRAME}R.png"], 2, "imageFiles")
    ['frame_{FRAME}.png', 'frame_{FRAME}R.png']
    """
    if isinstance(patterns, str):
        patterns = [patterns]
    patterns = [p for p in patterns if p != ""]
    if not patterns:
        raise BVSError(f"option {what} is empty: give one file per node or one pattern "
                       "with {NODE}")
    if len(patterns) == 1:
        if num_nodes > 1 and "{NODE}" not in patterns[0]:
            raise BVSError(f"option {what}: one entry {patterns[0]!r} for {num_nodes} nodes "
                           "needs a {NODE} placeholder (or give one entry per node)")
        return patterns * num_nodes
    if len(patterns) != num_nodes:
        raise BVSError(f"option {what} has {len(patterns)} entries for {num_nodes} nodes")
    return list(patterns)

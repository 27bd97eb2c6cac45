"""Delaunay triangulation of integer points by a lexicographic sweep (numba).

The support points have integer pixel positions (left image: a subset of the
candidate lattice; right image: ``u - d``), so the orientation and in-circle predicates
are evaluated exactly in int64: no tolerance, no robustness fallback. A radial sweep: a seed
triangle with an empty circumcircle, then the other points by distance from its
circumcentre, so that each lies outside the hull of those before it. A new point is
joined to the hull edges it sees (found from a hull vertex at about its angle, kept in a
small angle hash), and the edges opposite it are flipped until locally Delaunay
(Lawson's flips). Written for this project from the textbook algorithms (incremental
insertion with flips, e.g. de Berg et al., "Computational Geometry", ch. 9; the radial
order and angle hash as in Sinclair's S-hull and Agafonkin's Delaunator); no code was
copied. With a plain sort by (v, u) instead, each new row's first point sees the whole
row above, and the long fan it makes is flipped away again: about twice the time.

Co-circular points (common on the 5-px candidate lattice) have several Delaunay
triangulations. Of the two diagonals of a co-circular quadrilateral the flips keep the
preferred one (:func:`_better`), so the split does not depend on the insertion order.

Triangles are stored as half-edges: half-edge ``e`` of triangle ``e // 3`` runs from
vertex ``V[e]`` to ``V[next(e)]``; ``H[e]`` is its twin (-1 on the hull). All triangles
are counter-clockwise in (u, v) coordinates (``orient > 0``).
"""

from __future__ import annotations

import numba as nb
import numpy as np

#: largest coordinate span for which the int64 in-circle determinant cannot overflow
#: (its terms are below 3 * (2 * span**2) * (2 * span**2) < 2**63)
MAX_SPAN = 1 << 14


@nb.njit(nogil=True, cache=True)
def _orient(x, y, a, b, c):
    return (x[b] - x[a]) * (y[c] - y[a]) - (y[b] - y[a]) * (x[c] - x[a])


@nb.njit(nogil=True, cache=True)
def _incircle(x, y, a, b, c, d):
    # > 0 when d lies strictly inside the circumcircle of the ccw triangle (a, b, c)
    adx = x[a] - x[d]
    ady = y[a] - y[d]
    bdx = x[b] - x[d]
    bdy = y[b] - y[d]
    cdx = x[c] - x[d]
    cdy = y[c] - y[d]
    return ((adx * adx + ady * ady) * (bdx * cdy - cdx * bdy)
            + (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy)
            + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady))


@nb.njit(nogil=True, cache=True)
def _nxt(e):
    return e - e % 3 + (e % 3 + 1) % 3


@nb.njit(nogil=True, cache=True)
def _prv(e):
    return e - e % 3 + (e % 3 + 2) % 3


@nb.njit(nogil=True, cache=True)
def _legalize(x, y, V, H, htri, stack, top):
    """Flip the half-edges on ``stack`` (each opposite the new point) until Delaunay."""
    while top > 0:
        top -= 1
        e = stack[top]
        f = H[e]
        if f < 0:
            continue
        n1 = _nxt(e)
        p1 = _prv(e)
        n2 = _nxt(f)
        p2 = _prv(f)
        xv = V[e]
        yv = V[n1]
        pv = V[p1]
        qv = V[p2]
        ic = _incircle(x, y, xv, yv, pv, qv)
        if ic < 0:
            continue
        if ic == 0 and not _better(x, y, xv, yv, pv, qv):
            continue  # co-circular: either diagonal is Delaunay; keep the preferred one
        # (x, y, p) + (y, x, q) -> (x, q, p) in e's slots + (y, p, q) in f's slots
        hn1 = H[n1]
        hn2 = H[n2]
        V[n1] = qv
        V[n2] = pv
        H[e] = hn2
        if hn2 >= 0:
            H[hn2] = e
        else:
            htri[xv] = e
        H[f] = hn1
        if hn1 >= 0:
            H[hn1] = f
        else:
            htri[yv] = f
        H[n1] = n2
        H[n2] = n1
        stack[top] = e
        stack[top + 1] = p2
        top += 2


@nb.njit(nogil=True, cache=True)
def _better(x, y, a, b, c, d):
    """Whether diagonal (c, d) is preferred to (a, b) in a co-circular quadrilateral:
    the one running up-right in the image (du * dv < 0), then the smaller |du|, |dv|.

    A total order on the two (crossing chords are not parallel). The choice was measured
    on the oracle (docs/elas.md): within the noise of the others, with the best margin.
    """
    ua = x[b] - x[a]
    va = y[b] - y[a]
    uc = x[d] - x[c]
    vc = y[d] - y[c]
    sa = ua * va
    sc = uc * vc
    sa = 1 if sa > 0 else (-1 if sa < 0 else 0)
    sc = 1 if sc > 0 else (-1 if sc < 0 else 0)
    if sc != sa:
        return sc < sa
    if abs(uc) != abs(ua):
        return abs(uc) < abs(ua)
    return abs(vc) < abs(va)


@nb.njit(nogil=True, cache=True)
def _hash_key(px, py, cx, cy, size):
    # a monotone pseudo-angle of (p - c) in [0, 1), bucketed
    dx = px - cx
    dy = py - cy
    r = abs(dx) + abs(dy)
    q = dx / r if r > 0 else 0.0
    ang = (3.0 - q) / 4.0 if dy > 0 else (1.0 + q) / 4.0
    return int(ang * size) % size


@nb.njit(nogil=True, cache=True)
def _seed(x, y):
    """Seed triangle (i0, i1, i2), counter-clockwise, and the insertion keys.

    i0 is the point nearest the bounding box centre, i1 its nearest neighbour, i2 the
    point that makes the smallest circumcircle with them (that circle is then empty).
    Of equal points the first is taken. Returns ``(i0, i1, i2, cx, cy, keys, exact)``:
    the circumcentre and, per point, the squared distance from it, exactly as a unique
    int64 ``(D**2 * dist2) * n + index`` when that cannot overflow (``exact``), else as
    float64. i2 = -1: fewer than 3 distinct points, or all on a line.
    """
    n = x.shape[0]
    x0 = x.min()
    x1 = x.max()
    y0 = y.min()
    y1 = y.max()
    i0 = 0
    best = np.int64(-1)
    for i in range(n):
        dx = 2 * x[i] - x0 - x1
        dy = 2 * y[i] - y0 - y1
        dd = dx * dx + dy * dy
        if best < 0 or dd < best:
            i0 = i
            best = dd
    i1 = -1
    for i in range(n):
        dx = x[i] - x[i0]
        dy = y[i] - y[i0]
        dd = dx * dx + dy * dy
        if dd > 0 and (i1 < 0 or dd < best):
            i1 = i
            best = dd
    i2 = -1
    keys_f = np.empty(0, np.float64)
    keys_i = np.empty(0, np.int64)
    if i1 < 0:
        return i0, i1, i2, 0.0, 0.0, keys_i, keys_f, False
    rbest = np.inf
    bx = float(x[i1] - x[i0])
    by = float(y[i1] - y[i0])
    bb = bx * bx + by * by
    for i in range(n):
        o = _orient(x, y, i0, i1, i)
        if o == 0:
            continue
        cx = float(x[i] - x[i0])
        cy = float(y[i] - y[i0])
        cc = cx * cx + cy * cy
        dxc = (cy * bb - by * cc) / (2.0 * o)
        dyc = (bx * cc - cx * bb) / (2.0 * o)
        r = dxc * dxc + dyc * dyc
        if r < rbest:
            i2 = i
            rbest = r
    if i2 < 0:
        return i0, i1, i2, 0.0, 0.0, keys_i, keys_f, False
    if _orient(x, y, i0, i1, i2) < 0:
        i1, i2 = i2, i1
    # circumcentre = (N + D * p0) / D with integer N, D
    bx = x[i1] - x[i0]
    by = y[i1] - y[i0]
    cx = x[i2] - x[i0]
    cy = y[i2] - y[i0]
    bb = bx * bx + by * by
    cc = cx * cx + cy * cy
    den = 2 * _orient(x, y, i0, i1, i2)
    nx = cy * bb - by * cc + den * x[i0]
    ny = bx * cc - cx * bb + den * y[i0]
    ccx = nx / den
    ccy = ny / den
    # exact keys need (2 |D| span)^2 * n < 2**62
    reach = 2.0 * abs(den) * (max(x1 - x0, y1 - y0) + abs(ccx - x0) + abs(ccy - y0) + 1.0)
    exact = reach * reach * n < 2.0 ** 61
    if exact:
        keys_i = np.empty(n, np.int64)
        for i in range(n):
            dx = den * x[i] - nx
            dy = den * y[i] - ny
            keys_i[i] = (dx * dx + dy * dy) * n + i
    else:
        keys_f = np.empty(n, np.float64)
        for i in range(n):
            dx = x[i] - ccx
            dy = y[i] - ccy
            keys_f[i] = dx * dx + dy * dy
    return i0, i1, i2, ccx, ccy, keys_i, keys_f, exact


@nb.njit(nogil=True, cache=True)
def _sweep(x, y, i0, i1, i2, ccx, ccy, order, dist):
    """Triangles of the radial sweep, as (T, 3) indices, and whether it succeeded.

    ``order``: the points by ``dist`` (distance from the seed's circumcentre, ties by
    index). A point equal to an earlier one (same ``dist``) is skipped.
    """
    n = x.shape[0]
    cap = 2 * n
    V = np.empty(3 * cap, np.int32)
    H = np.full(3 * cap, -1, np.int32)
    hnext = np.empty(n, np.int32)
    hprev = np.empty(n, np.int32)
    htri = np.empty(n, np.int32)
    stack = np.empty(3 * cap + 8, np.int32)
    hsize = max(1, int(np.ceil(np.sqrt(n))))
    hhash = np.full(hsize, -1, np.int32)
    V[0] = i0
    V[1] = i1
    V[2] = i2
    hnext[i0] = i1
    hnext[i1] = i2
    hnext[i2] = i0
    hprev[i1] = i0
    hprev[i2] = i1
    hprev[i0] = i2
    htri[i0] = 0
    htri[i1] = 1
    htri[i2] = 2
    hhash[_hash_key(x[i0], y[i0], ccx, ccy, hsize)] = i0
    hhash[_hash_key(x[i1], y[i1], ccx, ccy, hsize)] = i1
    hhash[_hash_key(x[i2], y[i2], ccx, ccy, hsize)] = i2
    nt = 1
    group = 0  # first position in ``order`` of the points at the current distance
    for jj in range(n):
        p = order[jj]
        if jj > 0 and dist[p] != dist[order[jj - 1]]:
            group = jj
        if p == i0 or p == i1 or p == i2:
            continue
        dup = False
        for q in (i0, i1, i2):
            if x[q] == x[p] and y[q] == y[p]:
                dup = True
        for k in range(group, jj):
            q = order[k]
            if x[q] == x[p] and y[q] == y[p]:
                dup = True
        if dup:
            continue
        # a hull vertex at about p's angle (a removed vertex has hnext[v] == v) ...
        key = _hash_key(x[p], y[p], ccx, ccy, hsize)
        s = -1
        for k in range(hsize):
            s = hhash[(key + k) % hsize]
            if s >= 0 and hnext[s] != s:
                break
        # ... from which the hull is walked to an edge that p sees
        s = hprev[s]
        e = s
        while _orient(x, y, e, hnext[e], p) >= 0:
            e = hnext[e]
            if e == s:
                return V[:0].reshape(0, 3), False  # p is not outside the hull
        b = e
        while _orient(x, y, hprev[b], b, p) < 0:
            b = hprev[b]
        s = b
        top = 0
        first_t = 3 * nt
        while _orient(x, y, s, hnext[s], p) < 0:
            s1 = hnext[s]
            t = 3 * nt
            he = htri[s]
            V[t] = s1
            V[t + 1] = s
            V[t + 2] = p
            H[t] = he
            H[he] = t
            if t > first_t:  # (s, p) is the previous triangle's (p, s)
                H[t + 1] = t - 1
                H[t - 1] = t + 1
                hnext[s] = s  # s leaves the hull
            stack[top] = t
            top += 1
            nt += 1
            s = s1
        hnext[b] = p
        hprev[p] = b
        hnext[p] = s
        hprev[s] = p
        htri[b] = first_t + 1
        htri[p] = 3 * nt - 1
        hhash[key] = p
        hhash[_hash_key(x[b], y[b], ccx, ccy, hsize)] = b
        _legalize(x, y, V, H, htri, stack, top)
    return V[:3 * nt].reshape(nt, 3), True


def delaunay(x: np.ndarray, y: np.ndarray) -> np.ndarray | None:
    """Delaunay triangles of integer points, as a (T, 3) int64 array of indices.

    Of equal points the first is used. Fewer than 3 distinct or only collinear points
    give no triangles. None if the coordinates span :data:`MAX_SPAN` or more, or if a
    point was found inside the hull (possible only with the floating-point insertion
    keys of a far-away circumcentre; not seen on the oracle pairs): use another
    triangulation then.
    """
    x = np.ascontiguousarray(x, np.int64)
    y = np.ascontiguousarray(y, np.int64)
    if len(x) < 3:
        return np.zeros((0, 3), np.int64)
    if max(np.ptp(x), np.ptp(y)) >= MAX_SPAN:
        return None
    i0, i1, i2, ccx, ccy, keys_i, keys_f, exact = _seed(x, y)
    if i2 < 0:
        return np.zeros((0, 3), np.int64)
    # unique exact keys sort the same with any algorithm; float keys need a stable one
    order = np.argsort(keys_i) if exact else np.argsort(keys_f, kind="stable")
    dist = keys_i // len(x) if exact else keys_f
    tris, ok = _sweep(x, y, i0, i1, i2, ccx, ccy, order.astype(np.int32), dist)
    return tris.astype(np.int64) if ok else None

"""Numba kernels for the floorplan hot loops: wall crossing and wall-parallel angle.

All kernels are ``numba.njit(cache=True)`` with ``fastmath`` off: the crossing test is
exact (robust orientation predicates), so it must not let LLVM reassociate or contract
floating-point operations.

Wall grid (CSR form)
--------------------
The walls, an ``(m, 4)`` float64 array of ``x0, y0, x1, y1`` (m), are bucketed into a
uniform grid of ``nx * ny`` square cells of side ``cell_m`` whose lower-left corner is
``(gx0, gy0)``. Cell ``(i, j)`` (column ``i``, row ``j``) has flat index ``j * nx + i``; its
walls are ``cell_walls[cell_start[c]:cell_start[c + 1]]`` and ``cell_segs`` holds their
coordinates in the same order (``cell_segs[p] == walls[cell_walls[p]]``, read sequentially by
the query). A wall is registered in a superset of the cells it passes through (strips along
its major axis, widened by a margin far above rounding error); a move is looked up in every
cell of its bounding box (or, when that box spans more than 4 cells, in the same kind of
superset), with the same monotone cell function ``floor((x - gx0) * (1 / cell_m))``. Any common
point of a move and a wall is then in a cell both visit, which is what makes the query exact.

Calling the kernels from another jitted function
------------------------------------------------
A numba-jitted particle filter can call the kernels directly inside its own loop::

    from pfsurvey.floorplan.kernels import crosses_kernel

    @numba.njit
    def step(px, py, qx, qy, walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m,
             nx, ny):
        hit = np.empty(px.shape[0], np.bool_)
        crosses_kernel(px, py, qx, qy, walls, cell_start, cell_walls, cell_segs,
                       gx0, gy0, cell_m, nx, ny, hit)
        ...

    step(px, py, qx, qy, *floorplan.kernel_args())

``Floorplan.kernel_args()`` returns ``(walls, cell_start, cell_walls, cell_segs, gx0, gy0,
cell_m, nx, ny)`` in exactly this order. ``segments_intersect`` tests one move against one
wall and ``crosses_one`` one move against the grid, for filters that loop per particle
(a call passing arrays costs ~30 ns of reference counting, so prefer the batch kernel).
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = [
    "orient",
    "segments_intersect",
    "build_wall_grid",
    "crosses_one",
    "crosses_kernel",
    "build_clearance",
    "crosses_clear_kernel",
    "crosses_batch",
    "crosses_chunk",
    "parallel_angle_kernel",
    "point_segment_distance",
    "nearest_wall_kernel",
    "raster_lookup_kernel",
]

_EPS = 2.0**-53
_CCW_ERRBOUND_A = (3.0 + 16.0 * _EPS) * _EPS
_SPLITTER = 134217729.0  # 2**27 + 1, Dekker split of a double

_jit = numba.njit(cache=True, fastmath=False, nogil=True)
# helpers called per wall / per cell are inlined at the numba IR level: a plain call that
# passes arrays costs reference-count traffic (~20 ns) each time.
_jit_inline = numba.njit(cache=True, fastmath=False, nogil=True, inline="always")


@_jit
def _two_sum(a, b):
    x = a + b
    bv = x - a
    av = x - bv
    return x, (a - av) + (b - bv)


@_jit
def _two_prod(a, b):
    x = a * b
    c = _SPLITTER * a
    ahi = c - (c - a)
    alo = a - ahi
    c = _SPLITTER * b
    bhi = c - (c - b)
    blo = b - bhi
    err = ((ahi * bhi - x) + ahi * blo + alo * bhi) + alo * blo
    return x, err


@_jit
def _orient_exact(ax, ay, bx, by, cx, cy):
    # (a - c) x (b - c) = ax*by - ax*cy - cx*by - ay*bx + ay*cx + cy*bx, each product split
    # exactly into two doubles, summed exactly by Shewchuk's grow-expansion; the sign of
    # the result is the sign of its largest (last non-zero) component.
    terms = np.empty(12)
    terms[0], terms[1] = _two_prod(ax, by)
    terms[2], terms[3] = _two_prod(-ax, cy)
    terms[4], terms[5] = _two_prod(-cx, by)
    terms[6], terms[7] = _two_prod(-ay, bx)
    terms[8], terms[9] = _two_prod(ay, cx)
    terms[10], terms[11] = _two_prod(cy, bx)
    e = np.zeros(12)
    n = 0
    for k in range(12):
        q = terms[k]
        for i in range(n):
            q, h = _two_sum(q, e[i])
            e[i] = h
        e[n] = q
        n += 1
    for i in range(n - 1, -1, -1):
        if e[i] > 0.0:
            return 1
        if e[i] < 0.0:
            return -1
    return 0


@_jit
def orient(ax, ay, bx, by, cx, cy):
    """Exact sign of the orientation of ``c`` relative to the directed line ``a -> b``.

    Returns ``1`` (left, counter-clockwise), ``-1`` (right) or ``0`` (collinear). A floating
    point filter (Shewchuk's ``ccwerrboundA``) decides almost every case; the rest are
    decided by exact expansion arithmetic (exact while coordinate products neither overflow
    nor underflow: |coordinates| between ~1e-140 and ~1e150, or zero).
    """
    detleft = (ax - cx) * (by - cy)
    detright = (ay - cy) * (bx - cx)
    det = detleft - detright
    if detleft > 0.0:
        if detright <= 0.0:
            return 1 if det > 0.0 else (-1 if det < 0.0 else 0)
        detsum = detleft + detright
    elif detleft < 0.0:
        if detright >= 0.0:
            return 1 if det > 0.0 else (-1 if det < 0.0 else 0)
        detsum = -detleft - detright
    else:
        return 1 if det > 0.0 else (-1 if det < 0.0 else 0)
    bound = _CCW_ERRBOUND_A * detsum
    if det >= bound:
        return 1
    if -det >= bound:
        return -1
    return _orient_exact(ax, ay, bx, by, cx, cy)


@_jit
def segments_intersect(px0, py0, px1, py1, qx0, qy0, qx1, qy1):
    """Exact test: do the closed segments ``p`` and ``q`` share a point (touching counts)?

    Same answer as shapely/GEOS ``intersects`` of the two segments. A zero-length segment
    is a point.
    """
    # bounding-box reject (exact comparisons)
    if max(px0, px1) < min(qx0, qx1) or max(qx0, qx1) < min(px0, px1):
        return False
    if max(py0, py1) < min(qy0, qy1) or max(qy0, qy1) < min(py0, py1):
        return False
    d1 = orient(qx0, qy0, qx1, qy1, px0, py0)
    d2 = orient(qx0, qy0, qx1, qy1, px1, py1)
    if d1 * d2 > 0:
        return False
    d3 = orient(px0, py0, px1, py1, qx0, qy0)
    d4 = orient(px0, py0, px1, py1, qx1, qy1)
    if d3 * d4 > 0:
        return False
    # all collinear: the boxes overlap (checked above), so the segments do
    return True


def build_wall_grid(walls: np.ndarray, cell_m: float, bounds=None):
    """Bucket walls into a uniform grid (CSR form).

    Parameters
    ----------
    walls : (m, 4) float64 array, x0, y0, x1, y1 (m)
    cell_m : float
        Cell side (m).
    bounds : (minx, miny, maxx, maxy), optional
        Area the grid must cover (it must contain every wall); the walls' own bounding box
        by default.

    Returns
    -------
    gx0, gy0 : float
        Lower-left corner of the grid (m).
    nx, ny : int
        Number of columns and rows.
    cell_start : (nx * ny + 1,) int64
    cell_walls : (k,) int64 wall indices, grouped by cell, ascending within a cell.
    cell_segs : (k, 4) float64, ``walls[cell_walls]``.
    """
    walls = np.ascontiguousarray(walls, dtype=np.float64).reshape(-1, 4)
    if bounds is None:
        if len(walls):
            bounds = (
                walls[:, [0, 2]].min(),
                walls[:, [1, 3]].min(),
                walls[:, [0, 2]].max(),
                walls[:, [1, 3]].max(),
            )
        else:
            bounds = (0.0, 0.0, cell_m, cell_m)
    minx, miny, maxx, maxy = (float(b) for b in bounds)
    gx0, gy0 = minx - 0.5 * cell_m, miny - 0.5 * cell_m
    # one spare column/row: the kernels' cell function must map every wall point inside
    nx = max(1, int(math.floor((maxx - gx0) / cell_m)) + 2)
    ny = max(1, int(math.floor((maxy - gy0) / cell_m)) + 2)
    cell_start, cell_walls = _fill_grid(walls, gx0, gy0, float(cell_m), nx, ny)
    cell_segs = np.ascontiguousarray(walls[cell_walls]).reshape(-1, 4)
    return gx0, gy0, nx, ny, cell_start, cell_walls, cell_segs


@_jit_inline
def _cell_range(lo, hi, g0, cell_m, n):
    # Cells [a, b] (clamped to [0, n - 1]) of the interval [lo, hi]. Walls are registered
    # and moves looked up with this same monotone function, which is all exactness needs.
    # np.floor stays a float (numba's math.floor returns int64, which overflows far away)
    inv = 1.0 / cell_m  # loop-invariant once inlined: hoisted out of the callers' loops
    fa = np.floor((lo - g0) * inv)
    fb = np.floor((hi - g0) * inv)
    a = 0 if not fa > 0.0 else (int(fa) if fa < n else n)
    b = -1 if not fb >= 0.0 else (int(fb) if fb < n - 1 else n - 1)
    return a, b


@_jit
def _seg_cells(x0, y0, x1, y1, gx0, gy0, cell_m, nx, ny, buf):
    """Write into ``buf`` the flat indices of a superset of the grid cells the segment
    passes through (in `_cell_range`'s cell function); return how many, or -1 when they do
    not fit in ``buf`` (then use the segment's bounding-box cells instead).

    Strips along the major axis; in each, the cells covering the segment's extent there,
    widened by a margin far above rounding error. ``4 * (max(nx, ny) + 1)`` entries are
    enough unless the margin spans cells (coordinates of ~1e9 cells).
    """
    i0, i1 = _cell_range(min(x0, x1), max(x0, x1), gx0, cell_m, nx)
    j0, j1 = _cell_range(min(y0, y1), max(y0, y1), gy0, cell_m, ny)
    if i0 > i1 or j0 > j1:
        return 0
    if i0 == i1 and j0 == j1:
        buf[0] = j0 * nx + i0
        return 1
    dx = x1 - x0
    dy = y1 - y0
    along_x = (i1 - i0) >= (j1 - j0)
    if along_x:
        margin = 1e-9 * (abs(y0) + abs(y1) + abs(dy) + cell_m)
        lo_all, hi_all = min(y0, y1), max(y0, y1)
        s0, s1 = i0, i1
    else:
        margin = 1e-9 * (abs(x0) + abs(x1) + abs(dx) + cell_m)
        lo_all, hi_all = min(x0, x1), max(x0, x1)
        s0, s1 = j0, j1
    n = 0
    for s in range(s0, s1 + 1):
        if along_x:
            ua = max(min(x0, x1), gx0 + s * cell_m)
            ub = min(max(x0, x1), gx0 + (s + 1) * cell_m)
            va = y0 + min(max((ua - x0) / dx, 0.0), 1.0) * dy
            vb = y0 + min(max((ub - x0) / dx, 0.0), 1.0) * dy
        else:
            ua = max(min(y0, y1), gy0 + s * cell_m)
            ub = min(max(y0, y1), gy0 + (s + 1) * cell_m)
            va = x0 + min(max((ua - y0) / dy, 0.0), 1.0) * dx
            vb = x0 + min(max((ub - y0) / dy, 0.0), 1.0) * dx
        vlo = max(min(va, vb) - margin, lo_all)
        vhi = min(max(va, vb) + margin, hi_all)
        if along_x:
            a, b = _cell_range(vlo, vhi, gy0, cell_m, ny)
        else:
            a, b = _cell_range(vlo, vhi, gx0, cell_m, nx)
        if n + (b - a + 1) > buf.shape[0]:
            return -1
        for t in range(a, b + 1):
            buf[n] = t * nx + s if along_x else s * nx + t
            n += 1
    return n


@_jit
def _register(w, x0, y0, x1, y1, gx0, gy0, cell_m, nx, ny, buf, counts, fill, cell_walls):
    # count (fill is None) or store wall w in its cells; the bounding box when the strip
    # cells overflow buf
    n = _seg_cells(x0, y0, x1, y1, gx0, gy0, cell_m, nx, ny, buf)
    if n < 0:
        i0, i1 = _cell_range(min(x0, x1), max(x0, x1), gx0, cell_m, nx)
        j0, j1 = _cell_range(min(y0, y1), max(y0, y1), gy0, cell_m, ny)
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                _put(w, j * nx + i, counts, fill, cell_walls)
    else:
        for q in range(n):
            _put(w, buf[q], counts, fill, cell_walls)


@_jit_inline
def _put(w, c, counts, fill, cell_walls):
    if fill.shape[0] == 0:
        counts[c + 1] += 1
    else:
        cell_walls[fill[c]] = w
        fill[c] += 1


@_jit
def _fill_grid(walls, gx0, gy0, cell_m, nx, ny):
    # each wall goes into every cell it may pass through (`_seg_cells`): a superset, so
    # every point of the wall is in a cell that lists it
    m = walls.shape[0]
    buf = np.empty(4 * (max(nx, ny) + 1), np.int64)
    counts = np.zeros(nx * ny + 1, np.int64)
    none = np.empty(0, np.int64)
    for w in range(m):
        _register(
            w,
            walls[w, 0],
            walls[w, 1],
            walls[w, 2],
            walls[w, 3],
            gx0,
            gy0,
            cell_m,
            nx,
            ny,
            buf,
            counts,
            none,
            none,
        )
    cell_start = np.cumsum(counts)
    fill = cell_start[:-1].copy()
    cell_walls = np.empty(cell_start[-1], np.int64)
    for w in range(m):
        _register(
            w,
            walls[w, 0],
            walls[w, 1],
            walls[w, 2],
            walls[w, 3],
            gx0,
            gy0,
            cell_m,
            nx,
            ny,
            buf,
            counts,
            fill,
            cell_walls,
        )
    return cell_start, cell_walls


@_jit
def _crosses_long(
    k, x0, y0, x1, y1, walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny, stamp
):
    # a move whose box spans many cells: visit only the cells it may pass through
    buf = np.empty(4 * (max(nx, ny) + 1), np.int64)
    n = _seg_cells(x0, y0, x1, y1, gx0, gy0, cell_m, nx, ny, buf)
    if n < 0:  # strip cells overflow buf (absurd coordinates): every cell of the box
        i0, i1 = _cell_range(min(x0, x1), max(x0, x1), gx0, cell_m, nx)
        j0, j1 = _cell_range(min(y0, y1), max(y0, y1), gy0, cell_m, ny)
        n = 0
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                if n == buf.shape[0]:
                    buf = np.concatenate((buf, np.empty(buf.shape[0], np.int64)))
                buf[n] = j * nx + i
                n += 1
    for q in range(n):
        c = buf[q]
        for p in range(cell_start[c], cell_start[c + 1]):
            w = cell_walls[p]
            if stamp[w] == k:
                continue
            stamp[w] = k
            if segments_intersect(
                x0, y0, x1, y1, cell_segs[p, 0], cell_segs[p, 1], cell_segs[p, 2], cell_segs[p, 3]
            ):
                return True
    return False


@_jit_inline
def crosses_one(
    k, x0, y0, x1, y1, walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny, stamp
):
    """Does move ``(x0, y0) -> (x1, y1)`` intersect any wall? (exact, touching counts)

    ``stamp`` is an int64 scratch array of one entry per wall, initialised to a value that is
    never a move id (e.g. -1); ``k`` is this move's id, distinct for every call that shares
    ``stamp``. It makes each wall tested at most once per move. Prefer `crosses_kernel` for
    batches: a call that passes arrays costs ~30 ns of reference counting.
    """
    if not (abs(x0) + abs(y0) + abs(x1) + abs(y1) < math.inf):
        return True  # non-finite: count as crossing so that a filter drops the particle
    i0, i1 = _cell_range(min(x0, x1), max(x0, x1), gx0, cell_m, nx)
    j0, j1 = _cell_range(min(y0, y1), max(y0, y1), gy0, cell_m, ny)
    if i0 > i1 or j0 > j1:
        return False  # the move's box misses the grid, which holds every wall
    if (i1 - i0 + 1) * (j1 - j0 + 1) > 4:
        return _crosses_long(
            k,
            x0,
            y0,
            x1,
            y1,
            walls,
            cell_start,
            cell_walls,
            cell_segs,
            gx0,
            gy0,
            cell_m,
            nx,
            ny,
            stamp,
        )
    single = i0 == i1 and j0 == j1  # a cell lists a wall once: no need to de-duplicate
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            c = j * nx + i
            for p in range(cell_start[c], cell_start[c + 1]):
                if not single:
                    w = cell_walls[p]
                    if stamp[w] == k:
                        continue
                    stamp[w] = k
                if segments_intersect(
                    x0,
                    y0,
                    x1,
                    y1,
                    cell_segs[p, 0],
                    cell_segs[p, 1],
                    cell_segs[p, 2],
                    cell_segs[p, 3],
                ):
                    return True
    return False


@_jit
def crosses_kernel(
    x0, y0, x1, y1, walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny, out
):
    """Vectorised `crosses_one`: ``out[k]`` = move ``k`` intersects a wall.

    A move with a non-finite coordinate counts as crossing (a filter then drops it).

    Parameters
    ----------
    x0, y0, x1, y1 : (n,) float64, m
    walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny
        The wall grid (``Floorplan.kernel_args()``).
    out : (n,) bool, written.
    """
    no_clear = np.empty(0, np.float32)
    stamp = np.full(walls.shape[0], -1, np.int64)
    crosses_batch(
        x0,
        y0,
        x1,
        y1,
        walls,
        cell_start,
        cell_walls,
        cell_segs,
        gx0,
        gy0,
        cell_m,
        nx,
        ny,
        no_clear,
        0.0,
        0.0,
        1.0,
        0,
        0,
        np.zeros(1, np.int64),
        np.empty(0, np.int32),
        -1.0,
        stamp,
        0,
        out,
    )


@_jit
def crosses_clear_kernel(
    x0,
    y0,
    x1,
    y1,
    walls,
    cell_start,
    cell_walls,
    cell_segs,
    gx0,
    gy0,
    cell_m,
    nx,
    ny,
    clear,
    cx0,
    cy0,
    cres,
    cnx,
    cny,
    near_start,
    near_walls,
    near_h2,
    out,
):
    """`crosses_kernel` with the clearance early-out: the same answers, exactly.

    Every point of a move lies within half its length of its midpoint; where that half
    length is below the clearance bound of the midpoint's cell (`build_clearance`), the
    move touches no wall and the wall grid is not visited (about two thirds of PF2's moves
    on the simulated office). A move whose half length is at most ``sqrt(near_h2)`` is
    tested against the cell's list of near walls only (every wall within that distance
    plus the cell's half diagonal of its centre, `build_clearance`). Other moves take the
    exact test of `crosses_kernel`.

    Parameters
    ----------
    x0, y0, x1, y1 : (n,) float64, m
    walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny
        The wall grid (``Floorplan.kernel_args()``).
    clear, cx0, cy0, cres, cnx, cny, near_start, near_walls, near_h2
        The clearance raster and the near-wall lists (``Floorplan.clearance_args()``).
    out : (n,) bool, written.
    """
    stamp = np.full(walls.shape[0], -1, np.int64)
    crosses_batch(
        x0,
        y0,
        x1,
        y1,
        walls,
        cell_start,
        cell_walls,
        cell_segs,
        gx0,
        gy0,
        cell_m,
        nx,
        ny,
        clear,
        cx0,
        cy0,
        cres,
        cnx,
        cny,
        near_start,
        near_walls,
        near_h2,
        stamp,
        0,
        out,
    )


@_jit
def crosses_chunk(x0, y0, x1, y1, cross, stamp, kbase, out):  # pragma: no cover - compiled
    """`crosses_batch` with the floor's arrays as one tuple ``cross``
    (``Floorplan.kernel_args() + Floorplan.clearance_args()``), as the filter's kernels
    carry them; ``stamp``, ``kbase`` and ``out`` are `crosses_batch`'s."""
    walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny = cross[:9]
    clear, cx0, cy0, cres, cnx, cny, near_start, near_walls, near_h2 = cross[9:]
    crosses_batch(
        x0,
        y0,
        x1,
        y1,
        walls,
        cell_start,
        cell_walls,
        cell_segs,
        gx0,
        gy0,
        cell_m,
        nx,
        ny,
        clear,
        cx0,
        cy0,
        cres,
        cnx,
        cny,
        near_start,
        near_walls,
        near_h2,
        stamp,
        kbase,
        out,
    )


@_jit
def crosses_batch(
    x0,
    y0,
    x1,
    y1,
    walls,
    cell_start,
    cell_walls,
    cell_segs,
    gx0,
    gy0,
    cell_m,
    nx,
    ny,
    clear,
    cx0,
    cy0,
    cres,
    cnx,
    cny,
    near_start,
    near_walls,
    near_h2,
    stamp,
    kbase,
    out,
):
    """The loop of `crosses_kernel` / `crosses_clear_kernel`, for callers that test moves in
    chunks: ``stamp`` (one int64 per wall) is the caller's scratch and move ``k`` of this
    call uses the id ``kbase + k`` in it (ids must differ from every earlier call's on the
    same ``stamp``, and from its initial value); ``cnx == 0``: no clearance raster.

    Two passes: the clearance bound first, over every move, without a data-dependent branch
    (about a fifth of the moves are not decided by it, in no predictable order: branching on
    it cost ~3.7 ns a move in mispredictions, 8.9 against 5.2 ns apart); then the exact
    test of the moves it leaves, in order."""
    inv = 1.0 / cres
    m = x0.shape[0]
    todo = np.empty(m, np.int64)
    n = 0
    if cnx > 0:
        for k in range(m):
            a = x0[k]
            b = y0[k]
            c_ = x1[k]
            d = y1[k]
            fi = np.floor((0.5 * (a + c_) - cx0) * inv)
            fj = np.floor((0.5 * (b + d) - cy0) * inv)
            left = True
            if fi >= 0.0 and fi < cnx and fj >= 0.0 and fj < cny:  # False for NaN
                lb = np.float64(clear[int(fj) * cnx + int(fi)])
                dx = c_ - a
                dy = d - b
                left = not (0.25 * (dx * dx + dy * dy) < lb * lb)  # NaN / inf: left
            out[k] = False
            todo[n] = k
            n += left
    else:
        for k in range(m):
            todo[k] = k
        n = m
    for q in range(n):
        k = todo[q]
        kid = kbase + k
        a = x0[k]
        b = y0[k]
        c_ = x1[k]
        d = y1[k]
        if cnx > 0:  # the clearance early-out (see `crosses_clear_kernel`)
            fi = np.floor((0.5 * (a + c_) - cx0) * inv)
            fj = np.floor((0.5 * (b + d) - cy0) * inv)
            if fi >= 0.0 and fi < cnx and fj >= 0.0 and fj < cny:  # False for NaN
                lb = np.float64(clear[int(fj) * cnx + int(fi)])
                dx = c_ - a
                dy = d - b
                h2 = 0.25 * (dx * dx + dy * dy)
                if h2 < lb * lb:  # False for NaN / inf
                    out[k] = False
                    continue
                if h2 <= near_h2:  # the walls near the cell are the only candidates
                    c = int(fj) * cnx + int(fi)
                    hit = False
                    for p in range(near_start[c], near_start[c + 1]):
                        w = near_walls[p]
                        if segments_intersect(
                            a, b, c_, d, walls[w, 0], walls[w, 1], walls[w, 2], walls[w, 3]
                        ):
                            hit = True
                            break
                    out[k] = hit
                    continue
        if not (abs(a) + abs(b) + abs(c_) + abs(d) < math.inf):
            out[k] = True  # non-finite: count as crossing so that a filter drops the particle
            continue
        i0, i1 = _cell_range(min(a, c_), max(a, c_), gx0, cell_m, nx)
        j0, j1 = _cell_range(min(b, d), max(b, d), gy0, cell_m, ny)
        hit = False
        if i0 > i1 or j0 > j1:
            pass  # the move's box misses the grid, which holds every wall
        elif (i1 - i0 + 1) * (j1 - j0 + 1) > 4:
            hit = _crosses_long(
                kid,
                a,
                b,
                c_,
                d,
                walls,
                cell_start,
                cell_walls,
                cell_segs,
                gx0,
                gy0,
                cell_m,
                nx,
                ny,
                stamp,
            )
        else:
            single = i0 == i1 and j0 == j1  # a cell lists a wall once: no de-duplication
            for j in range(j0, j1 + 1):
                for i in range(i0, i1 + 1):
                    c = j * nx + i
                    for p in range(cell_start[c], cell_start[c + 1]):
                        if not single:
                            w = cell_walls[p]
                            if stamp[w] == kid:
                                continue
                            stamp[w] = kid
                        if segments_intersect(
                            a,
                            b,
                            c_,
                            d,
                            cell_segs[p, 0],
                            cell_segs[p, 1],
                            cell_segs[p, 2],
                            cell_segs[p, 3],
                        ):
                            hit = True
                            break
                    if hit:
                        break
                if hit:
                    break
        out[k] = hit


def build_clearance(
    kernel_args,
    bounds,
    res_m: float = 0.125,
    max_cells: int = 1 << 19,
    near_m: float = 1.0,
    max_near: int = 1 << 22,
    cap_m: float = 2.0,
):
    """A raster of lower bounds on the distance from any point of each cell to any wall.

    The early-out of `crosses_clear_kernel`: a move whose half length is below the bound of
    the cell holding its midpoint cannot touch a wall. Each cell's bound is the distance from
    its centre to the nearest wall (at most ``cap_m``) less its half diagonal and a
    margin far above rounding error (1e-9 m times the coordinates' magnitude plus the cell
    size), rounded down to float32; 0 where that is negative.

    Parameters
    ----------
    kernel_args : tuple
        ``Floorplan.kernel_args()``.
    bounds : (minx, miny, maxx, maxy), m
        Area to cover (outside it the kernel falls back to the exact test).
    res_m : float, m
        Cell side, enlarged so that the raster has at most ``max_cells`` cells.
    max_cells : int
    near_m : float, m
        Moves of half length up to this are tested against their cell's near-wall list:
        the walls within ``near_m`` plus the cell's half diagonal (and a margin) of its
        centre, which hold every wall such a move can touch.
    max_near : int
        No near-wall lists (every move that the bound does not decide takes the wall grid)
        when they would hold more entries than this.
    cap_m : float, m
        Distances are searched up to this (a cell farther from every wall gets the bound of
        ``cap_m``): bounded work per cell on large open floors (~50 ms for ILC20's 240 m x
        176 m site1/F1), and moves longer than ``2 * cap_m`` are rare.

    Returns
    -------
    clear : (cny * cnx,) float32, m
        Row-major (row = y) lower bounds.
    cx0, cy0 : float, m
        Lower-left corner.
    cres : float, m
        Cell side.
    cnx, cny : int
        Columns and rows.
    near_start : (cny * cnx + 1,) int64
    near_walls : (k,) int32
        Cell ``c``'s near walls are ``near_walls[near_start[c]:near_start[c + 1]]``.
    near_h2 : float, m^2
        ``near_m ** 2``; -1 without lists.
    """
    minx, miny, maxx, maxy = (float(b) for b in bounds)
    ext = max(maxx - minx, maxy - miny, 1e-9)
    res = max(float(res_m), ext / math.sqrt(max_cells))
    cnx = max(1, int(math.ceil((maxx - minx) / res)) + 1)
    cny = max(1, int(math.ceil((maxy - miny) / res)) + 1)
    cx0, cy0 = minx - 0.5 * res, miny - 0.5 * res
    cx = cx0 + (np.arange(cnx) + 0.5) * res
    cy = cy0 + (np.arange(cny) + 0.5) * res
    px = np.ascontiguousarray(np.tile(cx, cny))
    py = np.ascontiguousarray(np.repeat(cy, cnx))
    d = np.empty(px.size)
    walls = kernel_args[0]
    _capped_distance(px, py, float(cap_m), *kernel_args, d)
    scale = 1.0 + max(abs(cx0), abs(cy0), abs(cx0 + cnx * res), abs(cy0 + cny * res)) + res
    lb = d - (0.5 * math.sqrt(2.0) * res) * (1.0 + 1e-9) - 1e-9 * scale
    lb = np.where(np.isfinite(lb) & (lb > 0.0), lb, 0.0)
    f = lb.astype(np.float32)
    f = np.where(f.astype(np.float64) > lb, np.nextafter(f, np.float32(0.0)), f)
    near_start, near_walls, h2 = np.zeros(px.size + 1, np.int64), np.empty(0, np.int32), -1.0
    if walls.shape[0] and near_m > 0:
        reach = near_m + (0.5 * math.sqrt(2.0) * res) * (1.0 + 1e-9) + 1e-9 * scale
        counts = _near_lists(px, py, reach, *kernel_args, np.empty(0, np.int64), near_walls)
        if counts[-1] <= max_near:
            near_start = counts
            near_walls = np.empty(counts[-1], np.int32)
            _near_lists(px, py, reach, *kernel_args, near_start, near_walls)
            h2 = near_m * near_m
    return (
        np.ascontiguousarray(f, np.float32),
        float(cx0),
        float(cy0),
        float(res),
        cnx,
        cny,
        near_start,
        near_walls,
        float(h2),
    )


@_jit
def _capped_distance(
    px, py, cap, walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny, out
):
    # min(cap, distance to the nearest wall) for each point: only the grid cells within
    # cap are visited (every wall closer than cap is listed in one of them)
    for k in range(px.shape[0]):
        best = cap
        i0, i1 = _cell_range(px[k] - cap, px[k] + cap, gx0, cell_m, nx)
        j0, j1 = _cell_range(py[k] - cap, py[k] + cap, gy0, cell_m, ny)
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                c = j * nx + i
                for p in range(cell_start[c], cell_start[c + 1]):
                    dd = point_segment_distance(
                        px[k],
                        py[k],
                        cell_segs[p, 0],
                        cell_segs[p, 1],
                        cell_segs[p, 2],
                        cell_segs[p, 3],
                    )
                    if dd < best:
                        best = dd
        out[k] = best


@_jit
def _near_lists(
    px, py, reach, walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny, start, out
):
    # walls within `reach` of each point: counts as CSR starts (start empty) or the lists
    n = px.shape[0]
    fill = start.shape[0] > 0
    counts = np.zeros(n + 1, np.int64)
    stamp = np.full(walls.shape[0], -1, np.int64)
    for k in range(n):
        i0, i1 = _cell_range(px[k] - reach, px[k] + reach, gx0, cell_m, nx)
        j0, j1 = _cell_range(py[k] - reach, py[k] + reach, gy0, cell_m, ny)
        q = start[k] if fill else 0
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                c = j * nx + i
                for p in range(cell_start[c], cell_start[c + 1]):
                    w = cell_walls[p]
                    if stamp[w] == k:
                        continue
                    stamp[w] = k
                    dd = point_segment_distance(
                        px[k], py[k], walls[w, 0], walls[w, 1], walls[w, 2], walls[w, 3]
                    )
                    if dd <= reach:
                        if fill:
                            out[q] = w
                            q += 1
                        else:
                            counts[k + 1] += 1
    return np.cumsum(counts)


@_jit
def point_segment_distance(px, py, ax, ay, bx, by):
    """Euclidean distance (m) from point ``p`` to segment ``a-b``."""
    dx = bx - ax
    dy = by - ay
    l2 = dx * dx + dy * dy
    if l2 == 0.0:
        return math.hypot(px - ax, py - ay)
    t = ((px - ax) * dx + (py - ay) * dy) / l2
    t = min(max(t, 0.0), 1.0)
    return math.hypot(px - (ax + t * dx), py - (ay + t * dy))


@_jit
def parallel_angle_kernel(
    x0,
    y0,
    x1,
    y1,
    room,
    walls,
    wall_ok,
    room_start,
    room_walls,
    room_angles,
    room_member,
    cell_start,
    cell_walls,
    gx0,
    gy0,
    cell_m,
    nx,
    ny,
    radius_m,
    room_radius_m,
    out,
):
    """Acute angle (rad, in [0, pi/2]) between each move and its most parallel candidate wall.

    Candidates for move ``k`` (end point ``(x1[k], y1[k])``, room ``room[k]``, -1 for none):

    * ``room[k] >= 0`` and ``room_radius_m`` is infinite: the room's walls
      ``room_walls[room_start[r]:room_start[r + 1]]``, whose direction angles (mod pi, in
      [0, pi)) ``room_angles`` lists in ascending order: a binary search finds the closest;
    * ``room[k] >= 0`` and finite ``room_radius_m``: walls with ``room_member[r, w]`` within
      ``room_radius_m`` of the end point;
    * otherwise, or when the room gives no candidate: any wall within ``radius_m``.

    Only walls with ``wall_ok[w]`` (long enough) count. ``out[k]`` is NaN where there is no
    candidate or the move has zero length.
    """
    m = walls.shape[0]
    stamp = np.full(m, -1, np.int64)
    ux = np.empty(m)
    uy = np.empty(m)
    for w in range(m):
        dx = walls[w, 2] - walls[w, 0]
        dy = walls[w, 3] - walls[w, 1]
        ln = math.hypot(dx, dy)
        if ln > 0.0:
            ux[w] = dx / ln
            uy[w] = dy / ln
        else:
            ux[w] = 0.0
            uy[w] = 0.0
    stamp_id = 0
    for k in range(x0.shape[0]):
        mx = x1[k] - x0[k]
        my = y1[k] - y0[k]
        ml = math.hypot(mx, my)
        if not (ml > 0.0):
            out[k] = np.nan
            continue
        mx /= ml
        my /= ml
        px = x1[k]
        py = y1[k]
        best = -1.0
        bcross = 0.0
        bdot = 0.0
        direct = -1.0
        r = room[k]
        for attempt in range(2):
            if attempt == 1 and best >= 0.0:
                break
            use_room = attempt == 0 and r >= 0
            if attempt == 0 and r < 0:
                continue
            if use_room and math.isinf(room_radius_m):
                lo = room_start[r]
                hi = room_start[r + 1]
                if hi > lo:
                    phi = math.atan2(my, mx)
                    if phi < 0.0:
                        phi += math.pi
                    if phi >= math.pi:
                        phi -= math.pi
                    a = lo
                    b = hi
                    while a < b:
                        mid = (a + b) // 2
                        if room_angles[mid] < phi:
                            a = mid + 1
                        else:
                            b = mid
                    d0 = abs(phi - room_angles[a - 1 if a > lo else hi - 1])
                    d1 = abs(phi - room_angles[a if a < hi else lo])
                    direct = min(min(d0, math.pi - d0), min(d1, math.pi - d1))
                    best = 2.0
                continue
            rad = room_radius_m if use_room else radius_m
            i0, i1 = _cell_range(px - rad, px + rad, gx0, cell_m, nx)
            j0, j1 = _cell_range(py - rad, py + rad, gy0, cell_m, ny)
            if use_room and room_start[r + 1] - room_start[r] <= (i1 - i0 + 1) * (j1 - j0 + 1):
                # a small room: its wall list is shorter than the cells of the disc's box
                for p in range(room_start[r], room_start[r + 1]):
                    w = room_walls[p]
                    dt = abs(mx * ux[w] + my * uy[w])
                    if dt <= best:
                        continue
                    if (
                        point_segment_distance(
                            px, py, walls[w, 0], walls[w, 1], walls[w, 2], walls[w, 3]
                        )
                        > rad
                    ):
                        continue
                    best = dt
                    bcross = abs(mx * uy[w] - my * ux[w])
                    bdot = dt
                continue
            stamp_id += 1
            for j in range(j0, j1 + 1):
                for i in range(i0, i1 + 1):
                    c = j * nx + i
                    for p in range(cell_start[c], cell_start[c + 1]):
                        w = cell_walls[p]
                        if stamp[w] == stamp_id:
                            continue
                        stamp[w] = stamp_id
                        if not wall_ok[w]:
                            continue
                        if use_room and not room_member[r, w]:
                            continue
                        dt = abs(mx * ux[w] + my * uy[w])
                        if dt <= best:
                            continue
                        if (
                            point_segment_distance(
                                px, py, walls[w, 0], walls[w, 1], walls[w, 2], walls[w, 3]
                            )
                            > rad
                        ):
                            continue
                        best = dt
                        bcross = abs(mx * uy[w] - my * ux[w])
                        bdot = dt
        if direct >= 0.0:
            out[k] = min(direct, 0.5 * math.pi)
        elif best >= 0.0:
            out[k] = math.atan2(bcross, bdot)
        else:
            out[k] = np.nan


@_jit
def nearest_wall_kernel(
    x, y, walls, cell_start, cell_walls, cell_segs, gx0, gy0, cell_m, nx, ny, out
):
    """Distance (m) from each point to the nearest wall (inf without walls).

    Searches rings of cells around the point's cell until no unvisited cell can hold a
    closer wall; points off the grid are compared with every wall.
    """
    m = walls.shape[0]
    for k in range(x.shape[0]):
        px = x[k]
        py = y[k]
        best = math.inf
        fi = np.floor((px - gx0) * (1.0 / cell_m))
        fj = np.floor((py - gy0) * (1.0 / cell_m))
        if not (fi >= 0 and fi < nx and fj >= 0 and fj < ny):
            for w in range(m):
                dd = point_segment_distance(
                    px, py, walls[w, 0], walls[w, 1], walls[w, 2], walls[w, 3]
                )
                if dd < best:
                    best = dd
            out[k] = best
            continue
        ci = int(fi)
        cj = int(fj)
        rmax = max(ci, nx - 1 - ci, cj, ny - 1 - cj)
        for r in range(rmax + 1):
            for j in range(cj - r, cj + r + 1):
                if j < 0 or j >= ny:
                    continue
                edge = j == cj - r or j == cj + r
                step = 1 if edge else 2 * r
                i = ci - r
                while i <= ci + r:
                    if i >= 0 and i < nx:
                        c = j * nx + i
                        for p in range(cell_start[c], cell_start[c + 1]):
                            dd = point_segment_distance(
                                px,
                                py,
                                cell_segs[p, 0],
                                cell_segs[p, 1],
                                cell_segs[p, 2],
                                cell_segs[p, 3],
                            )
                            if dd < best:
                                best = dd
                    i += step
            # walls not yet seen lie in cells of ring r + 1 or beyond: at least r cells away
            if best <= r * cell_m:
                break
        out[k] = best


@_jit
def raster_lookup_kernel(x, y, labels, rx0, ry0, rcell_m, rnx, rny, outside, out):
    """Look points up in a label raster; points off the raster get ``outside``.

    ``labels`` is a flat (rny * rnx,) int array, row-major (row = y).
    """
    for k in range(x.shape[0]):
        # the same cell function as `_cell_range`, which registered the boundaries
        fi = np.floor((x[k] - rx0) * (1.0 / rcell_m))
        fj = np.floor((y[k] - ry0) * (1.0 / rcell_m))
        if fi >= 0 and fi < rnx and fj >= 0 and fj < rny:
            out[k] = labels[int(fj) * rnx + int(fi)]
        else:
            out[k] = outside

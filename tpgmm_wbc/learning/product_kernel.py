"""Compiled TP-GMM product over moving frames followed by GMR at a scalar input.

:meth:`TPGMM.regress <tpgmm_wbc.learning.tpgmm.TPGMM.regress>` with per-step task
parameters (``T`` steps, ``P`` frames, ``K`` components, ``D`` global dimensions) forms,
for every step and component, the product of the frames' transformed Gaussians (3.55,
3.56) and conditions it on the input (3.41–3.43), then moment-matches the mixture (3.44–3.46)
(``docs/method.md`` §2, §3). The numpy path does it with ``T K`` batched ``D x D``
factorisations, inverses and products; this module does the same per step in one compiled
loop (optionally with chunks of steps shared among threads, :data:`THREADS`):

- the information form of each frame (full column rank ``A``, ``A^+`` given or from its
  SVD): ``Lambda_j = A^+T Sigma^-1 A^+``, ``eta_j = A^+T Sigma^-1 (mu + A^+ b)``, using only
  the non-zero entries of ``A^+`` (found once per call over all steps: a pose frame
  ``blkdiag(1, R, H+(q), ...)`` has 51 of 225);
- ``Lambda = sum_j Lambda_j + reg I`` is factored with the input dimension ordered last,
  ``Lambda = L L^T``. Its last row gives the input marginal, ``Sigma_II = 1 / L_II^2``,
  ``mu_I = w_I / L_II`` with ``w = L^-1 eta``: the activations (3.43) need no inverse. The
  leading block ``L_OO`` is the factor of the conditional precision ``Lambda_OO``, so the
  conditional covariance (3.42) is ``L_OO^-T L_OO^-1`` and the conditional mean (3.41)
  ``L_OO^-T (w_O - x L_IO^T)``: both are formed only for the components with non-zero
  activation (the cut-off of :func:`~tpgmm_wbc.learning.gaussian.exp_normalised`);
- a frame whose ``A^+`` and ``b`` are the same at every step (the object frame of the
  bimanual skill) enters once per call, not once per step: the first moving frame reads
  that share (and the ridge) and writes the sum, no copy per block of steps;
- steps go through the product and factorisation 12 at a time in lock-step, one component
  at a time (its precision a scalar for all 12, the frames' ``A^+`` entries a vector): no
  lane idles whatever ``K`` (12 components in lock-step left 2 of 12 lanes idle at the
  bimanual model's K = 10); multiply-adds are fused (:data:`CONTRACT`);
- the conditionals are formed, a block's steps in lock-step again, for the components with
  weight at one of its steps (the weights change slowly with the input: about 4 of 10
  components have some in a block of 12 steps, 3.5 at each step), from the factors where
  they are (no copy); then each step's mixture is summed over its components.

First compilation takes about a minute (then cached, ``cache=True``).

The numbers equal the numpy path's to rounding (tests/learning/test_product_kernel.py). Any
step whose input is in the far field (:data:`~tpgmm_wbc.learning.gaussian.FAR_FIELD`),
whose precision does not factor, or whose result is not finite is flagged, and the caller
falls back to the numpy path for the whole call (which then handles or raises exactly as
before).
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence

import numba
import numba.core.config
import numpy as np

from ..compiled import free_cores, kernel
from .gaussian import FAR_FIELD, LOG_2PI

# fastmath flags of the arithmetic kernels: contraction of a * b + c into one fused
# multiply-add (rounded once) only; no reassociation, no assumption on NaN or infinity (the
# checks below hold). The numbers stay equal to the numpy path's to rounding, the same for
# any number of threads (the same machine code per step); about 8% faster here.
CONTRACT = {"contract"}
# The kernels that divide use numba's "numpy" error model: a division by zero gives inf or
# NaN instead of raising ZeroDivisionError, so each division is not preceded by a test and
# a branch (a pivot is > 0 or the factor fails; the activations' sum is >= 1, or NaN, which
# the checks flag). The same numbers; about 3% faster (the Cholesky 7%).
IEEE = "numpy"

# Status of a step.
_OK, _FAR, _FAILED = 0, 1, 2

# Steps go through a component's product and factorisation this many at a time in
# lock-step, innermost and contiguous (a multiple of 4 doubles, one AVX2 register), so that
# every loop over them is a few vector operations; so do the conditionals.
LANES = 12
# Threads for the chunks of steps of one call (TPGMM.regress): None takes the free cores
# (tpgmm_wbc.compiled.free_cores: two threads were 1.7x faster than one on this project's two
# free cores, and slower with other work on them); an int fixes the number. The numbers are
# the same for any number of threads.
THREADS: int | None = None
# Blocks of LANES steps per chunk: a chunk's blocks share one scratch workspace, and the
# threads of a parallel call take chunks.
BLOCKS = 4


def frame_pattern(frames: Sequence[object], order: np.ndarray) -> tuple[np.ndarray, ...]:
    """The non-zero entries of every frame's ``A^+`` over all steps, by global row.

    Args:
        frames: P per-step :class:`~tpgmm_wbc.learning.task_parameters.TaskParameters` of
            full column rank (``A_pinv (T, d_j, D)``).
        order: ``(D,)`` permutation of the global dimensions (outputs first, the input last).

    Returns:
        ``ptr (P, D + 1)``: entries ``ptr[j, p]:ptr[j, p + 1]`` are frame ``j``'s non-zeros
        in (permuted) global row ``p`` of ``A^+T``; ``local (E,)``: their local indices,
        in a per-frame local order ``perms[j]`` that sorts the local dimensions by the
        first global row they reach; ``values (T, E)``: their values per step
        (C-contiguous); ``row_end (P, D)``: local dimensions ``< row_end[j, p]`` are all
        that reach a global row ``<= p`` (so row ``p`` of ``A^+T Sigma^-1`` is needed
        only up to there for the lower triangle of ``Lambda``); ``perms``: P arrays;
        ``constant (P,)``: whether the frame's ``A^+`` and ``b`` are the same at every step.
    """
    dim = order.size
    n_frames = len(frames)
    steps = frames[0].A_pinv.shape[0]
    ptr = np.zeros((n_frames, dim + 1), dtype=np.int64)
    row_end = np.zeros((n_frames, dim), dtype=np.int64)
    constant = np.zeros(n_frames, dtype=np.bool_)
    local, rows_cols, perms, start = [], [], [], 0
    for j, f in enumerate(frames):
        # A^+ is often a transposed view: scanned as its transpose (contiguous, no copy).
        transposed = f.A_pinv.strides[1] < f.A_pinv.strides[2]
        scanned = np.swapaxes(f.A_pinv, 1, 2) if transposed else f.A_pinv
        nonzero, same = _scan(np.ascontiguousarray(scanned).reshape(steps, -1))
        nonzero = nonzero.reshape(scanned.shape[1:])
        if transposed:
            nonzero = nonzero.T
        ends, local_j, cols, rows, row_end[j], perm = _frame_layout(nonzero, order)
        ptr[j, 0] = start
        ptr[j, 1:] = start + ends
        start += cols.size
        local.append(local_j)
        rows_cols.append((cols, rows))
        constant[j] = same and bool((f.b == f.b[:1]).all())
        perms.append(perm)
    values = np.empty((steps, start))
    for j, (f, (cols, rows)) in enumerate(zip(frames, rows_cols)):
        # A constant frame's values are read at step 0 only: gathered once, then repeated.
        _gather(f.A_pinv[:1] if constant[j] else f.A_pinv, cols, rows, values, ptr[j, 0])
        if constant[j]:
            values[1:, ptr[j, 0] : ptr[j, -1]] = values[0, ptr[j, 0] : ptr[j, -1]]
    return ptr, np.concatenate(local).astype(np.int64), values, row_end, perms, constant


# Layouts of the patterns seen (frames of one kind share one: pose frames, Jacobian frames).
_LAYOUTS: dict[tuple[object, ...], tuple[np.ndarray, ...]] = {}


def _frame_layout(nonzero: np.ndarray, order: np.ndarray) -> tuple[np.ndarray, ...]:
    """What :func:`frame_pattern` derives from one frame's pattern ``nonzero (d, D)`` (the
    non-zeros of ``A^+`` over all steps) and ``order``: ``ends (D,)``, the end of each
    permuted global row's entries, counted from the frame's first; ``local (E,)`` the
    entries' local indices in the frame's kernel order ``perm (d,)``; ``cols``, ``rows``
    ``(E,)`` the entries' places in ``A^+`` (local, global); ``row_end (D,)``.

    A function of the pattern and the order only, so remembered for each (read-only): the
    dozen numpy calls cost 60 us a frame, more than the kernel's set-up otherwise."""
    key = (nonzero.shape, nonzero.tobytes(), order.tobytes())
    layout = _LAYOUTS.get(key)
    if layout is None:
        dim = order.size
        pattern = nonzero.T[order]  # (D, d): rows of A^+T, permuted
        first = np.where(pattern.any(axis=0), pattern.argmax(axis=0), dim)  # first row of each column
        perm = np.argsort(first, kind="stable")
        rank = np.argsort(perm)  # new local index of each old one
        rows, cols = np.nonzero(pattern)  # row-major: sorted by row
        ends = np.cumsum(np.bincount(rows, minlength=dim))
        row_end = np.searchsorted(first[perm], np.arange(dim), side="right")
        layout = (ends, rank[cols], cols, order[rows], row_end, perm)
        for array in layout:
            array.flags.writeable = False
        if len(_LAYOUTS) >= 64:
            _LAYOUTS.clear()
        _LAYOUTS[key] = layout
    return layout


@kernel
def _scan(flat):
    """Whether each entry of ``flat (T, n)`` (the steps' matrices, flattened) is non-zero at
    some step, and whether every step equals step 0, in one pass: sums of ``|v|`` and
    ``|v - v_0|`` (vector operations), 0 only if every term is (NaN is not 0; a step
    differing by inf - inf counts as different)."""
    steps, size = flat.shape
    mass = np.zeros(size)
    change = np.zeros(size)
    for t in range(steps):
        for i in range(size):
            v = flat[t, i]
            mass[i] += abs(v)
            change[i] += abs(v - flat[0, i])
    return mass != 0.0, not (change != 0.0).any()


@kernel
def _gather(matrices, cols, rows, values, offset):
    """``values[t, offset + e] = matrices[t, cols[e], rows[e]]`` for every step."""
    for t in range(matrices.shape[0]):
        for e in range(cols.size):
            values[t, offset + e] = matrices[t, cols[e], rows[e]]


@kernel
def _blocked(values):
    """``values (T, E)`` as ``(B, E, LANES)`` blocks of :data:`LANES` steps, the last step
    repeated into the last block's spare lanes (computed, never read)."""
    steps, n = values.shape
    blocks = -(-steps // LANES)
    out = np.empty((blocks, n, LANES))
    for t in range(blocks * LANES):
        s = min(t, steps - 1)
        blk, lane = t // LANES, t % LANES
        for e in range(n):
            out[blk, e, lane] = values[s, e]
    return out


@kernel
def _block_columns(source, order, out, j):
    """``out[B, j, p, lane] = source[t, order[p]]`` for step ``t = LANES B + lane`` (the
    last step in the spare lanes): a frame's ``b``, permuted, in blocks of steps."""
    steps = source.shape[0]
    for t in range(out.shape[0] * LANES):
        s = min(t, steps - 1)
        blk, lane = t // LANES, t % LANES
        for p in range(order.size):
            out[blk, j, p, lane] = source[s, order[p]]


@kernel
def _shift(j, d, ptr, local, values, b, shift):
    """``A^+ b`` of frame ``j`` at a block's :data:`LANES` steps into ``shift (d, LANES)``
    (local coordinates, kernel order), from the block's ``values (E, LANES)`` and
    ``b (P, D, LANES)``."""
    for r in range(d):
        for k in range(LANES):
            shift[r, k] = 0.0
    for p in range(b.shape[1]):
        for e in range(ptr[j, p], ptr[j, p + 1]):
            r = local[e]
            for k in range(LANES):
                shift[r, k] += values[e, k] * b[j, p, k]


@kernel(fastmath=CONTRACT)
def _add_frame(j, d, pk, pm, ptr, local, row_end, values, shift, src_lam, src_eta, lam, eta, y, lam_n):
    """Add frame ``j``'s information form for one component at :data:`LANES` steps at once
    to ``lam (D, D, LANES)`` (lower triangle) and ``eta (D, LANES)``:
    ``Lambda_j = A^+T Sigma^-1 A^+``, ``eta_j = A^+T Sigma^-1 (mu + A^+ b)`` (3.55, 3.56).
    ``pk (d, d)`` and ``pm (d,)`` are the component's local precision and ``Sigma^-1 mu``;
    ``values (E, LANES)`` the non-zeros of ``A^+`` at the steps (:func:`_blocked`);
    ``shift (d, LANES)`` is ``A^+ b`` (:func:`_shift`).

    The lanes are written out (``a0 ... a11``): sums run in registers, one store per
    entry, where a loop over the lanes would add through memory (numba cannot tell the
    arrays apart, so every partial sum would be stored and reloaded). The sums over a row's
    3 or 4 non-zeros are short: two entries are formed per pass (two columns of
    ``A^+T Sigma^-1``, two rows of ``Lambda_j``), which share their loads and give twice the
    independent additions (0.92 of the kernel)."""
    dim = lam.shape[0]
    for r in range(d):  # y = Sigma^-1 mu + Sigma^-1 A^+ b
        s = pm[r]
        a0 = s
        a1 = s
        a2 = s
        a3 = s
        a4 = s
        a5 = s
        a6 = s
        a7 = s
        a8 = s
        a9 = s
        a10 = s
        a11 = s
        for m in range(d):
            s = pk[r, m]
            a0 += s * shift[m, 0]
            a1 += s * shift[m, 1]
            a2 += s * shift[m, 2]
            a3 += s * shift[m, 3]
            a4 += s * shift[m, 4]
            a5 += s * shift[m, 5]
            a6 += s * shift[m, 6]
            a7 += s * shift[m, 7]
            a8 += s * shift[m, 8]
            a9 += s * shift[m, 9]
            a10 += s * shift[m, 10]
            a11 += s * shift[m, 11]
        y[r, 0] = a0
        y[r, 1] = a1
        y[r, 2] = a2
        y[r, 3] = a3
        y[r, 4] = a4
        y[r, 5] = a5
        y[r, 6] = a6
        y[r, 7] = a7
        y[r, 8] = a8
        y[r, 9] = a9
        y[r, 10] = a10
        y[r, 11] = a11
    for p in range(dim):  # row p of A^+T Sigma^-1 (up to row_end), and eta
        start, stop = ptr[j, p], ptr[j, p + 1]
        a0 = src_eta[p, 0]
        a1 = src_eta[p, 1]
        a2 = src_eta[p, 2]
        a3 = src_eta[p, 3]
        a4 = src_eta[p, 4]
        a5 = src_eta[p, 5]
        a6 = src_eta[p, 6]
        a7 = src_eta[p, 7]
        a8 = src_eta[p, 8]
        a9 = src_eta[p, 9]
        a10 = src_eta[p, 10]
        a11 = src_eta[p, 11]
        for e in range(start, stop):
            r = local[e]
            a0 += values[e, 0] * y[r, 0]
            a1 += values[e, 1] * y[r, 1]
            a2 += values[e, 2] * y[r, 2]
            a3 += values[e, 3] * y[r, 3]
            a4 += values[e, 4] * y[r, 4]
            a5 += values[e, 5] * y[r, 5]
            a6 += values[e, 6] * y[r, 6]
            a7 += values[e, 7] * y[r, 7]
            a8 += values[e, 8] * y[r, 8]
            a9 += values[e, 9] * y[r, 9]
            a10 += values[e, 10] * y[r, 10]
            a11 += values[e, 11] * y[r, 11]
        eta[p, 0] = a0
        eta[p, 1] = a1
        eta[p, 2] = a2
        eta[p, 3] = a3
        eta[p, 4] = a4
        eta[p, 5] = a5
        eta[p, 6] = a6
        eta[p, 7] = a7
        eta[p, 8] = a8
        eta[p, 9] = a9
        eta[p, 10] = a10
        eta[p, 11] = a11
        end = row_end[j, p]
        for m in range(0, end - 1, 2):  # two columns at a time: independent sums, shared loads
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            a3 = 0.0
            a4 = 0.0
            a5 = 0.0
            a6 = 0.0
            a7 = 0.0
            a8 = 0.0
            a9 = 0.0
            a10 = 0.0
            a11 = 0.0
            b0 = 0.0
            b1 = 0.0
            b2 = 0.0
            b3 = 0.0
            b4 = 0.0
            b5 = 0.0
            b6 = 0.0
            b7 = 0.0
            b8 = 0.0
            b9 = 0.0
            b10 = 0.0
            b11 = 0.0
            for e in range(start, stop):
                r = local[e]
                s = pk[r, m]
                u = pk[r, m + 1]
                x0 = values[e, 0]
                x1 = values[e, 1]
                x2 = values[e, 2]
                x3 = values[e, 3]
                x4 = values[e, 4]
                x5 = values[e, 5]
                x6 = values[e, 6]
                x7 = values[e, 7]
                x8 = values[e, 8]
                x9 = values[e, 9]
                x10 = values[e, 10]
                x11 = values[e, 11]
                a0 += x0 * s
                a1 += x1 * s
                a2 += x2 * s
                a3 += x3 * s
                a4 += x4 * s
                a5 += x5 * s
                a6 += x6 * s
                a7 += x7 * s
                a8 += x8 * s
                a9 += x9 * s
                a10 += x10 * s
                a11 += x11 * s
                b0 += x0 * u
                b1 += x1 * u
                b2 += x2 * u
                b3 += x3 * u
                b4 += x4 * u
                b5 += x5 * u
                b6 += x6 * u
                b7 += x7 * u
                b8 += x8 * u
                b9 += x9 * u
                b10 += x10 * u
                b11 += x11 * u
            lam_n[p, m, 0] = a0
            lam_n[p, m, 1] = a1
            lam_n[p, m, 2] = a2
            lam_n[p, m, 3] = a3
            lam_n[p, m, 4] = a4
            lam_n[p, m, 5] = a5
            lam_n[p, m, 6] = a6
            lam_n[p, m, 7] = a7
            lam_n[p, m, 8] = a8
            lam_n[p, m, 9] = a9
            lam_n[p, m, 10] = a10
            lam_n[p, m, 11] = a11
            lam_n[p, m + 1, 0] = b0
            lam_n[p, m + 1, 1] = b1
            lam_n[p, m + 1, 2] = b2
            lam_n[p, m + 1, 3] = b3
            lam_n[p, m + 1, 4] = b4
            lam_n[p, m + 1, 5] = b5
            lam_n[p, m + 1, 6] = b6
            lam_n[p, m + 1, 7] = b7
            lam_n[p, m + 1, 8] = b8
            lam_n[p, m + 1, 9] = b9
            lam_n[p, m + 1, 10] = b10
            lam_n[p, m + 1, 11] = b11
        if end % 2:
            m = end - 1
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            a3 = 0.0
            a4 = 0.0
            a5 = 0.0
            a6 = 0.0
            a7 = 0.0
            a8 = 0.0
            a9 = 0.0
            a10 = 0.0
            a11 = 0.0
            for e in range(start, stop):
                s = pk[local[e], m]
                a0 += values[e, 0] * s
                a1 += values[e, 1] * s
                a2 += values[e, 2] * s
                a3 += values[e, 3] * s
                a4 += values[e, 4] * s
                a5 += values[e, 5] * s
                a6 += values[e, 6] * s
                a7 += values[e, 7] * s
                a8 += values[e, 8] * s
                a9 += values[e, 9] * s
                a10 += values[e, 10] * s
                a11 += values[e, 11] * s
            lam_n[p, m, 0] = a0
            lam_n[p, m, 1] = a1
            lam_n[p, m, 2] = a2
            lam_n[p, m, 3] = a3
            lam_n[p, m, 4] = a4
            lam_n[p, m, 5] = a5
            lam_n[p, m, 6] = a6
            lam_n[p, m, 7] = a7
            lam_n[p, m, 8] = a8
            lam_n[p, m, 9] = a9
            lam_n[p, m, 10] = a10
            lam_n[p, m, 11] = a11
    for q in range(dim):  # lower triangle of (A^+T Sigma^-1) A^+, two rows at a time
        start, stop = ptr[j, q], ptr[j, q + 1]
        for p in range(q, dim - 1, 2):
            a0 = src_lam[p, q, 0]
            a1 = src_lam[p, q, 1]
            a2 = src_lam[p, q, 2]
            a3 = src_lam[p, q, 3]
            a4 = src_lam[p, q, 4]
            a5 = src_lam[p, q, 5]
            a6 = src_lam[p, q, 6]
            a7 = src_lam[p, q, 7]
            a8 = src_lam[p, q, 8]
            a9 = src_lam[p, q, 9]
            a10 = src_lam[p, q, 10]
            a11 = src_lam[p, q, 11]
            b0 = src_lam[p + 1, q, 0]
            b1 = src_lam[p + 1, q, 1]
            b2 = src_lam[p + 1, q, 2]
            b3 = src_lam[p + 1, q, 3]
            b4 = src_lam[p + 1, q, 4]
            b5 = src_lam[p + 1, q, 5]
            b6 = src_lam[p + 1, q, 6]
            b7 = src_lam[p + 1, q, 7]
            b8 = src_lam[p + 1, q, 8]
            b9 = src_lam[p + 1, q, 9]
            b10 = src_lam[p + 1, q, 10]
            b11 = src_lam[p + 1, q, 11]
            for e in range(start, stop):
                r = local[e]
                x0 = values[e, 0]
                x1 = values[e, 1]
                x2 = values[e, 2]
                x3 = values[e, 3]
                x4 = values[e, 4]
                x5 = values[e, 5]
                x6 = values[e, 6]
                x7 = values[e, 7]
                x8 = values[e, 8]
                x9 = values[e, 9]
                x10 = values[e, 10]
                x11 = values[e, 11]
                a0 += lam_n[p, r, 0] * x0
                a1 += lam_n[p, r, 1] * x1
                a2 += lam_n[p, r, 2] * x2
                a3 += lam_n[p, r, 3] * x3
                a4 += lam_n[p, r, 4] * x4
                a5 += lam_n[p, r, 5] * x5
                a6 += lam_n[p, r, 6] * x6
                a7 += lam_n[p, r, 7] * x7
                a8 += lam_n[p, r, 8] * x8
                a9 += lam_n[p, r, 9] * x9
                a10 += lam_n[p, r, 10] * x10
                a11 += lam_n[p, r, 11] * x11
                b0 += lam_n[p + 1, r, 0] * x0
                b1 += lam_n[p + 1, r, 1] * x1
                b2 += lam_n[p + 1, r, 2] * x2
                b3 += lam_n[p + 1, r, 3] * x3
                b4 += lam_n[p + 1, r, 4] * x4
                b5 += lam_n[p + 1, r, 5] * x5
                b6 += lam_n[p + 1, r, 6] * x6
                b7 += lam_n[p + 1, r, 7] * x7
                b8 += lam_n[p + 1, r, 8] * x8
                b9 += lam_n[p + 1, r, 9] * x9
                b10 += lam_n[p + 1, r, 10] * x10
                b11 += lam_n[p + 1, r, 11] * x11
            lam[p, q, 0] = a0
            lam[p, q, 1] = a1
            lam[p, q, 2] = a2
            lam[p, q, 3] = a3
            lam[p, q, 4] = a4
            lam[p, q, 5] = a5
            lam[p, q, 6] = a6
            lam[p, q, 7] = a7
            lam[p, q, 8] = a8
            lam[p, q, 9] = a9
            lam[p, q, 10] = a10
            lam[p, q, 11] = a11
            lam[p + 1, q, 0] = b0
            lam[p + 1, q, 1] = b1
            lam[p + 1, q, 2] = b2
            lam[p + 1, q, 3] = b3
            lam[p + 1, q, 4] = b4
            lam[p + 1, q, 5] = b5
            lam[p + 1, q, 6] = b6
            lam[p + 1, q, 7] = b7
            lam[p + 1, q, 8] = b8
            lam[p + 1, q, 9] = b9
            lam[p + 1, q, 10] = b10
            lam[p + 1, q, 11] = b11
        if (dim - q) % 2:
            p = dim - 1
            a0 = src_lam[p, q, 0]
            a1 = src_lam[p, q, 1]
            a2 = src_lam[p, q, 2]
            a3 = src_lam[p, q, 3]
            a4 = src_lam[p, q, 4]
            a5 = src_lam[p, q, 5]
            a6 = src_lam[p, q, 6]
            a7 = src_lam[p, q, 7]
            a8 = src_lam[p, q, 8]
            a9 = src_lam[p, q, 9]
            a10 = src_lam[p, q, 10]
            a11 = src_lam[p, q, 11]
            for e in range(start, stop):
                r = local[e]
                a0 += lam_n[p, r, 0] * values[e, 0]
                a1 += lam_n[p, r, 1] * values[e, 1]
                a2 += lam_n[p, r, 2] * values[e, 2]
                a3 += lam_n[p, r, 3] * values[e, 3]
                a4 += lam_n[p, r, 4] * values[e, 4]
                a5 += lam_n[p, r, 5] * values[e, 5]
                a6 += lam_n[p, r, 6] * values[e, 6]
                a7 += lam_n[p, r, 7] * values[e, 7]
                a8 += lam_n[p, r, 8] * values[e, 8]
                a9 += lam_n[p, r, 9] * values[e, 9]
                a10 += lam_n[p, r, 10] * values[e, 10]
                a11 += lam_n[p, r, 11] * values[e, 11]
            lam[p, q, 0] = a0
            lam[p, q, 1] = a1
            lam[p, q, 2] = a2
            lam[p, q, 3] = a3
            lam[p, q, 4] = a4
            lam[p, q, 5] = a5
            lam[p, q, 6] = a6
            lam[p, q, 7] = a7
            lam[p, q, 8] = a8
            lam[p, q, 9] = a9
            lam[p, q, 10] = a10
            lam[p, q, 11] = a11


@kernel
def _copy_lower(src_lam, src_eta, lam, eta):
    """The lower triangle of ``src_lam (D, D, LANES)`` and ``src_eta (D, LANES)`` into
    ``lam``, ``eta`` (a step without moving frames)."""
    dim = lam.shape[0]
    for p in range(dim):
        for k in range(LANES):
            eta[p, k] = src_eta[p, k]
        for q in range(p + 1):
            for k in range(LANES):
                lam[p, q, k] = src_lam[p, q, k]


@kernel(fastmath=CONTRACT, error_model=IEEE)
def _factor(lam, eta, inv_diag):
    """In place, for one group of components in lock-step: the lower Cholesky factor ``L``
    of ``lam (D, D, LANES)`` (lower triangle), ``w = L^-1 eta`` in ``eta (D, LANES)`` and
    ``1 / L_ii`` in ``inv_diag``. False if a pivot is not positive (or NaN). Lanes written
    out as in :func:`_add_frame`; the ``1 / L_cc`` of a row's scaling are loaded before its
    stores, which keeps the scaling in vector instructions (numba cannot tell the arrays
    apart: a store between two loads would keep them scalar; 10% of the whole kernel)."""
    dim = lam.shape[0]
    for i in range(dim):
        for c in range(i + 1):
            a0 = lam[i, c, 0]
            a1 = lam[i, c, 1]
            a2 = lam[i, c, 2]
            a3 = lam[i, c, 3]
            a4 = lam[i, c, 4]
            a5 = lam[i, c, 5]
            a6 = lam[i, c, 6]
            a7 = lam[i, c, 7]
            a8 = lam[i, c, 8]
            a9 = lam[i, c, 9]
            a10 = lam[i, c, 10]
            a11 = lam[i, c, 11]
            for m in range(c):
                a0 -= lam[i, m, 0] * lam[c, m, 0]
                a1 -= lam[i, m, 1] * lam[c, m, 1]
                a2 -= lam[i, m, 2] * lam[c, m, 2]
                a3 -= lam[i, m, 3] * lam[c, m, 3]
                a4 -= lam[i, m, 4] * lam[c, m, 4]
                a5 -= lam[i, m, 5] * lam[c, m, 5]
                a6 -= lam[i, m, 6] * lam[c, m, 6]
                a7 -= lam[i, m, 7] * lam[c, m, 7]
                a8 -= lam[i, m, 8] * lam[c, m, 8]
                a9 -= lam[i, m, 9] * lam[c, m, 9]
                a10 -= lam[i, m, 10] * lam[c, m, 10]
                a11 -= lam[i, m, 11] * lam[c, m, 11]
            if i == c:
                if not min(a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11) > 0.0:
                    return False
                a0 = np.sqrt(a0)
                a1 = np.sqrt(a1)
                a2 = np.sqrt(a2)
                a3 = np.sqrt(a3)
                a4 = np.sqrt(a4)
                a5 = np.sqrt(a5)
                a6 = np.sqrt(a6)
                a7 = np.sqrt(a7)
                a8 = np.sqrt(a8)
                a9 = np.sqrt(a9)
                a10 = np.sqrt(a10)
                a11 = np.sqrt(a11)
                lam[i, i, 0] = a0
                lam[i, i, 1] = a1
                lam[i, i, 2] = a2
                lam[i, i, 3] = a3
                lam[i, i, 4] = a4
                lam[i, i, 5] = a5
                lam[i, i, 6] = a6
                lam[i, i, 7] = a7
                lam[i, i, 8] = a8
                lam[i, i, 9] = a9
                lam[i, i, 10] = a10
                lam[i, i, 11] = a11
                inv_diag[i, 0] = 1.0 / a0
                inv_diag[i, 1] = 1.0 / a1
                inv_diag[i, 2] = 1.0 / a2
                inv_diag[i, 3] = 1.0 / a3
                inv_diag[i, 4] = 1.0 / a4
                inv_diag[i, 5] = 1.0 / a5
                inv_diag[i, 6] = 1.0 / a6
                inv_diag[i, 7] = 1.0 / a7
                inv_diag[i, 8] = 1.0 / a8
                inv_diag[i, 9] = 1.0 / a9
                inv_diag[i, 10] = 1.0 / a10
                inv_diag[i, 11] = 1.0 / a11
            else:
                d0 = inv_diag[c, 0]
                d1 = inv_diag[c, 1]
                d2 = inv_diag[c, 2]
                d3 = inv_diag[c, 3]
                d4 = inv_diag[c, 4]
                d5 = inv_diag[c, 5]
                d6 = inv_diag[c, 6]
                d7 = inv_diag[c, 7]
                d8 = inv_diag[c, 8]
                d9 = inv_diag[c, 9]
                d10 = inv_diag[c, 10]
                d11 = inv_diag[c, 11]
                lam[i, c, 0] = a0 * d0
                lam[i, c, 1] = a1 * d1
                lam[i, c, 2] = a2 * d2
                lam[i, c, 3] = a3 * d3
                lam[i, c, 4] = a4 * d4
                lam[i, c, 5] = a5 * d5
                lam[i, c, 6] = a6 * d6
                lam[i, c, 7] = a7 * d7
                lam[i, c, 8] = a8 * d8
                lam[i, c, 9] = a9 * d9
                lam[i, c, 10] = a10 * d10
                lam[i, c, 11] = a11 * d11
    for p in range(dim):
        a0 = eta[p, 0]
        a1 = eta[p, 1]
        a2 = eta[p, 2]
        a3 = eta[p, 3]
        a4 = eta[p, 4]
        a5 = eta[p, 5]
        a6 = eta[p, 6]
        a7 = eta[p, 7]
        a8 = eta[p, 8]
        a9 = eta[p, 9]
        a10 = eta[p, 10]
        a11 = eta[p, 11]
        for m in range(p):
            a0 -= lam[p, m, 0] * eta[m, 0]
            a1 -= lam[p, m, 1] * eta[m, 1]
            a2 -= lam[p, m, 2] * eta[m, 2]
            a3 -= lam[p, m, 3] * eta[m, 3]
            a4 -= lam[p, m, 4] * eta[m, 4]
            a5 -= lam[p, m, 5] * eta[m, 5]
            a6 -= lam[p, m, 6] * eta[m, 6]
            a7 -= lam[p, m, 7] * eta[m, 7]
            a8 -= lam[p, m, 8] * eta[m, 8]
            a9 -= lam[p, m, 9] * eta[m, 9]
            a10 -= lam[p, m, 10] * eta[m, 10]
            a11 -= lam[p, m, 11] * eta[m, 11]
        d0 = inv_diag[p, 0]
        d1 = inv_diag[p, 1]
        d2 = inv_diag[p, 2]
        d3 = inv_diag[p, 3]
        d4 = inv_diag[p, 4]
        d5 = inv_diag[p, 5]
        d6 = inv_diag[p, 6]
        d7 = inv_diag[p, 7]
        d8 = inv_diag[p, 8]
        d9 = inv_diag[p, 9]
        d10 = inv_diag[p, 10]
        d11 = inv_diag[p, 11]
        eta[p, 0] = a0 * d0
        eta[p, 1] = a1 * d1
        eta[p, 2] = a2 * d2
        eta[p, 3] = a3 * d3
        eta[p, 4] = a4 * d4
        eta[p, 5] = a5 * d5
        eta[p, 6] = a6 * d6
        eta[p, 7] = a7 * d7
        eta[p, 8] = a8 * d8
        eta[p, 9] = a9 * d9
        eta[p, 10] = a10 * d10
        eta[p, 11] = a11 * d11
    return True


@kernel(fastmath=CONTRACT)
def _conditionals(lam, dinv, mu, v, gram):
    """The conditionals (3.41, 3.42) of one component at :data:`LANES` steps in lock-step,
    lanes written out as in :func:`_add_frame`, from its factors ``lam (D, D, LANES)``
    (``L[a, m]``, lower triangle) and ``dinv (D, LANES) = 1 / L_mm``: the output block
    ``L_OO`` is the factor of the conditional precision. ``mu (O, LANES)`` holds
    ``w_O - x L_IO^T`` and gets the conditional mean ``L_OO^-T (w_O - x L_IO^T)`` (3.41);
    ``gram (O, O, LANES)`` gets the lower triangle of the conditional covariance
    ``L_OO^-T L_OO^-1`` (3.42). Scratch: ``v (O, O, LANES)``, ``L_OO^-1``.

    Substitutions and products are written as updates of the remaining entries, each
    loading its operands before it stores: independent operations (a dot product would
    chain dependent additions), and vector instructions (numba cannot tell the arrays
    apart, so a store between loads would keep them scalar)."""
    n_out = mu.shape[0]
    # (3.41): back substitution.
    for a in range(n_out - 1, -1, -1):
        u0 = mu[a, 0] * dinv[a, 0]
        u1 = mu[a, 1] * dinv[a, 1]
        u2 = mu[a, 2] * dinv[a, 2]
        u3 = mu[a, 3] * dinv[a, 3]
        u4 = mu[a, 4] * dinv[a, 4]
        u5 = mu[a, 5] * dinv[a, 5]
        u6 = mu[a, 6] * dinv[a, 6]
        u7 = mu[a, 7] * dinv[a, 7]
        u8 = mu[a, 8] * dinv[a, 8]
        u9 = mu[a, 9] * dinv[a, 9]
        u10 = mu[a, 10] * dinv[a, 10]
        u11 = mu[a, 11] * dinv[a, 11]
        mu[a, 0] = u0
        mu[a, 1] = u1
        mu[a, 2] = u2
        mu[a, 3] = u3
        mu[a, 4] = u4
        mu[a, 5] = u5
        mu[a, 6] = u6
        mu[a, 7] = u7
        mu[a, 8] = u8
        mu[a, 9] = u9
        mu[a, 10] = u10
        mu[a, 11] = u11
        for m in range(a):
            r0 = mu[m, 0] - lam[a, m, 0] * u0
            r1 = mu[m, 1] - lam[a, m, 1] * u1
            r2 = mu[m, 2] - lam[a, m, 2] * u2
            r3 = mu[m, 3] - lam[a, m, 3] * u3
            r4 = mu[m, 4] - lam[a, m, 4] * u4
            r5 = mu[m, 5] - lam[a, m, 5] * u5
            r6 = mu[m, 6] - lam[a, m, 6] * u6
            r7 = mu[m, 7] - lam[a, m, 7] * u7
            r8 = mu[m, 8] - lam[a, m, 8] * u8
            r9 = mu[m, 9] - lam[a, m, 9] * u9
            r10 = mu[m, 10] - lam[a, m, 10] * u10
            r11 = mu[m, 11] - lam[a, m, 11] * u11
            mu[m, 0] = r0
            mu[m, 1] = r1
            mu[m, 2] = r2
            mu[m, 3] = r3
            mu[m, 4] = r4
            mu[m, 5] = r5
            mu[m, 6] = r6
            mu[m, 7] = r7
            mu[m, 8] = r8
            mu[m, 9] = r9
            mu[m, 10] = r10
            mu[m, 11] = r11
    # (3.42): V = L_OO^-1 column by column (L_OO v = e_c), then Sigma_O|I = V^T V.
    for c in range(n_out):
        u0 = dinv[c, 0]
        u1 = dinv[c, 1]
        u2 = dinv[c, 2]
        u3 = dinv[c, 3]
        u4 = dinv[c, 4]
        u5 = dinv[c, 5]
        u6 = dinv[c, 6]
        u7 = dinv[c, 7]
        u8 = dinv[c, 8]
        u9 = dinv[c, 9]
        u10 = dinv[c, 10]
        u11 = dinv[c, 11]
        v[c, c, 0] = u0
        v[c, c, 1] = u1
        v[c, c, 2] = u2
        v[c, c, 3] = u3
        v[c, c, 4] = u4
        v[c, c, 5] = u5
        v[c, c, 6] = u6
        v[c, c, 7] = u7
        v[c, c, 8] = u8
        v[c, c, 9] = u9
        v[c, c, 10] = u10
        v[c, c, 11] = u11
        for a in range(c + 1, n_out):
            r0 = -(lam[a, c, 0] * u0)
            r1 = -(lam[a, c, 1] * u1)
            r2 = -(lam[a, c, 2] * u2)
            r3 = -(lam[a, c, 3] * u3)
            r4 = -(lam[a, c, 4] * u4)
            r5 = -(lam[a, c, 5] * u5)
            r6 = -(lam[a, c, 6] * u6)
            r7 = -(lam[a, c, 7] * u7)
            r8 = -(lam[a, c, 8] * u8)
            r9 = -(lam[a, c, 9] * u9)
            r10 = -(lam[a, c, 10] * u10)
            r11 = -(lam[a, c, 11] * u11)
            v[a, c, 0] = r0
            v[a, c, 1] = r1
            v[a, c, 2] = r2
            v[a, c, 3] = r3
            v[a, c, 4] = r4
            v[a, c, 5] = r5
            v[a, c, 6] = r6
            v[a, c, 7] = r7
            v[a, c, 8] = r8
            v[a, c, 9] = r9
            v[a, c, 10] = r10
            v[a, c, 11] = r11
        for m in range(c + 1, n_out):
            u0 = v[m, c, 0] * dinv[m, 0]
            u1 = v[m, c, 1] * dinv[m, 1]
            u2 = v[m, c, 2] * dinv[m, 2]
            u3 = v[m, c, 3] * dinv[m, 3]
            u4 = v[m, c, 4] * dinv[m, 4]
            u5 = v[m, c, 5] * dinv[m, 5]
            u6 = v[m, c, 6] * dinv[m, 6]
            u7 = v[m, c, 7] * dinv[m, 7]
            u8 = v[m, c, 8] * dinv[m, 8]
            u9 = v[m, c, 9] * dinv[m, 9]
            u10 = v[m, c, 10] * dinv[m, 10]
            u11 = v[m, c, 11] * dinv[m, 11]
            v[m, c, 0] = u0
            v[m, c, 1] = u1
            v[m, c, 2] = u2
            v[m, c, 3] = u3
            v[m, c, 4] = u4
            v[m, c, 5] = u5
            v[m, c, 6] = u6
            v[m, c, 7] = u7
            v[m, c, 8] = u8
            v[m, c, 9] = u9
            v[m, c, 10] = u10
            v[m, c, 11] = u11
            for a in range(m + 1, n_out):
                r0 = v[a, c, 0] - lam[a, m, 0] * u0
                r1 = v[a, c, 1] - lam[a, m, 1] * u1
                r2 = v[a, c, 2] - lam[a, m, 2] * u2
                r3 = v[a, c, 3] - lam[a, m, 3] * u3
                r4 = v[a, c, 4] - lam[a, m, 4] * u4
                r5 = v[a, c, 5] - lam[a, m, 5] * u5
                r6 = v[a, c, 6] - lam[a, m, 6] * u6
                r7 = v[a, c, 7] - lam[a, m, 7] * u7
                r8 = v[a, c, 8] - lam[a, m, 8] * u8
                r9 = v[a, c, 9] - lam[a, m, 9] * u9
                r10 = v[a, c, 10] - lam[a, m, 10] * u10
                r11 = v[a, c, 11] - lam[a, m, 11] * u11
                v[a, c, 0] = r0
                v[a, c, 1] = r1
                v[a, c, 2] = r2
                v[a, c, 3] = r3
                v[a, c, 4] = r4
                v[a, c, 5] = r5
                v[a, c, 6] = r6
                v[a, c, 7] = r7
                v[a, c, 8] = r8
                v[a, c, 9] = r9
                v[a, c, 10] = r10
                v[a, c, 11] = r11
    for a in range(n_out):  # gram = row n_out - 1 of V, outer product (lower triangle)
        u0 = v[n_out - 1, a, 0]
        u1 = v[n_out - 1, a, 1]
        u2 = v[n_out - 1, a, 2]
        u3 = v[n_out - 1, a, 3]
        u4 = v[n_out - 1, a, 4]
        u5 = v[n_out - 1, a, 5]
        u6 = v[n_out - 1, a, 6]
        u7 = v[n_out - 1, a, 7]
        u8 = v[n_out - 1, a, 8]
        u9 = v[n_out - 1, a, 9]
        u10 = v[n_out - 1, a, 10]
        u11 = v[n_out - 1, a, 11]
        for c in range(a + 1):
            r0 = u0 * v[n_out - 1, c, 0]
            r1 = u1 * v[n_out - 1, c, 1]
            r2 = u2 * v[n_out - 1, c, 2]
            r3 = u3 * v[n_out - 1, c, 3]
            r4 = u4 * v[n_out - 1, c, 4]
            r5 = u5 * v[n_out - 1, c, 5]
            r6 = u6 * v[n_out - 1, c, 6]
            r7 = u7 * v[n_out - 1, c, 7]
            r8 = u8 * v[n_out - 1, c, 8]
            r9 = u9 * v[n_out - 1, c, 9]
            r10 = u10 * v[n_out - 1, c, 10]
            r11 = u11 * v[n_out - 1, c, 11]
            gram[a, c, 0] = r0
            gram[a, c, 1] = r1
            gram[a, c, 2] = r2
            gram[a, c, 3] = r3
            gram[a, c, 4] = r4
            gram[a, c, 5] = r5
            gram[a, c, 6] = r6
            gram[a, c, 7] = r7
            gram[a, c, 8] = r8
            gram[a, c, 9] = r9
            gram[a, c, 10] = r10
            gram[a, c, 11] = r11
    for m in range(n_out - 1):  # gram += row m of V, outer product
        for a in range(m + 1):
            u0 = v[m, a, 0]
            u1 = v[m, a, 1]
            u2 = v[m, a, 2]
            u3 = v[m, a, 3]
            u4 = v[m, a, 4]
            u5 = v[m, a, 5]
            u6 = v[m, a, 6]
            u7 = v[m, a, 7]
            u8 = v[m, a, 8]
            u9 = v[m, a, 9]
            u10 = v[m, a, 10]
            u11 = v[m, a, 11]
            for c in range(a + 1):
                r0 = gram[a, c, 0] + u0 * v[m, c, 0]
                r1 = gram[a, c, 1] + u1 * v[m, c, 1]
                r2 = gram[a, c, 2] + u2 * v[m, c, 2]
                r3 = gram[a, c, 3] + u3 * v[m, c, 3]
                r4 = gram[a, c, 4] + u4 * v[m, c, 4]
                r5 = gram[a, c, 5] + u5 * v[m, c, 5]
                r6 = gram[a, c, 6] + u6 * v[m, c, 6]
                r7 = gram[a, c, 7] + u7 * v[m, c, 7]
                r8 = gram[a, c, 8] + u8 * v[m, c, 8]
                r9 = gram[a, c, 9] + u9 * v[m, c, 9]
                r10 = gram[a, c, 10] + u10 * v[m, c, 10]
                r11 = gram[a, c, 11] + u11 * v[m, c, 11]
                gram[a, c, 0] = r0
                gram[a, c, 1] = r1
                gram[a, c, 2] = r2
                gram[a, c, 3] = r3
                gram[a, c, 4] = r4
                gram[a, c, 5] = r5
                gram[a, c, 6] = r6
                gram[a, c, 7] = r7
                gram[a, c, 8] = r8
                gram[a, c, 9] = r9
                gram[a, c, 10] = r10
                gram[a, c, 11] = r11


@kernel
def _block_conditionals(t0, x, lam, eta, inv_diag, h_out, status, full, v, means, grams):
    """The conditionals (:func:`_conditionals`) of every component with weight at one of
    the block's steps ``t0 ...`` (of every component with ``full``), all the block's steps in
    lock-step (a component's weight changes slowly: about 4 of 10 have some in a block of
    12 steps, 3.5 at each step): component ``k``'s conditional means into ``means[k]``
    ``(O, LANES)``, its covariances into ``grams[k]`` ``(O, O, LANES)``, lower triangle.
    Scratch: ``v (O, O, LANES)``."""
    n_comp = h_out.shape[1]
    n_out = lam.shape[1] - 1
    used = min(LANES, x.shape[0] - t0)
    for k in range(n_comp):
        wanted = full
        for lane in range(used):
            wanted = wanted or (status[t0 + lane] == _OK and h_out[t0 + lane, k] > 0.0)
        if not wanted:
            continue
        mu = means[k]
        for lane in range(LANES):
            xt = x[t0 + min(lane, used - 1)]  # the spare lanes repeat the last step
            for a in range(n_out):
                mu[a, lane] = eta[k, a, lane] - xt * lam[k, n_out, a, lane]
        _conditionals(lam[k], inv_diag[k], mu, v, grams[k])


@kernel
def _workspace(n_comp, dim, d_max, n_frames):
    """Scratch arrays of one block of :data:`LANES` steps (allocated once per call, or once
    per chunk of :data:`BLOCKS` blocks and thread): the factors of every component, the
    conditionals' scratch and their results."""
    n_out = dim - 1
    return (
        np.empty((n_comp, dim, dim, LANES)),
        np.empty((n_comp, dim, LANES)),
        np.empty((n_comp, dim, LANES)),
        np.empty((n_frames, d_max, LANES)),
        np.empty((d_max, LANES)),
        np.empty((dim, d_max, LANES)),
        np.empty(n_comp),
        np.empty((n_out, n_out, LANES)),
        np.empty((n_comp, n_out, LANES)),
        np.empty((n_comp, n_out, n_out, LANES)),
        np.empty(n_out),
    )


@kernel(error_model=IEEE)
def _product(blk, x, inputs, h_out, status, work):
    """The products (3.56) of every component at the :data:`LANES` steps of block ``blk``
    (one component at a time, its steps in lock-step), factored, then the activations
    (3.43) of the block's steps into ``h_out`` and their status into ``status``. The
    factors stay in ``work`` (:func:`_workspace`) until the next block. False if a factor
    failed (its block's steps are flagged). ``inputs``: :func:`_inputs`."""
    log_priors, prec, prec_mean, local_dims, ptr, local, row_end, values, b, moving, base_lam, base_eta = inputs
    n_frames, n_comp = prec.shape[0], prec.shape[1]
    lam, eta, inv_diag, shift, y, lam_n, log_h = work[:7]
    block_values, block_b = values[blk], b[blk]
    t0 = blk * LANES
    used = min(LANES, x.shape[0] - t0)
    for j in range(n_frames):
        if moving[j]:
            _shift(j, local_dims[j], ptr, local, block_values, block_b, shift[j])
    for k in range(n_comp):
        first = True
        for j in range(n_frames):
            if moving[j]:
                # The first moving frame reads the fixed frames' share (and reg I), the
                # others the running sum: no copy of it per block.
                src_lam = base_lam[k] if first else lam[k]
                src_eta = base_eta[k] if first else eta[k]
                _add_frame(
                    j,
                    local_dims[j],
                    prec[j, k],
                    prec_mean[j, k],
                    ptr,
                    local,
                    row_end,
                    block_values,
                    shift[j],
                    src_lam,
                    src_eta,
                    lam[k],
                    eta[k],
                    y,
                    lam_n,
                )
                first = False
        if first:
            _copy_lower(base_lam[k], base_eta[k], lam[k], eta[k])
        if not _factor(lam[k], eta[k], inv_diag[k]):
            for lane in range(used):
                status[t0 + lane] = _FAILED
            return False
    for lane in range(used):
        t = t0 + lane
        status[t] = _activations(lane, x[t], log_priors, lam, eta, h_out[t], log_h)
    return True


@kernel
def _activations(lane, xt, log_priors, lam, eta, h, log_h):
    """The activations (3.43) ``h (K,)`` of the step in lane ``lane`` of the factors, at its
    input ``xt``, from the input marginal: ``Sigma_II = 1 / L_II^2``, ``mu_I = w_I / L_II``;
    as gmr, the whitened distance ``(x - mu_I) / sqrt(Sigma_II)``. Returns the status."""
    n_comp = h.shape[0]
    n_out = lam.shape[1] - 1
    nearest = np.inf
    for k in range(n_comp):
        l_in = lam[k, n_out, n_out, lane]
        dist = (xt - eta[k, n_out, lane] / l_in) * l_in
        quad = dist * dist
        nearest = min(nearest, quad)
        log_h[k] = log_priors[k] + np.log(l_in) - 0.5 * quad - 0.5 * LOG_2PI
    if not nearest <= FAR_FIELD:
        return _FAR
    top = -np.inf
    for k in range(n_comp):
        top = max(top, log_h[k])
    total = 0.0
    for k in range(n_comp):
        rel = log_h[k] - top
        h[k] = np.exp(rel) if rel > -500.0 else 0.0  # exp_normalised's cut-off
        total += h[k]
    for k in range(n_comp):
        h[k] /= total
    return _OK


@kernel
def _mixture(t, lane, h_out, means, grams, mean_out, cov_out, full, comp_means, comp_covs, dev):
    """GMR's moments at step ``t`` (3.44–3.46) from its components' conditional means
    ``means[k, :, lane]`` and covariances ``grams[k, :, :, lane]`` (lower triangle; the
    step's lane of its block, :func:`_block_conditionals`); with ``full`` every component's
    conditionals into ``comp_means[t]``, ``comp_covs[t]``. Returns the status (a non-finite
    result fails)."""
    n_out = mean_out.shape[1]
    h = h_out[t]
    mean = mean_out[t]
    cov = cov_out[t]
    for a in range(n_out):
        mean[a] = 0.0
        for c in range(a + 1):
            cov[a, c] = 0.0
    n_active = 0
    for k in range(h.shape[0]):
        mu, gram = means[k], grams[k]
        if full:
            for a in range(n_out):
                comp_means[t, k, a] = mu[a, lane]
                for c in range(a + 1):
                    comp_covs[t, k, a, c] = gram[a, c, lane]
                    comp_covs[t, k, c, a] = gram[a, c, lane]
        hk = h[k]
        if hk == 0.0:
            continue
        n_active += 1
        for a in range(n_out):
            mean[a] += hk * mu[a, lane]
            for c in range(a + 1):
                cov[a, c] += hk * gram[a, c, lane]
    # (3.46): the spread, only where more than one component has weight (else it is 0).
    if n_active > 1:
        for k in range(h.shape[0]):
            hk = h[k]
            if hk == 0.0:
                continue
            for a in range(n_out):
                dev[a] = means[k, a, lane] - mean[a]
            for a in range(n_out):
                da = dev[a]
                for c in range(a + 1):
                    cov[a, c] += hk * da * dev[c]
    # A finite sum means finite entries (NaN and infinity propagate); only a non-finite sum
    # (perhaps an overflow of finite entries) needs the entries tested.
    total = 0.0
    for a in range(n_out):
        total += mean[a]
        for c in range(a + 1):
            total += cov[a, c]
    if not np.isfinite(total):
        for a in range(n_out):
            if not np.isfinite(mean[a]):
                return _FAILED
            for c in range(a + 1):
                if not np.isfinite(cov[a, c]):
                    return _FAILED
    for a in range(n_out):
        for c in range(a):
            cov[c, a] = cov[a, c]
    return _OK


@kernel
def _chunk(chunk, x, inputs, outputs, full, work):
    """Blocks ``BLOCKS chunk`` to ``BLOCKS (chunk + 1)`` of :data:`LANES` steps (or to the
    end): the products and activations (:func:`_product`), the conditionals
    (:func:`_block_conditionals`), then each step's mixture (:func:`_mixture`).
    ``inputs``: :func:`_inputs`; ``outputs``: ``mean_out``, ``cov_out``, ``h_out``,
    ``status``, ``comp_means``, ``comp_covs`` of :func:`regress_scalar`."""
    mean_out, cov_out, h_out, status, comp_means, comp_covs = outputs
    lam, eta, inv_diag = work[0], work[1], work[2]
    v, means, grams, dev = work[7:]
    n_blocks = -(-x.shape[0] // LANES)
    for blk in range(chunk * BLOCKS, min(chunk * BLOCKS + BLOCKS, n_blocks)):
        if not _product(blk, x, inputs, h_out, status, work):
            continue
        t0 = blk * LANES
        _block_conditionals(t0, x, lam, eta, inv_diag, h_out, status, full, v, means, grams)
        for lane in range(min(LANES, x.shape[0] - t0)):
            t = t0 + lane
            if status[t] == _OK:
                status[t] = _mixture(t, lane, h_out, means, grams, mean_out, cov_out, full, comp_means, comp_covs, dev)


@kernel
def _constant_frames(prec, prec_mean, local_dims, ptr, local, row_end, values, constant, b, reg):
    """The ridge and the frames that do not move, entered once from the first block: the
    information form's start ``(Lambda (K, D, D, LANES), eta (K, D, LANES))`` of every
    block (the same in every lane)."""
    n_frames, n_comp, d_max = prec.shape[0], prec.shape[1], prec.shape[2]
    dim = b.shape[2]
    base_lam = np.zeros((n_comp, dim, dim, LANES))
    base_eta = np.zeros((n_comp, dim, LANES))
    for k in range(n_comp):
        for p in range(dim):
            for lane in range(LANES):
                base_lam[k, p, p, lane] = reg
    shift = np.empty((d_max, LANES))
    y = np.empty((d_max, LANES))
    lam_n = np.empty((dim, d_max, LANES))
    for j in range(n_frames):
        if constant[j]:
            _shift(j, local_dims[j], ptr, local, values[0], b[0], shift)
            for k in range(n_comp):
                _add_frame(
                    j,
                    local_dims[j],
                    prec[j, k],
                    prec_mean[j, k],
                    ptr,
                    local,
                    row_end,
                    values[0],
                    shift,
                    base_lam[k],
                    base_eta[k],
                    base_lam[k],
                    base_eta[k],
                    y,
                    lam_n,
                )
    return base_lam, base_eta


@kernel
def _inputs(log_priors, prec, prec_mean, local_dims, ptr, local, row_end, values, b, constant, reg):
    """What every block of a call reads, as one tuple: :func:`regress_scalar`'s inputs, the
    moving frames (``~constant``) and the fixed frames' share (:func:`_constant_frames`)."""
    base_lam, base_eta = _constant_frames(prec, prec_mean, local_dims, ptr, local, row_end, values, constant, b, reg)
    return (log_priors, prec, prec_mean, local_dims, ptr, local, row_end, values, b, ~constant, base_lam, base_eta)


@kernel
def regress_scalar(
    x: np.ndarray,
    log_priors: np.ndarray,
    prec: np.ndarray,
    prec_mean: np.ndarray,
    local_dims: np.ndarray,
    ptr: np.ndarray,
    local: np.ndarray,
    row_end: np.ndarray,
    values: np.ndarray,
    b: np.ndarray,
    constant: np.ndarray,
    reg: float,
    mean_out: np.ndarray,
    cov_out: np.ndarray,
    h_out: np.ndarray,
    status: np.ndarray,
    full: bool,
    comp_means: np.ndarray,
    comp_covs: np.ndarray,
) -> None:
    """Product (3.56) over P per-step frames and GMR (3.41–3.46) at a scalar input, per step.

    Args:
        x: ``(T,)`` inputs, one per step.
        log_priors: ``(K,)``.
        prec: ``(P, K, d, d)`` local precisions ``Sigma_k^(j)-1``, local dimensions in
            the order of :func:`frame_pattern` and zero-padded to the largest ``d``;
            prec_mean: ``(P, K, d)``, ``Sigma^-1 mu``.
        local_dims: ``(P,)``.
        ptr, local, row_end, constant: :func:`frame_pattern`; values: its ``values`` in
            blocks of steps, ``(B, E, LANES)`` (:func:`_blocked`).
        b: ``(B, P, D, LANES)`` the frames' ``b`` in blocks of steps, global dimensions
            permuted as for the pattern (outputs first, the input last).
        reg: ridge added to the summed precision.
        mean_out: ``(T, O)``; cov_out: ``(T, O, O)``; h_out: ``(T, K)`` activations;
        status: ``(T,)`` written: 0 done, 1 far field, 2 factorisation or result failed.
        full: also write every component's conditional mean and covariance into
            comp_means ``(T, K, O)`` and comp_covs ``(T, K, O, O)`` (else they may be
            ``(1, 1, 1)`` and ``(1, 1, 1, 1)`` placeholders).
    """
    inputs = _inputs(log_priors, prec, prec_mean, local_dims, ptr, local, row_end, values, b, constant, reg)
    outputs = (mean_out, cov_out, h_out, status, comp_means, comp_covs)
    work = _workspace(prec.shape[1], b.shape[2], prec.shape[2], prec.shape[0])
    for chunk in range(-(-x.shape[0] // (BLOCKS * LANES))):
        _chunk(chunk, x, inputs, outputs, full, work)


@kernel(parallel=True)
def regress_scalar_parallel(
    x: np.ndarray,
    log_priors: np.ndarray,
    prec: np.ndarray,
    prec_mean: np.ndarray,
    local_dims: np.ndarray,
    ptr: np.ndarray,
    local: np.ndarray,
    row_end: np.ndarray,
    values: np.ndarray,
    b: np.ndarray,
    constant: np.ndarray,
    reg: float,
    mean_out: np.ndarray,
    cov_out: np.ndarray,
    h_out: np.ndarray,
    status: np.ndarray,
    full: bool,
    comp_means: np.ndarray,
    comp_covs: np.ndarray,
) -> None:
    """:func:`regress_scalar` with the steps shared among numba's threads (``prange``)."""
    inputs = _inputs(log_priors, prec, prec_mean, local_dims, ptr, local, row_end, values, b, constant, reg)
    outputs = (mean_out, cov_out, h_out, status, comp_means, comp_covs)
    for chunk in numba.prange(-(-x.shape[0] // (BLOCKS * LANES))):
        work = _workspace(prec.shape[1], b.shape[2], prec.shape[2], prec.shape[0])
        _chunk(chunk, x, inputs, outputs, full, work)


class LocalPrecisions:
    """What the kernel needs of a TP-GMM, computed once per model: the local precisions
    ``U U^T`` (from the cached precision Cholesky factors ``U``) and ``Sigma^-1 mu``,
    zero-padded to the largest local dimension.

    Args:
        priors: ``(K,)``; means: P arrays ``(K, d_j)``; prec_chol: P arrays ``(K, d_j, d_j)``.
    """

    def __init__(self, priors: np.ndarray, means: Sequence[np.ndarray], prec_chol: Sequence[np.ndarray]):
        n_comp = priors.shape[0]
        d_max = max(m.shape[1] for m in means)
        self.local_dims = np.array([m.shape[1] for m in means], dtype=np.int64)
        self.prec = np.zeros((len(means), n_comp, d_max, d_max))
        self.prec_mean = np.zeros((len(means), n_comp, d_max))
        for j, (m, u) in enumerate(zip(means, prec_chol)):
            d = m.shape[1]
            p = u @ np.swapaxes(u, -1, -2)
            p = 0.5 * (p + np.swapaxes(p, -1, -2))
            self.prec[j, :, :d, :d] = p
            self.prec_mean[j, :, :d] = np.einsum("kij,kj->ki", p, m)
        with np.errstate(divide="ignore"):
            self.log_priors = np.log(priors)
        self._permuted: dict[tuple[bytes, ...], tuple[np.ndarray, np.ndarray]] = {}

    def permuted(self, perms: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """``prec (P, K, d, d)`` and ``prec_mean (P, K, d)`` in each frame's local order
        ``perms[j]`` (the kernel's layout)."""
        key = tuple(np.asarray(p, dtype=np.int64).tobytes() for p in perms)
        if key not in self._permuted:  # frames of the same kinds give the same orders: once
            if len(self._permuted) >= 8:
                self._permuted.clear()
            self._permuted[key] = self._permute(perms)
        return self._permuted[key]

    def _permute(self, perms: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`permuted`, computed (the kernel only reads the arrays it returns)."""
        prec = np.zeros_like(self.prec)
        prec_mean = np.zeros_like(self.prec_mean)
        for j, perm in enumerate(perms):
            d = perm.size
            prec[j, :, :d, :d] = self.prec[j][:, perm[:, None], perm]
            prec_mean[j, :, :d] = self.prec_mean[j][:, perm]
        return prec, prec_mean


@contextlib.contextmanager
def _slp_vectorized():
    """LLVM's SLP vectoriser on while the kernel is called, hence while it is compiled (at
    its first call, or when its cache is stale). numba leaves it off by default
    (``NUMBA_SLP_VECTORIZE=0``); the written-out lanes of :func:`_add_frame` and
    :func:`_factor` need it to become vector instructions (about 2x faster). It packs
    independent operations only (no fastmath, no reassociation): the numbers are the same.
    numba documents setting ``numba.core.config`` values directly; the previous value is
    restored."""
    previous = numba.core.config.SLP_VECTORIZE
    numba.core.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.core.config.SLP_VECTORIZE = previous


def regress_moving(
    data: LocalPrecisions,
    frames: Sequence[object],
    x: np.ndarray,
    in_dim: int,
    reg: float,
    full: bool = False,
    threads: int | None = None,
) -> tuple[np.ndarray, ...] | None:
    """Product + GMR over per-step frames at scalar inputs, or ``None`` if some step needs
    the numpy path (far field, failed factorisation, non-finite result).

    Args:
        data: the model's :class:`LocalPrecisions`.
        frames: P per-step task parameters of full column rank, ``T`` steps, ``D`` rows.
        x: ``(T,)`` inputs (global dimension ``in_dim``).
        reg: ridge on the summed precision (> 0).
        full: also return every component's conditional means ``(T, K, O)`` and
            covariances ``(T, K, O, O)``.
        threads: 1 for the serial kernel, more to share the chunks of steps among that many
            numba threads (default :data:`THREADS`; None: :func:`~tpgmm_wbc.compiled.free_cores`).

    Returns:
        ``(mean (T, O), covariance (T, O, O), activations (T, K))`` and with ``full`` the
        component means and covariances; outputs in increasing order of global dimension.
    """
    dim = frames[0].global_dim
    order = np.r_[np.delete(np.arange(dim), in_dim), in_dim]
    ptr, local, values, row_end, perms, constant = frame_pattern(frames, order)
    prec, prec_mean = data.permuted(perms)
    values = _blocked(values)
    b = np.empty((values.shape[0], len(frames), dim, LANES))
    for j, f in enumerate(frames):
        _block_columns(f.b, order, b, j)
    steps, n_comp, n_out = x.shape[0], data.log_priors.shape[0], dim - 1
    mean = np.empty((steps, n_out))
    cov = np.empty((steps, n_out, n_out))
    h = np.empty((steps, n_comp))
    status = np.empty(steps, dtype=np.int64)
    if full:
        comp_means, comp_covs = np.empty((steps, n_comp, n_out)), np.empty((steps, n_comp, n_out, n_out))
    else:
        comp_means, comp_covs = np.empty((1, 1, 1)), np.empty((1, 1, 1, 1))
    args = (
        np.ascontiguousarray(x, dtype=float),
        data.log_priors,
        prec,
        prec_mean,
        data.local_dims,
        ptr,
        local,
        row_end,
        values,
        b,
        constant,
        float(reg),
        mean,
        cov,
        h,
        status,
        bool(full),
        comp_means,
        comp_covs,
    )
    threads = THREADS if threads is None else threads
    if threads is None:  # free cores, for calls of more than one chunk per thread
        threads = free_cores() if steps >= 2 * BLOCKS * LANES else 1
    run = regress_scalar if threads <= 1 else regress_scalar_parallel
    # Only a call that may compile (or load from the cache) needs the setting.
    with _slp_vectorized() if not run.signatures else contextlib.nullcontext():
        if threads <= 1:
            run(*args)
        else:
            previous = numba.get_num_threads()
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
            try:
                run(*args)
            finally:
                numba.set_num_threads(previous)
    if status.any():
        return None
    return (mean, cov, h, comp_means, comp_covs) if full else (mean, cov, h)

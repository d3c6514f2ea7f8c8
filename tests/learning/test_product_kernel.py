"""The compiled product + GMR over moving frames (product_kernel.py) against the numpy path
(TPGMM.regress_reference): pose frames, dense Jacobian frames, inputs other than time,
component counts that do not fill the kernel's lanes, and the cases the kernel hands back."""

import numpy as np
import pytest

from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.learning import product_kernel
from tpgmm_wbc.learning.jacobian_frames import damped_pinv, stacked_frames, stacked_positions
from tpgmm_wbc.learning.pose_frames import pose_task_parameters
from tpgmm_wbc.learning.task_parameters import TaskParameters
from tpgmm_wbc.learning.tpgmm import TPGMM, local_data

STEPS = 300


def relative_error(reference, value):
    """Largest difference relative to the largest entry of the reference."""
    return float(np.abs(value - reference).max() / np.abs(reference).max())


def assert_equal_to_reference(model, frames, x, in_dims=(0,)):
    """Kernel (regress) against the numpy path: means 1e-12, activations 1e-12,
    covariances 5e-11 (relative to the largest entry), components on first access."""
    reference = model.regress_reference(frames, x, in_dims)
    fast = model.regress(frames, x, in_dims)
    assert fast.mean.shape == reference.mean.shape and fast.covariance.shape == reference.covariance.shape
    errors = [relative_error(reference.mean, fast.mean), relative_error(reference.activations, fast.activations)]
    errors.append(relative_error(reference.covariance, fast.covariance))
    assert errors[0] < 1e-12
    # The activations exponentiate -(x - mu_I)^2 / 2 Sigma_II: the two paths' rounding of
    # mu_I (~1e-16) comes out multiplied by (x - mu_I) / Sigma_II.
    assert errors[1] < 1e-11
    # The mixture's covariance sum_k h_k (Sigma_k + mu_k mu_k^T) - mu mu^T cancels: with one
    # BLAS thread (another summation order on the numpy side) both pose frames moving reach
    # 2.6e-11 on the same kernel numbers.
    assert errors[2] < 5e-11
    np.testing.assert_array_equal(fast.covariance, np.swapaxes(fast.covariance, -1, -2))
    assert relative_error(reference.component_means, fast.component_means) < 1e-12
    scale = np.abs(reference.component_covariances).max(axis=(-2, -1), keepdims=True)
    assert (np.abs(fast.component_covariances - reference.component_covariances) / scale).max() < 1e-11
    return reference, fast


def uses_kernel(model, frames, x, in_dims=(0,)):
    """Whether regress answered from the kernel (its result forms components lazily)."""
    return model.regress(frames, x, in_dims)._components is not None


def bimanual(rng, steps, phase):
    """Two hands' poses over time and their frames (other hand per step, object fixed)."""
    t = np.linspace(0.0, 8.0, steps)
    left = np.column_stack([0.4 + 0.1 * np.sin(t + phase), 0.2 + 0.05 * np.cos(2 * t), 0.9 + 0.02 * t])
    right = left + np.column_stack([0.0 * t, -0.4 + 0.05 * np.sin(t), -0.2 + 0.0 * t])
    e_l = Q.exp(np.column_stack([0.2 * np.sin(t), 0.1 * np.cos(t), 0.3 + 0.0 * t]))
    e_r = Q.exp(np.column_stack([0.1 * np.cos(t), 0.2 * np.sin(t + phase), -0.3 + 0.0 * t]))
    data = np.column_stack([t, left, e_l, right, e_r])
    other = pose_task_parameters(np.stack([right, left], 1), np.stack([e_r, e_l], 1))
    obj_q = np.tile(Q.exp(np.array([0.0, 0.0, rng.uniform(-0.3, 0.3)])), (steps, 2, 1))
    obj = pose_task_parameters(np.tile(rng.normal([0.5, 0, 0], 0.05), (steps, 2, 1)), obj_q)
    return t, data, [other, obj]


@pytest.fixture(scope="module")
def pose_model():
    """The bimanual TP-GMM of the benchmark (D = 15, P = 2, K = 10), smaller."""
    rng = np.random.default_rng(0)
    per_frame = [[], []]
    for _ in range(3):
        _, data, frames = bimanual(rng, STEPS, rng.uniform(0, 0.5))
        for j, x in enumerate(local_data(data, frames)):
            per_frame[j].append(x)
    return TPGMM.fit([np.concatenate(x) for x in per_frame], 10, reg=1e-5, n_iter=40)


def test_pose_frames_equal_the_reference(pose_model):
    """The benchmark's case: the other hand moves, the object frame is the same every step
    (entered once by the kernel)."""
    t, _, frames = bimanual(np.random.default_rng(5), STEPS, 0.2)
    assert uses_kernel(pose_model, frames, t[:, None])
    reference, _ = assert_equal_to_reference(pose_model, frames, t[:, None])
    assert (np.count_nonzero(reference.activations, axis=1) > 1).any()  # the spread (3.46) enters


def test_both_pose_frames_moving_equal_the_reference(pose_model):
    t, _, frames = bimanual(np.random.default_rng(6), STEPS, 0.4)
    turn = Q.exp(np.column_stack([0.1 * np.sin(t), 0.0 * t, 0.2 * np.cos(t)]))
    obj = pose_task_parameters(
        np.stack([np.column_stack([0.5 + 0.1 * t, 0.0 * t, 0.01 * t])] * 2, 1), np.stack([turn, turn], 1)
    )
    assert uses_kernel(pose_model, [frames[0], obj], t)
    assert_equal_to_reference(pose_model, [frames[0], obj], t)


def test_threads_give_the_same_numbers(pose_model):
    """Steps are independent: one or two threads compute each step identically."""
    t, _, frames = bimanual(np.random.default_rng(7), STEPS, 0.1)
    data = product_kernel.LocalPrecisions(pose_model.priors, pose_model.means, pose_model.prec_chol)
    one = product_kernel.regress_moving(data, frames, t, 0, 1e-9, threads=1, full=True)
    two = product_kernel.regress_moving(data, frames, t, 0, 1e-9, threads=2, full=True)
    for a, b in zip(one, two):
        np.testing.assert_array_equal(a, b)


def test_the_default_takes_the_free_cores(pose_model, monkeypatch):
    """THREADS = None: free_cores() threads for a call of more than one chunk per thread (the
    same numbers as one thread), one thread for a shorter call or when no core is free."""
    t, _, frames = bimanual(np.random.default_rng(7), STEPS, 0.1)
    data = product_kernel.LocalPrecisions(pose_model.priors, pose_model.means, pose_model.prec_chol)
    one = product_kernel.regress_moving(data, frames, t, 0, 1e-9, threads=1)
    calls = []
    monkeypatch.setattr(product_kernel, "THREADS", None)
    for free in (2, 1):
        monkeypatch.setattr(product_kernel, "free_cores", lambda free=free: calls.append(free) or free)
        for a, b in zip(one, product_kernel.regress_moving(data, frames, t, 0, 1e-9)):
            np.testing.assert_array_equal(a, b)
    assert calls == [2, 1] and product_kernel.regress_scalar_parallel.signatures
    short = 2 * product_kernel.BLOCKS * product_kernel.LANES - 1
    few = [TaskParameters(f.A[:short], f.b[:short], f.A_pinv[:short]) for f in frames]
    product_kernel.regress_moving(data, few, t[:short], 0, 1e-9)
    assert calls == [2, 1]  # not asked


def jacobian(q):
    """A smooth 3 x 7 position Jacobian-like matrix of a configuration."""
    return np.array([[np.cos((r + 1) * q[i] + i + r) * (1.0 + 0.1 * i) for i in range(7)] for r in range(3)])


def dense_frames(steps, rng):
    """Per step: a Jacobian position frame ``blkdiag(1, J^+ R_O)`` (D = 8, d = 4, dense, its
    A^+ from an SVD), and the joint-space frame ``I`` (d = 8) that does not move."""
    A, b = np.zeros((steps, 8, 4)), np.zeros((steps, 8))
    e_o = Q.normalize(np.array([1.0, 0.1, -0.2, 0.3]))
    for n in range(steps):
        q = 0.3 * np.sin(0.01 * n + np.arange(7))
        P = damped_pinv(jacobian(q), damping=0.0)
        A[n, 0, 0] = 1.0
        A[n, 1:, 1:], b[n, 1:] = stacked_positions(P, rng.normal(0.0, 0.01, (1, 3)), q, np.zeros(3), e_o)
    joints = TaskParameters(np.tile(np.eye(8), (steps, 1, 1)), np.zeros((steps, 8)))
    return [TaskParameters(A, b, name="jacobian"), joints]


def random_model(local_dims, n_components, rng, in_dim=0):
    """Components spread along local dimension ``in_dim`` over [0, 1] (as over time)."""
    priors = rng.uniform(0.5, 1.0, n_components)
    means, covs = [], []
    for d in local_dims:
        m = rng.normal(0.0, 0.3, (n_components, d))
        m[:, in_dim] = np.linspace(0.0, 1.0, n_components)
        means.append(m)
        root = rng.normal(0.0, 0.15, (n_components, d, d))
        covs.append(root @ np.swapaxes(root, -1, -2) + 0.05 * np.eye(d))  # condition number ~10
    return TPGMM(priors / priors.sum(), means, covs)


@pytest.mark.parametrize("n_components", [1, 3, 5, 13])
def test_dense_jacobian_frames_equal_the_reference(n_components):
    """Dense A^+ (no zero to skip), frames of different local dimensions, and component
    counts that leave the kernel's 12 lanes partly empty or need two groups of them (13)."""
    rng = np.random.default_rng(n_components)
    frames = dense_frames(120, rng)
    assert all(f.full_column_rank and not f.pinv_given for f in frames[:1])
    model = random_model([4, 8], n_components, rng)
    t = np.linspace(-0.1, 1.1, 120)
    assert uses_kernel(model, frames, t[:, None])
    assert_equal_to_reference(model, frames, t[:, None])


def input_case(in_dim):
    """Dense, well-conditioned per-step frames (a random orthogonal matrix, scaled; an
    ill-conditioned one makes both paths only as accurate as their difference would show)
    that leave dimension ``in_dim`` as it is, a fixed identity frame, inputs over the
    components' range."""
    rng = np.random.default_rng(in_dim)
    steps = 50
    rest = np.delete(np.arange(8), in_dim)
    A = np.zeros((steps, 8, 8))
    A[:, rest[:, None], rest] = np.linalg.qr(rng.normal(size=(steps, 7, 7)))[0] * rng.uniform(0.5, 2.0, (steps, 1, 7))
    A[:, in_dim, in_dim] = 1.0
    b = rng.normal(0.0, 0.1, (steps, 8))  # frames that roughly agree
    b[:, in_dim] = 0.0
    joints = TaskParameters(np.tile(np.eye(8), (steps, 1, 1)), np.zeros((steps, 8)))
    return random_model([8, 8], 3, rng, in_dim), [TaskParameters(A, b), joints], rng.uniform(0.0, 1.0, steps)


@pytest.mark.parametrize("in_dim", [0, 3, 7])
def test_an_input_other_than_the_first_dimension(in_dim):
    """The kernel orders the input last; the outputs come back in the reference's order."""
    model, frames, x = input_case(in_dim)
    assert uses_kernel(model, frames, x, (in_dim,))
    assert_equal_to_reference(model, frames, x[:, None], (in_dim,))


def test_rank_deficient_frames_and_vector_inputs_take_the_numpy_path():
    """A Jacobian pose frame (A (8, 8) of rank 7: the quaternion's 4 columns reach 3
    directions) and inputs of two dimensions are not the kernel's: same answer as the
    numpy path, bit for bit."""
    rng = np.random.default_rng(1)
    steps = 20
    A, b = np.zeros((steps, 8, 8)), np.zeros((steps, 8))
    for n in range(steps):
        q = 0.3 * np.sin(0.1 * n + np.arange(7))
        J = np.vstack([jacobian(q), jacobian(q + 1.0)])
        A[n, 0, 0] = 1.0
        A[n, 1:, 1:], b[n, 1:] = stacked_frames(
            damped_pinv(J),
            np.zeros((1, 3)),
            Q.normalize(np.array([[1.0, 0.1, 0.0, 0.0]])),
            q,
            np.zeros(3),
            np.array([1.0, 0.0, 0.0, 0.0]),
            2.0,
        )
    deficient = TaskParameters(A, b)
    assert not deficient.full_column_rank
    model = random_model([8, 8], 3, rng)
    joints = TaskParameters(np.tile(np.eye(8), (steps, 1, 1)), np.zeros((steps, 8)))
    t = np.linspace(0.0, 1.0, steps)
    for frames, x, in_dims in (([deficient, joints], t, (0,)), ([joints, joints], np.column_stack([t, t]), (0, 1))):
        assert not uses_kernel(model, frames, x, in_dims)
        want, got = model.regress_reference(frames, x, in_dims), model.regress(frames, x, in_dims)
        np.testing.assert_array_equal(got.mean, want.mean)
        np.testing.assert_array_equal(got.covariance, want.covariance)


def test_far_inputs_are_handed_back_to_the_numpy_path(pose_model):
    """An input far from every component (the far-field activations of gmr): the kernel
    flags the call and the numpy path answers it, bit for bit."""
    t, _, frames = bimanual(np.random.default_rng(8), STEPS, 0.3)
    x = t.copy()
    x[7] = 1e8
    data = product_kernel.LocalPrecisions(pose_model.priors, pose_model.means, pose_model.prec_chol)
    assert product_kernel.regress_moving(data, frames, x, 0, 1e-9) is None
    want, got = pose_model.regress_reference(frames, x), pose_model.regress(frames, x)
    np.testing.assert_array_equal(got.mean, want.mean)
    np.testing.assert_array_equal(got.covariance, want.covariance)


def test_pattern_keeps_every_non_zero_of_a_pose_frame():
    """A pose frame's A^+ = blkdiag(1, R, H+(q), ...): 1 + 2 (9 + 16) non-zeros per step at
    most, all of them kept, in the rows of the permuted global order."""
    t, _, frames = bimanual(np.random.default_rng(9), 40, 0.0)
    order = np.r_[np.arange(1, 15), 0]
    ptr, local, values, row_end, perms, constant = product_kernel.frame_pattern(frames, order)
    assert ptr[0, -1] - ptr[0, 0] == 51 and constant.tolist() == [False, True]
    rebuilt = np.zeros((40, 15, 15))  # A^+T, rows permuted, columns in the original local order
    for p in range(15):
        for e in range(ptr[0, p], ptr[0, p + 1]):
            rebuilt[:, p, perms[0][local[e]]] = values[:, e]
    np.testing.assert_array_equal(rebuilt, np.swapaxes(frames[0].A_pinv, -1, -2)[:, order])
    assert (np.diff(row_end[0]) >= 0).all() and row_end[0, -1] == 15


def test_pattern_and_constancy_of_extreme_entries():
    """frame_pattern's one-pass scan: an entry non-zero at one step only (even the smallest
    subnormal) is in the pattern; a frame is constant only if every step equals the first
    (one ulp at one step makes it per-step), and a constant frame's values are repeated for
    every step."""
    steps, order = 5, np.array([1, 2, 0])
    a_pinv = np.zeros((steps, 2, 3))
    a_pinv[:, 0, 0] = 2.0
    a_pinv[3, 1, 2] = 5e-324
    frames = [TaskParameters(np.swapaxes(a_pinv, -1, -2), np.zeros((steps, 3)), a_pinv)]
    fixed = np.tile(np.array([[0.0, 3.0, 0.0], [0.0, 0.0, -1.0]]), (steps, 1, 1))
    frames.append(TaskParameters(np.swapaxes(fixed, -1, -2), np.ones((steps, 3)), fixed))
    ptr, local, values, _, _, constant = product_kernel.frame_pattern(frames, order)
    assert ptr[0, -1] - ptr[0, 0] == 2 and ptr[1, -1] - ptr[1, 0] == 2
    assert constant.tolist() == [False, True]
    np.testing.assert_array_equal(values[:, ptr[1, 0] : ptr[1, -1]], np.tile([3.0, -1.0], (steps, 1)))
    spoilt = fixed.copy()
    spoilt[2, 1, 2] = np.nextafter(-1.0, 0.0)  # one step differs by one ulp
    frame = TaskParameters(np.swapaxes(spoilt, -1, -2), np.ones((steps, 3)), spoilt)
    ptr, _, values, _, _, constant = product_kernel.frame_pattern([frame], order)
    assert ptr[0, -1] == 2 and not constant[0] and values[2, 1] == spoilt[2, 1, 2]


def test_pattern_is_the_same_for_any_layout_of_a_pinv():
    """frame_pattern scans a transposed view of A^+ as its contiguous transpose: the same
    pattern, values and constancy as from a C-contiguous copy (a pose frame, 40 steps)."""
    _, _, frames = bimanual(np.random.default_rng(3), 40, 0.0)
    order = np.r_[np.arange(1, 15), 0]
    results = []
    for layout in (np.ascontiguousarray, lambda a: np.swapaxes(np.ascontiguousarray(np.swapaxes(a, 1, 2)), 1, 2)):
        stored = [TaskParameters(f.A, f.b, layout(f.A_pinv)) for f in frames]
        assert stored[0].A_pinv.flags.c_contiguous == (layout is np.ascontiguousarray)
        results.append(product_kernel.frame_pattern(stored, order))
    for a, b in zip(*results):
        for x, y in zip(a, b) if isinstance(a, list) else [(a, b)]:
            np.testing.assert_array_equal(x, y)

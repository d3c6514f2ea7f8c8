"""A frame's Cartesian spring–damper, executed as a joint torque ``J^T W``.

The wrench on the frame, from its measured pose and velocity (world axes):

    f = K (x_hat - x) - D x_dot                        (4.6, as a force)
    m = K_o 2 log(e_hat * conj(e)) - D_o omega          (4.8, as a torque)

are the thesis's spring–dampers acting on the robot itself, as on its torque-controlled arms:
a push ``F`` on the frame is resisted by ``K`` and, at rest, displaces it by ``K^-1 F``
(``docs/method.md`` §4). The same formulas give the unit-mass accelerations of
:func:`tpgmm_wbc.learning.attractor.position_acceleration` and
:func:`~tpgmm_wbc.learning.attractor.orientation_acceleration` (tested equal).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..checks import as_array
from ..errors import InputError
from ..geometry import quaternion as quat
from ..geometry import quaternion_kernels as qk


def _site_id(model: mujoco.MjModel, site: str) -> int:
    """The id of ``site`` in ``model``, or an :class:`InputError` listing the sites."""
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if site_id < 0:
        names = [model.site(i).name for i in range(model.nsite)]
        raise InputError("site", f"a site of the model ({', '.join(names)})", repr(site))
    return site_id


def apparent_inertia(model: mujoco.MjModel, data: mujoco.MjData, site: str, dofs: np.ndarray) -> np.ndarray:
    """The frame's operational-space inertia ``Lambda = (J M^-1 J^T)^-1`` (6, 6) at the
    state of ``data`` (after ``mj_forward``), over the velocity coordinates ``dofs`` that move
    it (the others held): what a Cartesian spring pushes against. Units kg (translation),
    kg m^2 (rotation), world axes.

    The thesis's gains (``docs/sweeping.md``) are those of a unit-mass spring–damper; on an
    arm of apparent mass ``m`` the same stiffness ``K`` and damping ``D`` give the damping
    ratio ``D / (2 sqrt(K m))``.
    """
    site_id = _site_id(model, site)
    jacobian = np.zeros((6, model.nv))
    mujoco.mj_jacSite(model, data, jacobian[:3], jacobian[3:], site_id)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    dofs = np.asarray(dofs, dtype=int)
    J = jacobian[:, dofs]
    return np.linalg.inv(J @ np.linalg.solve(full[np.ix_(dofs, dofs)], J.T))


def _gain(value: object, name: str) -> np.ndarray:
    """A gain as a symmetric positive semi-definite (3, 3) matrix (a scalar means ``value I``)."""
    gain = np.asarray(value, dtype=float)
    if gain.ndim == 0:
        gain = float(gain) * np.eye(3)
    gain = as_array(gain, name, (3, 3))
    if not np.allclose(gain, gain.T) or np.linalg.eigvalsh(gain).min() < -1e-12:
        raise InputError(name, "a symmetric positive semi-definite 3x3 matrix or a scalar >= 0", repr(gain.tolist()))
    return gain


class CartesianImpedance:
    """The spring–damper of one frame (a MuJoCo site) toward a target pose.

    Args:
        site: the site's name in the simulated model (a robot frame: ``"left_tool"``).
        stiffness: K, N/m ((3, 3) or a scalar); damping: D, N s/m.
        rotational_stiffness: K_o, N m/rad; rotational_damping: D_o, N m s/rad.

    Attributes:
        position: (3,) target, m, world frame; orientation: (4,) target unit quaternion
            (w, x, y, z), world frame. Both start as None: :meth:`set_target` before use.
    """

    def __init__(
        self,
        site: str,
        stiffness: object,
        damping: object,
        rotational_stiffness: object,
        rotational_damping: object,
    ):
        self.site = str(site)
        self.stiffness = _gain(stiffness, "stiffness")
        self.damping = _gain(damping, "damping")
        self.rotational_stiffness = _gain(rotational_stiffness, "rotational_stiffness")
        self.rotational_damping = _gain(rotational_damping, "rotational_damping")
        self.position: np.ndarray | None = None
        self.orientation: np.ndarray | None = None
        self._site_id: int | None = None
        self._model: mujoco.MjModel | None = None
        self._jacobian = np.zeros((6, 0))

    def set_target(self, position: object, orientation: object) -> None:
        """Target pose, world frame: ``position`` (3,) m, ``orientation`` (4,) unit quaternion."""
        self.position = as_array(position, "position", (3,)).copy()
        self.orientation = quat.check_unit(orientation, "orientation").copy()

    def _resolve(self, model: mujoco.MjModel) -> int:
        if self._model is not model:
            self._model, self._site_id, self._jacobian = model, _site_id(model, self.site), np.zeros((6, model.nv))
        return self._site_id

    def jacobian(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """(6, nv) ``[J_p; J_r]`` of the site, world axes, at the state of ``data``."""
        site = self._resolve(model)
        mujoco.mj_jacSite(model, data, self._jacobian[:3], self._jacobian[3:], site)
        return self._jacobian

    def wrench(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """(6,) ``[f; m]``, N and N m, world axes, from the measured state (module docstring)."""
        return self.evaluate(model, data)[1]

    def evaluate(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`jacobian` and :meth:`wrench` together, the Jacobian computed once (the
        joint controller calls this every physics step)."""
        if self.position is None or self.orientation is None:
            raise InputError(f"impedance of {self.site}", "a target (set_target) before it acts", "none")
        site = self._resolve(model)
        jacobian = self.jacobian(model, data)
        twist = jacobian @ data.qvel
        e = np.empty(4)
        mujoco.mju_mat2Quat(e, data.site_xmat[site])
        error = qk.mul(self.orientation, qk.conj(e))
        if error[0] < 0.0:  # the shortest rotation, whatever the targets' sign
            error = -error
        force = self.stiffness @ (self.position - data.site_xpos[site]) - self.damping @ twist[:3]
        torque = self.rotational_stiffness @ (2.0 * qk.log(error)) - self.rotational_damping @ twist[3:]
        return jacobian, np.concatenate([force, torque])

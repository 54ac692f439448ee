"""An MJCF model of a platform for MuJoCo, and its state set from a platform pose and twist.

The mechanism is modelled as MuJoCo's kinematic tree plus closed-chain constraints: the
platform on a free joint; each leg a cylinder on a ball joint at its base joint and a rod on a
slide joint (the drive) inside it; the rod's top joined to the platform joint by a ``connect``
equality (a spherical joint). The ball joint at the base matches the core's leg model: legs
that do not spin about their own axis (exact for axisymmetric legs, see
``stewart_core::dynamics``).

Only positions come from the core (leg directions and lengths, i.e. geometry); velocities and
accelerations of the 30 tree coordinates are solved from MuJoCo's own constraint Jacobians, and
forces from MuJoCo's mass matrix and bias forces, so a check against the core is independent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stewart._core import Platform

try:  # MuJoCo is a test dependency only.
    import mujoco  # type: ignore[import-untyped]
except ImportError as exc:  # pragma: no cover - exercised only without the test extra
    raise ImportError("stewart.validation needs MuJoCo: pip install 'stewart[test]'") from exc

Array = NDArray[np.float64]


def _vec(v: Any) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(v))


def _z_to(n: Array) -> Array:
    q = np.zeros(4)
    mujoco.mju_quatZ2Vec(q, np.asarray(n, dtype=float))
    return q


def build_mjcf(
    platform: Platform,
    timestep: float = 1e-4,
    integrator: str = "RK4",
    armature: float = 0.0,
    constraint_solref: tuple[float, float] | None = None,
    constraint_solimp: tuple[float, float, float, float, float] | None = None,
) -> str:
    """Return the MJCF text of a platform, assembled at its home pose.

    Parameters
    ----------
    platform : Platform
        The platform model.
    timestep : float
        Simulation step, s.
    integrator : str
        MuJoCo integrator name (``"RK4"``, ``"Euler"``, ``"implicitfast"``).
    armature : float
        Inertia added to each drive (slide) joint, kg: the drives' reflected inertia.
    constraint_solref, constraint_solimp : tuple, optional
        ``solref`` and ``solimp`` of the six spherical-joint constraints (MuJoCo's defaults when
        None). Stiff values make MuJoCo's soft constraints nearly hard, for simulation.

    Returns
    -------
    str
        MJCF text. Bodies ``platform``, ``cylinder{i}``, ``rod{i}`` (i = 1..6); joints
        ``platform`` (free), ``base{i}`` (ball), ``drive{i}`` (slide, + extends the leg);
        sites ``top{i}`` and ``joint{i}``; motors ``drive{i}`` in N.
    """
    p = platform.parameters()
    home_pos, home_rot = platform.home_position, platform.home_rotation
    ik = platform.inverse_kinematics(home_pos, home_rot)
    home_quat = np.zeros(4)
    mujoco.mju_mat2Quat(home_quat, home_rot.ravel())
    plat = p["platform"]
    rod, cyl = p["legs"]["rod"], p["legs"]["cylinder"]
    a_pts = platform.platform_joints
    b_pts = platform.base_joints
    lines = [
        '<mujoco model="stewart">',
        f'  <option timestep="{timestep}" integrator="{integrator}"'
        f' gravity="{_vec(p["gravity"])}">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <worldbody>",
        f'    <body name="platform" pos="{_vec(home_pos)}" quat="{_vec(home_quat)}">',
        '      <freejoint name="platform"/>',
        f'      <inertial pos="{_vec(plat["com"])}" mass="{plat["mass"]}" '
        f'diaginertia="{_vec(plat["inertia"])}"/>',
    ]
    lines += [f'      <site name="joint{i + 1}" pos="{_vec(a_pts[i])}"/>' for i in range(6)]
    lines.append("    </body>")
    for i in range(6):
        n = ik["unit_vectors"][i]
        length = ik["lengths"][i]
        lines += [
            f'    <body name="cylinder{i + 1}" pos="{_vec(b_pts[i])}" quat="{_vec(_z_to(n))}">',
            f'      <joint name="base{i + 1}" type="ball"/>',
            f'      <inertial pos="0 0 {cyl["com_from_joint"]}" mass="{cyl["mass"]}" '
            f'diaginertia="{_vec(cyl["inertia"])}"/>',
            f'      <body name="rod{i + 1}" pos="0 0 {length:.17g}">',
            f'        <joint name="drive{i + 1}" type="slide" axis="0 0 1" '
            f'armature="{float(armature):.17g}"/>',
            f'        <inertial pos="0 0 {-rod["com_from_joint"]}" mass="{rod["mass"]}" '
            f'diaginertia="{_vec(rod["inertia"])}"/>',
            f'        <site name="top{i + 1}" pos="0 0 0"/>',
            "      </body>",
            "    </body>",
        ]
    lines.append("  </worldbody>")
    lines.append("  <equality>")
    soft = ""
    if constraint_solref is not None:
        soft += f' solref="{_vec(constraint_solref)}"'
    if constraint_solimp is not None:
        soft += f' solimp="{_vec(constraint_solimp)}"'
    lines += [f'    <connect site1="top{i + 1}" site2="joint{i + 1}"{soft}/>' for i in range(6)]
    lines.append("  </equality>")
    lines.append("  <actuator>")
    lines += [f'    <motor name="drive{i + 1}" joint="drive{i + 1}"/>' for i in range(6)]
    lines.append("  </actuator>")
    lines.append("</mujoco>")
    return "\n".join(lines)


@dataclass
class MujocoPlatform:
    """A MuJoCo model of a platform with helpers to set and read its closed-chain state."""

    platform: Platform
    model: Any
    data: Any

    @classmethod
    def build(cls, platform: Platform, **kwargs: Any) -> MujocoPlatform:
        """Compile the MJCF of :func:`build_mjcf` (keyword arguments are passed on)."""
        model = mujoco.MjModel.from_xml_string(build_mjcf(platform, **kwargs))
        return cls(platform, model, mujoco.MjData(model))

    def _ids(self, kind: Any, names: list[str]) -> list[int]:
        return [mujoco.mj_name2id(self.model, kind, n) for n in names]

    @property
    def drive_dofs(self) -> list[int]:
        """DOF indices of the six slide (drive) joints."""
        j = self._ids(mujoco.mjtObj.mjOBJ_JOINT, [f"drive{i + 1}" for i in range(6)])
        return [int(self.model.jnt_dofadr[k]) for k in j]

    @property
    def spin_dofs(self) -> list[int]:
        """DOF index of each ball joint's rotation about the leg axis (local z)."""
        j = self._ids(mujoco.mjtObj.mjOBJ_JOINT, [f"base{i + 1}" for i in range(6)])
        return [int(self.model.jnt_dofadr[k]) + 2 for k in j]

    def constraint_jacobian(self) -> Array:
        """Jacobian (18, nv) of the six spherical joints: top site minus platform site."""
        nv = self.model.nv
        out = np.zeros((18, nv))
        for i in range(6):
            jt = np.zeros((3, nv))
            jp = np.zeros((3, nv))
            mujoco.mj_jacSite(self.model, self.data, jt, None, self._site(f"top{i + 1}"))
            mujoco.mj_jacSite(self.model, self.data, jp, None, self._site(f"joint{i + 1}"))
            out[3 * i : 3 * i + 3] = jt - jp
        return out

    def _site(self, name: str) -> int:
        return int(mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name))

    def set_positions(self, position: Array, rotation: Array) -> float:
        """Set ``qpos`` for a platform pose; returns the largest constraint violation, m."""
        m, d = self.model, self.data
        ik = self.platform.inverse_kinematics(position, rotation)
        qpos = np.zeros(m.nq)
        qpos[0:3] = position
        mujoco.mju_mat2Quat(qpos[3:7], np.ascontiguousarray(rotation).ravel())
        for i in range(6):
            body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"cylinder{i + 1}")
            ball = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"base{i + 1}")
            slide = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"drive{i + 1}")
            body_quat = m.body_quat[body].copy()
            inv = np.zeros(4)
            mujoco.mju_negQuat(inv, body_quat)
            q = np.zeros(4)
            mujoco.mju_mulQuat(q, inv, _z_to(ik["unit_vectors"][i]))
            qpos[m.jnt_qposadr[ball] : m.jnt_qposadr[ball] + 4] = q
            rod = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"rod{i + 1}")
            qpos[m.jnt_qposadr[slide]] = ik["lengths"][i] - m.body_pos[rod][2]
        d.qpos[:] = qpos
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        gap = max(
            float(
                np.linalg.norm(
                    d.site_xpos[self._site(f"top{i + 1}")]
                    - d.site_xpos[self._site(f"joint{i + 1}")]
                )
            )
            for i in range(6)
        )
        return gap

    def _platform_rows(self, value: Array, rotation: Array) -> Array:
        # Free joint: linear part in world, angular part in the body frame.
        out = np.zeros(6)
        out[:3] = value[:3]
        out[3:] = rotation.T @ value[3:]
        return out

    def solve_velocities(self, twist: Array, rotation: Array) -> Array:
        """``qvel`` (nv,) with the platform twist (base frame), no leg spin, constraints kept."""
        nv = self.model.nv
        c = self.constraint_jacobian()
        rows = [c, np.zeros((6, nv)), np.zeros((6, nv))]
        rhs = [np.zeros(18), self._platform_rows(twist, rotation), np.zeros(6)]
        rows[1][:, :6] = np.eye(6)
        for k, dof in enumerate(self.spin_dofs):
            rows[2][k, dof] = 1.0
        return np.linalg.solve(np.vstack(rows), np.concatenate(rhs))

    def constraint_bias(self) -> Array:
        """``d/dt(C) qvel`` (18,): constraint acceleration at zero ``qacc``, m/s^2."""
        m, d = self.model, self.data
        saved = d.qacc.copy()
        d.qacc[:] = 0.0
        mujoco.mj_rnePostConstraint(m, d)
        out = np.zeros(18)
        res = np.zeros(6)
        for i in range(6):
            mujoco.mj_objectAcceleration(
                m, d, mujoco.mjtObj.mjOBJ_SITE, self._site(f"top{i + 1}"), res, 0
            )
            top = res[3:].copy()
            mujoco.mj_objectAcceleration(
                m, d, mujoco.mjtObj.mjOBJ_SITE, self._site(f"joint{i + 1}"), res, 0
            )
            out[3 * i : 3 * i + 3] = top - res[3:]
        d.qacc[:] = saved
        return out

    def drive_forces(
        self,
        position: Array,
        rotation: Array,
        twist: Array,
        twist_rate: Array,
        wrench_ext: Array,
    ) -> tuple[Array, float]:
        """Drive forces (6,) N for a platform motion, by virtual work on MuJoCo's tree.

        The tree's equation of motion ``M qacc + bias = B f + J_ext^T W + C^T lambda`` is
        solved for the drive forces f and constraint forces lambda in the least-squares sense,
        with ``qacc`` consistent with the platform motion and the constraints. Returns the forces
        and the relative residual of that solve (zero when the leg model's no-spin assumption
        holds; a check of the harness).
        """
        m, d = self.model, self.data
        self.set_positions(position, rotation)
        d.qvel[:] = self.solve_velocities(twist, rotation)
        mujoco.mj_forward(m, d)
        c = self.constraint_jacobian()
        nv = m.nv
        rows = [c, np.zeros((6, nv)), np.zeros((6, nv))]
        rows[1][:, :6] = np.eye(6)
        for k, dof in enumerate(self.spin_dofs):
            rows[2][k, dof] = 1.0
        rhs = np.concatenate(
            [-self.constraint_bias(), self._platform_rows(twist_rate, rotation), np.zeros(6)]
        )
        qacc = np.linalg.solve(np.vstack(rows), rhs)
        mass = np.zeros((nv, nv))
        mujoco.mj_fullM(m, d, mass)
        tau = mass @ qacc + d.qfrc_bias
        ext = np.zeros(nv)
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "platform")
        mujoco.mj_applyFT(
            m,
            d,
            wrench_ext[:3].copy(),
            wrench_ext[3:].copy(),
            np.asarray(position, dtype=float).copy(),
            body,
            ext,
        )
        b = np.zeros((nv, 6))
        for k, dof in enumerate(self.drive_dofs):
            b[dof, k] = 1.0
        a = np.hstack([b, c.T])
        sol, *_ = np.linalg.lstsq(a, tau - ext, rcond=None)
        scale = max(1.0, float(np.linalg.norm(tau)))
        residual = float(np.linalg.norm(a @ sol - (tau - ext))) / scale
        return sol[:6], residual

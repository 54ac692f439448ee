"""An independent plant of a 6-UPS Stewart platform: MuJoCo rigid bodies and its own servo drives.

Written by a hostile tester (2026-12-25) from the platform file's numbers alone, without
stewart's code: MuJoCo 4 (implicitfast, 1e-4 s), universal joints at the base, sliders, ball
joints to a free platform body; drives with a P position loop, a PI velocity loop with
anti-windup, a first-order current loop, a current limit, force ``i K_t 2 pi eta / lead``, and
the current averaged over the controller's period with Gaussian noise, rounded to 1 mA. With
``mismatch`` the machine differs from ``presets/reference.toml``: every joint 1-3 mm off in a
random direction, platform mass and inertia +10 %, its centre of mass (4, -3, 10) mm off, legs
and reflected inertia +5 %, Coulomb and viscous friction +30 % (+-5 % per leg) with a breakaway
``stribeck_ratio`` below ``stribeck_v``. Its friction law has the model's form, the rest is its
own. Used by ``benches/independent_plant/bench.py``.
"""

# ruff: noqa: E501  (the MJCF template's lines)

import mujoco
import numpy as np

# ---------------- nominal numbers (as in reference.toml) ----------------
NOM = dict(
    base_r=1.0,
    base_deg=[260.0, 280.0, 20.0, 40.0, 140.0, 160.0],
    plat_r=0.7,
    plat_deg=[220.0, 320.0, 340.0, 80.0, 100.0, 200.0],
    mass=120.0,
    com=[0.0, 0.0, 0.10],
    inertia=[12.0, 12.0, 20.0],
    home=[0.0, 0.0, 1.6],
    rod_m=4.0,
    rod_c=0.50,
    rod_I=[0.12, 0.12, 0.004],
    cyl_m=8.0,
    cyl_c=0.45,
    cyl_I=[0.25, 0.25, 0.01],
    lead=0.010,
    eta=0.90,
    kt=0.95,
    jm=1.7e-4,
    js=3.0e-5,
    fc=20.0,
    bv=200.0,
    vs=1e-3,
)


def joints(r, deg):
    """Six joints on a circle of radius ``r`` (m) at angles ``deg`` (degrees), z = 0."""
    a = np.radians(deg)
    return np.stack([r * np.cos(a), r * np.sin(a), np.zeros(6)], axis=1)


class Plant:
    """The machine: its MuJoCo model, drives and sensors; ``advance`` runs one period."""

    def __init__(
        self,
        seed=0,
        step=1e-4,
        mismatch=True,
        stribeck_ratio=1.3,
        stribeck_v=0.01,
        noise_std=0.025,
        current_limit=20.0,
        kp=80.0,
        kv=56.0,
        ki=4400.0,
        current_bw_hz=1000.0,
    ):
        rng = np.random.default_rng(seed)
        n = NOM
        self.b = joints(n["base_r"], n["base_deg"])
        self.a = joints(n["plat_r"], n["plat_deg"])
        mass, com = n["mass"], np.array(n["com"])
        inertia = np.array(n["inertia"])
        rod_m, cyl_m = n["rod_m"], n["cyl_m"]
        self.fc = np.full(6, n["fc"])
        self.bv = np.full(6, n["bv"])
        refl = (n["jm"] + n["js"]) * (2 * np.pi / n["lead"]) ** 2 * n["eta"]
        self.stribeck_ratio = 1.0
        if mismatch:
            # joint centres off by 1-3 mm in a random direction (planar + height)
            for pts in (self.b, self.a):
                d = rng.normal(size=(6, 3))
                d /= np.linalg.norm(d, axis=1, keepdims=True)
                pts += d * rng.uniform(1e-3, 3e-3, size=(6, 1))
            mass *= 1.10  # +10 % platform mass
            com = com + np.array([0.004, -0.003, 0.01])  # CoM off by ~1 cm
            inertia = inertia * 1.10
            rod_m *= 1.05
            cyl_m *= 1.05
            self.fc *= 1.30 * rng.uniform(0.95, 1.05, 6)  # +30 % (+-5 % per leg)
            self.bv *= 1.30 * rng.uniform(0.95, 1.05, 6)
            refl *= 1.05  # +5 % rotor/screw inertia
            self.stribeck_ratio = stribeck_ratio
        self.stribeck_v = stribeck_v
        self.vs = n["vs"]
        self.kf = n["kt"] * 2 * np.pi * n["eta"] / n["lead"]  # N per A (537.2)
        self.home = np.array(n["home"])
        self.step = step
        self.noise_std = noise_std
        self.ilim = current_limit
        self.kp, self.kv, self.ki = kp, kv, ki
        self.alpha_i = 1.0 - np.exp(-2 * np.pi * current_bw_hz * step)
        self.rng = np.random.default_rng(seed + 1000)

        # ---- MJCF, built in the home configuration (qpos0 = home) ----
        top = self.home + self.a  # platform joints in base frame at home
        L0 = np.linalg.norm(top - self.b, axis=1)
        self.L0 = L0
        legs = []
        for i in range(6):
            d = (top[i] - self.b[i]) / L0[i]
            # body frame with z along the leg
            z = np.array([0, 0, 1.0])
            ax = np.cross(z, d)
            s = np.linalg.norm(ax)
            c = d @ z
            ang = np.arctan2(s, c)
            ax = ax / s
            q = np.r_[np.cos(ang / 2), np.sin(ang / 2) * ax]
            legs.append(f"""
    <body name="cyl{i}" pos="{self.b[i][0]} {self.b[i][1]} {self.b[i][2]}" quat="{q[0]} {q[1]} {q[2]} {q[3]}">
      <joint name="ux{i}" type="hinge" axis="1 0 0" armature="1e-4"/>
      <joint name="uy{i}" type="hinge" axis="0 1 0" armature="1e-4"/>
      <inertial pos="0 0 {n["cyl_c"]}" mass="{cyl_m}" diaginertia="{n["cyl_I"][0]} {n["cyl_I"][1]} {n["cyl_I"][2]}"/>
      <body name="rod{i}" pos="0 0 {L0[i]}">
        <joint name="slide{i}" type="slide" axis="0 0 1" armature="{refl}"/>
        <inertial pos="0 0 {-n["rod_c"]}" mass="{rod_m}" diaginertia="{n["rod_I"][0]} {n["rod_I"][1]} {n["rod_I"][2]}"/>
      </body>
    </body>""")
        eqs = "\n".join(
            f'    <connect body1="rod{i}" body2="plat" anchor="0 0 0" solref="0.0004 1" solimp="0.99 0.999 0.0001"/>'
            for i in range(6)
        )
        xml = f"""
<mujoco>
  <option timestep="{step}" gravity="0 0 -9.81" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <worldbody>
{"".join(legs)}
    <body name="plat" pos="{self.home[0]} {self.home[1]} {self.home[2]}">
      <freejoint name="pf"/>
      <inertial pos="{com[0]} {com[1]} {com[2]}" mass="{mass}" diaginertia="{inertia[0]} {inertia[1]} {inertia[2]}"/>
    </body>
  </worldbody>
  <equality>
{eqs}
  </equality>
</mujoco>"""
        self.m = mujoco.MjModel.from_xml_string(xml)
        self.d = mujoco.MjData(self.m)
        self.slide_qadr = np.array(
            [self.m.jnt_qposadr[self.m.joint(f"slide{i}").id] for i in range(6)]
        )
        self.slide_dadr = np.array(
            [self.m.jnt_dofadr[self.m.joint(f"slide{i}").id] for i in range(6)]
        )
        self.plat_id = self.m.body("plat").id
        mujoco.mj_forward(self.m, self.d)
        # drive state
        self.i_act = np.zeros(6)
        self.integ = np.zeros(6)
        self.cmd_p = self.lengths().copy()
        self.cmd_v = np.zeros(6)
        self.cmd_a = np.zeros(6)
        self.cmd_t = 0.0
        self.t = 0.0
        self.ext_force = np.zeros(3)  # applied at the platform origin, base frame
        self.i_sum = np.zeros(6)
        self.n_sum = 0
        # settle gravity with the drives holding position (velocity loop integral)
        self.settle(1.0)

    def settle(self, seconds):
        """Run ``seconds`` with the drives holding, then restart the clock."""
        for _ in range(int(round(seconds / self.step))):
            self._substep()
        self.t = 0.0
        self.cmd_t = 0.0
        self.i_sum[:] = 0
        self.n_sum = 0

    # ----- sensors -----
    def lengths(self):
        """Leg lengths, m."""
        return self.L0 + self.d.qpos[self.slide_qadr]

    def rates(self):
        """Leg rates, m/s (the sliders' velocities at the instant)."""
        return self.d.qvel[self.slide_dadr].copy()

    def pose(self):
        """Return the platform's position (m) and rotation matrix, base frame."""
        return self.d.xpos[self.plat_id].copy(), self.d.xmat[self.plat_id].reshape(3, 3).copy()

    def friction(self, v):
        """Each leg's friction force (N) at leg rate ``v`` (m/s)."""
        r = self.stribeck_ratio
        return (
            self.fc * (1 + (r - 1) * np.exp(-((v / self.stribeck_v) ** 2))) * np.tanh(v / self.vs)
            + self.bv * v
        )

    def command(self, pos, vel, acc):
        """Take a cycle's position, velocity and acceleration commands."""
        self.cmd_p = np.asarray(pos, float).copy()
        self.cmd_v = np.asarray(vel, float).copy()
        self.cmd_a = np.asarray(acc, float).copy()
        self.cmd_t = self.t

    def _substep(self):
        dt = self.step
        tau = self.t - self.cmd_t
        lref = self.cmd_p + self.cmd_v * tau + 0.5 * self.cmd_a * tau * tau
        vff = self.cmd_v + self.cmd_a * tau
        length = self.lengths()
        v = self.rates()
        vcmd = vff + self.kp * (lref - length)
        e = vcmd - v
        icmd = self.kv * e + self.ki * self.integ
        lim = np.abs(icmd) > self.ilim
        icmd = np.clip(icmd, -self.ilim, self.ilim)
        self.integ += np.where(lim & (np.sign(e) == np.sign(icmd)), 0.0, e * dt)  # anti-windup
        self.i_act += self.alpha_i * (icmd - self.i_act)
        f = self.i_act * self.kf - self.friction(v)
        self.d.qfrc_applied[:] = 0.0
        self.d.qfrc_applied[self.slide_dadr] = f
        # external force at the platform origin: force at CoM plus the moment (origin - com) x F
        self.d.xfrc_applied[:] = 0.0
        if np.any(self.ext_force):
            p0 = self.d.xpos[self.plat_id]
            pc = self.d.xipos[self.plat_id]
            self.d.xfrc_applied[self.plat_id, :3] = self.ext_force
            self.d.xfrc_applied[self.plat_id, 3:] = np.cross(p0 - pc, self.ext_force)
        mujoco.mj_step(self.m, self.d)
        self.t += dt
        self.i_sum += self.i_act
        self.n_sum += 1

    def advance(self, period):
        """Run one controller period; return what the drives report at its end."""
        for _ in range(int(round(period / self.step))):
            self._substep()
        i_mean = self.i_sum / max(self.n_sum, 1)
        self.i_sum[:] = 0
        self.n_sum = 0
        meas_i = np.round(i_mean + self.rng.normal(0, self.noise_std, 6), 3)
        return self.lengths(), self.rates(), meas_i

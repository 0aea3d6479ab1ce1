"""``close_laptop`` (revolute): close a laptop's lid while the left hand holds its base.

The laptop's base is a plate (the mocap base ``obj_base``, standing on a thin rubber
stand so its side edge overhangs); the left hand pinches the base's left (+y) side edge,
pads closing vertically on its thickness. The lid hangs on a hinge along the base's back
edge (object ``y`` axis) and starts open at ``open_deg`` (about 100 deg, leaning back);
the right hand pinches the lid's right side edge 3 cm below its top corner, pads
closing on the lid's thickness. The
hinge is a real laptop hinge: dry friction (``frictionloss``, larger than the lid's
gravity torque, so the lid stays wherever it is left) plus a little viscous damping,
and a joint limit at 0 deg (lid shut on the base). Success: lid angle < 10 deg.

The true action is a rotation of ``theta_total = 1.7`` rad (97 deg) about the hinge line,
``s_hat = -y`` (closing), ``q`` on the hinge: the lid lags the hand by ~4 deg at the end
(impedance lag plus creep in the pads), so 1.6 rad would leave a 100-deg lid at ~12 deg.

Why a wrong axis fails: the lid can only turn about its hinge. A tilted axis moves the
right hand off the lid's circle (sideways along the hinge, and turns the hand against the
lid's plane), an axis shifted off the hinge changes the circle's centre so the hand pulls
the lid's edge radially (along the lid) or pushes it through its own plane. The hinge
refuses all of it; the impedance controller builds the error up into force/torque on the
wrist sensor until it exceeds ``high_force``. The error grows with the angle turned, so a
slightly wrong axis (5 deg, 1 cm) gets further than a badly wrong one (25 deg, 4 cm).

Contacts: ``gripper.pad_pairs`` (five-number, isotropic pad friction).

Thresholds (measured with ``/tmp/tasks_a_check.py``, C engine, instance 0):

- ``low_force = 0.8`` N: the true action's per-waypoint mean wrench stays at 4-10 N (the
  hinge's 0.45 N m friction and 0.4 N m s/rad damping at a ~0.2 m lever; gravity helps
  near the end); a hand swinging in free air senses < 0.3 N. 0.8 N sits well between.
- ``high_force = 14`` N: the true action peaks at 10-12 N (all instances, all poses tried;
  the pinch's small push left by the approach overshoot relaxes a little as the lid turns,
  which the tared wrench reads); 14 N is reached within 1-11 waypoints by a 25 deg / 4 cm
  error, later by a 5 deg / 1 cm one. The margin over the true action is small (~1.2x):
  a wrong axis's wrench grows slowly because the pinched lid slides and pivots a little in
  the pads.
- ``min_gap_l = 0.012`` m (base plate 0.016-0.024 m thick) and ``min_gap_r = 0.005`` m (lid
  0.016 m thick incl. bezel, 0.009-0.012 for the other instances): fingers closing past
  these mean the plate left the pads.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from screwjax.reward import Thresholds
from screwjax.screw import ScrewAction
from tasks.base import ObjectParts, Task
from tasks import gripper

# Stiffer pad contacts on the lid (gripper.pad_pairs uses solref 0.008): less creep of the
# soft friction constraint, so the pinch holds its place on the lid.
PAD_SOFT = ("0.008 1", "0.95 0.99 0.001")


# Left hand: approach the base's +y edge along -y, pads close vertically (object frame).
R_LEFT = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)  # columns: hand x, y, z
# Right hand in the *lid* frame (lid along its local -x from the hinge, normal local z):
# approach the lid's right (-y) side edge along +y, parallel to the hinge, pads close along
# local z. Approaching parallel to the hinge matters: the hand's approach overshoots and
# leaves a small push along the approach axis in the pads, which the wrench tare removes in
# the world frame; along the hinge axis that push does not turn with the lid, so the tare
# stays valid all the way (approaching from the top edge, it turned by 90 deg and read as
# a growing false wrench).
R_RIGHT_LID = np.array([[-1, 0, 0], [0, 0, 1], [0, 1, 0]], float)

STAND_H = 0.02  # m, rubber stand under the base plate
EDGE_IN = 0.014  # m, right pinch point inside the lid's side edge (the approach overshoots ~1 cm deeper)


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


class CloseLaptop(Task):
    """The ``close_laptop`` task: close a laptop's lid while the left hand holds its base.

    Scene, success, thresholds and how a wrong axis fails: the module docstring.
    """

    name = "close_laptop"
    kind = "revolute"
    theta_total = 1.7  # rad, close ~97 deg (the lid lags the hand by ~4 deg at the end)
    thresholds = Thresholds(low_force=0.8, high_force=14.0, min_gap_l=0.012, min_gap_r=0.005)
    obj_sensors = ("lid_hinge",)
    # Newton caps 6 and 12 until the manipulation starts, not the scenes' 4 and 8: while the
    # fingers close on the lid, four iterations do not converge in MJX (its wrench then rings
    # through the F/T tare), and C needs both six iterations and twelve line-search steps; with
    # these both engines give the converged solver's wrench (as with 50, 50) and agree on the
    # candidates around the true action. From the first waypoint on, 4 and 8 give the same
    # outcomes and wrenches as 6 and 12 (docs/benchmarks.md), and batched MJX pays its caps at
    # every step.
    grasp_solver_iterations = (6, 12)
    instances = (
        # depth/width/lid_len: half-depth of the base (x), half-width (y), lid length (m)
        dict(depth=0.11, width=0.16, thick=0.02, lid_len=0.21, lid_thick=0.016, open_deg=100.0,
             friction=0.45, damping=0.4, lid_mass=0.30),  # training laptop (13")
        dict(depth=0.10, width=0.14, thick=0.018, lid_len=0.19, lid_thick=0.009, open_deg=98.0,
             friction=0.40, damping=0.35, lid_mass=0.25),  # 11" netbook
        dict(depth=0.125, width=0.18, thick=0.024, lid_len=0.235, lid_thick=0.012, open_deg=100.0,
             friction=0.55, damping=0.5, lid_mass=0.40),  # 15" laptop
        dict(depth=0.11, width=0.15, thick=0.016, lid_len=0.21, lid_thick=0.012, open_deg=99.0,
             friction=0.40, damping=0.4, lid_mass=0.25),  # thin ultrabook, opened wider
    )

    # geometry helpers (object frame)
    def _hinge(self, p):
        return np.array([p["depth"], 0.0, STAND_H + p["thick"]])

    def _alpha0(self, p):
        return np.deg2rad(p["open_deg"])

    def object_parts(self, p):
        d, w, t, L, lt = p["depth"], p["width"], p["thick"], p["lid_len"], p["lid_thick"]
        a0 = self._alpha0(p)
        hx, _, hz = self._hinge(p)
        qw, qy = np.cos(a0 / 2), np.sin(a0 / 2)
        lo = -a0  # joint angle of the shut lid
        body = f"""
    <body name="obj_base" mocap="true" pos="0.45 0 0">
      <geom name="stand" type="box" size="{d - 0.02} {w - 0.05} {STAND_H / 2}" pos="0 0 {STAND_H / 2}" rgba="0.1 0.1 0.1 1"/>
      <geom name="lap_base" type="box" size="{d} {w} {t / 2}" pos="0 0 {STAND_H + t / 2}" rgba="0.7 0.7 0.72 1"/>
      <geom name="keyboard" type="box" size="{d * 0.6} {w * 0.8} 0.001" pos="{-0.1 * d} 0 {STAND_H + t}" rgba="0.2 0.2 0.22 1"/>
      <body name="lid" pos="{hx} 0 {hz}" quat="{qw} 0 {qy} 0">
        <joint name="lid_hinge" type="hinge" axis="0 1 0" range="{lo} 0.3" frictionloss="{p['friction']}" damping="{p['damping']}" armature="0.002"/>
        <inertial pos="{-L / 2} 0 {lt / 2}" mass="{p['lid_mass']}" diaginertia="{p['lid_mass'] * w * w / 3} {p['lid_mass'] * L * L / 12} {p['lid_mass'] * (L * L / 12 + w * w / 3)}"/>
        <geom name="lid" type="box" size="{L / 2} {w} {lt / 2}" pos="{-L / 2} 0 {lt / 2}" rgba="0.72 0.72 0.75 1"/>
        <geom name="screen" type="box" size="{L / 2 - 0.012} {w - 0.012} 0.0005" pos="{-L / 2} 0 -0.0005" rgba="0.05 0.08 0.12 1"/>
      </body>
    </body>"""
        pairs = gripper.pad_pairs("l", ["lap_base"]) + "\n" + gripper.pad_pairs("r", ["lid"], solref=PAD_SOFT[0], solimp=PAD_SOFT[1])
        return ObjectParts(body, pairs, sensors='<jointpos name="lid_hinge" joint="lid_hinge"/>')

    def _lid_pose(self, p):
        return _ry(self._alpha0(p)), self._hinge(p)

    def true_action_local(self, p):
        R, h = self._lid_pose(p)
        g_r = R @ np.array([-p["lid_len"] + 0.03, -p["width"] + EDGE_IN, p["lid_thick"] / 2]) + h
        g_l = np.array([-0.35 * p["depth"], p["width"] - 0.012, STAND_H + p["thick"] / 2])
        return ScrewAction(g_l=jnp.asarray(g_l, jnp.float32), g_r=jnp.asarray(g_r, jnp.float32),
                           s_hat=jnp.array([0.0, -1.0, 0.0]), q=jnp.asarray(h, jnp.float32), kind=self.kind)

    def grasp_rotations_local(self, p):
        R, _ = self._lid_pose(p)
        return R_LEFT, R @ R_RIGHT_LID

    def _closed_at(self, p):
        return -(self._alpha0(p) - np.deg2rad(10.0))  # joint angle where the lid is at 10 deg

    def success(self, obj, p):
        return obj[:, 0] <= self._closed_at(p)

    def progress(self, obj, p):
        return obj[:, 0] / self._closed_at(p)

"""``insert_roll`` (prismatic): push a paper roll into a box held by the left hand.

The box (the mocap base ``obj_base``, origin at the centre of its mouth on the table) is a
tunnel open towards ``-y``: two side walls, a roof and a back wall; the table is its floor.
The tunnel is ``clearance`` m larger than the roll on every side.
The left hand pinches the back wall's top edge from above. The roll lies on the table
beside the box, aligned with the tunnel, its front ``s0`` m inside the mouth. It is a
body on three slide joints (its orientation is fixed, so the box-shaped contact geometry
behaves like the round roll drawn around it; it can translate freely in 3D). Its weight
(~1.5 N) is compensated (``gravcomp``) so it floats centred in the tunnel's cross-section:
resting it on the table made the table contact chatter (50 N spikes at the wrist). It is
held by the right hand only through the pads' contact and friction
(approach along ``+y`` from behind the roll, pads squeeze its sides). The axial slide
carries dry friction and damping: the paper dragging on the table and the box's lining.
Success: at least 90 % of the roll's length inside the box.

The true action is a translation of ``theta_total = 0.19`` m along ``+y`` (object frame),
which takes every instance's roll to full insertion (``s0 = length - 0.19``); the hand's
lag leaves it at ~95 %.

Why a wrong axis fails: the tunnel is only ``clearance`` m larger than the roll all round.
A tilted push direction carries the roll sideways into a side wall, down into the table
or up into the roof, after ``clearance / sin(error)`` m of travel; from then on the hand's
impedance turns the growing offset into force and torque at the wrist, plus friction on the
wall, until ``high_force``. The larger the tilt, the earlier: 25 deg fails within a few
waypoints, 5 deg after about half the insertion. A shifted axis (``q``) does not change a
pure translation at all (the paper: for prismatic axes ``q`` is any point), so the 4 cm /
1 cm shift tests are not meaningful here: shifted axes behave exactly like the true one.

``timing.close = 100`` steps: the hand's approach overshoot pushes the roll ~1 cm in and
recoils; the longer close lets that settle before the wrench is tared.

Contacts: the roll's box meets the tunnel's inner faces as planes (invisible, on the wall
boxes' inner faces): plane-box is cheap in MJX where box-box made the MJX compile take over
10 minutes on a 2-core CPU. The planes are unbounded, which is exact here: the roll starts
inside the mouth and only moves in.

Thresholds (measured with ``/tmp/tasks_a_check.py``, C engine):

- ``low_force = 0.8`` N: the true action senses 3-5 N per waypoint (3 N of dry friction
  plus damping, force along the hand's approach axis); a hand pushing in free air < 0.3 N.
- ``high_force = 12`` N: the true action peaks below ~7 N; a roll pressed into a wall
  passes 12 N after ~5 mm of extra offset.
- ``min_gap_r = 0.02`` m: the pads rest ~0.05 m apart on the roll; fingers closing below
  0.02 m mean the roll left the hand. ``min_gap_l = 0.01`` m on the 0.02 m back wall.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from screwjax.episode import Timing
from screwjax.reward import Thresholds
from screwjax.screw import ScrewAction
from tasks.base import ObjectParts, Task
from tasks import gripper


# Hand orientations in the object frame (columns: hand x, y, z; z = approach).
R_LEFT = np.array([[-1, 0, 0], [0, 1, 0], [0, 0, -1]], float)  # from above, pads close along y
R_RIGHT = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], float)  # along +y from behind, pads close along x

THETA = 0.19  # m, push length (= class theta_total)
WALL = 0.008  # m, side walls and roof
BACK = 0.02  # m, back wall (the left hand holds it)
EDGE_IN = 0.015  # m, right pinch point ahead of the roll's rear end


class InsertRoll(Task):
    """The ``insert_roll`` task: push a paper roll into a box held by the left hand.

    Scene, success, thresholds and how a wrong axis fails: the module docstring.
    """

    name = "insert_roll"
    kind = "prismatic"
    theta_total = THETA
    thresholds = Thresholds(low_force=0.8, high_force=12.0, min_gap_l=0.01, min_gap_r=0.02)
    obj_sensors = ("roll_y", "roll_x", "roll_z")  # insertion first; lateral/vertical for diagnostics
    timing = Timing(close=100)  # the hand's approach overshoot settles before the wrench is tared
    instances = (
        dict(radius=0.025, length=0.20, clearance=0.003, friction=3.0, mass=0.15),  # training roll
        dict(radius=0.022, length=0.21, clearance=0.003, friction=2.5, mass=0.12),
        dict(radius=0.030, length=0.22, clearance=0.004, friction=3.5, mass=0.20),
        dict(radius=0.028, length=0.20, clearance=0.0025, friction=3.0, mass=0.18),
    )

    def _s0(self, p):
        return p["length"] - THETA  # initial insertion, m

    def object_parts(self, p):
        R, L, c = p["radius"], p["length"], p["clearance"]
        s0 = self._s0(p)
        D = L + 0.02  # tunnel depth
        H = 2 * R + 2 * c  # inner height (the roll floats at its centre)
        W = R + c  # inner half-width
        body = f"""
    <body name="obj_base" mocap="true" pos="0.45 0 0">
      <geom name="wall_px" type="box" size="{WALL / 2} {D / 2} {(H + WALL) / 2}" pos="{W + WALL / 2} {D / 2} {(H + WALL) / 2}" rgba="0.75 0.6 0.4 1"/>
      <geom name="wall_nx" type="box" size="{WALL / 2} {D / 2} {(H + WALL) / 2}" pos="{-W - WALL / 2} {D / 2} {(H + WALL) / 2}" rgba="0.75 0.6 0.4 1"/>
      <geom name="roof" type="box" size="{W} {D / 2} {WALL / 2}" pos="0 {D / 2} {H + WALL / 2}" rgba="0.8 0.65 0.45 0.6"/>
      <geom name="back" type="box" size="{W + WALL} {BACK / 2} {(H + WALL) / 2}" pos="0 {D + BACK / 2} {(H + WALL) / 2}" rgba="0.7 0.55 0.35 1"/>
      <geom name="plane_px" type="plane" size="0.1 0.2 0.01" pos="{W} {D / 2} {H / 2}" zaxis="-1 0 0" rgba="0 0 0 0"/>
      <geom name="plane_nx" type="plane" size="0.1 0.2 0.01" pos="{-W} {D / 2} {H / 2}" zaxis="1 0 0" rgba="0 0 0 0"/>
      <geom name="plane_roof" type="plane" size="0.1 0.2 0.01" pos="0 {D / 2} {H}" zaxis="0 0 -1" rgba="0 0 0 0"/>
      <body name="roll" pos="0 {s0 - L / 2} {R + c}" gravcomp="1">
      <joint name="roll_x" type="slide" axis="1 0 0" damping="2"/>
      <joint name="roll_y" type="slide" axis="0 1 0" frictionloss="{p['friction']}" damping="5"/>
      <joint name="roll_z" type="slide" axis="0 0 1" damping="2"/>
      <inertial pos="0 0 0" mass="{p['mass']}" diaginertia="1e-4 1e-4 1e-4"/>
      <geom name="roll" type="box" size="{R} {L / 2} {R}" rgba="0.95 0.95 0.92 0"/>
      <geom name="roll_vis" type="cylinder" size="{R} {L / 2}" quat="0.7071 0.7071 0 0" rgba="0.95 0.95 0.92 1"/>
      <geom name="roll_core" type="cylinder" size="{0.4 * R} {L / 2 + 0.001}" quat="0.7071 0.7071 0 0" rgba="0.6 0.45 0.3 1"/>
      </body>
    </body>"""
        env = 'condim="3" friction="0.4 0.4 0.005 0.0001 0.0001" solref="0.008 1" solimp="0.95 0.99 0.001"'
        pairs = "\n".join([gripper.pad_pairs("l", ["back"]), gripper.pad_pairs("r", ["roll"])]
                          + [f'<pair geom1="roll" geom2="{g}" {env}/>' for g in ("table", "plane_px", "plane_nx", "plane_roof")])
        return ObjectParts(body, pairs, sensors="".join(f'<jointpos name="{j}" joint="{j}"/>' for j in ("roll_y", "roll_x", "roll_z")))

    def true_action_local(self, p):
        R, L = p["radius"], p["length"]
        H = 2 * R + 2 * p["clearance"]
        D = L + 0.02
        g_l = np.array([0.0, D + BACK / 2, H + WALL - 0.012])
        g_r = np.array([0.0, self._s0(p) - L + EDGE_IN, R + p["clearance"]])
        return ScrewAction(g_l=jnp.asarray(g_l, jnp.float32), g_r=jnp.asarray(g_r, jnp.float32),
                           s_hat=jnp.array([0.0, 1.0, 0.0]), q=jnp.asarray([0.0, 0.0, R + p["clearance"]], jnp.float32),
                           kind=self.kind)

    def grasp_rotations_local(self, p):
        return R_LEFT, R_RIGHT

    def _need(self, p):
        return 0.9 * p["length"] - self._s0(p)  # slide travel for 90 % insertion

    def success(self, obj, p):
        return obj[:, 0] >= self._need(p)

    def progress(self, obj, p):
        return obj[:, 0] / self._need(p)

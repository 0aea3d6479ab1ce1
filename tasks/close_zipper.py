"""``close_zipper`` (prismatic): pull a zipper's slider along its track, the left hand
holding the jacket's bottom.

The jacket lies flat on the table (the mocap base ``obj_base``); its zipper track runs from
the bottom stop (object origin side, ``+y``, the robot's left) towards ``-y``. The left
hand pinches the bottom stop, a stiff block at the track's start, from above. The slider
sits on the track with its pull tab standing up; the right hand pinches the tab from above
(pads close along ``x``) and pulls. Physics of the slider:

- along the track: a slide joint with dry friction (``frictionloss``, the stiff zipper's
  teeth) and damping; its range is the zip's length ``travel``;
- across the track (``x``) and out of the jacket (``z``): two short slide joints with
  springs (``cloth`` N/m, the fabric the track is sewn into gives a little) and hard
  limits: +-12 mm sideways and upwards (the fabric is taut), 2 mm downwards (the table
  under the jacket).

Success: the slider has covered at least 90 % of ``travel``.

The true action is a translation of ``theta_total = 0.22`` m along ``-y`` (object frame).

Why a wrong axis fails: the slider can only run along its track; a tilted pull direction
drags it sideways or lifts it out of the jacket at ``sin(error)`` m per m pulled. The
cloth springs and the hand's impedance in series turn that growing offset into a growing
force and torque at the wrist (the wrench rises steadily, faster for a larger error) until
``high_force``; pulled upwards, the tab may instead slide out of the pads (grasp lost).
Pulled 5 deg *upwards* (out of the jacket) the zipper completes (20 waypoints, success):
the approach leaves the right hand pressing the tab ~1 cm down (tared away), and an upward
error first releases that press, then uses the cloth's 12 mm of give.
A shifted axis (``q``) does not change a pure translation at all, so the 4 cm / 1 cm shift
tests are not meaningful here: shifted axes behave exactly like the true one.

The right pads' contacts are stiffer than ``gripper.pad_pairs``' (solref 0.004): with
the default, the soft friction constraint lets the tab creep out of the pads (~3 cm over
the pull) at a fraction of the friction limit. ``timing.close = 100`` steps lets the
approach overshoot settle before the wrench is tared.

Thresholds (measured with ``/tmp/tasks_a_check.py``, C engine):

- ``low_force = 0.8`` N: the true action senses ~4-7 N per waypoint (the teeth's 3-5 N of
  dry friction plus damping, pulled through the tab); a hand moving in free air < 0.3 N.
- ``high_force = 12`` N: the true action peaks below ~8 N; 12 N is reached after ~1 cm of
  sideways or vertical offset of the slider.
- ``min_gap_r = 0.005`` m: the pads rest ~0.012 m apart on the tab; below 5 mm the tab has
  left the hand. ``min_gap_l = 0.01`` m on the 0.02 m bottom stop.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from screwjax.episode import Timing
from screwjax.reward import Thresholds
from screwjax.screw import ScrewAction
from tasks.base import ObjectParts, Task
from tasks import gripper



# Both hands from above, pads closing along object x (columns: hand x, y, z; z = approach).
R_DOWN = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]], float)

PAD_SOFT = ("0.004 1", "0.99 0.999 0.001")
THETA = 0.22  # m, pull length (= class theta_total)
JACKET_T = 0.006  # m, jacket thickness on the table
TRACK_H = 0.006  # m, track height above the jacket
STOP = (0.012, 0.03, 0.022)  # m, half sizes of the bottom stop block (left hand holds it)
SLIDER = (0.009, 0.012, 0.005)  # m, half sizes of the slider body
TAB_H = 0.04  # m, pull-tab height
TAB_L = 0.012  # m, pull-tab half length along the track
PINCH_DOWN = 0.014  # m, right pinch point below the tab's top


class CloseZipper(Task):
    """The ``close_zipper`` task: pull a zipper's slider along its track, the left hand holding
    the jacket's bottom.

    Scene, success, thresholds and how a wrong axis fails: the module docstring.
    """

    name = "close_zipper"
    kind = "prismatic"
    theta_total = THETA
    thresholds = Thresholds(low_force=0.8, high_force=12.0, min_gap_l=0.01, min_gap_r=0.005)
    timing = Timing(close=100)  # the hands' approach overshoot settles before the wrench is tared
    obj_sensors = ("slider_y", "slider_x", "slider_z")  # along the track first
    instances = (
        dict(travel=0.22, friction=4.0, damping=4.0, tab=0.012, cloth=800.0),  # training jacket
        dict(travel=0.215, friction=3.0, damping=3.0, tab=0.010, cloth=600.0),  # light windbreaker
        dict(travel=0.21, friction=5.0, damping=5.0, tab=0.014, cloth=1000.0),  # heavy coat
        dict(travel=0.22, friction=4.5, damping=4.0, tab=0.012, cloth=700.0),
    )

    def _slider_z(self):
        return JACKET_T + TRACK_H + SLIDER[2]

    def object_parts(self, p):
        tr, tb = p["travel"], p["tab"]
        z0 = self._slider_z()
        y0 = -STOP[1] - SLIDER[1]  # slider start, against the bottom stop
        body = f"""
    <body name="obj_base" mocap="true" pos="0.45 0 0">
      <geom name="jacket" type="box" size="0.12 {tr / 2 + 0.06} {JACKET_T / 2}" pos="0 {-tr / 2} {JACKET_T / 2}" rgba="0.2 0.3 0.55 1"/>
      <geom name="track" type="box" size="0.006 {tr / 2 + 0.02} {TRACK_H / 2}" pos="0 {-tr / 2 - 0.01} {JACKET_T + TRACK_H / 2}" rgba="0.75 0.75 0.7 1"/>
      <geom name="stop" type="box" size="{STOP[0]} {STOP[1]} {STOP[2]}" pos="0 0 {JACKET_T + STOP[2]}" rgba="0.15 0.15 0.15 1"/>
      <body name="slider" pos="0 {y0} {z0}">
        <joint name="slider_y" type="slide" axis="0 -1 0" range="0 {tr + 0.02}" frictionloss="{p['friction']}" damping="{p['damping']}"/>
        <joint name="slider_x" type="slide" axis="1 0 0" range="-0.012 0.012" stiffness="{p['cloth']}" damping="8"/>
        <joint name="slider_z" type="slide" axis="0 0 1" range="-0.002 0.012" stiffness="{p['cloth']}" damping="8"/>
        <inertial pos="0 0 0.01" mass="0.02" diaginertia="2e-6 2e-6 2e-6"/>
        <geom name="slider" type="box" size="{SLIDER[0]} {SLIDER[1]} {SLIDER[2]}" rgba="0.8 0.8 0.8 1"/>
        <geom name="tab" type="box" size="{tb / 2} {TAB_L} {TAB_H / 2}" pos="0 0 {SLIDER[2] + TAB_H / 2}" rgba="0.85 0.85 0.85 1"/>
      </body>
    </body>"""
        pairs = gripper.pad_pairs("l", ["stop"]) + "\n" + gripper.pad_pairs("r", ["tab"], solref=PAD_SOFT[0], solimp=PAD_SOFT[1])
        sensors = "".join(f'<jointpos name="{j}" joint="{j}"/>' for j in ("slider_y", "slider_x", "slider_z"))
        return ObjectParts(body, pairs, sensors=sensors)

    def true_action_local(self, p):
        z0 = self._slider_z()
        g_l = np.array([0.0, 0.015, JACKET_T + 2 * STOP[2] - 0.012])  # far end of the stop: palms clear
        g_r = np.array([0.0, -STOP[1] - SLIDER[1], z0 + SLIDER[2] + TAB_H - PINCH_DOWN])
        return ScrewAction(g_l=jnp.asarray(g_l, jnp.float32), g_r=jnp.asarray(g_r, jnp.float32),
                           s_hat=jnp.array([0.0, -1.0, 0.0]), q=jnp.asarray([0.0, 0.0, z0], jnp.float32),
                           kind=self.kind)

    def grasp_rotations_local(self, p):
        return R_DOWN, R_DOWN

    def success(self, obj, p):
        return obj[:, 0] >= 0.9 * p["travel"]

    def progress(self, obj, p):
        return obj[:, 0] / (0.9 * p["travel"])

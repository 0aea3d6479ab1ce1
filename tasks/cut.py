"""``cut`` (prismatic): press a scraper knife down through a block of clay held by the left hand.

Scene (object frame = the clay's base, a mocap body ``obj_base``; the robot stands at -x):

- the clay block (``length`` along x, ``height`` ~7 cm as in the paper) already carries a
  shallow starting cut (``notch``) along its mid-plane ``y = 0``: it is two halves (boxes)
  with a slit between them a little wider than the blade. The slit's walls are the clay on
  either side of the blade: a soft contact (direct stiffness ``wall_k``, frictionless),
  so the blade can only go *down its own plane*;
- the uncut clay under the blade's edge is a thin slab on a slide joint ("cut depth",
  pointing down) resisting with a nearly constant force (the force needed to part the clay)
  and viscous damping (see ``CLAY_K``). The knife's edge pushes it down; its joint position is the depth
  of the cut and its lower limit is the table (the block cut through);
- the knife: a bench-scraper, a flat blade (longer than the block) under a thick handle
  that the right hand pinches from above. It is a free rigid body (three slide joints and
  a ball joint relative to the clay's base, all frictionless: a MuJoCo free joint must be
  top-level, and its world-frame ``qpos0`` would not follow the sampled block pose), held
  only by the pads' contact and friction. It starts standing in the notch, its weight on
  the uncut slab. If it is wrenched out of the pads the gap / touch sensors report
  ``grasp_lost``.

Success: the cut depth reaches the block's height (less ``SUCCESS_TOL``), i.e. the block is
in two pieces; ``progress`` = depth / (height - notch) of remaining travel.
``theta_total`` = the remaining height + a few mm for the impedance lag (m).

Why a wrong axis fails (physics, not a rule):

- axis tilted *out of the blade's plane* (about the blade's long axis, object x): the hand
  drags the blade sideways into the slit's wall; the clay's reaction grows with depth
  (lateral offset = depth * tan(tilt)) until the F/T wrench exceeds ``high_force``
  (25 deg: early; 5 deg: late, near the bottom);
- axis tilted *within* the blade's plane (about object y): the blade slides along its own
  cut (the blade is longer than the block, so nothing resists that) and only goes
  ``cos(tilt)`` as deep: the action runs all its waypoints but does not cut through
  (no failure signal, no success; a 5 deg in-plane tilt still cuts through);
- a shifted axis *line* changes nothing for a translation (``q`` is irrelevant); what a
  4 cm error can do is misplace the *grasp*: 4 cm along the handle and the pads close
  beside it (``grasp_lost``); 4 cm across it is absorbed by the fingers' travel.

Thresholds (instance 0, wrench traces from ``/tmp/tasks_b_check.py``): the true cut reads a
nearly constant 4.3-5.5 N (the clay's preload + spring + damping, along the F/T axis); a
knife moving without clay (lifted or lost) 0.1-0.4 N; a 5 deg out-of-plane tilt rises with
depth to ~10 N at the bottom, 25 deg past 7.5 N within 3-4 waypoints. ``low_force`` = 2 N
(between free motion and cutting), ``high_force`` = 7.5 N (1.4x the true peak; the 5 deg
tilt crosses it about 60 % of the way down). ``grace_waypoints`` = 2: the knife can be
lifted a few mm while the fingers close (the hand rings about its target), so the first
~6 mm of travel may be in air. ``min_gap_r`` = 0.014 m is half the handle's thickness,
``min_gap_l`` = 0.04 m half the block's length the left pads span. ``theta_total`` is
longer than the clay left under the notch because the hand lags ~1.5 cm behind its target
under load; the block's bottom (the joint's lower limit, slightly soft: a board) stops
the knife.

Framework notes: ``theta_total`` is per task, so all instances leave the same 58 mm of
clay under their notch.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from screwjax.episode import Timing
from screwjax.reward import Thresholds
from screwjax.screw import ScrewAction
from tasks.base import ObjectParts, Task
from tasks import gripper

BLADE_HT = 0.0015  # m, blade half-thickness
SLIT_CLEAR = 0.001  # m, clearance between the blade and each slit wall
BLADE_HH = 0.03  # m, blade half-height
HANDLE = (0.025, 0.014, 0.015)  # m, handle half-sizes (x along the blade, y between the pads)
SUCCESS_TOL = 0.004  # m, cut depth short of the table that still counts as through
# The clay's resistance to parting: nearly constant (plastic flow), modelled as a long,
# preloaded spring (``preload`` N at zero depth, CLAY_K N/m more per m of depth) plus
# viscous damping. Not joint ``frictionloss``: MuJoCo's dry friction is soft and lets the
# knife's own weight creep ~1 cm into the clay before the grasp; a preload against the
# joint's limit holds it exactly.
CLAY_K = 20.0  # N/m
HALF_W = 0.025  # m, width (y) of each half of the block
# Hand orientations in the object frame (columns: hand x, y, z; z = approach).
R_TOP = np.array([[-1, 0, 0], [0, 1, 0], [0, 0, -1]], float)  # right: from above, close along y
R_LEFT = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]], float)  # left: from above, close along x


class Cut(Task):
    """The ``cut`` task: press a scraper knife down through a block of clay held by the left
    hand.

    Scene, success, thresholds and how a wrong axis fails: the module docstring.
    """

    name = "cut"
    kind = "prismatic"
    theta_total = 0.072  # m: 58 mm of clay under the notch + ~2 cm the impedance hand lags behind
    thresholds = Thresholds(low_force=2.0, high_force=7.5, min_gap_l=0.04, min_gap_r=0.014, grace_waypoints=2)
    # Slower approach (0.6 s): after the default fast approach the impedance hand still
    # travels (and rings ~1 cm about its target) when the fingers close.
    timing = Timing(approach=150)
    obj_sensors = ("cut_depth",)
    instances = (
        # theta_total is per task, so every block leaves the same 58 mm under the notch.
        dict(length=0.08, height=0.070, notch=0.012, preload=3.0, damping=30.0, wall_k=20000.0),  # training block
        dict(length=0.07, height=0.065, notch=0.007, preload=3.2, damping=32.0, wall_k=20000.0),
        dict(length=0.075, height=0.072, notch=0.014, preload=3.0, damping=35.0, wall_k=25000.0),
        dict(length=0.06, height=0.068, notch=0.010, preload=3.5, damping=25.0, wall_k=15000.0),
    )

    def object_parts(self, p):
        L, H, n = p["length"], p["height"], p["notch"]
        s = BLADE_HT + SLIT_CLEAR  # slit half-width
        yc = s + HALF_W / 2
        z_edge = H - n  # blade edge at rest
        blade_len = L / 2 + 0.015  # half-length: longer than the block
        body = f"""
    <body name="obj_base" mocap="true" pos="0.45 0 0">
      <geom name="half_pos" type="box" size="{L / 2} {HALF_W / 2} {H / 2}" pos="0 {yc} {H / 2}" rgba="0.75 0.45 0.3 1"/>
      <geom name="half_neg" type="box" size="{L / 2} {HALF_W / 2} {H / 2}" pos="0 {-yc} {H / 2}" rgba="0.75 0.45 0.3 1"/>
      <body name="uncut" pos="0 0 {z_edge}">
        <joint name="cut_depth" type="slide" axis="0 0 -1" range="0 {z_edge}" stiffness="{CLAY_K}" springref="{-p['preload'] / CLAY_K:.5f}" damping="{p['damping']}" armature="0.05" solreflimit="0.02 1"/>
        <geom name="uncut" type="box" size="{L / 2} {s * 0.8:.5f} 0.004" pos="0 0 -0.004" mass="0.02" rgba="0.6 0.35 0.25 1"/>
      </body>
      <body name="knife" pos="0 0 {z_edge + BLADE_HH}">
        {gripper.free_body_joints("knife")}
        <geom name="blade" type="box" size="{blade_len} {BLADE_HT} {BLADE_HH}" mass="0.06" rgba="0.8 0.8 0.85 1"/>
        <geom name="handle" type="box" size="{HANDLE[0]} {HANDLE[1]} {HANDLE[2]}" pos="0 0 {BLADE_HH + HANDLE[2]}" mass="0.04" rgba="0.2 0.2 0.2 1"/>
      </body>
    </body>"""
        wall = f'condim="1" solref="-{p["wall_k"]} -60" solimp="0.95 0.99 0.001"'
        pairs = [gripper.pad_pairs("l", ["half_pos"]),
                 gripper.pad_pairs("r", ["handle"]),
                 f'<pair geom1="blade" geom2="half_pos" {wall}/>',
                 f'<pair geom1="blade" geom2="half_neg" {wall}/>',
                 # the edge on the uncut clay: frictionless (the joint is the cutting
                 # resistance; contact friction on a held tool only adds pyramid-cone
                 # artefacts: sticking friction pushes the bodies apart), firm.
                 '<pair geom1="blade" geom2="uncut" condim="1" solref="0.006 1" solimp="0.95 0.99 0.001"/>']
        sensors = '<jointpos name="cut_depth" joint="cut_depth"/>'
        return ObjectParts(body, "\n".join(pairs), sensors=sensors)

    def true_action_local(self, p):
        H, n = p["height"], p["notch"]
        s = BLADE_HT + SLIT_CLEAR
        g_r = jnp.array([0.0, 0.0, H - n + 2 * BLADE_HH + HANDLE[2]])
        return ScrewAction(g_l=jnp.array([0.0, s + HALF_W / 2, H / 2]), g_r=g_r,
                           s_hat=jnp.array([0.0, 0.0, -1.0]), q=g_r, kind=self.kind)

    def grasp_rotations_local(self, p):
        return R_LEFT, R_TOP

    def success(self, obj, p):
        return obj[:, 0] >= p["height"] - p["notch"] - SUCCESS_TOL

    def progress(self, obj, p):
        return obj[:, 0] / (p["height"] - p["notch"] - SUCCESS_TOL)

"""``open_bottle`` (revolute): twist a threaded cap off a bottle held by the left hand.

The cap turns on a hinge about the bottle's axis with dry friction (``frictionloss``, the
thread) and a little viscous damping; the thread disengages after ``thread_turn`` rad,
which is the success rule ("the cap has turned off the thread"). The cap has flats (a
square prism, like a square jar lid) that the pads close on: capsule-vs-box *face*
contacts are computed the same way by MJX and MuJoCo C, whereas capsule-vs-rotated-box
*edge* contacts (an octagonal cap made of two boxes, tried first) differ between the two
engines by millimetres of penetration, enough to jam the MJX twist.

Why a wrong axis fails: the cap can only turn about its hinge. A tilted axis or one
shifted off the cap's centre asks the right hand to swing the cap sideways; the hinge
refuses, the impedance controller builds up force until the wrench exceeds
``high_force`` or the cap is pulled out of the pads (grasp lost).

Thresholds (measured, C engine, 2 poses per instance): the true twist reads 1.5-2.8 N
mean and peaks at 1.7-4.0 N over the four instances (thread friction 0.07-0.10 N m at the
wrench's 0.1 m torque scale); ``high_force = 12`` N keeps a 3x margin. At instance 0 a
1 cm shift (normal to the pads) reaches 12 N at waypoint 3, a 4 cm shift at waypoint 1,
a 25 deg tilt at waypoint 2; a 5 deg tilt peaks at 8.4 N and still succeeds (the pads'
compliance absorbs the wobble). A tighter 8 N limit would fail the 5 deg tilt at waypoint
16 but flattens the reward for CEM: from a 10 deg / 2 cm start, 1 of 4 seeds succeeded
with 8 N against 2 of 4 with 12 N (paper budget, C engine). ``low_force = 0.5`` N: the turning cap never
reads below 1.2 N, free motion reads < 0.2 N.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from screwjax.reward import Thresholds
from screwjax.screw import ScrewAction
from tasks.base import ObjectParts, Task
from tasks import gripper

# Hand orientations in the object frame (columns: hand x, y, z; z = approach).
R_SIDE = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)  # approach along +x, close along y
R_TOP = np.array([[-1, 0, 0], [0, 1, 0], [0, 0, -1]], float)  # approach downwards, close along y


class OpenBottle(Task):
    """The ``open_bottle`` task: twist a threaded cap off a bottle held by the left hand.

    Scene, success, thresholds and how a wrong axis fails: the module docstring.
    """

    name = "open_bottle"
    kind = "revolute"
    theta_total = 4.0  # rad, the authors' 0 -> 4.0 rad in 0.2 rad steps
    thresholds = Thresholds(low_force=0.5, high_force=12.0, min_gap_l=0.02, min_gap_r=0.01)
    obj_sensors = ("cap_turn",)
    instances = (
        dict(radius=0.035, height=0.18, cap=0.016, thread_turn=3.4, friction=0.08),  # training bottle
        dict(radius=0.030, height=0.22, cap=0.014, thread_turn=3.4, friction=0.10),
        dict(radius=0.042, height=0.15, cap=0.019, thread_turn=3.2, friction=0.07),
        dict(radius=0.038, height=0.25, cap=0.015, thread_turn=3.6, friction=0.09),
        # Unseen bottles of other shapes (session 12): instances 1-3 differ from the training
        # bottle only in size, so they test little of what an encoder learned about shape.
        dict(radius=0.030, height=0.20, cap=0.015, thread_turn=3.4, friction=0.08, shape="square"),
        dict(radius=0.042, height=0.20, cap=0.013, thread_turn=3.4, friction=0.09, shape="shouldered"),
        dict(radius=0.022, height=0.17, cap=0.017, thread_turn=3.3, friction=0.08, shape="flask"),
    )

    def object_parts(self, p):
        r, h, c = p["radius"], p["height"], p["cap"]
        body = f"""
    <body name="obj_base" mocap="true" pos="0.45 0 0">
      {_bottle_body(p.get("shape", "cylinder"), r, h)}
      <geom name="neck" type="cylinder" size="{0.8 * c} 0.012" pos="0 0 {h + 0.01}" rgba="0.2 0.45 0.8 1"/>
      <body name="cap" pos="0 0 {h + 0.02}">
        <joint name="cap_turn" type="hinge" axis="0 0 1" frictionloss="{p['friction']}" damping="0.02" armature="0.0005"/>
        <inertial pos="0 0 0.011" mass="0.02" diaginertia="3e-6 3e-6 3e-6"/>
        <geom name="cap" type="box" size="{c} {c} 0.011" pos="0 0 0.011" rgba="0.92 0.92 0.92 1"/>
      </body>
    </body>"""
        pairs = gripper.pad_pairs("l", ["bottle"]) + "\n" + gripper.pad_pairs("r", ["cap"])
        return ObjectParts(body, pairs, sensors='<jointpos name="cap_turn" joint="cap_turn"/>')

    def true_action_local(self, p):
        h = p["height"]
        return ScrewAction(g_l=jnp.array([0.0, 0.0, 0.55 * h]), g_r=jnp.array([0.0, 0.0, h + 0.031]),
                           s_hat=jnp.array([0.0, 0.0, 1.0]), q=jnp.array([0.0, 0.0, h]), kind=self.kind)

    def grasp_rotations_local(self, p):
        return R_SIDE, R_TOP

    def success(self, obj, p):
        return obj[:, 0] >= p["thread_turn"]

    def progress(self, obj, p):
        return obj[:, 0] / p["thread_turn"]


def _bottle_body(shape: str, r: float, h: float) -> str:
    """The bottle's MJCF geoms below the neck; ``bottle`` is the one the left pads hold.

    ``cylinder``: radius ``r``. ``square``: a square prism of half-width ``r``. ``shouldered``:
    a cylinder of radius ``r`` up to 0.6 ``h``, a rounded shoulder (ellipsoid) and a narrow upper
    part (0.55 ``r``). ``flask``: a flat box, half-width ``r`` between the pads and 2.2 ``r``
    along the left hand's approach. Only ``bottle`` has contact pairs; the other geoms are seen by the camera.
    """
    blue = 'rgba="0.2 0.45 0.8 1"'
    if shape == "cylinder":
        return f'<geom name="bottle" type="cylinder" size="{r} {h / 2}" pos="0 0 {h / 2}" {blue}/>'
    if shape == "square":
        return f'<geom name="bottle" type="box" size="{r} {r} {h / 2}" pos="0 0 {h / 2}" {blue}/>'
    if shape == "shouldered":
        lo = 0.6 * h
        return (f'<geom name="bottle" type="cylinder" size="{r} {lo / 2}" pos="0 0 {lo / 2}" {blue}/>\n'
                f'      <geom name="shoulder" type="ellipsoid" size="{r} {r} {0.5 * r}" pos="0 0 {lo}" {blue}/>\n'
                f'      <geom name="upper" type="cylinder" size="{0.55 * r} {(h - lo) / 2}" pos="0 0 {(h + lo) / 2}" {blue}/>')
    if shape == "flask":
        return f'<geom name="bottle" type="box" size="{2.2 * r} {r} {h / 2}" pos="0 0 {h / 2}" {blue}/>'
    raise ValueError(f"unknown bottle shape {shape!r}; accepted: cylinder, square, shouldered, flask")

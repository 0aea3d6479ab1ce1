"""``stir`` (revolute3d): stir a pot with a ladle held by the right hand.

Scene (object frame = the pot's base, a mocap body ``obj_base``; the robot stands at -x):

- the pot: a flat bottom and a 12-sided wall of boxes (inner apothem ``radius``, height
  ``height``) with a handle on the +y side that the left hand pinches from above;
- the ladle: a round bowl (sphere) on a shaft (capsule) with a thick grip (box, for the
  pads) at the top, standing upright in the pot on a small foot (two crossed capsules),
  its bowl ``r_s`` from the axis on the robot's side. It is a free rigid body (three slide
  joints and a ball joint, frictionless and undamped, relative to the pot's base: a free
  joint must be a top-level body in MuJoCo, and its world-frame ``qpos0`` would not follow
  the sampled pot pose, see ``screwjax/engines._initial_qpos``). Nothing holds it but the
  right pads' contact and friction: wrenched out of the pads, the finger gap / pad touch
  sensors report ``grasp_lost``;
- the contents ("beans", 3 cm deep): one rigid body on a hinge about the pot's axis with
  dry friction (``friction``, N m) and viscous damping (N m s), whose paddle sits just
  ahead of the bowl. Sweeping the contents round the pot is what the bowl pushes against,
  so the correct motion is not force-free and ``low_force`` means something: a ladle that
  circles without sweeping the contents (a circle that misses the axis, or a bowl lifted
  out of the beans) feels only its own inertia.

With the true axis (the pot's axis, vertical) the hand, whose orientation revolute3d keeps
fixed, carries the upright ladle once round the pot and the bowl sweeps the contents.
Success: the bowl's centre sweeps >= 300 deg around the pot's axis while inside the pot
(below the rim, inside the wall), from a ``framepos`` sensor of the bowl in the pot frame;
``progress`` = swept angle / 300 deg. ``theta_total`` = 2 pi.

The bowl's rest radius leaves room for how the impedance hand follows a circle: an
effective ~11 kg, ~12 rad/s, zeta ~0.35 system (measured), it runs the 1.2 s circle ~15 %
wider than commanded (``HAND_CIRCLE_GAIN``), so the commanded circle is that much smaller
than the free space between bowl and wall.

Why a wrong axis fails (physics, not a rule):

- tilted axis: the circle tilts; where it goes down the bowl is driven into the bottom
  (a compliant contact, the beans under the foot: 3 kN/m) and the F/T wrench rises to
  ``high_force`` (25 deg: ~4 cm deep, at once; 5 deg: 4-9 mm, at the deepest point
  half-way round). Where the tilt *lifts* the bowl, 25 deg takes it out of the 3 cm of
  beans (``low_force``) while 5 deg (9 mm lift at most) still stirs and succeeds;
- axis shifted away from the bowl's start or sideways: the circle grows and the bowl hits
  the wall (``high_force``; 4 cm at once, 1 cm where the circle meets the wall);
- axis shifted towards the bowl's start: the circle shrinks; 4 cm and it no longer goes
  round the axis: the paddle is pushed a little and left behind (``low_force``, no sweep);
  1 cm still goes round, hitting the wall on the far side late (or succeeding).

Thresholds (instance 0, wrench traces from ``/tmp/tasks_b_check.py``; the wrench norm counts
torque / 0.1 m and the bowl is ~0.2 m below the F/T site, so a force at the bowl reads
about 2.2 times larger): the true stir reads 3.3 N mean, 4.4 N peak (instances 1-3: peaks
3.8-5.2 N); a ladle moving without load 0.3-0.7 N; a 5 deg tilt into the bottom peaks
7.0-9.2 N, a wall hit 6.5-33 N. ``low_force`` = 1.2 N sits between free motion and
stirring; ``high_force`` = 6.5 N is 1.5x the true peak and below the slightly-wrong peaks.
``min_gap_r`` = 0.014 m is half the grip's thickness (0.028 m), ``min_gap_l`` = 0.01 m
half the handle's (0.02 m).
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from screwjax.episode import Timing
from screwjax.reward import Thresholds
from screwjax.screw import ScrewAction
from tasks.base import ObjectParts, Task
from tasks import gripper

N_WALL = 12
WALL_T = 0.008  # m, wall thickness
BOTTOM_T = 0.01  # m, bottom thickness (its top is at z = BOTTOM_T)
TIP_R = 0.012  # m, ladle bowl radius (a sphere)
SHAFT_R = 0.005  # m, radius of the shaft (a capsule) below the grip
GRIP_HW = 0.008  # m, half-width of the grip section (hand x)
FOOT_R, FOOT_HL = 0.004, 0.010  # m: the ladle stands on a foot of two crossed capsules
# (rounded: a flat box foot catches its edges on the bottom when the ladle tilts in the pads)
PADDLE_H = 0.03  # m, height of the contents' paddle above the bottom
PADDLE_GAP = 0.0015  # m, between the bowl and the paddle at rest
GRIP_HT = 0.014  # m, half-thickness of the handle's grip section between the pads: gap 0.028 m
# (the finger servo's force is kp * travel: a thin handle would be held with only ~7 N)
GRASP_ABOVE_RIM = 0.035  # m, pinch point above the rim
HAND_CIRCLE_GAIN = 1.15  # measured: followed / commanded circle radius at 2 pi per 1.2 s
SWEEP_GOAL = np.deg2rad(300.0)  # rad
# Left hand: pinch the handle from above, pads closing along the object x axis.
R_LEFT = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]], float)  # columns: hand x, y, z


def _geometry(p: dict) -> dict:
    """Derived ladle geometry (object frame, m): the ladle stands upright on its foot."""
    R, H = p["radius"], p["height"]
    r_s = (R - TIP_R - p["margin"]) / HAND_CIRCLE_GAIN  # bowl centre's distance from the axis
    z_t = BOTTOM_T + TIP_R  # bowl centre height (the bowl's lowest point is on the bottom)
    z_g = H + GRASP_ABOVE_RIM
    return dict(r_s=r_s, z_t=z_t, z_g=z_g, L_low=z_g - z_t, x_g=-r_s, L_up=0.04)


class Stir(Task):
    """The ``stir`` task: stir a pot with a ladle held by the right hand.

    Scene, success, thresholds and how a wrong axis fails: the module docstring.
    """

    name = "stir"
    kind = "revolute3d"
    theta_total = float(2 * np.pi)  # rad: one full turn of the bowl around the pot
    # see the module docstring (Thresholds)
    thresholds = Thresholds(low_force=1.2, high_force=6.5, min_gap_l=0.01, min_gap_r=0.014)
    # A slower approach (0.6 s instead of 0.16 s): the impedance-controlled hand lags its
    # target by ~2 cm at the default speed and rings ~1 cm past it; the fingers would close
    # while it still slides down the grip, ramming the free ladle into the pot's bottom
    # (it bounces out of the pads).
    timing = Timing(approach=150)
    obj_sensors = ("ladle_tip", "beans_turn")
    instances = (
        dict(radius=0.075, height=0.09, margin=0.006, friction=0.015, damping=0.01),  # training pot
        dict(radius=0.065, height=0.08, margin=0.006, friction=0.012, damping=0.009),
        dict(radius=0.090, height=0.10, margin=0.007, friction=0.015, damping=0.01),
        dict(radius=0.080, height=0.12, margin=0.006, friction=0.015, damping=0.01),
    )

    def object_parts(self, p):
        R, H = p["radius"], p["height"]
        g = _geometry(p)
        Ro = R + WALL_T
        half_side = Ro * np.tan(np.pi / N_WALL) + 0.002
        wall_h = (H - BOTTOM_T) / 2
        walls = []
        for k in range(N_WALL):
            a = 2 * np.pi * k / N_WALL
            c, s = np.cos(a), np.sin(a)
            rc = R + WALL_T / 2
            walls.append(f'<geom name="wall{k}" type="box" size="{WALL_T / 2} {half_side:.5f} {wall_h:.5f}" '
                         f'pos="{rc * c:.5f} {rc * s:.5f} {BOTTOM_T + wall_h:.5f}" euler="0 0 {a:.6f}" '
                         f'rgba="0.55 0.55 0.6 1"/>')
        L_low, L_up = g["L_low"], g["L_up"]
        # Paddle: a radial blade just ahead (CCW: -y at angle pi) of the bowl.
        r_in, r_out = 0.012, R - 2 * TIP_R
        pad_t = 0.002
        y_p = -(TIP_R + PADDLE_GAP + pad_t)
        body = f"""
    <body name="obj_base" mocap="true" pos="0.45 0 0">
      <geom name="bottom" type="box" size="{Ro:.5f} {Ro:.5f} {BOTTOM_T / 2}" pos="0 0 {BOTTOM_T / 2}" rgba="0.5 0.5 0.55 1"/>
      {chr(10).join(walls)}
      <geom name="handle" type="box" size="0.01 0.035 0.012" pos="0 {Ro + 0.033:.5f} {H - 0.015:.5f}" rgba="0.2 0.2 0.2 1"/>
      <site name="pot_axis" pos="0 0 {BOTTOM_T}" size="0.004"/>
      <body name="beans" pos="0 0 {BOTTOM_T}">
        <joint name="beans_turn" type="hinge" axis="0 0 1" frictionloss="{p['friction']}" damping="{p['damping']}" armature="0.0002"/>
        <inertial pos="0 0 0.01" mass="0.05" diaginertia="5e-5 5e-5 5e-5"/>
        <geom name="paddle" type="box" size="{(r_out - r_in) / 2:.5f} {pad_t} {PADDLE_H / 2}" pos="{-(r_in + r_out) / 2:.5f} {y_p:.5f} {PADDLE_H / 2}" rgba="0.6 0.35 0.2 1"/>
      </body>
      <body name="ladle" pos="{g['x_g']:.6f} 0 {g['z_g']:.6f}">
        {gripper.free_body_joints("ladle")}
        <geom name="shaft" type="capsule" fromto="0 0 {-L_low:.5f} 0 0 {L_up:.5f}" size="{SHAFT_R}" mass="0.02" rgba="0.85 0.75 0.55 1"/>
        <geom name="grip" type="box" size="{GRIP_HT} {GRIP_HW} 0.03" pos="0 0 0" mass="0.01" rgba="0.35 0.2 0.1 1"/>
        <geom name="bowl" type="sphere" size="{TIP_R}" pos="0 0 {-L_low:.5f}" mass="0.03" rgba="0.85 0.75 0.55 1"/>
        <geom name="foot_x" type="capsule" size="{FOOT_R} {FOOT_HL}" pos="0 0 {-L_low - TIP_R + FOOT_R:.5f}" euler="0 1.5707963 0" mass="0.03" rgba="0.8 0.7 0.5 1"/>
        <geom name="foot_y" type="capsule" size="{FOOT_R} {FOOT_HL}" pos="0 0 {-L_low - TIP_R + FOOT_R:.5f}" euler="1.5707963 0 0" mass="0.03" rgba="0.8 0.7 0.5 1"/>
        <site name="ladle_tip" pos="0 0 {-L_low:.5f}" size="0.003"/>
      </body>
    </body>"""
        fr = 'condim="3" friction="0.3 0.3 0.005 0.0001 0.0001" solref="0.006 1" solimp="0.95 0.99 0.001"'
        # The ladle's foot stands in the beans on the bottom: a compliant contact (direct
        # stiffness/damping, 3 kN/m). A stiff one has to stop the whole held hand (an ~11 kg
        # effective mass behind the impedance) on every mm the hand bobs: 20 N spikes.
        soft = 'condim="1" solref="-3000 -60" solimp="0.95 0.99 0.001"'
        pairs = [gripper.pad_pairs("l", ["handle"]),
                 gripper.pad_pairs("r", ["grip"]),
                 *[f'<pair geom1="{f}" geom2="bottom" {soft}/>' for f in ("foot_x", "foot_y")],
                 f'<pair geom1="bowl" geom2="paddle" condim="3" friction="0.1 0.1 0.005 0.0001 0.0001" solref="0.03 1" solimp="0.95 0.99 0.001"/>']
        pairs += [f'<pair geom1="bowl" geom2="wall{k}" {fr}/>' for k in range(N_WALL)]
        sensors = ('<framepos name="ladle_tip" objtype="site" objname="ladle_tip" reftype="site" refname="pot_axis"/>\n'
                   '<jointpos name="beans_turn" joint="beans_turn"/>')
        return ObjectParts(body, "\n".join(pairs), sensors=sensors)

    def true_action_local(self, p):
        g = _geometry(p)
        R, H = p["radius"], p["height"]
        # The hand circles the pot's axis shifted by the hand-to-bowl offset, so the bowl
        # circles the pot's centre.
        return ScrewAction(g_l=jnp.array([0.0, R + WALL_T + 0.04, H - 0.015]),
                           g_r=jnp.array([g["x_g"], 0.0, g["z_g"]]),
                           s_hat=jnp.array([0.0, 0.0, 1.0]),
                           q=jnp.array([0.0, 0.0, g["z_g"]]), kind=self.kind)

    def grasp_rotations_local(self, p):
        # Top grasp of the upright grip, pads closing radially (object x).
        R_r = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]], float)
        return R_LEFT, R_r

    # ----- success / progress from the bowl's swept angle --------------------------------
    def _sweep(self, obj, p):
        x, y, z = obj[:, 0], obj[:, 1], obj[:, 2]
        ang = jnp.arctan2(y, x)
        d = jnp.diff(ang, prepend=ang[:1])
        d = jnp.mod(d + jnp.pi, 2 * jnp.pi) - jnp.pi
        inside = (z < p["height"] - BOTTOM_T) & (jnp.hypot(x, y) < p["radius"])
        return jnp.cumsum(jnp.where(inside, d, 0.0))

    def success(self, obj, p):
        return self._sweep(obj, p) >= SWEEP_GOAL

    def progress(self, obj, p):
        return jnp.clip(self._sweep(obj, p) / SWEEP_GOAL, 0.0, 1.0)

"""The shared embodiment: two floating parallel-jaw grippers, as MJCF snippets.

Each hand is a free body (the wrist) pulled toward a mocap *target* by a soft weld whose
stiffness and damping are given directly (negative ``solref``), which acts as a
Cartesian impedance controller: the hand tracks its target in free space and, when the
object resists, deviates from it with a restoring force of about ``WELD_STIFFNESS`` N/m.
Wrenches therefore come from the physics: the right hand's 6-axis force-torque sensor
sits on a site of the ``r_hand`` body, a rigid child of the wrist, and measures what
passes between them (contacts on the pads plus the hand's own inertia).

Hand frame (both hands): origin at the pinch point between the two pads, ``+z`` is the
approach direction (palm -> fingertips), the pads close along ``y``. Units: m, kg, N.

Contacts are explicit ``<pair>`` elements between pads and the object parts a hand may
touch; every other geom has ``contype = conaffinity = 0`` so MJX only tests those pairs.
"""
from __future__ import annotations

PAD_RADIUS = 0.008  # m, capsule pads
PAD_HALF_LENGTH = 0.015  # m, along the hand's z
FINGER_RANGE = 0.05  # m, travel of each finger from closed (0) to open
FINGER_OPEN = 0.045  # m, each finger's target when open
FINGER_KP = 1500.0  # N/m, finger position servo
FINGER_FORCE = 30.0  # N, force limit of each finger (grip force)
# Impedance weld. MuJoCo's soft-constraint spring is  k_eff = d k / ((1 - d) w)  with w the
# body's invweight0, so with impedance d = 0.9 these values give (measured by
# a static deflection test) about 1.6 kN/m translational and 30 N m/rad rotational
# stiffness. The damping is light: a step response overshoots by about 30 % (measured),
# which the episode's approach hold lets settle before the fingers close.
WELD_SOLREF = (-158.6, -8.6)
WELD_IMPEDANCE = 0.9
WELD_TORQUESCALE = 4.77
FT_OFFSET = 0.10  # m behind the pinch point, where a real wrist sensor would sit
# A <pair>'s friction has five numbers: tangent 1, tangent 2, torsion (m), roll 1, roll 2 (m).
PAD_FRICTION = "1.2 1.2 0.02 0.0001 0.0001"

HANDS = ("l", "r")


def _finger(p: str, f: str, sign: str, rgba: str) -> str:
    """MJCF of finger ``f`` (``"a"`` opens along +y, ``"b"`` along -y: ``sign`` "" or "-")."""
    r, hl = PAD_RADIUS, PAD_HALF_LENGTH
    return f"""        <body name="{p}_f{f}" pos="0 {sign}{r} 0" gravcomp="1">
          <joint name="{p}_f{f}" type="slide" axis="0 {sign}1 0" range="0 {FINGER_RANGE}" damping="20" armature="0.01"/>
          <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
          <geom name="{p}_pad_{f}" type="capsule" fromto="0 0 -{hl} 0 0 {hl}" size="{r}" contype="0" conaffinity="0" rgba="0.15 0.15 0.15 1"/>
          <geom name="{p}_link_{f}" type="box" size="0.006 0.004 0.012" pos="0 {sign}0.008 -{hl + 0.012}" contype="0" conaffinity="0" rgba="{rgba}"/>
          <site name="{p}_touch_{f}" type="capsule" fromto="0 0 -{hl} 0 0 {hl}" size="{r + 0.002}" rgba="0 0 0 0"/>
        </body>"""


def free_body_joints(name: str) -> str:
    """Three slides and a ball joint (frictionless, undamped) for body ``name``: a free
    rigid body nested inside a task's object (a ``<freejoint>`` must be a top-level body,
    and its world-frame ``qpos0`` would not follow the sampled object pose)."""
    return "\n".join(
        [f'<joint name="{name}_{a}" type="slide" axis="{v}" damping="0" armature="0"/>'
         for a, v in (("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1"))]
        + [f'<joint name="{name}_rot" type="ball" damping="0" armature="0"/>'])


def hand_body(p: str, pos: str = "0 0 0.5", quat: str = "1 0 0 0", rgba: str = "0.3 0.3 0.35 1") -> str:
    """MJCF of one hand (prefix ``p`` in ``{"l", "r"}``) as a world child with a free joint."""
    r, hl = PAD_RADIUS, PAD_HALF_LENGTH
    return f"""
    <body name="{p}_target" mocap="true" pos="{pos}" quat="{quat}"/>
    <body name="{p}_wrist" pos="{pos}" quat="{quat}" gravcomp="1">
      <freejoint name="{p}_free"/>
      <inertial pos="0 0 -0.08" mass="0.8" diaginertia="0.003 0.003 0.002"/>
      <body name="{p}_hand" gravcomp="1">
        <inertial pos="0 0 -0.05" mass="0.2" diaginertia="0.0005 0.0005 0.0005"/>
        <site name="{p}_ft" pos="0 0 -{FT_OFFSET}" size="0.012" rgba="0.9 0.5 0.1 1"/>
        <geom name="{p}_palm" type="box" size="0.02 0.06 0.012" pos="0 0 -{hl + 0.03}" contype="0" conaffinity="0" rgba="{rgba}"/>
        <geom name="{p}_wristgeom" type="cylinder" size="0.025 0.03" pos="0 0 -{FT_OFFSET + 0.02}" contype="0" conaffinity="0" rgba="{rgba}"/>
{_finger(p, "a", "", rgba)}
{_finger(p, "b", "-", rgba)}
      </body>
    </body>"""


def hand_equalities(p: str) -> str:
    """MJCF ``<equality>`` entry of hand ``p`` (``l`` or ``r``): the weld of its wrist to its mocap
    target that acts as the impedance controller."""
    return (f'<weld name="{p}_impedance" body1="{p}_wrist" body2="{p}_target" '
            f'solref="{WELD_SOLREF[0]} {WELD_SOLREF[1]}" solimp="{WELD_IMPEDANCE} {WELD_IMPEDANCE} 0.001" '
            f'torquescale="{WELD_TORQUESCALE}"/>')


def hand_actuators(p: str) -> str:
    """MJCF ``<actuator>`` entries of hand ``p`` (``l`` or ``r``): a position servo per finger."""
    return "\n".join(
        f'<position name="{p}_{f}" joint="{p}_{f}" kp="{FINGER_KP}" ctrlrange="0 {FINGER_RANGE}" '
        f'forcerange="-{FINGER_FORCE} {FINGER_FORCE}"/>' for f in ("fa", "fb"))


def hand_sensors(p: str) -> str:
    """Finger proprioception and pad touch for both hands; the F/T sensor only on the right."""
    s = [f'<jointpos name="{p}_fa_pos" joint="{p}_fa"/>', f'<jointpos name="{p}_fb_pos" joint="{p}_fb"/>',
         f'<touch name="{p}_touch_a" site="{p}_touch_a"/>', f'<touch name="{p}_touch_b" site="{p}_touch_b"/>']
    if p == "r":
        s = [f'<force name="r_force" site="r_ft"/>', f'<torque name="r_torque" site="r_ft"/>',
             f'<framequat name="r_ft_quat" objtype="site" objname="r_ft"/>'] + s
    return "\n".join(s)


def pad_pairs(p: str, geoms: list[str], friction: str = PAD_FRICTION, condim: int = 4,
              solref: str = "0.008 1", solimp: str = "0.95 0.99 0.001") -> str:
    """Explicit contact pairs between both pads of hand ``p`` and each geom in ``geoms``.

    ``friction`` must have five numbers (a pair's friction is anisotropic: with three, the
    second tangent direction would get the torsional value)."""
    if len(friction.split()) != 5:
        raise ValueError(f"pad friction needs 5 numbers (tangent1 tangent2 torsion roll1 roll2), got {friction!r}")
    return "\n".join(
        f'<pair geom1="{p}_pad_{s}" geom2="{g}" condim="{condim}" friction="{friction}" solref="{solref}" solimp="{solimp}"/>'
        for g in geoms for s in ("a", "b"))


# The scene's Newton solver caps (iterations, line-search iterations). MuJoCo C averages about
# one iteration a step on these tasks; see Task.with_solver for the what-if of other caps.
SOLVER_ITERATIONS = (4, 8)


def scene_xml(name: str, object_body: str, pairs: str, extra_equality: str = "",
              extra_sensors: str = "", timestep: float = 0.004, extra_default: str = "",
              solver: tuple[int, int] = SOLVER_ITERATIONS) -> str:
    """Full MJCF: options, table, light, camera, the two hands, the task's object and pairs.
    ``solver``: the Newton solver's caps (iterations, line-search iterations).

    ``object_body`` must contain a mocap body named ``obj_base`` (the object's base,
    clamped to the table; its pose is part of the state) and the task's moving parts.
    """
    return f"""<mujoco model="{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast" solver="Newton" iterations="{solver[0]}" ls_iterations="{solver[1]}" cone="pyramidal">
    <flag warmstart="enable"/>
  </option>
  <visual><global offwidth="640" offheight="480"/><quality shadowsize="2048"/></visual>
  <default>
    <geom contype="0" conaffinity="0"/>
    {extra_default}
  </default>
  <worldbody>
    <light pos="0.4 -0.4 1.6" dir="-0.2 0.3 -1" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <light pos="-0.5 0.5 1.2" dir="0.3 -0.3 -1" diffuse="0.4 0.4 0.4" castshadow="false"/>
    <geom name="table" type="plane" size="1 1 0.05" rgba="0.82 0.76 0.66 1"/>
    <camera name="head" pos="-0.55 0 0.75" xyaxes="0 -1 0 0.6 0 0.8" fovy="58"/>
    <camera name="front" pos="0.75 -0.75 0.65" xyaxes="0.707 0.707 0 -0.35 0.35 0.87" fovy="45"/>
    {object_body}
    {hand_body("l", rgba="0.25 0.35 0.6 1")}
    {hand_body("r", rgba="0.6 0.3 0.25 1")}
  </worldbody>
  <contact>
    {pairs}
  </contact>
  <equality>
    {hand_equalities("l")}
    {hand_equalities("r")}
    {extra_equality}
  </equality>
  <actuator>
    {hand_actuators("l")}
    {hand_actuators("r")}
  </actuator>
  <sensor>
    {hand_sensors("r")}
    {hand_sensors("l")}
    {extra_sensors}
  </sensor>
</mujoco>"""

"""The single parameter table of the project's BRUCE model (v0.0.7 numbers, see /work/shared/bruce/FACTS.md).

Every number that enters ``bruce.urdf``, ``bruce.xml``, ``scene.xml`` and ``bruce.json`` is written here once;
``generate.py`` derives the model files from it. Plain data only: no file I/O, no third-party imports.

Units: m, rad, kg, kg m^2, N m, s.

Conventions of the table (those of the official v0.0.7 description):

* Every joint origin is ``(xyz, rpy)`` in the parent link frame, URDF rpy (fixed-axis roll, pitch, yaw,
  ``R = Rz(yaw) Ry(pitch) Rx(roll)``), and every joint rotates about the local z axis of its child frame.
* Link inertials are ``(mass, CoM xyz in the link frame, inertia about the CoM in link axes)``, the inertia
  given as ``(ixx, ixy, ixz, iyy, iyz, izz)``.
* The right-angle rotations tabulated as 1.5708 in the official files are taken as exactly pi/2 (the official
  rounding leaves the axes 3.7e-6 rad off and the feet not exactly level; the intent is a right angle).

The foot (ankle_pitch_link) is the one frame the generator re-expresses: the official ankle-pitch child frame
has x down, y forward, z to the right at q = 0, while the controller's foot frame (in which the toe/heel
points and "foot level" are stated) has the base axes at q = 0. ``FOOT_FRAME_FROM_OFFICIAL`` below records
that constant rotation; the generated models use the base-aligned foot frame, with the foot inertial rotated
accordingly and the ankle axis expressed as local -y. The physics is unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

HALF_PI = math.pi / 2

MODEL_NAME = "bruce"
MODEL_VERSION = "0.2.0"  # this project's model version (see CHANGELOG.md); the source kinematics are v0.0.7
SOURCE_KINEMATICS = "BRUCE v0.0.7"
MUJOCO_VERSION = "4.0.1"  # the MuJoCo release the MJCF was written and tested against


@dataclass(frozen=True)
class Inertial:
    """Rigid-body inertial of a link.

    Attributes:
        mass: [kg].
        com: centre of mass in the link frame [m].
        inertia: (ixx, ixy, ixz, iyy, iyz, izz) about the CoM, link axes [kg m^2].
    """

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Joint:
    """A joint of the official kinematic tree (revolute about its local z).

    Attributes:
        name: joint name.
        parent: parent link.
        child: child link.
        xyz: origin position in the parent link frame [m].
        rpy: origin orientation in the parent link frame (URDF roll, pitch, yaw) [rad].
        lower: lower position limit [rad].
        upper: upper position limit [rad].
        actuated: True for the 10 torque-controlled leg joints; False for the arm servos, which the models
            weld at ``ARM_NOMINAL_POSE``.
    """

    name: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    lower: float
    upper: float
    actuated: bool


# ----------------------------------------------------------------------------------------------------------
# Masses, CoMs (link frame) and inertias about the CoM (link axes), FACTS.md "Masses, CoMs ...".

# The hip-pitch shaft: the controller's parameter table gives 0.0129553 kg, the Gazebo file 0.05 kg. This
# model uses the controller's figure (total mass 4.4497 kg, the figure the official controller is tuned for).
HIP_SHAFT_MASS_CONTROLLER = 0.0129553
HIP_SHAFT_MASS_GAZEBO = 0.05
HIP_SHAFT_MASS = HIP_SHAFT_MASS_CONTROLLER

BASE_LINK = "base_link"

LINK_INERTIALS: dict[str, Inertial] = {
    BASE_LINK: Inertial(
        1.31689,
        (0.022596, -0.000113, 0.061401),
        (0.0133543, -3.36e-06, 0.00182725, 0.0102363, -1.163e-05, 0.005471),
    ),
    # right leg
    "hip_yaw_link_r": Inertial(
        0.637563,
        (3e-06, -0.000248, 0.005224),
        (0.00048541, 1.12e-06, 1.74e-06, 0.00161689, -7.02e-06, 0.00152129),
    ),
    "hip_pitch_link_r": Inertial(HIP_SHAFT_MASS, (0.0, 7e-06, 0.0), (9.1e-07, 0.0, 0.0, 9.1e-07, 0.0, 4.7e-07)),
    "hip_roll_link_r": Inertial(
        0.663519, (0.139, 0.000373, -0.00649), (0.000442, 7.29e-05, -0.000291, 0.016, 1.11e-06, 0.0157)
    ),
    "knee_pitch_link_r": Inertial(
        0.0956654,
        (0.072931, 0.017464, 0.002164),
        (0.00010962, 5.28e-05, 1.57e-05, 0.00101941, -6.68e-06, 0.00108317),
    ),
    "ankle_pitch_link_r": Inertial(
        0.0276265, (0.012078, 0.001975, 0.000295), (2.04e-05, 2.87e-06, -3e-08, 6.2e-06, -2.4e-07, 2.59e-05)
    ),
    # left leg
    "hip_yaw_link_l": Inertial(
        0.637386, (0.0, -0.000208, 0.00528), (0.0004852, 0.0, -1.6e-07, 0.0016181, -7.5e-06, 0.00152105)
    ),
    "hip_pitch_link_l": Inertial(HIP_SHAFT_MASS, (0.0, 7e-06, 0.0), (9.1e-07, 0.0, 0.0, 9.1e-07, 0.0, 4.7e-07)),
    "hip_roll_link_l": Inertial(
        0.663519, (0.139, -0.000373, -0.00649), (0.000442, -7.29e-05, -0.000291, 0.016, -1.11e-06, 0.0157)
    ),
    "knee_pitch_link_l": Inertial(
        0.0952654,
        (0.0731, 0.01781, -0.002198),
        (0.00010799, 5.26e-05, -1.74e-05, 0.00101705, 6.07e-06, 0.0010792),
    ),
    "ankle_pitch_link_l": Inertial(
        0.0274829, (0.01234, 0.00253, -0.000304), (2.04e-05, 2.91e-06, 3e-08, 6.27e-06, 2.4e-07, 2.6e-05)
    ),
    # right arm
    "shoulder_pitch_link_r": Inertial(
        0.0493169, (0.0, -0.000383, -0.014137), (2.507e-05, 0.0, 0.0, 2.403e-05, 1.8e-07, 8.32e-06)
    ),
    "shoulder_roll_link_r": Inertial(
        0.024,
        (0.057094, -0.004195, 0.000937),
        (7.75e-06, -6.9e-06, 2.62e-06, 0.00012556, -1.1e-07, 0.00012619),
    ),
    "elbow_link_r": Inertial(0.0524404, (0.021788, 0.0, 0.00036), (7.53e-06, 0.0, 1.8e-07, 7.261e-05, 0.0, 7.103e-05)),
    # left arm
    "shoulder_pitch_link_l": Inertial(
        0.0493169, (0.0, 0.000383, -0.014137), (2.507e-05, 0.0, 0.0, 2.403e-05, -1.8e-07, 8.32e-06)
    ),
    "shoulder_roll_link_l": Inertial(
        0.0313652,
        (0.057094, 0.004195, 0.000942),
        (1.013e-05, 9.02e-06, 3.42e-06, 0.00016409, 1.5e-07, 0.00016491),
    ),
    "elbow_link_l": Inertial(0.0524404, (0.021788, 0.0, 0.00036), (7.53e-06, 0.0, 1.8e-07, 7.261e-05, 0.0, 7.103e-05)),
}

TOTAL_MASS_EXPECTED = 4.4497  # FACTS.md total with the controller's hip shafts [kg]

# ----------------------------------------------------------------------------------------------------------
# Kinematics (FACTS.md "Frames and kinematic chain", v0.0.7). Left mirrors right in y where FACTS says so.

HIP_Y = 0.075855745  # exact hip lateral offset [m]
THIGH = 0.204949408  # hip centre to knee axis [m]
SHANK = 0.199880614  # knee axis to ankle axis [m]

# Controller joint limits (FACTS.md "Limits and actuation").
HIP_YAW_LIMIT = (-HALF_PI, HALF_PI)
HIP_PITCH_LIMIT = (-0.40, 2.50)
HIP_ROLL_LIMIT = (-math.pi / 4, math.pi / 4)
KNEE_LIMIT = (-2.50, 0.00)
ANKLE_LIMIT = (-1.50, 1.50)
SHOULDER_PITCH_LIMIT = (-math.pi, math.pi)
SHOULDER_ROLL_LIMIT_R = (-HALF_PI, 1.9)
SHOULDER_ROLL_LIMIT_L = (-1.9, HALF_PI)
ELBOW_LIMIT = (-2.3, 2.3)


def _leg(side: str, sign: float) -> list[Joint]:
    """The five joints of one leg (sign = -1 right, +1 left: the lateral direction of the hip)."""
    return [
        Joint(f"hip_yaw_{side}", BASE_LINK, f"hip_yaw_link_{side}", (0.029216, sign * HIP_Y, -0.039765),
              (0.0, 0.0, -HALF_PI), *HIP_YAW_LIMIT, True),
        Joint(f"hip_pitch_{side}", f"hip_yaw_link_{side}", f"hip_pitch_link_{side}", (0.0, 0.0, 0.0),
              (0.0, HALF_PI, 0.0), *HIP_PITCH_LIMIT, True),
        Joint(f"hip_roll_{side}", f"hip_pitch_link_{side}", f"hip_roll_link_{side}", (0.0, 0.0, 0.0),
              (-HALF_PI, 0.0, 0.0), *HIP_ROLL_LIMIT, True),
        Joint(f"knee_pitch_{side}", f"hip_roll_link_{side}", f"knee_pitch_link_{side}", (THIGH, 0.0, 0.0),
              (HALF_PI, 0.0, 0.0), *KNEE_LIMIT, True),
        Joint(f"ankle_pitch_{side}", f"knee_pitch_link_{side}", f"ankle_pitch_link_{side}", (SHANK, 0.0, 0.0),
              (0.0, 0.0, 0.0), *ANKLE_LIMIT, True),
    ]  # fmt: skip


ARM_JOINTS_R = [
    Joint("shoulder_pitch_r", BASE_LINK, "shoulder_pitch_link_r", (0.029216, -0.12375, 0.152985),
          (HALF_PI, -HALF_PI, 0.0), *SHOULDER_PITCH_LIMIT, False),
    Joint("shoulder_roll_r", "shoulder_pitch_link_r", "shoulder_roll_link_r", (0.0, 0.0, 0.0),
          (HALF_PI, -HALF_PI, 0.0), *SHOULDER_ROLL_LIMIT_R, False),
    Joint("elbow_r", "shoulder_roll_link_r", "elbow_link_r", (0.1146, -0.005, 0.005),
          (HALF_PI, 0.0, 0.0), *ELBOW_LIMIT, False),
]  # fmt: skip
ARM_JOINTS_L = [
    Joint("shoulder_pitch_l", BASE_LINK, "shoulder_pitch_link_l", (0.029216, 0.12375, 0.152985),
          (-HALF_PI, HALF_PI, 0.0), *SHOULDER_PITCH_LIMIT, False),
    # FACTS.md lists no left-side difference for shoulder roll: same origin and rpy as the right.
    Joint("shoulder_roll_l", "shoulder_pitch_link_l", "shoulder_roll_link_l", (0.0, 0.0, 0.0),
          (HALF_PI, -HALF_PI, 0.0), *SHOULDER_ROLL_LIMIT_L, False),
    Joint("elbow_l", "shoulder_roll_link_l", "elbow_link_l", (0.1146, 0.005, 0.005),
          (-HALF_PI, 0.0, 0.0), *ELBOW_LIMIT, False),
]  # fmt: skip

LEG_JOINTS_R = _leg("r", -1.0)
LEG_JOINTS_L = _leg("l", 1.0)

# Tree order = URDF/MJCF order = controller order for the legs (right then left, hip to ankle), then the arms.
JOINTS: list[Joint] = LEG_JOINTS_R + LEG_JOINTS_L + ARM_JOINTS_R + ARM_JOINTS_L
LEG_JOINT_NAMES: list[str] = [j.name for j in LEG_JOINTS_R + LEG_JOINTS_L]

FOOT_LINKS = {"right": "ankle_pitch_link_r", "left": "ankle_pitch_link_l"}

# Foot frame used by the models (base axes at q = 0) from the official ankle-pitch child frame (x down,
# y forward, z right at q = 0): columns are the official frame's axes in foot-frame coordinates. Exact signed
# permutation; generate.py checks it against the forward kinematics of the table.
FOOT_FRAME_FROM_OFFICIAL = ((0.0, 1.0, 0.0), (0.0, 0.0, -1.0), (-1.0, 0.0, 0.0))

# ----------------------------------------------------------------------------------------------------------
# Nominal poses (FACTS.md "Standing posture, CoM height").

# Arms, welded at the nominal pose in both models: (shoulder pitch, shoulder roll, elbow).
ARM_NOMINAL_POSE = {
    "shoulder_pitch_r": -0.7,
    "shoulder_roll_r": 1.3,
    "elbow_r": 2.0,
    "shoulder_pitch_l": 0.7,
    "shoulder_roll_l": -1.3,
    "elbow_l": -2.0,
}

# Stand, right leg [yaw, pitch, roll, knee, ankle]; the left negates yaw and roll.
STAND_RIGHT = (-0.0104, 0.5674, 0.0193, -0.9219, 0.3545)
STAND_LEFT = (0.0104, 0.5674, -0.0193, -0.9219, 0.3545)
STAND_POSTURE: dict[str, float] = dict(zip(LEG_JOINT_NAMES, STAND_RIGHT + STAND_LEFT, strict=True))
STAND_ANKLE_NOMINAL = {"right": (0.07, -0.07, -0.40), "left": (0.07, 0.07, -0.40)}  # in the base frame [m]

# ----------------------------------------------------------------------------------------------------------
# Feet and contacts (FACTS.md "Feet (point/line contact)").


@dataclass(frozen=True)
class ContactPointSpec:
    """A toe or heel contact point.

    Attributes:
        name: frame/site name.
        foot: "right" or "left".
        offset: position in the (base-aligned) foot frame [m]; it is the lowest point of the contact sphere.
    """

    name: str
    foot: str
    offset: tuple[float, float, float]


TOE_OFFSET = (0.050, 0.0, -0.024)
HEEL_OFFSET = (-0.035, 0.0, -0.024)
CONTACT_POINTS = [
    ContactPointSpec("right_toe", "right", TOE_OFFSET),
    ContactPointSpec("right_heel", "right", HEEL_OFFSET),
    ContactPointSpec("left_toe", "left", TOE_OFFSET),
    ContactPointSpec("left_heel", "left", HEEL_OFFSET),
]
FOOT_LENGTH = TOE_OFFSET[0] - HEEL_OFFSET[0]  # 0.085 m

CONTACT_SPHERE_RADIUS = 0.005
# Touch sensors count the contacts inside their site volume: a site a bit bigger than the sphere, same centre.
TOUCH_SITE_RADIUS = 0.006
CONTACT_FRICTION = (1.0, 0.005, 0.0001)  # sliding, torsional, rolling (MuJoCo); sliding 1.0 > WBC's mu = 0.5
CONTACT_SOLREF = (0.005, 1.0)  # time constant 5 ms = 5 physics steps, critically damped
CONTACT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)  # MuJoCo's default impedance curve
CONTACT_CONDIM = 3
CONTACT_PRIORITY = 1  # the foot spheres' parameters win against any floor/terrain geom

# ----------------------------------------------------------------------------------------------------------
# Actuation and joint dynamics (FACTS.md "Limits and actuation").

LEG_TORQUE_LIMIT = 10.5  # per leg actuator [N m] (30 A x 0.35 N m/A, 9:1)
HIP_DIFFERENTIAL_LIMIT = 21.0  # |tau_hip_pitch| + |tau_hip_roll| <= 21 [N m]
KNEE_ANKLE_LIMIT = 10.5  # |tau_ankle - tau_knee| <= 10.5 [N m]
# Joint-space box per leg joint [N m], implied by the actuators above (not a FACTS number of its own):
# - hip yaw has its own actuator: 10.5;
# - hip pitch and roll are driven by two 10.5 N m actuators through the cable differential, whose joint
#   torques obey |tau_pitch| + |tau_roll| <= 21: either joint alone reaches 21 when the other carries none;
# - the ankle actuator drives the ankle through the knee's 4-bar: tau_ankle is that actuator's torque (10.5) and
#   tau_knee - tau_ankle the knee actuator's (10.5), so the knee alone reaches 10.5 + 10.5 = 21.
# The box is the bounding box of the coupled polytope (the rows of bruce.json bind inside it). Until 2026-12-17
# the model clipped every leg joint at 10.5, half of what the hip and knee can give (docs/walking_diagnosis.md).
JOINT_TORQUE_LIMITS = {
    "hip_yaw": LEG_TORQUE_LIMIT,
    "hip_pitch": HIP_DIFFERENTIAL_LIMIT,
    "hip_roll": HIP_DIFFERENTIAL_LIMIT,
    "knee_pitch": LEG_TORQUE_LIMIT + KNEE_ANKLE_LIMIT,
    "ankle_pitch": LEG_TORQUE_LIMIT,
}


def joint_torque_limit(joint: str) -> float:
    """The joint-space torque box of a leg joint (``hip_pitch_r`` -> ``JOINT_TORQUE_LIMITS['hip_pitch']``)."""
    return JOINT_TORQUE_LIMITS[joint.rsplit("_", 1)[0]]


LEG_ARMATURE = 0.00182  # reflected actuator inertia per leg joint [kg m^2]
LEG_DAMPING = 0.002  # viscous joint damping per leg joint [N m s/rad]
# Not a FACTS number: URDF requires a velocity limit. Informative only; neither model enforces it.
LEG_VELOCITY_LIMIT = 30.0  # [rad/s]

# ----------------------------------------------------------------------------------------------------------
# IMU and simulation.

# FACTS.md places the IMU "in the torso" without coordinates: this model puts it at the base-link origin with
# the base axes (the estimator reads its frame from bruce.json, so the choice is consistent everywhere).
IMU_FRAME = "imu"
IMU_XYZ = (0.0, 0.0, 0.0)

TIMESTEP = 0.001  # [s], 1 kHz like the official simulation
INTEGRATOR = "implicitfast"

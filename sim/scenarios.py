"""The paper's scenarios as data: one record each, one runner (:mod:`sim.runner`).

A :class:`Scenario` says what the paper says (its words in ``paper``), what we chose where the
paper leaves a value open (``choices``: value and reason, every one an option of
:func:`apply_options` / the ``simulate`` command), and what is implausible about it as written
(``notes``). Geometry is relative, so a scenario runs on any robot file: the robot starts at
rest with its platform at the origin, heading +x, the arm in :func:`initial_configuration`;
circles start at the initial tool point and lie ahead of it; walls, obstacles and forces are
placed relative to the initial tool point, the circle's centre or the platform.

Section 4 (simulation, "a raw comparison" of velocity, torque and combined control) gives no
gains. We take the task gains the paper states for Section 5 (K_p = 1000, K_d = 160), K_n = 10
(with Section 5's K_n = 1 the 10 N segment force drives the null space into a singular arm and
the torque and combined runs diverge at t = 4.1 s and 3.4 s), and for the velocity controller's Eq. 23 a K_p of
6.5 s⁻¹: the slow pole of s² + 160 s + 1000, so that the three controllers' task errors decay
alike ("all three systems have similar responses", Section 4.1). The circles use W = I: under
the inertia weight the 50 g tip link takes the motion (kinetic energy is cheapest there), the arm
stretches and whips: at 1 kHz torque and combined control diverge at t = 0.18 s and 0.25 s (the
combined run tracks at 10 kHz) and velocity control loses the circle (AIAE 0.7 m) -- the paper's
own Section 5.1.1 complaint about the inertia weight. The wall and force
scenarios keep the inertia weight the paper discusses there (dynamic consistency).

Combined control multiplies Ĉ in Eq. 10 by [q̇_vc; q̇_t] (``coriolis_velocity =
"commanded_platform"``): the platform's integrated command, as printed, and the arm's measured
velocity. The printed arm part q̇_tc, an open integral of q̈_tc, drifts from the arm's real
velocity as soon as a force acts on the arm (in ``wall`` the arm then turns by 2.6 rad instead of
0.04 rad and presses with 43 N instead of 1 N);
``"measured"`` (Eq. 3, and Eq. 11's derivation) and ``"commanded"`` are options.

The velocity controller's per-joint velocity loops run in the arm joints' drives (PI servos at
the physics rate, like the platform's): the controller-side PID loops at 1 kHz must stay soft to
be stable on this strongly coupled light arm, and then let the tip link flip over under the
wall's force (``velocity_loops = "controller"`` runs them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from symbolic.errors import ScenarioError

from .servo import PlatformServo, VelocityServo
from .sonar import SonarRing

__all__ = [
    "CONTROLLERS",
    "SCENARIOS",
    "Circle",
    "ForceSpec",
    "Hold",
    "ObstacleSpec",
    "Scenario",
    "WallSpec",
    "apply_options",
    "check_controller",
    "check_robot",
    "get_scenario",
    "initial_configuration",
    "option_names",
    "scenario_names",
]

#: The controllers a scenario can be run with.
CONTROLLERS = ("velocity", "torque", "combined", "fixed")

#: The XR4000's data-sheet speeds (m/s) and accelerations (m/s²), for plausibility notes.
_XR4000_SPEED, _XR4000_ACCEL = 1.5, 1.5
#: Centripetal acceleration (in g) beyond which a reference is physically implausible for any mobile manipulator.
_IMPLAUSIBLE_G = 10.0

# Gains of the only set the paper states (Section 5.3), used everywhere (see the module docstring).
_KP, _KD, _KN = 1000.0, 160.0, 1.0
_KN4 = 10.0
_VELOCITY_KP = (_KD - math.sqrt(_KD**2 - 4 * _KP)) / 2  # slow root of s² + K_d s + K_p ≈ 6.51 s⁻¹
# The idealised simulations of Section 4 presume the platform tracks its velocity command;
# the real robot of Section 5 gets a servo of ordinary bandwidth.
_SERVO4 = PlatformServo(bandwidth_hz=100.0)
_SERVO5 = PlatformServo(bandwidth_hz=20.0)


@dataclass(frozen=True)
class Circle:
    """A circular reference: radius, period, laps, a smooth start.

    The circle starts at the initial tool point and its centre lies one radius ahead of it
    along the platform's heading, so it runs counter-clockwise away from the robot (the far
    side is 2 r from the start: a fixed arm meets its workspace boundary there when the
    circle is large). The angular rate rises from 0 to 2π/period over ``ramp_s`` seconds
    (quintic smoothstep, so r̈ is continuous); ``ramp_s = 0`` starts at full speed.
    """

    radius: float
    period: float
    laps: float = 1.0
    ramp_s: float = 0.0


@dataclass(frozen=True)
class Hold:
    """A point reference: the initial tool point moved by ``offset`` (m) over ``ramp_s`` (quintic)."""

    offset: tuple[float, float] = (0.0, 0.0)
    ramp_s: float = 0.0


@dataclass(frozen=True)
class WallSpec:
    """A wall: its surface passes through ``anchor`` + ``offset``; ``normal`` points out of it.

    ``anchor`` is ``"tool"`` (the initial tool point) or ``"centre"`` (the circle's centre).
    """

    anchor: str
    offset: tuple[float, float]
    normal: tuple[float, float]
    stiffness: float
    damping: float = 0.0


@dataclass(frozen=True)
class ObstacleSpec:
    """A cylinder at ``anchor`` + ``offset``; anchor ``"platform"`` (its start), ``"centre"`` or ``"tool"``."""

    name: str
    anchor: str
    offset: tuple[float, float]
    radius: float
    z_range: tuple[float, float]
    collides_with_arm: bool


@dataclass(frozen=True)
class ForceSpec:
    """A constant external force of ``magnitude`` N at ``point`` from ``start_s`` to ``stop_s``.

    ``direction`` is a world angle in degrees, or ``"normal"``: perpendicular (to the left)
    of the segment the point ends, at the initial configuration (for the platform, its heading's left).
    """

    point: str
    magnitude: float
    direction: float | str
    start_s: float = 0.0
    stop_s: float = math.inf


@dataclass(frozen=True)
class Scenario:
    """One of the paper's experiments, with every value it needs.

    Attributes:
        name, section: the fixed name and the paper's section.
        paper: what the paper says about it.
        controllers: the controllers the paper compares in it.
        duration_s: simulated time.
        reference: a :class:`Circle` or :class:`Hold`.
        kp, kd, kn: gains of Eqs. 7 and 8 (torque, combined, fixed).
        velocity_kp: K_p of Eq. 23 (velocity controller).
        velocity_loops: where the velocity controller's per-joint velocity loops on the arm run:
            ``"servo"`` (in the joints' drives, at the physics rate: ``arm_servo``) or
            ``"controller"`` (the PID loops of :mod:`numeric.velocity_loops`, at the control rate).
        arm_servo: the arm joints' velocity servo under velocity control (``velocity_loops="servo"``);
            ``None``: 50 Hz with integral ratio 0.25, lowered where the robot's coupled arm needs
            it (see :func:`sim.runner.arm_servo_for`).
        velocity_loop_hz: bandwidth of the controller's PID loops (``velocity_loops="controller"``);
            ``None``: :mod:`numeric.velocity_loops`' default.
        coriolis_velocity: the velocity Ĉ multiplies in Eq. 10 (``commanded_platform``,
            ``measured`` or ``commanded``; see the module docstring).
        weight, k: the generalized-inverse weight (``inertia``, ``scaled``, ...) and the scaled weight's k.
        rate_hz, substeps: control rate and physics steps per control period.
        servo: the platform's velocity servo.
        reach: where the tool starts, as a fraction of the way from the arm's shortest to its
            longest tool distance (see :func:`initial_configuration`).
        walls, obstacles, forces: the environment.
        sonar: the sonar ring (``None``: no sonar, no repulsion).
        repulsion_gain, repulsion_range: K_s (m/s) and d_so (m) of Section 5.2.1.
        seed: seed of the run's random generator (sonar noise).
        choices: value → reason for everything the paper leaves open.
        notes: plausibility and other remarks the report prints.
        spatial: (option, value, reason) applied on a spatial robot (a URDF/MJCF description)
            before the caller's options: where the paper's numbers are beyond any real arm
            (:func:`spatial_scenario`).
    """

    name: str
    section: str
    paper: str
    controllers: tuple[str, ...]
    duration_s: float
    reference: Circle | Hold
    kp: float = _KP
    kd: float = _KD
    kn: float = _KN
    velocity_kp: float = _VELOCITY_KP
    velocity_loops: str = "servo"
    arm_servo: VelocityServo | None = None
    velocity_loop_hz: float | None = None
    coriolis_velocity: str = "commanded_platform"
    weight: str = "inertia"
    k: float = 10.0
    rate_hz: float = 1000.0
    substeps: int = 1
    servo: PlatformServo = _SERVO5
    reach: float = 0.5
    walls: tuple[WallSpec, ...] = ()
    obstacles: tuple[ObstacleSpec, ...] = ()
    forces: tuple[ForceSpec, ...] = ()
    sonar: SonarRing | None = None
    repulsion_gain: float = 0.0
    repulsion_range: float = 0.5
    seed: int = 0
    choices: Mapping[str, str] = field(default_factory=dict, compare=False)
    notes: tuple[str, ...] = ()
    spatial: tuple[tuple[str, Any, str], ...] = field(default=(), compare=False)

    def circle_centre(self, tool0: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The circle's centre for an initial tool point (``None`` for a point reference)."""
        if isinstance(self.reference, Circle):
            tool0 = np.asarray(tool0, dtype=float)
            # One radius along world +x, in the horizontal plane (a spatial tool keeps its height).
            return tool0 + np.array([self.reference.radius] + [0.0] * (len(tool0) - 1))
        return None

    def plausibility(self) -> list[str]:
        """What is physically implausible in the scenario as written (empty when nothing).

        A circle faster than the XR4000 platform can move is flagged; one whose centripetal
        acceleration exceeds :data:`_IMPLAUSIBLE_G` g is flagged as physically implausible for
        any mobile manipulator (it is run as written all the same).
        """
        out = list(self.notes)
        ref = self.reference
        if isinstance(ref, Circle):
            omega = 2 * math.pi / ref.period
            speed, accel = ref.radius * omega, ref.radius * omega**2
            if speed > _XR4000_SPEED or accel > _XR4000_ACCEL:
                verdict = "physically implausible: " if accel > _IMPLAUSIBLE_G * 9.81 else ""
                out.append(
                    f"{verdict}the reference moves at {speed:.3g} m/s with {accel:.4g} m/s² centripetal acceleration "
                    f"({accel / 9.81:.3g} g); the XR4000 platform manages {_XR4000_SPEED} m/s and {_XR4000_ACCEL} m/s² "
                    "(its limits are off, as in the paper's idealised simulations)"
                )
        return out


# ----------------------------------------------------------------------------- the registry
_SECTION4_CHOICES = {
    "gains": f"K_p = {_KP:g}, K_d = {_KD:g} (Section 5.3's; Section 4 gives none), K_n = {_KN4:g} (with K_n = 1 the "
             "segment force drives torque and combined control into a singular arm: they diverge at 4.1 s and 3.4 s)",
    "velocity_kp": f"{_VELOCITY_KP:.3g} s⁻¹: the slow pole of s² + K_d s + K_p, so the controllers' errors decay alike (Section 4.1)",
    "velocity loops": "each arm joint's drive runs a PI velocity servo (50 Hz, integral ratio 0.25) at the physics "
                      "rate, like the platform's; with the controller-side PID loops of numeric.velocity_loops (20 Hz "
                      "at 1 kHz) the light tip link flips over under the wall's force and the slow circle's AIAE is "
                      "15 mm instead of 2 mm (option velocity_loops = controller)",
    "weight": "inertia (W = H): Section 4.3 speaks of 'using the inertia matrix as a weight'",
    "servo": "PI velocity servo, 100 Hz bandwidth, integral ratio 0.25, no delay, limits off (the paper's simulations are "
             "idealised: the platform is presumed to track its command)",
    "coriolis_velocity": "commanded_platform: Ĉ times [q̇_vc; q̇_t] in Eq. 10, the platform's integrated command as printed "
                         "and the arm's measured velocity; the printed arm integral q̇_tc drifts under a force on the arm "
                         "(wall: the arm turns 2.6 rad instead of 0.04; option: commanded, measured)",
    "initial configuration": "platform at the origin heading +x; arm bent in an even arc, tool straight ahead at half the arm's reach (option reach)",
}
_SECTION5_CHOICES = {
    "gains": "K_p = 1000, K_v = 160, K_n = 1 (Section 5.3)",
    "weight": "scaled, k = 10 (Section 5.1.1); the fixed arm uses its own H_t",
    "servo": "PI velocity servo, 20 Hz bandwidth, integral ratio 0.25, no delay, limits off (exposed: --servo-* options)",
    "coriolis_velocity": "commanded_platform: Ĉ times [q̇_vc; q̇_t] in Eq. 10, the platform's integrated command as printed "
                         "and the arm's measured velocity; the printed arm integral q̇_tc drifts under a force on the arm "
                         "(wall: the arm turns 2.6 rad instead of 0.04; option: commanded, measured)",
    "initial configuration": "platform at the origin heading +x; arm bent in an even arc, tool straight ahead at half the arm's reach (option reach)",
    "circle centre": "one radius ahead of the initial tool point, so the circle starts at the tool and runs away from the robot",
    "ramp": "the angular rate rises over a tenth of the period (quintic), so the robot starts at rest on a reference at rest",
}


#: The slow circle's period on spatial robots (s; see its ``spatial`` reason), the fast one's a quarter of it.
_SPATIAL_SLOW_PERIOD = 6.0

#: Choices every scenario on a spatial robot adds to its ``choices`` (:func:`spatial_scenario`).
SPATIAL_CHOICES = {
    "initial configuration (spatial robots)": "platform at the origin heading +x; the tool straight ahead of the arm's root "
                                              "at its height, at reach (option) of the arm's longest tool distance, the arm "
                                              "solved there nearest the middle of its joint ranges (sim.spatial_robot)",
    "gravity (spatial robots)": "on, as the description or robot file gives it; torque and combined control carry ĝ (Eqs. 24, "
                                "10), the velocity servos' integrators start holding the gravity torque of their joint",
    "collision proxies (spatial robots)": "a sphere on the tool and a cylinder of [base] radius for the footprint (the "
                                          "descriptions ship without meshes); the walls are springs on the tool point, as "
                                          "on the planar robot",
}


def _circle4(name: str, period: float, laps: float, paper: str, spatial: tuple[tuple[str, Any, str], ...] = ()) -> Scenario:
    return Scenario(
        spatial=spatial,
        name=name, section="4.2", paper=paper, controllers=("velocity", "torque", "combined"),
        duration_s=laps * period + period / 20, reference=Circle(1.0, period, laps, period / 10),
        kn=_KN4, servo=_SERVO4, weight="identity",
        choices={**_SECTION4_CHOICES,
                 "weight": "identity (W = I) for all three: under the inertia weight the 50 g tip link takes the motion and "
                           "the arm stretches and whips: torque and combined control diverge at 0.18 s and 0.25 s at 1 kHz "
                           "(combined tracks at 10 kHz), velocity control loses the circle",
                 "circle centre": "one radius ahead of the initial tool point (the circle starts at the tool)",
                 "ramp": "the angular rate rises over a tenth of the period (quintic smoothstep)",
                 "duration": f"{laps:g} laps"},
    )


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        _circle4("slow-circle", 1.0, 3,
                 "circle r = 1 m, period 1 s: the tracking errors of the three controllers are approximately the same",
                 (("period", _SPATIAL_SLOW_PERIOD,
                   "the paper's 1 s (6.3 m/s, 4 g) is far beyond a real arm's effort limits: on the shipped Panda, Jaco2 and "
                   "UR5 torque and combined control diverge within 0.3 s; 6 s moves the tool at 1.05 m/s with 1.1 m/s², "
                   "within the XR4000's 1.5 m/s and 1.5 m/s² (the paper's real platform) and the shipped bases' 1.1 m/s"),)),
        _circle4("fast-circle", 0.1, 10,
                 "circle r = 1 m, period 0.1 s: velocity control's error is much higher; torque and combined control "
                 "compensate the dynamic interactions",
                 (("period", _SPATIAL_SLOW_PERIOD / 4,
                   "the paper's fast circle is 10x its slow one; 10x the spatial slow circle (0.6 s) drives every controller "
                   "of the shipped arms past their effort limits into divergence; at 4x (1.5 s: 4.2 m/s, 1.8 g) torque and "
                   "combined control of all three still track within the limits but for a few samples"),)),
        Scenario(
            name="wall", kn=_KN4, servo=_SERVO4, section="4.3",
            paper="the reference is 5 cm inside an object of stiffness 5000 N/m (x direction): velocity control is stiff "
                  "(small error, large force); torque and combined control are compliant (larger error, much smaller force)",
            controllers=("velocity", "torque", "combined"), duration_s=10.0,
            reference=Hold((0.05, 0.0), 0.5),
            walls=(WallSpec("tool", (0.0, 0.0), (-1.0, 0.0), 5000.0),),
            choices={**_SECTION4_CHOICES,
                     "wall": "surface through the initial tool point, object on the +x side; a spring on the tool point (force = k·depth)",
                     "reference": "moves 5 cm into the object along +x over 0.5 s (quintic), then holds",
                     "duration": "10 s: the paper says the combined controller's self-motion 'is noticeable after longer time'"},
        ),
        Scenario(
            name="segment-force", kn=_KN4, servo=_SERVO4, section="4.4.1",
            paper="10 N at the end of arm segment 2 for 100 s: velocity control keeps its configuration; combined control's "
                  "arm gives way and the platform moves to reduce the task error; torque control's whole system gives way; "
                  "the task error of torque and combined control is about the same",
            controllers=("velocity", "torque", "combined"), duration_s=101.0,
            reference=Hold(),
            forces=(ForceSpec("seg2", 10.0, "normal", 1.0, 101.0),),
            choices={**_SECTION4_CHOICES,
                     "force": "10 N perpendicular (to the left) of segment 2 at the start, fixed in the world, on from t = 1 s to the end",
                     "reference": "hold the initial tool point"},
        ),
        Scenario(
            name="platform-force", kn=_KN4, servo=_SERVO4, section="4.4.2",
            paper="10 N on the platform: velocity and combined control do not move (stiff velocity servo); torque control "
                  "moves away from the force with a larger task error",
            controllers=("velocity", "torque", "combined"), duration_s=21.0,
            reference=Hold(),
            forces=(ForceSpec("platform", 10.0, 90.0, 1.0, 21.0),),
            choices={**_SECTION4_CHOICES,
                     "force": "10 N along world +y (sideways) at the platform centre, from t = 1 s for 20 s",
                     "reference": "hold the initial tool point",
                     "duration": "21 s: the paper gives none; under torque control the platform drifts at about F/(m K_n)"},
        ),
        Scenario(
            name="small-circle", section="5.4",
            paper="circle r = 15 cm, period 20 s: the fixed and the mobile manipulator track it with AIAE 7.5 and 8.5 mm (real robot)",
            controllers=("fixed", "combined"), duration_s=21.0, reference=Circle(0.15, 20.0, 1.0, 2.0),
            weight="scaled", choices=dict(_SECTION5_CHOICES),
        ),
        Scenario(
            name="large-circle", section="5.4",
            paper="circle r = 50 cm, period 50 s: the fixed manipulator reaches the end of its workspace and stops; the mobile "
                  "one tracks the whole circle with AIAE 7.5 mm, about the small circle's",
            controllers=("fixed", "combined"), duration_s=52.5, reference=Circle(0.5, 50.0, 1.0, 5.0),
            weight="scaled", choices=dict(_SECTION5_CHOICES),
        ),
        Scenario(
            name="obstacles", section="5.5",
            paper="the large circle among obstacles: those near the platform are seen by the sonar and repel it, others hit "
                  "the arm undetected; AIAE 6.9-8.6 mm, about the undisturbed one; the largest error rises at the collisions "
                  "and recovers",
            controllers=("combined",), duration_s=52.5, reference=Circle(0.5, 50.0, 1.0, 5.0),
            weight="scaled",
            sonar=SonarRing(noise_std=0.01),
            repulsion_gain=0.05, repulsion_range=0.5,
            obstacles=(
                # Seen by the sonar (both rings), below the arm's plane: they repel the platform.
                ObstacleSpec("post_left", "platform", (0.6, 0.72), 0.12, (-0.24, -0.04), False),
                ObstacleSpec("post_right", "platform", (0.3, -0.7), 0.12, (-0.24, -0.04), False),
                ObstacleSpec("post_back", "platform", (-0.6, 0.0), 0.12, (-0.24, -0.04), False),
                # Above the sonar rings, at the arm's height: undetected, the arm collides with them.
                ObstacleSpec("shelf_1", "centre", (-0.3, -0.25), 0.03, (-0.04, 0.5), True),
                ObstacleSpec("shelf_2", "centre", (-0.2, 0.4), 0.03, (-0.04, 0.5), True),
            ),
            choices={**_SECTION5_CHOICES,
                     "obstacles": "three posts around the platform's start, 0.75 m off (sonar-visible, below the arm); two "
                                  "thin shelves beside the circle at arm height (above the sonar rings, undetected)",
                     "sonar": "XR4000 ring: 2 × 24 rays at 0.30 m, 15° apart, 25 Hz, 3 m range, 1 cm noise",
                     "repulsion": "K_s = 0.05 m/s, d_so = 0.5 m from the platform's rim, every beam inside weighted 1"},
        ),
        Scenario(
            name="wall-contact", section="5.6",
            paper="part of the large circle lies inside a wall: the tool tracks the circle to the wall and presses on it; the "
                  "force is not controlled, it follows from the tracking error and the configuration",
            controllers=("combined",), duration_s=52.5, reference=Circle(0.5, 50.0, 1.0, 5.0),
            weight="scaled",
            walls=(WallSpec("centre", (0.4, 0.0), (-1.0, 0.0), 5000.0),),
            choices={**_SECTION5_CHOICES,
                     "wall": "plane 0.4 m ahead of the circle's centre, so the far 10 cm of the circle are inside; stiffness "
                             "5000 N/m (Section 4.3's object; Section 5.6 gives none)"},
        ),
    )
}


def scenario_names() -> tuple[str, ...]:
    return tuple(SCENARIOS)


def get_scenario(name: str) -> Scenario:
    """The scenario of that name.

    Raises:
        ScenarioError: an unknown name, listing the known ones.
    """
    try:
        return SCENARIOS[name]
    except (KeyError, TypeError):
        raise ScenarioError(f"unknown scenario {name!r}; known scenarios: {', '.join(SCENARIOS)}") from None


#: Scenarios a spatial robot cannot run, and why (the sonar ring and the obstacles are laid out
#: around a planar arm in the plane z = 0).
_PLANAR_ONLY = {
    "obstacles": "its sonar ring and obstacles are laid out for a planar arm in the plane z = 0 (the XR4000's sonar rings "
                 "below it, shelves at its height)",
}


def check_robot(scenario: "Scenario", spec: Any) -> None:
    """Refuse a scenario that makes no sense on a robot, naming what does.

    A spatial robot (a URDF/MJCF description) runs every scenario but those of :data:`_PLANAR_ONLY`,
    and none with a sonar or obstacles. A ``pose`` task holds the tool's start orientation.

    Raises:
        ScenarioError: naming the scenario, the robot, why, and what it can run.
    """
    if getattr(spec, "kind", None) != "spatial":
        return
    ok = [n for n, s in SCENARIOS.items() if n not in _PLANAR_ONLY and s.sonar is None and not s.obstacles]
    why = _PLANAR_ONLY.get(scenario.name)
    if why is None and (scenario.sonar is not None or scenario.obstacles):
        why = "it has a sonar ring or obstacles, which are modelled for planar robots only"
    if why is not None:
        raise ScenarioError(f"scenario {scenario.name!r} does not run on the spatial robot {spec.name!r}: {why}; "
                            f"it runs {', '.join(ok)}")


def spatial_scenario(scenario: Scenario, options: Mapping[str, Any]) -> tuple[Scenario, dict[str, Any]]:
    """A scenario as it runs on a spatial robot: its ``spatial`` options under the caller's, and the choices they add.

    Returns:
        (the scenario with :data:`SPATIAL_CHOICES` and each ``spatial`` reason in its choices, the
        options to apply: the ``spatial`` ones, each replaced by the caller's of the same name).
    """
    from dataclasses import replace

    opts = {k: v for k, v, _ in scenario.spatial}
    # A caller's period or laps sets the duration itself (sim.scenario_options), so does ours.
    opts.update({k: v for k, v in options.items() if v is not None})
    choices = dict(scenario.choices)
    choices.update(SPATIAL_CHOICES)
    choices.update({f"{k} (spatial robots)": f"{v:g}: {why}" for k, v, why in scenario.spatial})
    return replace(scenario, choices=choices), opts


def check_controller(name: str) -> str:
    """``name`` if it is a known controller, else a ScenarioError listing them."""
    if name not in CONTROLLERS:
        raise ScenarioError(f"unknown controller {name!r}; known controllers: {', '.join(CONTROLLERS)}")
    return name


# The options and the starting configuration live in their own modules; their names are part
# of this module's surface (a scenario is used with them).
# sim.scenario_options imports this module, so its names are looked up on first use (an import
# here would be circular when sim.scenario_options is imported first).
from .initial import initial_configuration  # noqa: E402


def __getattr__(name: str) -> Any:
    if name in ("apply_options", "option_names"):
        from . import scenario_options

        return getattr(scenario_options, name)
    raise AttributeError(f"module 'sim.scenarios' has no attribute {name!r}")

"""The MJCF model of a DU ROBO-like robot: a free base, two driven wheels, a ball caster.

The base body's frame sits at the axle midpoint H (seed Fig. 1), at wheel-centre height, x
forward and y to the left (REP-103). Its centre of mass lies ``com_offset_m`` ahead of H (behind
it when negative), by default at the tracked point C, ``c`` ahead (``[robot]``).
The wheels turn on hinges about the body's y axis at ``y = +-l/2``; each is driven by a velocity
actuator (the robot's wheel-speed loop) with a torque limit. The tyres touch the floor in one
point each (a sphere of the wheel radius, as a narrow tyre does), with the floor's friction;
the caster is a ball whose contact is frictionless (normal force only), so all traction and
all lateral grip come from the two wheels. Skid is whatever these contacts do: nothing in the
model prescribes ``eta`` (seed eq. 5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from mactrack.config import RobotConfig
from mactrack.errors import ConfigError

#: Gravity of the model [m/s^2] (MuJoCo's default, written into the MJCF).
GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class RobotBuild:
    """What the physics needs beyond ``[robot]``: masses, inertia, caster, motors, timestep.

    The defaults describe a robot of about 8.5 kg: a chassis of 8 kg (a solid box
    0.36 x 0.26 x 0.08 m gives the inertia) whose centre of mass is C, wheels of 0.25 kg, a
    ball caster 0.22 m ahead of the axle, motors of 0.5 N m at the wheel behind a wheel-speed
    loop of 30 ms, tyres whose contact yields with MuJoCo's default time constant of 20 ms.
    """

    #: Chassis mass, wheels excluded [kg].
    body_mass_kg: float = 8.0
    #: Principal inertia of the chassis about its centre of mass, x y z [kg m^2].
    body_inertia_kg_m2: tuple[float, float, float] = (0.0493, 0.0907, 0.1315)
    #: Height of the chassis' centre of mass above the axle [m].
    com_height_m: float = 0.03
    #: Mass of one wheel [kg].
    wheel_mass_kg: float = 0.25
    #: Distance of the chassis' centre of mass ahead of H [m] (negative: behind the axle);
    #: ``None`` puts it at the tracked point C, ``[robot] c`` ahead.
    com_offset_m: float | None = None
    #: Distance of the caster's contact ahead of H [m] (negative: a caster behind the axle);
    #: beyond the centre of mass, on its side of the axle.
    caster_offset_m: float = 0.22
    #: Radius of the caster ball [m].
    caster_radius_m: float = 0.02
    #: Torque limit of each wheel motor [N m].
    wheel_torque_max_nm: float = 0.5
    #: Time constant of each wheel's speed loop when it carries half the robot [s].
    speed_loop_time_constant_s: float = 0.03
    #: How soft the tyres' contact with the floor is: the time constant of MuJoCo's contact
    #: spring-damper (``solref``, critically damped) [s]; larger is softer.
    contact_time_constant_s: float = 0.02
    #: Physics timestep [s]; the sampling period must be a whole number of them.
    timestep_s: float = 0.005

    def __post_init__(self) -> None:
        for name in ("com_offset_m", "caster_offset_m"):
            value = getattr(self, name)
            if value is not None and not _finite(value):
                raise ConfigError(f"{name} = {value!r}: expected a finite number [m]")
        if self.caster_offset_m == 0.0:
            raise ConfigError(
                "caster_offset_m = 0.0: expected a caster ahead of or behind the axle [m]"
            )
        for f in fields(self):
            if f.name in ("com_offset_m", "caster_offset_m"):
                continue
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if len(values) != (3 if f.name == "body_inertia_kg_m2" else 1) or not all(
                _positive(x) for x in values
            ):
                expected = "3 numbers > 0" if f.name == "body_inertia_kg_m2" else "a number > 0"
                raise ConfigError(f"{f.name} = {value!r}: expected {expected}")
        ixx, iyy, izz = self.body_inertia_kg_m2
        if max(ixx, iyy, izz) > 0.5 * (ixx + iyy + izz):
            raise ConfigError(
                f"body_inertia_kg_m2 = {self.body_inertia_kg_m2!r}: expected the principal "
                "inertias of a rigid body, each at most the sum of the other two [kg m^2]"
            )
        if self.contact_time_constant_s < 2.0 * self.timestep_s:
            raise ConfigError(
                f"contact_time_constant_s = {self.contact_time_constant_s}: expected at least "
                f"twice timestep_s = {self.timestep_s} [s] (a stiffer contact is not resolved)"
            )

    @property
    def total_mass_kg(self) -> float:
        """Chassis and both wheels [kg]."""
        return self.body_mass_kg + 2.0 * self.wheel_mass_kg

    def com_ahead_m(self, robot: RobotConfig) -> float:
        """Where the chassis' centre of mass lies ahead of H [m]: ``com_offset_m``, or C."""
        return robot.c if self.com_offset_m is None else self.com_offset_m

    def tyre_load_share(self, robot: RobotConfig) -> float:
        """The share of the robot's weight on the two tyres standing still: the chassis rests
        on the axle and the caster by the lever rule (its centre of mass at
        :meth:`com_ahead_m`, the caster at ``caster_offset_m``), the wheels on their own
        tyres."""
        on_axle = (self.caster_offset_m - self.com_ahead_m(robot)) / self.caster_offset_m
        return (self.body_mass_kg * on_axle + 2.0 * self.wheel_mass_kg) / self.total_mass_kg

    def grip_acceleration(self, robot: RobotConfig, friction: float) -> float:
        """The largest horizontal acceleration of the centre of mass [m/s^2] the tyres can give
        on a floor of Coulomb ``friction``: ``friction g`` times :meth:`tyre_load_share` (the
        caster is frictionless). Any acceleration of C counts: along the track, centripetal
        (``v w`` at H) and the yaw acceleration's ``alpha`` times the centre of mass' lever."""
        if not _positive(friction):
            raise ConfigError(f"friction = {friction!r}: expected a finite number > 0")
        return friction * GRAVITY_M_S2 * self.tyre_load_share(robot)

    def substeps(self, period_s: float) -> int:
        """How many physics timesteps make one sampling period of ``period_s`` [s] (a whole
        number of them, else an error)."""
        steps = int(round(period_s / self.timestep_s))
        if steps < 1 or abs(steps * self.timestep_s - period_s) > 1e-9:
            raise ConfigError(
                f"timestep_s = {self.timestep_s}: expected controller.T = {period_s} [s] to "
                "be a whole number of physics timesteps"
            )
        return steps

    def wheel_damping(self, wheel_radius: float) -> float:
        """The velocity gain ``kv`` [N m s/rad] that gives a wheel carrying half the robot
        (its own axial inertia plus ``m r^2 / 2``) the speed-loop time constant."""
        inertia = 0.5 * (self.wheel_mass_kg + self.total_mass_kg) * wheel_radius**2
        return inertia / self.speed_loop_time_constant_s


def _finite(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _positive(value: object) -> bool:
    return _finite(value) and value > 0  # type: ignore[operator]


def robot_mjcf(robot: RobotConfig, build: RobotBuild, friction: float, imu: bool = False) -> str:
    """The MJCF text of the robot on a flat floor of Coulomb ``friction`` (> 0).

    Geometry from ``robot`` (``wheel_radius`` r, ``axle_length`` l, ``c``); the centre of
    mass must lie between the axle and the caster so that the robot stands on its three
    contacts. With ``imu``, a site ``imu`` at H (the base's frame) carries an accelerometer
    ``imu_accel`` and a gyro ``imu_gyro``.
    """
    if not _positive(friction):
        raise ConfigError(f"friction = {friction!r}: expected a finite number > 0")
    com = build.com_ahead_m(robot)
    caster = build.caster_offset_m
    if not (0.0 <= com / caster < 1.0):
        raise ConfigError(
            f"caster_offset_m = {caster}: expected beyond the centre of mass, {com} [m] ahead "
            "of the axle, on its side (the robot must stand between its wheels and caster)"
        )
    r, half = robot.wheel_radius, 0.5 * robot.axle_length
    if build.caster_radius_m > r:
        raise ConfigError(
            f"caster_radius_m = {build.caster_radius_m}: expected at most robot.wheel_radius "
            f"= {r} [m]"
        )
    ixx, iyy, izz = build.body_inertia_kg_m2
    # a thin disc, axial = 2 x diametral: the edge of the triangle inequality MuJoCo checks,
    # which both rounded to 6 digits can cross; the diametral is half the axial as written
    wheel_axial = float(f"{0.5 * build.wheel_mass_kg * r**2:.6g}")
    wheel_diametral = 0.5 * wheel_axial
    kv = build.wheel_damping(r)
    torque = build.wheel_torque_max_nm
    caster_z = build.caster_radius_m - r
    wheels = "\n".join(
        f"""      <body name="wheel_{side}" pos="0 {sign * half:.6g} 0">
        <joint name="wheel_{side}" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="{build.wheel_mass_kg:.6g}"
                  diaginertia="{wheel_diametral!r} {wheel_axial!r} {wheel_diametral!r}"/>
        <geom name="tyre_{side}" type="sphere" size="{r:.6g}" condim="3"/>
      </body>"""
        for side, sign in (("left", 1.0), ("right", -1.0))
    )
    actuators = "\n".join(
        f'    <velocity name="wheel_{side}" joint="wheel_{side}" kv="{kv:.6g}" '
        f'forcelimited="true" forcerange="{-torque:.6g} {torque:.6g}"/>'
        for side in ("left", "right")
    )
    site = '\n      <site name="imu" pos="0 0 0"/>' if imu else ""
    sensors = (
        '\n  <sensor>\n    <accelerometer name="imu_accel" site="imu"/>\n'
        '    <gyro name="imu_gyro" site="imu"/>\n  </sensor>'
        if imu
        else ""
    )
    return f"""<mujoco model="durobo">
  <option timestep="{build.timestep_s:.6g}" gravity="0 0 {-GRAVITY_M_S2:.6g}"
          integrator="implicitfast" cone="elliptic"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" condim="3" priority="1"
          friction="{friction:.6g} 0 0" solref="{build.contact_time_constant_s:.6g} 1"/>
    <body name="base" pos="0 0 {r:.6g}">
      <freejoint name="base"/>
      <inertial pos="{com:.6g} 0 {build.com_height_m:.6g}" mass="{build.body_mass_kg:.6g}"
                diaginertia="{ixx!r} {iyy!r} {izz!r}"/>
      <geom name="caster" type="sphere" size="{build.caster_radius_m:.6g}"
            pos="{build.caster_offset_m:.6g} 0 {caster_z:.6g}" condim="1" priority="2"/>
{wheels}{site}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>{sensors}
</mujoco>
"""

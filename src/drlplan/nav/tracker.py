"""What every path tracker shares: the command it sends, the cusp and arrival logic, the speed law and the
collision-ahead check. :mod:`drlplan.nav.pure_pursuit` and :mod:`drlplan.nav.stanley` supply the steering.

Each control cycle a tracker locates the car on the current gear segment of its path
(:mod:`drlplan.nav.tracked_path`). Within ``transition_tolerance`` of the segment's end (half a segment
shorter than twice that) it stops there: at a cusp it changes gear and takes the next segment (one cycle
at speed 0, the car standing still while its gear flips), at the path's end it reports ``arrived``.
Otherwise it drives at the desired speed of the gear, lowered on tight curves (Nav2's curvature
regulation) and near the segment's end (Nav2's approach slow-down), steering as the subclass says, and
checks that the commanded arc stays clear of the costmap's obstacles for
``max_allowed_time_to_collision_up_to_carrot`` seconds (or up to the lookahead point or the segment's end,
whichever is nearer); if not, it stops and reports ``blocked`` (Nav2's RPP then fails the controller, so
the stack replans).

Commands always lie within the car's limits: ``-max_reverse_speed <= speed <= max_speed`` and
``|steer| <= max_steer``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import NamedTuple

import numpy as np

from drlplan.errors import InputError
from drlplan.nav.footprint import SweptFootprint
from drlplan.nav.tracked_path import Projection, Segment, project, split_segments, window
from drlplan.vehicle import Vehicle

TRACKING, CUSP, ARRIVED, BLOCKED, IDLE = "tracking", "cusp", "arrived", "blocked", "idle"

#: The car the default parameters were tuned on (the ``default`` preset): turning radius (m), top speed (m/s).
REFERENCE_TURNING_RADIUS, REFERENCE_MAX_SPEED = 0.5858, 1.0


class Command(NamedTuple):
    """A control for one period: rear-wheel speed (m/s, negative in reverse), front steering angle (rad), and
    what the tracker is doing (``tracking``, ``cusp``, ``arrived``, ``blocked`` or ``idle``)."""

    speed: float
    steer: float
    status: str


@dataclass(frozen=True)
class TrackerParams:
    """Speed law and transitions shared by the trackers (Nav2 RPP's names where they exist; m, s, m/s).

    ``desired_linear_vel`` and ``desired_reverse_vel`` of ``None`` take the car's ``max_speed`` and
    ``max_reverse_speed`` (Nav2's RPP default is 0.5 m/s for a generic robot). The defaults suit a car that
    turns as tightly as the project's default one; :meth:`for_vehicle` scales the distances (``LENGTHS``)
    with another car's turning radius, lookaheads (``ROOT_LENGTHS``) with its square root (a carrot ``L``
    ahead on an arc of radius ``R`` cuts it by about ``L^2 / 8R``: so the error stays the same) and the speed
    floors (``SPEEDS``) with its top speed.
    """

    LENGTHS = ("regulated_linear_scaling_min_radius", "approach_velocity_scaling_dist", "search_ahead")
    SPEEDS = ("regulated_linear_scaling_min_speed", "min_approach_linear_velocity")
    ROOT_LENGTHS = ()  # scaled with the square root of the turning radius (see subclasses)

    desired_linear_vel: float | None = None  # m/s forward; None: the car's max_speed
    desired_reverse_vel: float | None = None  # m/s backwards; None: the car's max_reverse_speed
    use_regulated_linear_velocity_scaling: bool = True  # slow down on curves tighter than the radius below
    regulated_linear_scaling_min_radius: float = 0.9  # m (Nav2)
    regulated_linear_scaling_min_speed: float = 0.25  # m/s (Nav2): curvature regulation never goes slower
    approach_velocity_scaling_dist: float = 0.6  # m (Nav2): slow down linearly within this of a segment's end
    min_approach_linear_velocity: float = 0.05  # m/s (Nav2): ... but not below this
    use_collision_detection: bool = True  # Nav2: check the commanded arc ahead against the costmap
    max_allowed_time_to_collision_up_to_carrot: float = 1.0  # s (Nav2)
    transition_tolerance: float = 0.02  # m of a segment's end left: the cusp or goal counts as reached
    search_ahead: float = 1.0  # m of path ahead of the last projection searched for the car's place

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type == "bool" or isinstance(value, bool):
                if not isinstance(value, bool):
                    raise InputError(f"tracker: {f.name} must be true or false, got {value!r}")
                continue
            if value is None and "None" in str(f.type):
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value < 0:
                raise InputError(f"tracker: {f.name} must be a non-negative number, got {value!r}")

    @classmethod
    def for_vehicle(cls, vehicle: Vehicle) -> "TrackerParams":
        """The defaults scaled to ``vehicle`` (see the class docstring)."""
        size = vehicle.min_turning_radius / REFERENCE_TURNING_RADIUS
        pace = vehicle.max_speed / REFERENCE_MAX_SPEED
        base = cls()
        changes = {name: getattr(base, name) * size for name in cls.LENGTHS}
        changes.update({name: getattr(base, name) * math.sqrt(size) for name in cls.ROOT_LENGTHS})
        changes.update({name: getattr(base, name) * pace for name in cls.SPEEDS})
        return replace(base, **changes)


class Tracker:
    """Base class of the path trackers (see the module docstring); subclasses implement :meth:`_curvature`.

    :param vehicle: the car (its wheelbase and limits bound every command).
    :param params: the tracker's parameters.
    :param footprint: the costmap test of the collision-ahead check (``None``: no check).
    """

    params: TrackerParams

    def __init__(self, vehicle: Vehicle, params: TrackerParams, footprint: SweptFootprint | None = None):
        self.vehicle = vehicle
        self.params = params
        self.footprint = footprint
        self.segments: list[Segment] = []
        self.index = 0
        self.last: Projection | None = None
        self._s = 0.0

    # ----------------------------------------------------------------- path
    def set_path(self, path: np.ndarray) -> None:
        """Follow ``path`` (N, 4) from its start (a new plan replaces the old one)."""
        self.segments = split_segments(path)
        self.index = 0
        self._s = 0.0
        self.last = None

    @property
    def segment(self) -> Segment | None:
        """The gear segment being driven (``None`` without a path)."""
        return self.segments[self.index] if self.segments else None

    @property
    def done(self) -> bool:
        """True once the path's end has been reached (or there is no path)."""
        return not self.segments or (self.index == len(self.segments) - 1 and self.last is not None
                                     and self._at_end(self.segment, self.last))

    def remaining(self) -> float:
        """Arc length (m) of the path still ahead of the car, all segments together."""
        if not self.segments:
            return 0.0
        ahead = sum(seg.length for seg in self.segments[self.index + 1:])
        return ahead + max(self.segment.length - self._s, 0.0)

    def locate(self, pose) -> Projection:
        """Where the car's rear axle lies on the current segment (searched near the last place)."""
        seg = self.segment
        lo, hi = window(seg, self._s, 0.3, self.params.search_ahead)
        proj = project(seg.poses[:, :2], seg, float(pose[0]), float(pose[1]), lo, hi)
        self._s = proj.s
        self.last = proj
        return proj

    # ----------------------------------------------------------------- control
    def compute(self, pose, speed: float) -> Command:
        """The command for this control period, from the car's rear-axle ``pose`` and current ``speed``."""
        if not self.segments:
            return Command(0.0, 0.0, IDLE)
        p = self.params
        proj = self.locate(pose)
        seg = self.segment
        if self._at_end(seg, proj):
            if self.index == len(self.segments) - 1:
                return Command(0.0, 0.0, ARRIVED)
            self.index += 1
            self._s = 0.0
            proj = self.locate(pose)
            kappa, _, _ = self._curvature(pose, 0.0, self.segment, proj)
            return Command(0.0, self._steer(kappa, self.segment.direction), CUSP)
        kappa, kappa_regulated, reach = self._curvature(pose, speed, seg, proj)
        v = self._speed(seg, proj, kappa_regulated)
        steer = self._steer(kappa, seg.direction)
        if p.use_collision_detection and self.footprint is not None:
            # Up to the carrot, and never past the segment's end: beyond a cusp the car will not drive on.
            ahead = min(reach, seg.length - proj.s)
            horizon = min(p.max_allowed_time_to_collision_up_to_carrot, ahead / abs(v))
            if self.footprint.arc_hits(pose, v, steer, horizon):
                return Command(0.0, steer, BLOCKED)
        return Command(v, steer, TRACKING)

    def _at_end(self, seg: Segment, proj: Projection) -> bool:
        """Whether the car stands within ``transition_tolerance`` of the segment's end, or within half of a
        segment shorter than twice that: a short move the plan needs (a back-off of a few cm before turning
        out of a tight spot) is driven, not skipped from where it starts."""
        return seg.length - proj.s <= min(self.params.transition_tolerance, seg.length / 2)

    def _speed(self, seg: Segment, proj: Projection, kappa: float) -> float:
        """The signed speed: the gear's desired speed, regulated by curvature and by the approach to the
        segment's end, within the car's limits."""
        p, car = self.params, self.vehicle
        if seg.direction > 0:
            top = car.max_speed if p.desired_linear_vel is None else min(p.desired_linear_vel, car.max_speed)
        else:
            top = car.max_reverse_speed if p.desired_reverse_vel is None else min(p.desired_reverse_vel,
                                                                                   car.max_reverse_speed)
        v = top
        radius = 1.0 / abs(kappa) if kappa != 0.0 else math.inf
        if p.use_regulated_linear_velocity_scaling and radius < p.regulated_linear_scaling_min_radius:
            v = max(v * radius / p.regulated_linear_scaling_min_radius, min(p.regulated_linear_scaling_min_speed, v))
        left = seg.length - proj.s
        if left < p.approach_velocity_scaling_dist:
            v = max(v * left / p.approach_velocity_scaling_dist, min(p.min_approach_linear_velocity, v))
        return seg.direction * min(v, top)

    def _steer(self, kappa: float, direction: int) -> float:
        """Steering angle for curvature ``kappa`` in the direction of travel, within the steering limit."""
        car = self.vehicle
        return float(np.clip(math.atan(direction * kappa * car.wheelbase), -car.max_steer, car.max_steer))

    def _curvature(self, pose, speed: float, seg: Segment, proj: Projection) -> tuple[float, float, float]:
        """``(curvature to steer, curvature to regulate the speed by, metres of path it looks ahead)``, the
        curvatures in the direction of travel."""
        raise NotImplementedError

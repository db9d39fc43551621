"""Built-in scenarios: determinism, valid and connected start / goal poses, and the shape of each case."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest
from scipy import ndimage

from drlplan.errors import InputError
from drlplan.geometry.angles import wrap_angle
from drlplan.vehicle import get_vehicle
from drlplan.world.collision import exact_collides_cells
from drlplan.world.grid import OccupancyGrid
from drlplan.world.scenarios import (
    DIFFICULTIES, GENERATORS, SAFETY_FRACTION, Layout, Scenario, _rotate, footprint_centre, list_scenarios,
    make_scenario, resolution_for, same_free_component, validity_problem,
)

NAMES = ["open", "clutter", "maze", "corridor", "parking", "pocket"]
SEEDS = range(5)

#: Digests of (grid cells, poses) for seed 0 / medium / default robot. They pin the generators bit for bit, on
#: every machine: a change here means a generator changed (update them only for a deliberate change).
GOLDEN = {
    "open": "2e356c78ad3ca39b",
    "clutter": "9fc8771d10377091",
    "maze": "8015ec457277f628",
    "corridor": "5f7103d6e13cad1b",
    "parking": "842040b560a06ed9",
    "pocket": "4ebb85c56a291444",
}


def digest(sc: Scenario) -> str:
    text = repr((sc.grid.data.shape, sc.start, sc.goal)).encode()
    return hashlib.sha256(sc.grid.data.tobytes() + text).hexdigest()[:16]


def shifted(pose, forward: float = 0.0, left: float = 0.0):
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    return (x + forward * c - left * s, y + forward * s + left * c, th)


def free_run(grid: OccupancyGrid, x: float, y: float, dx: float, dy: float):
    """Free distance from (x, y) along the unit direction (dx, dy) and the first blocked cell (col, row)."""
    step = grid.resolution / 8
    d = 0.0
    while True:
        col, row = (int(v) for v in grid.world_to_cell(x + (d + step) * dx, y + (d + step) * dy))
        if not (0 <= row < grid.height and 0 <= col < grid.width) or grid.obstacles[row, col]:
            return d, (col, row)
        d += step


# ----------------------------------------------------------------------------------- registry and errors
def test_registry_lists_every_generator():
    assert list_scenarios() == NAMES
    assert list(GENERATORS) == NAMES
    assert DIFFICULTIES == ("easy", "medium", "hard")


@pytest.mark.parametrize("kwargs, words", [
    ({"name": "nope"}, ["nope", *NAMES]),
    ({"name": "maze", "difficulty": "insane"}, ["insane", "easy", "medium", "hard"]),
    ({"name": "maze", "seed": -1}, ["seed"]),
    ({"name": "maze", "seed": 1.5}, ["seed"]),
    ({"name": "maze", "seed": True}, ["seed"]),
    ({"name": "maze", "vehicle": "bus"}, ["bus"]),
    ({"name": "maze", "vehicle": 3}, ["vehicle"]),
])
def test_bad_input_raises_input_error(kwargs, words):
    with pytest.raises(InputError) as err:
        make_scenario(**kwargs)
    message = str(err.value)
    assert "\n" not in message
    for word in words:
        assert word in message


# ----------------------------------------------------------------------------------- determinism
@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_scenario_other_seed_differs(name):
    a, b = make_scenario(name, 3), make_scenario(name, np.int64(3))
    assert a.grid.data.dtype == np.int8
    assert np.array_equal(a.grid.data, b.grid.data)
    assert a.start == b.start and a.goal == b.goal
    assert a.map_ref == b.map_ref == f"builtin:{name}:3" and a.seed == 3
    others = [make_scenario(name, seed) for seed in (4, 5)]
    assert any(o.grid.data.shape != a.grid.data.shape or not np.array_equal(o.grid.data, a.grid.data)
               or o.start != a.start or o.goal != a.goal for o in others)


@pytest.mark.parametrize("name", NAMES)
def test_golden_digest(name):
    assert digest(make_scenario(name, 0)) == GOLDEN[name]


def test_scenario_is_frozen():
    sc = make_scenario("open", 0)
    with pytest.raises(AttributeError):
        sc.goal = (0.0, 0.0, 0.0)


# ----------------------------------------------------------------------------------- validity
def check_valid(sc: Scenario) -> None:
    grid, car = sc.grid, sc.vehicle
    assert validity_problem(grid, car, sc.start, sc.goal) is None
    for pose in (sc.start, sc.goal):
        assert len(pose) == 3 and all(isinstance(v, float) and math.isfinite(v) for v in pose)
        assert -math.pi <= pose[2] < math.pi
        assert grid.contains(pose[0], pose[1])
    poses = np.array([sc.start, sc.goal])
    assert not exact_collides_cells(grid, car, poses, inflation=SAFETY_FRACTION * car.width).any()
    assert math.dist(sc.start[:2], sc.goal[:2]) >= car.width
    assert same_free_component(grid, car, sc.start, sc.goal)
    walls = grid.obstacles
    assert walls[0].all() and walls[-1].all() and walls[:, 0].all() and walls[:, -1].all()
    assert grid.origin == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("difficulty", DIFFICULTIES)
@pytest.mark.parametrize("name", NAMES)
def test_default_robot_scenarios_are_valid(name, difficulty):
    for seed in SEEDS:
        sc = make_scenario(name, seed, difficulty=difficulty)
        check_valid(sc)
        assert sc.vehicle == get_vehicle("default") and sc.name == name
        assert sc.grid.resolution == 0.05
        assert max(sc.grid.width, sc.grid.height) <= 400


@pytest.mark.parametrize("name", NAMES)
def test_tpcap_car_scenarios_are_valid_and_scaled(name):
    for difficulty in DIFFICULTIES:
        for seed in (0, 1):
            sc = make_scenario(name, seed, vehicle="tpcap", difficulty=difficulty)
            check_valid(sc)
            assert sc.vehicle.name == "tpcap" and sc.grid.resolution == 0.3
    small, large = make_scenario(name, 0), make_scenario(name, 0, vehicle="tpcap")
    assert large.grid.extent[1] + large.grid.extent[3] > 5 * (small.grid.extent[1] + small.grid.extent[3])


def test_custom_vehicle_object():
    car = get_vehicle("pythonrobotics").with_overrides(name="wide", width=2.4)
    for name in NAMES:
        sc = make_scenario(name, 2, vehicle=car, difficulty="hard")
        check_valid(sc)
        assert sc.vehicle is car


def test_resolution_is_a_round_fraction_of_the_width():
    assert resolution_for(get_vehicle("default")) == 0.05
    assert resolution_for(get_vehicle("tpcap")) == 0.3
    assert resolution_for(get_vehicle("pythonrobotics")) == 0.3
    assert resolution_for(get_vehicle("default").with_overrides(width=0.2)) == 0.03


def test_validity_check_catches_bad_poses():
    car = get_vehicle("default")
    data = np.zeros((60, 100), dtype=np.int8)
    data[:, 48:52] = 100  # a wall splitting the field in two
    grid = OccupancyGrid(data, 0.05)
    left, right = (0.8, 1.5, 0.0), (4.0, 1.5, 0.0)
    assert not same_free_component(grid, car, left, right)
    assert "connected" in validity_problem(grid, car, left, right)
    assert "coincide" in validity_problem(grid, car, left, left)
    assert "start footprint" in validity_problem(grid, car, (2.2, 1.5, 0.0), right)
    assert "outside" in validity_problem(grid, car, left, (9.0, 1.5, 0.0))
    data[:, 48:52] = 0
    assert validity_problem(OccupancyGrid(data, 0.05), car, left, right) is None


def test_rotation_keeps_poses_on_the_same_cells():
    car = get_vehicle("default")
    data = np.zeros((40, 70), dtype=np.int8)
    data[10:14, 30:33] = 100
    touching, clear = (1.2, 0.6, 0.3), (2.5, 1.4, -2.0)
    layout = Layout(data, touching, clear)
    for turns in range(4):
        turned = _rotate(layout, turns, 0.05)
        grid = OccupancyGrid(turned.data, 0.05)
        assert grid.data.shape == (data.shape if turns % 2 == 0 else data.shape[::-1])
        assert exact_collides_cells(grid, car, [turned.start, turned.goal]).tolist() == [True, False]
        assert abs(wrap_angle(turned.start[2] - 0.3 + turns * math.pi / 2)) < 1e-12


# ----------------------------------------------------------------------------------- scenario shapes
@pytest.mark.parametrize("vehicle", ["default", "tpcap"])
@pytest.mark.parametrize("difficulty", DIFFICULTIES)
def test_pocket_goal_is_deep_in_a_narrow_dead_end(vehicle, difficulty):
    for seed in SEEDS:
        sc = make_scenario("pocket", seed, vehicle=vehicle, difficulty=difficulty)
        grid, car, goal = sc.grid, sc.vehicle, sc.goal
        nx, ny = -math.sin(goal[2]), math.cos(goal[2])
        narrow = car.width * (1 + 2 * 0.2) + 2 * grid.resolution
        # The bay hugs the car along its whole length: free width across it barely above the car's width.
        for along in np.linspace(-car.rear_overhang, car.front, 7):
            x, y, _ = shifted(goal, forward=float(along))
            width = free_run(grid, x, y, nx, ny)[0] + free_run(grid, x, y, -nx, -ny)[0]
            assert car.width < width < narrow
        # A dead end behind the car (it must back in), open ahead, and deeper than the car is long.
        assert exact_collides_cells(grid, car, [shifted(goal, forward=-car.length / 2)])[0]
        assert not exact_collides_cells(grid, car, [shifted(goal, forward=car.length / 2)])[0]
        x, y = footprint_centre(car, goal)
        behind = free_run(grid, x, y, -math.cos(goal[2]), -math.sin(goal[2]))[0]
        assert behind < car.length / 2 + 0.2 * car.width + grid.resolution
        x, y, _ = shifted(goal, forward=car.front + car.length * 0.15)
        assert free_run(grid, x, y, nx, ny)[0] + free_run(grid, x, y, -nx, -ny)[0] < narrow


def parked_car_hit(grid: OccupancyGrid, car, labels: np.ndarray, x: float, y: float, dx: float, dy: float):
    """Distance to the obstacle hit along a ray, if that obstacle is a separate car-sized box (else None)."""
    dist, (col, row) = free_run(grid, x, y, dx, dy)
    if not (0 <= row < grid.height and 0 <= col < grid.width):
        return None
    rows, cols = np.nonzero(labels == labels[row, col])
    if rows.min() == 0 or cols.min() == 0 or rows.max() == grid.height - 1 or cols.max() == grid.width - 1:
        return None  # part of the outer wall
    dims = sorted((rows.max() - rows.min() + 1, cols.max() - cols.min() + 1))
    res = grid.resolution
    if not (0.85 * car.width / res - 1 <= dims[0] <= car.width / res + 1e-9
            and 0.8 * car.length / res - 1 <= dims[1] <= car.length / res + 1e-9):
        return None
    return dist


@pytest.mark.parametrize("vehicle", ["default", "tpcap"])
@pytest.mark.parametrize("difficulty", DIFFICULTIES)
def test_parking_goal_sits_between_two_parked_cars(vehicle, difficulty):
    styles = set()
    for seed in range(8):
        sc = make_scenario("parking", seed, vehicle=vehicle, difficulty=difficulty)
        grid, car, goal = sc.grid, sc.vehicle, sc.goal
        labels, _ = ndimage.label(grid.obstacles)
        x, y = footprint_centre(car, goal)
        c, s = math.cos(goal[2]), math.sin(goal[2])
        across = [parked_car_hit(grid, car, labels, x, y, d * -s, d * c) for d in (1, -1)]
        along = [parked_car_hit(grid, car, labels, x, y, d * c, d * s) for d in (1, -1)]
        if all(h is not None and h < 2 * car.width for h in across):
            styles.add("perpendicular")
        elif all(h is not None and h < 2.5 * car.length for h in along):
            styles.add("parallel")
        else:
            pytest.fail(f"seed {seed}: goal not between two parked cars (across {across}, along {along})")
    assert styles == {"perpendicular", "parallel"}


@pytest.mark.parametrize("difficulty", DIFFICULTIES)
def test_maze_and_corridor_start_and_goal_face_along_their_corridor(difficulty):
    for name in ("maze", "corridor"):
        for seed in SEEDS:
            sc = make_scenario(name, seed, difficulty=difficulty)
            for pose in (sc.start, sc.goal):
                assert min(abs(pose[2] - k * math.pi / 2) for k in range(-2, 3)) < 1e-12
                ahead = free_run(sc.grid, *footprint_centre(sc.vehicle, pose), math.cos(pose[2]),
                                 math.sin(pose[2]))[0]
                assert ahead > sc.vehicle.length / 2


def test_clutter_density_grows_with_difficulty():
    fill = {d: np.mean([make_scenario("clutter", s, difficulty=d).grid.obstacles.mean() for s in SEEDS])
            for d in DIFFICULTIES}
    assert fill["easy"] < fill["medium"] < fill["hard"]


def test_open_field_is_empty_inside_the_walls():
    sc = make_scenario("open", 1)
    wall = int(np.argmin(sc.grid.obstacles[sc.grid.height // 2]))
    assert not sc.grid.obstacles[wall:-wall, wall:-wall].any()

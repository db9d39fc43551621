"""The one atomic writer: permissions as ``open()`` gives them, nothing left behind on failure, stale temporary
files cleared, and every writer of results (plans, summaries, checkpoints, policy files, CSV) going through it."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pytest
import torch

from drlplan.io.atomic import TEMP_NAME, remove_stale_temps, write_atomic, write_json_atomic
from drlplan.io.plan_file import write_path_csv
from drlplan.rl.checkpoint import load_checkpoint, save_checkpoint
from drlplan.rl.networks import Actor
from drlplan.rl.policy_file import load_policy, save_policy


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_every_writer_makes_0644_files_under_umask_022(tmp_path, umask_022):
    written = [
        write_json_atomic({"a": np.float32(1.5), "b": float("nan"), "c": np.arange(2)}, tmp_path / "summary.json"),
        save_checkpoint({"x": torch.ones(2)}, tmp_path / "checkpoint.pt"),
        save_policy(Actor(3, 2, (4,)), tmp_path / "policy.npz", action_low=[-1, -1], action_high=[1, 1]),
        write_path_csv(np.array([[0.0, 0.0, 0.0, 1], [1.0, 0.0, 0.0, 1]]), tmp_path / "path.csv"),
    ]
    assert [mode(p) for p in written] == [0o644] * 4
    assert json.loads(written[0].read_text()) == {"a": 1.5, "b": None, "c": [0, 1]}
    assert torch.equal(load_checkpoint(written[1])["x"], torch.ones(2))
    assert load_policy(written[2]).obs_dim == 3
    assert written[3].read_text().splitlines()[0] == "x,y,theta,direction"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.pt", "path.csv", "policy.npz", "summary.json"]


def test_maps_scenarios_configs_pictures_and_results_are_written_atomically(tmp_path, umask_022, monkeypatch):
    from drlplan.bench.common import write_results
    from drlplan.rl.train_config import TrainConfig
    from drlplan.sim.render import save_gif
    from drlplan.viz import save_map_picture
    from drlplan.world.ros_map import load_ros_map, save_ros_map
    from drlplan.world import load_scenario
    from drlplan.world.scenario_file import save_scenario
    from drlplan.world.scenarios import make_scenario

    import drlplan.io.atomic as atomic

    scn = make_scenario("pocket", 1)
    calls = []
    real = atomic.write_atomic

    def counted(path, write):
        calls.append(os.path.basename(path))
        return real(path, write)

    for module in ("drlplan.world.ros_map", "drlplan.viz", "drlplan.sim.render"):
        monkeypatch.setattr(f"{module}.write_atomic", counted)
    monkeypatch.setattr(atomic, "write_atomic", counted)  # the text and JSON writers look it up here
    yaml_path, pgm_path = save_ros_map(scn.grid, tmp_path / "map.yaml")
    written = [yaml_path, pgm_path,
               save_scenario(scn, tmp_path / "scenario.json", map_ref="map.yaml"),
               TrainConfig().save(tmp_path / "config.yaml"),
               save_map_picture(scn.grid, tmp_path / "map.png"),
               save_gif([np.zeros((4, 4, 3), dtype=np.uint8)] * 2, tmp_path / "run.gif")]
    write_results(tmp_path, "bench", {"rows": []}, "| a |")
    assert sorted(calls) == sorted(["map.pgm", "map.yaml", "scenario.json", "config.yaml", "map.png", "run.gif",
                                    "bench.json", "bench.md"])
    assert [mode(p) for p in written] == [0o644] * 6
    assert np.array_equal(load_ros_map(yaml_path).obstacles, scn.grid.obstacles)
    assert load_scenario(tmp_path / "scenario.json").goal == pytest.approx(scn.goal)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_the_mode_follows_the_umask(tmp_path):
    old = os.umask(0o077)
    try:
        path = write_atomic(tmp_path / "private", lambda fh: fh.write(b"x"))
    finally:
        os.umask(old)
    assert mode(path) == 0o600


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = write_atomic(tmp_path / "f.json", lambda fh: fh.write(b"old"))

    def fail(fh):
        fh.write(b"half")
        raise KeyboardInterrupt  # as Ctrl-C in the middle of torch.save

    with pytest.raises(KeyboardInterrupt):
        write_atomic(target, fail)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["f.json"]
    (tmp_path / "folder").mkdir()
    with pytest.raises(OSError):  # the target is a folder: the rename fails
        write_atomic(tmp_path / "folder", lambda fh: fh.write(b"x"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.json", "folder"]


def test_stale_temporaries_are_removed_and_nothing_else(tmp_path):
    stale = [tmp_path / ".checkpoint.pt.a1b2c3d4.tmp", tmp_path / ".policy.npz.x_9zq0r1.tmp"]  # ours, mkstemp's
    kept = [tmp_path / "checkpoint.pt", tmp_path / ".hidden", tmp_path / "notes.tmp", tmp_path / ".a.short.tmp"]
    for p in stale + kept:
        p.write_bytes(b"")
    assert sorted(remove_stale_temps(tmp_path)) == sorted(stale)
    assert sorted(tmp_path.iterdir()) == sorted(kept)
    assert remove_stale_temps(tmp_path / "missing") == []


def test_the_temporary_name_is_the_one_cleaned(tmp_path):
    seen = []
    write_atomic(tmp_path / "checkpoint.pt", lambda fh: seen.extend(p.name for p in tmp_path.iterdir()))
    assert len(seen) == 1 and TEMP_NAME.match(seen[0]) and seen[0].startswith(".checkpoint.pt.")

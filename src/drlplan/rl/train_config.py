"""Configuration of a training run: one dataclass, every field with its default, loaded from YAML and
overridden from the command line (``--set key=value``, ``--set sim.difficulty=easy``).

Unknown keys raise an :class:`~drlplan.errors.InputError` that names them; values given as text are
converted to the field's type (``true``/``false``, numbers, ``[256, 256]`` lists, ``null``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import yaml

from drlplan.errors import InputError
from drlplan.io.atomic import write_text_atomic
from drlplan.io.files import parse_yaml
from drlplan.sim.config import SimConfig
from drlplan.validation import Invalid, flag, from_mapping, integer, number, rule, validate

_WHERE = "train config: "


def _layer_sizes(value) -> tuple[int, ...]:
    if not isinstance(value, (list, tuple)) or not value or not all(
            isinstance(h, int) and not isinstance(h, bool) and h > 0 for h in value):
        raise Invalid("must be a list of positive layer sizes")
    return tuple(value)


def _sim_fields(value) -> dict:
    if not isinstance(value, Mapping):
        raise Invalid("must be a mapping of simulator fields")
    return dict(value)


@dataclass(frozen=True)
class TrainConfig:
    """A training run of SAC/PSAC on ``drlplan/Nav-v0`` (env steps count every robot's steps)."""

    # --- run
    total_steps: int = integer(2_000_000, at_least=1, doc="env steps, over all robots")
    max_minutes: float | None = number(None, above=0, optional=True, unit="min",
                                       doc="wall-clock cap of the run (resumed runs count their earlier time)")
    seed: int = integer(0, at_least=0, doc="seed of the run (networks, env streams; evaluations add their own)")
    torch_threads: int = integer(1, at_least=1,
                                 doc="pinned: one busy core elsewhere slows multi-threaded SAC several-fold")
    numba_threads: int = integer(1, at_least=1, doc="threads of the simulator's kernels")
    # --- environment: SimConfig fields overriding its defaults (the default task is SimConfig())
    sim: dict = rule(check=_sim_fields, kind="simulator fields", default_factory=dict,
                     doc="SimConfig fields overriding its defaults")
    num_envs: int = integer(32, at_least=1, doc="robots stepped as one batch")
    # --- PSAC switches (num_envs=1, parallel and bidirectional off: plain SAC)
    parallel: bool = flag(True, doc="collector process beside the learner")
    bidirectional: bool = flag(True, doc="every drawn task also runs goal-to-start")
    policy_sync_every: int = integer(50, at_least=1, doc="learner updates between weight copies to the "
                                     "collector (bounds the lag)")
    # --- SAC
    replay_ratio: float = number(0.25, above=0, doc="gradient updates per env step")
    batch_size: int = integer(256, at_least=1, doc="transitions per gradient update")
    buffer_size: int = integer(500_000, at_least=1, doc="transitions the replay buffer holds")
    learning_starts: int = integer(10_000, at_least=0, doc="env steps of uniform random actions before learning")
    learning_rate: float = number(3e-4, above=0, doc="Adam step size of the actor, critics and temperature")
    gamma: float = number(0.99, above=0, at_most=1, doc="discount factor")
    tau: float = number(0.005, above=0, at_most=1, doc="Polyak rate of the target critics")
    n_step: int = integer(1, at_least=1, doc="steps of the bootstrapped return")
    hidden: tuple[int, ...] = rule((256, 256), check=_layer_sizes, kind="layer sizes",
                                   doc="hidden layer sizes of the actor and the critics")
    init_alpha: float = number(1.0, above=0, doc="initial entropy temperature")
    target_entropy: float | None = number(None, optional=True, doc="None: -|A|")
    actor_averaging: float = number(0.0, at_least=0, below=1, doc="> 0: evaluate and save a Polyak average of "
                                    "the actor (this rate per update)")
    # --- evaluation, checkpoints, logs
    eval_every: int = integer(100_000, at_least=1, doc="env steps between evaluations")
    eval_episodes: int = integer(200, at_least=1, doc="episodes per evaluation")
    checkpoint_every: int = integer(100_000, at_least=1, doc="env steps between checkpoints")
    save_buffer: bool = flag(False, doc="store the replay buffer in checkpoints (exact resume, large files)")
    log_every: int = integer(10_000, at_least=1, doc="env steps between log lines")

    def __post_init__(self) -> None:
        validate(self, _WHERE)
        if self.batch_size > self.buffer_size:
            raise InputError(f"{_WHERE}batch_size ({self.batch_size}) must not exceed buffer_size "
                             f"({self.buffer_size})")
        self.sim_config()  # validates the simulator fields

    def sim_config(self) -> SimConfig:
        """The simulator configuration: SimConfig defaults with :attr:`sim` applied."""
        return SimConfig.from_dict(self.sim)

    def sac_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :class:`~drlplan.rl.sac.SAC`."""
        names = ("learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "replay_ratio",
                 "n_step", "hidden", "init_alpha", "target_entropy", "actor_averaging")
        return {name: getattr(self, name) for name in names}

    def to_dict(self) -> dict[str, Any]:
        """Plain values for YAML/JSON, the simulator section fully resolved."""
        out = asdict(self)
        out["hidden"] = list(self.hidden)
        out["sim"] = self.sim_config().to_dict()
        return out

    def save(self, path: str | Path) -> Path:
        """Write the resolved config as YAML."""
        return write_text_atomic(yaml.safe_dump(self.to_dict(), sort_keys=False), path)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> TrainConfig:
        """A config from a mapping of field names (``sim`` a nested mapping)."""
        return from_mapping(cls, values, _WHERE, what="key")

    @classmethod
    def load(cls, path: str | Path | None = None, overrides: Sequence[str] = ()) -> TrainConfig:
        """The config of YAML file ``path`` (None: the defaults) with ``key=value`` overrides applied."""
        values: dict[str, Any] = {}
        if path is not None:
            path = Path(path)
            try:
                values = parse_yaml(path.read_text()) or {}
            except OSError as exc:
                raise InputError(f"train config {path}: cannot read ({exc.strerror})") from None
            except yaml.YAMLError as exc:
                raise InputError(f"train config {path}: not valid YAML ({type(exc).__name__})") from None
            if not isinstance(values, dict):
                raise InputError(f"train config {path}: must be a mapping of field names")
        config = cls.from_dict(values)
        return config.with_overrides(overrides)

    def with_overrides(self, overrides: Sequence[str]) -> TrainConfig:
        """This config with ``key=value`` strings applied (``sim.NAME=value`` sets a simulator field)."""
        changes: dict[str, Any] = {}
        sim = dict(self.sim)
        known = {f.name for f in fields(self)}
        sim_known = {f.name for f in fields(SimConfig)}
        for item in overrides:
            key, sep, text = item.partition("=")
            key = key.strip()
            if not sep or not key:
                raise InputError(f"--set expects key=value, got {item!r}")
            value = _parse_value(key, text)
            if key.startswith("sim."):
                name = key[4:]
                if name not in sim_known:
                    raise InputError(f"train config: unknown key {key}; "
                                     f"simulator fields: {', '.join(sorted(sim_known))}")
                sim[name] = value
            elif key in known and key != "sim":
                changes[key] = value
            else:
                raise InputError(f"train config: unknown key {key}; known: {', '.join(sorted(known))}")
        if sim != self.sim:
            changes["sim"] = sim
        return replace(self, **changes) if changes else self


def _parse_value(key: str, text: str) -> Any:
    try:
        return parse_yaml(text)
    except yaml.YAMLError:
        raise InputError(f"--set {key}: cannot read the value {text!r}") from None


"""The formation configuration (config/formation.yaml): graph, gains, delay, slots, leader-follower settings.

:func:`load_config` reads and validates a file (:class:`ConfigError` naming file, key and rule),
:func:`parse_config` an already parsed YAML document; both return a :class:`FormationConfig` in
SI units. Used by the agents, the consensus CLI (uav_agent.consensus_cli), the launcher and the
analysis.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uav_agent.consensus import ConsensusGains
from uav_agent.formation_controller import FormationGains
from uav_agent.graph import Graph


class ConfigError(ValueError):
    """Invalid configuration; the message names file, key and rule."""


@dataclass(frozen=True)
class SimulationConfig:
    """Closed-loop run settings of ``--figure``."""

    t_final: float
    dt: float
    seed: int
    position_spread: float
    velocity_spread: float


@dataclass(frozen=True)
class FormationConfig:
    """Validated contents of config/formation.yaml (SI units)."""

    graph: Graph
    gains: ConsensusGains
    h: np.ndarray  # (n,)
    v_s: np.ndarray  # (3,)
    tau: float
    offsets: np.ndarray  # (n, 3) body (forward, left, up)
    formation_gains: FormationGains
    leader: int | None
    reference: str  # "leader": followers' slots move with the leader's received state; "slot": own plan only
    leader_speed: float
    turn_radius: float
    simulation: SimulationConfig


_SECTIONS: dict[str, set[str] | None] = {  # None: not a section of keys
    "n_uav": None,
    "graph": None,
    "consensus": {"k1", "k2", "k3", "h", "v_s", "tau"},
    "formation": {"offsets"},
    "leader_follower": {"kp", "kd", "k1", "k2", "leader", "reference", "speed", "turn_radius"},
    "simulation": {"t_final", "dt", "seed", "position_spread", "velocity_spread"},
}
_OPTIONAL = {"leader_follower": {"reference"}}
REFERENCES = ("leader", "slot")


def _section(data: Mapping[str, Any], name: str) -> Mapping[str, Any]:
    sec = data.get(name)
    if not isinstance(sec, Mapping):
        raise ValueError(f"{name}: required mapping is missing or not a mapping")
    allowed = _SECTIONS[name] or set()
    unknown = set(sec) - allowed
    if unknown:
        raise ValueError(f"{name}: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
    missing = allowed - set(sec) - _OPTIONAL.get(name, set())
    if missing:
        raise ValueError(f"{name}: missing key(s) {sorted(missing)}")
    return sec


def _number(sec: Mapping[str, Any], section: str, key: str, low: float = 0.0, strict: bool = False) -> float:
    value = sec[key]
    ok = isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)
    if not ok or value < low or (strict and value == low):
        rule = f"> {low:g}" if strict else f"≥ {low:g}"
        raise ValueError(f"{section}.{key}: must be a finite number {rule}, got {value!r}")
    return float(value)


def _array(value: Any, where: str, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: must be numeric with shape {shape}, got {value!r}") from None
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise ValueError(f"{where}: must be finite numbers with shape {shape}, got shape {arr.shape}")
    return arr


def parse_config(data: Any) -> FormationConfig:
    """Validate parsed YAML; raises ValueError naming the key and the rule."""
    if not isinstance(data, Mapping):
        raise ValueError("top level: must be a mapping")
    unknown = set(data) - set(_SECTIONS)
    if unknown:
        raise ValueError(f"top level: unknown key(s) {sorted(unknown)}; allowed: {sorted(_SECTIONS)}")
    n = data.get("n_uav")
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ValueError(f"n_uav: must be an integer ≥ 2, got {n!r}")
    graph = Graph.from_dict(data.get("graph"), n=n, key="graph")
    c = _section(data, "consensus")
    gains = ConsensusGains(*(_number(c, "consensus", k) for k in ("k1", "k2", "k3")))
    h_raw = c["h"]
    h = np.full(n, h_raw, dtype=float) if isinstance(h_raw, int | float) else _array(h_raw, "consensus.h", (n,))
    if isinstance(h_raw, bool) or not np.all(np.isfinite(h)) or np.any((h < 0) | (h > 1)):
        raise ValueError(f"consensus.h: must be a number or {n} numbers in [0, 1], got {h_raw!r}")
    if not h.any():
        raise ValueError("consensus.h: at least one UAV must know v_s (some h > 0)")
    v_s = _array(c["v_s"], "consensus.v_s", (3,))
    tau = _number(c, "consensus", "tau")
    offsets = _array(_section(data, "formation")["offsets"], "formation.offsets", (n, 3))
    lf = _section(data, "leader_follower")
    fgains = FormationGains(*(_number(lf, "leader_follower", k) for k in ("kp", "kd", "k1", "k2")))
    leader = lf["leader"]
    if leader is not None and (isinstance(leader, bool) or not isinstance(leader, int) or not 0 <= leader < n):
        raise ValueError(f"leader_follower.leader: must be null or a UAV index in 0..{n - 1}, got {leader!r}")
    reference = lf.get("reference", "leader")
    if reference not in REFERENCES:
        raise ValueError(f"leader_follower.reference: must be one of {list(REFERENCES)}, got {reference!r}")
    if reference == "leader" and leader is None:
        raise ValueError("leader_follower.reference: 'leader' needs a leader (leader_follower.leader is null)")
    s = _section(data, "simulation")
    seed = s["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"simulation.seed: must be an integer ≥ 0, got {seed!r}")
    sim = SimulationConfig(
        t_final=_number(s, "simulation", "t_final", strict=True),
        dt=_number(s, "simulation", "dt", strict=True),
        seed=seed,
        position_spread=_number(s, "simulation", "position_spread"),
        velocity_spread=_number(s, "simulation", "velocity_spread"),
    )
    return FormationConfig(
        graph=graph,
        gains=gains,
        h=h,
        v_s=v_s,
        tau=tau,
        offsets=offsets,
        formation_gains=fgains,
        leader=leader,
        reference=reference,
        leader_speed=_number(lf, "leader_follower", "speed", strict=True),
        turn_radius=_number(lf, "leader_follower", "turn_radius"),
        simulation=sim,
    )


def load_config(path: str | Path) -> FormationConfig:
    """Read and validate a formation YAML file; ConfigError('FILE: key: rule') on any problem."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    try:
        return parse_config(data)
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None

"""Parameters of a built model: names → slots of one float64 vector p (docs/parameters.md).

A model is built once; its force elements read their parameter values from p at evaluation time
(:class:`mbsim.dynamics.Equations` holds p), so changing p never rebuilds or recompiles anything.
Each element declares its parameters (:attr:`mbsim.forces.ForceElement.parameters`), one
:class:`Parameter` each, in the order of its own slice of p; the model's p is the elements'
slices concatenated in element order. Names are ``<element>.<quantity>`` or
``<element>.<component>.<quantity>`` (the table in docs/parameters.md, generated from
:data:`KINDS`).

A *group* is a name standing for several parameters (``front.radial.scale`` = the ``radial``
scale of every front lower-arm bushing): setting it sets all of them, and its derivative is the
sum of theirs (the chain rule for members moved together). Groups are declared when the model is
built (:meth:`mbsim.model.ModelBuilder.parameter_group`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Parameter:
    """One parameter: full ``name``, ``nominal`` value (the built model's), ``unit`` (SI; ``1``
    for a factor) and ``kind`` (a key of :data:`KINDS`)."""

    name: str
    nominal: float
    unit: str
    kind: str


KINDS: dict[str, tuple[str, str, str]] = {
    "bushing.scale": ("<bushing>.<component>.scale", "1",
                      "factor on the component's law: force, stiffness and energy (damping "
                      "b K scales with it)"),
    "bushing.damping": ("<bushing>.<component>.damping", "s",
                        "stiffness-proportional damping factor b of the component"),
    "bushing.direction": ("<bushing>.<component>.direction:<name>", "1",
                          "amplitude ε of a law direction δF: the law is s (F + Σ ε δF); "
                          "nominal 0 (registered with Equations.with_directions)"),
    "spring.scale": ("<spring_damper>.spring.scale", "1", "factor on the spring law F_s"),
    "damper.scale": ("<spring_damper>.damper.scale", "1", "factor on the damper law F_d"),
    "bar.rate": ("<anti_roll_bar>.rate", "N·m/rad", "torsional rate k of the anti-roll bar"),
    "bar.damping": ("<anti_roll_bar>.damping", "N·m·s/rad", "damping c of the anti-roll bar"),
    "tire.stiffness": ("tire.<corner>.stiffness", "N/m", "vertical stiffness k of the tyre"),
    "drive.torque": ("drive.torque", "N·m", "steady-state drive torque T_ss of the speed "
                     "controller"),
}
"""Kinds of parameter: name pattern, unit and meaning (the documentation table)."""


class ParameterError(KeyError):
    """An unknown parameter or group name; the message lists what is valid."""

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True, eq=False)
class Parameters:
    """The parameters of a model: ``items`` in the order of p, ``groups`` (name → member names).

    ``nominal`` (k,) is p of the built model, read-only.
    """

    items: tuple[Parameter, ...]
    groups: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    nominal: np.ndarray = field(init=False)

    def __post_init__(self):
        index = {}
        for k, item in enumerate(self.items):
            if item.name in index:
                raise ValueError(f"parameter {item.name!r} declared twice")
            index[item.name] = k
        slots = {}
        for group, members in self.groups.items():
            if group in index:
                raise ValueError(f"parameter group {group!r} has the name of a parameter")
            missing = [m for m in members if m not in index]
            if missing or not members:
                raise ValueError(f"parameter group {group!r}: unknown members {missing}"
                                 if missing else f"parameter group {group!r} has no members")
            slots[group] = np.array([index[m] for m in members], dtype=np.int64)
        nominal = np.array([item.nominal for item in self.items], dtype=float)
        nominal.setflags(write=False)
        object.__setattr__(self, "nominal", nominal)
        object.__setattr__(self, "_index", index)
        object.__setattr__(self, "_slots", slots)

    def __len__(self) -> int:
        return len(self.items)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(item.name for item in self.items)

    def slots(self, name: str) -> np.ndarray:
        """Slots (int64) of p that ``name`` (a parameter or a group) stands for."""
        if name in self._index:
            return np.array([self._index[name]], dtype=np.int64)
        if name in self._slots:
            return self._slots[name]
        raise ParameterError(f"unknown parameter {name!r}; valid: {self._listing()}")

    def vector(self, values: Mapping[str, float] | np.ndarray | None, base=None) -> np.ndarray:
        """p with ``values`` applied to ``base`` (default the nominal p): a mapping name → value
        (groups set every member; later entries win) or a whole vector (k,)."""
        if isinstance(values, np.ndarray) or (values is not None and not isinstance(values, Mapping)):
            p = np.array(values, dtype=float)
            if p.shape != self.nominal.shape:
                raise ValueError(f"need {len(self)} parameter values, got shape {p.shape}")
        else:
            p = np.array(self.nominal if base is None else base, dtype=float)
            for name, value in (values or {}).items():
                x = float(value)
                if not np.isfinite(x):
                    raise ValueError(f"parameter {name!r}: value must be finite, got {value!r}")
                p[self.slots(name)] = x
        p.setflags(write=False)
        return p

    def combine(self, matrix: np.ndarray, names: Sequence[str]) -> np.ndarray:
        """Derivatives with respect to ``names`` from those with respect to every parameter:
        ``matrix`` (..., k) → (..., len(names)), a group's column the sum of its members'."""
        return np.stack([matrix[..., self.slots(n)].sum(axis=-1) for n in names], axis=-1)

    def _listing(self, shown: int = 12) -> str:
        names = list(self.groups) + list(self.names)
        more = f", … ({len(names) - shown} more)" if len(names) > shown else ""
        return (", ".join(names[:shown]) + more) if names else "(the model has no parameters)"


def table_markdown() -> str:
    """The documentation table of parameter kinds (docs/parameters.md is generated from it)."""
    lines = ["| name | unit | meaning |", "|---|---|---|"]
    for pattern, unit, meaning in KINDS.values():
        lines.append(f"| `{pattern}` | {unit} | {meaning} |")
    return "\n".join(lines) + "\n"

"""Vehicle parameters: one table (``vehicle.toml``), one frozen structure.

The table is the single source of every coefficient's value, unit and
source.  :class:`VehicleParameters` is what the model code reads; the docs
page ``docs/parameters.md`` is rendered from the same table by running
``python -m rksp.dynamics.parameters``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

#: the parameter table, package data of ``rksp.dynamics``
TABLE = resources.files("rksp.dynamics").joinpath("vehicle.toml")


class ParameterError(ValueError):
    """A parameter override names an unknown field or breaks a physical rule."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"vehicle.{field}: {reason}")
        self.field = field
        self.reason = reason


@dataclass(frozen=True)
class TableRow:
    """One documented coefficient: name, group, value, unit and source."""

    name: str
    group: str
    value: float
    unit: str
    source: str


@lru_cache(maxsize=1)
def table_rows() -> tuple[TableRow, ...]:
    """Read ``vehicle.toml`` into documented rows, in file order."""
    with TABLE.open("rb") as handle:
        raw: dict[str, Any] = tomllib.load(handle)
    rows = []
    for group, entries in raw.items():
        for name, entry in entries.items():
            rows.append(
                TableRow(name, group, float(entry["value"]), entry["unit"], entry["source"])
            )
    return tuple(rows)


@dataclass(frozen=True)
class VehicleParameters:
    """All coefficients of the 6-DOF model, SI units (see ``vehicle.toml``).

    Hydrodynamic coefficients follow Prestero's naming: ``Xuu`` multiplies
    ``u|u|`` in the surge equation, ``Yvdot`` is the sway added mass, and so
    on.  Build it with :meth:`default` and :meth:`with_overrides`; the
    constructor alone does not validate.
    """

    # rigid body
    m: float
    L: float
    xg: float
    yg: float
    zg: float
    xb: float
    yb: float
    zb: float
    Ixx: float
    Iyy: float
    Izz: float
    g: float
    net_buoyancy: float
    # propulsion
    X_prop: float
    K_prop: float
    # added mass
    Xudot: float
    Yvdot: float
    Yrdot: float
    Zwdot: float
    Zqdot: float
    Kpdot: float
    Mwdot: float
    Mqdot: float
    Nvdot: float
    Nrdot: float
    # damping and added-mass cross terms
    Xuu: float
    Xwq: float
    Xqq: float
    Xvr: float
    Xrr: float
    Yvv: float
    Yrr: float
    Yuv: float
    Yur: float
    Ywp: float
    Ypq: float
    Zww: float
    Zqq: float
    Zuw: float
    Zuq: float
    Zvp: float
    Zrp: float
    Kpp: float
    Mww: float
    Mqq: float
    Mrp: float
    Muq: float
    Muw: float
    Mvp: float
    Nvv: float
    Nrr: float
    Nuv: float
    Npq: float
    Nwp: float
    Nur: float
    # fin lift
    Yuudr: float
    Zuuds: float
    Muuds: float
    Nuudr: float
    Kuuda: float
    # actuators
    fin_max: float
    fin_rate_max: float
    fin_tau: float
    thrust_min: float
    thrust_max: float
    thrust_tau: float
    # motion limits
    pitch_cmd_max: float
    yaw_cmd_step_max: float
    pitch_rate_max: float
    yaw_rate_max: float
    cruise_speed: float
    # energy
    hotel_power: float

    @property
    def W(self) -> float:
        """Weight ``m g`` in N."""
        return self.m * self.g

    @property
    def B(self) -> float:
        """Buoyancy ``W + net_buoyancy`` in N."""
        return self.W + self.net_buoyancy

    @property
    def max_speed(self) -> float:
        """Top surge speed in m/s: the steady speed at full thrust, where
        ``thrust_max + Xuu u |u| = 0``, i.e. ``sqrt(thrust_max / -Xuu)``
        (0 without forward thrust; needs ``Xuu < 0``)."""
        return math.sqrt(max(self.thrust_max, 0.0) / -self.Xuu)

    @classmethod
    def default(cls) -> VehicleParameters:
        """The documented default vehicle of ``vehicle.toml``."""
        return _default()

    def with_overrides(self, overrides: Mapping[str, float]) -> VehicleParameters:
        """Return a validated copy with some fields replaced.

        Raises
        ------
        ParameterError
            An unknown field, a non-finite value, or a physical rule broken
            (the message names the field and the reason).
        """
        known = {f.name for f in dataclasses.fields(self)}
        clean: dict[str, float] = {}
        for name, value in overrides.items():
            if name not in known:
                raise ParameterError(name, "unknown vehicle parameter")
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(name, f"must be a number, got {type(value).__name__}")
            try:
                clean[name] = float(value)
            except OverflowError:
                raise ParameterError(name, "must be finite, got an integer beyond the"
                                           " float range") from None
        updated = dataclasses.replace(self, **clean)
        updated.validate()
        return updated

    def validate(self) -> None:
        """Check finiteness and the physical rules; raise :class:`ParameterError`.

        The rules: masses, inertias, limits and time constants positive; added masses
        <= 0 and surge drag ``Xuu`` < 0; ``thrust_max > thrust_min``; fins below 90 deg
        and the pitch command below 45 deg; a cruise speed below :attr:`max_speed`.
        """
        for f in dataclasses.fields(self):
            if not math.isfinite(getattr(self, f.name)):
                raise ParameterError(f.name, "must be finite")
        for name in ("m", "L", "Ixx", "Iyy", "Izz", "g", "fin_max", "fin_rate_max",
                     "fin_tau", "thrust_tau", "pitch_cmd_max", "yaw_cmd_step_max",
                     "pitch_rate_max", "yaw_rate_max", "cruise_speed"):
            if getattr(self, name) <= 0.0:
                raise ParameterError(name, "must be positive")
        for name in ("Xudot", "Yvdot", "Zwdot", "Kpdot", "Mqdot", "Nrdot"):
            if getattr(self, name) > 0.0:
                raise ParameterError(name, "added mass must be <= 0 (Prestero sign convention)")
        if self.hotel_power < 0.0:
            raise ParameterError("hotel_power", "must be >= 0")
        if self.Xuu >= 0.0:
            raise ParameterError("Xuu", "surge drag must be negative")
        if self.thrust_max <= self.thrust_min:
            raise ParameterError("thrust_max", "must exceed thrust_min")
        if self.fin_max >= math.pi / 2:
            raise ParameterError("fin_max", "must be below 90 deg")
        if self.pitch_cmd_max >= math.radians(45.0):
            raise ParameterError("pitch_cmd_max", "must be below 45 deg (model assumption)")
        if self.cruise_speed >= self.max_speed:
            raise ParameterError("cruise_speed", f"{self.cruise_speed:g} m/s is beyond reach:"
                                 f" the steady speed at thrust_max is {self.max_speed:.4g} m/s"
                                 " (sqrt(thrust_max / -Xuu))")


@lru_cache(maxsize=1)
def _default() -> VehicleParameters:
    values = {row.name: row.value for row in table_rows()}
    params = VehicleParameters(**values)
    params.validate()
    return params


def render_markdown() -> str:
    """The parameter table as a Markdown page (``docs/parameters.md``)."""
    lines = [
        "# Vehicle parameters",
        "",
        "Rendered from `dynamics/vehicle.toml` by `python -m rksp.dynamics.parameters`;"
        " do not edit by hand.",
        "",
        "| group | name | value | unit | source |",
        "|---|---|---:|---|---|",
    ]
    for row in table_rows():
        lines.append(
            f"| {row.group} | `{row.name}` | {row.value:.6g} | {row.unit} | {row.source} |"
        )
    return "\n".join(lines) + "\n"


DOCS_PATH = Path(__file__).resolve().parent.parent / "docs" / "parameters.md"

if __name__ == "__main__":
    DOCS_PATH.write_text(render_markdown(), encoding="utf-8")
    print(f"wrote {DOCS_PATH}")

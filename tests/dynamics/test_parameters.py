"""The parameter table: complete, documented, validated, rendered."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rksp.dynamics.model import mass_matrix
from rksp.dynamics.parameters import (
    DOCS_PATH,
    ParameterError,
    VehicleParameters,
    render_markdown,
    table_rows,
)


def test_every_field_has_exactly_one_documented_row() -> None:
    names = [row.name for row in table_rows()]
    fields = [f.name for f in dataclasses.fields(VehicleParameters)]
    assert sorted(names) == sorted(fields)
    assert len(set(names)) == len(names)
    for row in table_rows():
        assert row.unit.strip(), row.name
        assert row.source.strip(), row.name


def test_sources_follow_the_damage_rule() -> None:
    rows = {row.name: row for row in table_rows()}
    # illegible seed rows come from Prestero
    for name in ("Xudot", "Yur", "Zuq", "Zvp"):
        assert "Prestero" in rows[name].source and "illegible" in rows[name].source
    # the seed does not give M and N damping: Prestero
    for name in ("Mqq", "Muw", "Nrr", "Nuv"):
        assert rows[name].source.startswith("Prestero")
    assert rows["Xuu"].source == "seed A.1"
    assert rows["m"].value == 31.0


def test_added_mass_is_symmetric_positive_definite_and_consistent() -> None:
    """An ideal fluid's added mass is symmetric; Prestero's identity Z_vp = Y_vdot holds."""
    p = VehicleParameters.default()
    m = mass_matrix(p)
    assert np.array_equal(m, m.T)
    assert np.linalg.eigvalsh(m).min() > 0.0
    assert p.Zvp == p.Yvdot


def test_docs_page_is_rendered_from_the_table() -> None:
    assert DOCS_PATH.read_text(encoding="utf-8") == render_markdown()


def test_default_is_frozen() -> None:
    p = VehicleParameters.default()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.m = 40.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("overrides", "field", "reason"),
    [
        ({"mass": 3.0}, "mass", "unknown"),
        ({"m": -1.0}, "m", "positive"),
        ({"Yvdot": 5.0}, "Yvdot", "added mass"),
        ({"Ixx": float("nan")}, "Ixx", "finite"),
        ({"thrust_max": -1.0}, "thrust_max", "exceed"),
        ({"fin_max": "wide"}, "fin_max", "number"),
    ],
)
def test_bad_override_names_field_and_reason(overrides: dict, field: str, reason: str) -> None:
    with pytest.raises(ParameterError) as err:
        VehicleParameters.default().with_overrides(overrides)
    assert err.value.field == field
    assert reason in str(err.value)
    assert str(err.value).startswith(f"vehicle.{field}:")


def test_valid_override_returns_new_structure() -> None:
    base = VehicleParameters.default()
    heavier = base.with_overrides({"m": 32.5})
    assert heavier.m == 32.5 and base.m == 31.0
    assert pytest.approx(32.5 * 9.81) == heavier.W

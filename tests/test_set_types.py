"""Every ``--set`` value is checked against its field's type (and range) in one line,
before LIGGGHTS starts: no text from a flag reaches the deck."""

from __future__ import annotations

import dataclasses
from unittest import mock

import pytest

from collisio.cli.main import main
from collisio.decks.params import SiloParams, parse_value
from collisio.errors import ParameterError

FIELDS = {f.name: f for f in dataclasses.fields(SiloParams) if f.init}


@pytest.mark.parametrize(
    ("name", "text", "value"),
    [
        ("friction", "0.25", 0.25),
        ("friction", "1", 1.0),
        ("dt", "5e-6", 5e-6),
        ("check_every", "1000", 1000),
        ("check_every", "1_000", 1000),
        ("n_particles", "none", None),
        ("n_particles", "120", 120),
        ("contact_steps", "null", None),
        ("contacts", "true", True),
        ("contacts", "False", False),
        ("contacts", "yes", True),
        ("contacts", "off", False),
        ("contacts", "1", True),
        ("contacts", "0", False),
        ("fill_region", "silo", "silo"),
    ],
)
def test_values_of_each_type(name, text, value):
    got = parse_value(name, text)
    assert got == value and type(got) is type(value)


@pytest.mark.parametrize(
    ("name", "text", "why"),
    [
        ("friction", "abc", "must be a finite number"),
        ("friction", "nan", "must be a finite number"),
        ("dt", "inf", "must be a finite number"),
        ("friction", "none", "must be a finite number"),  # not optional
        ("check_every", "1.5", "must be an integer"),
        ("check_every", "abc", "must be an integer"),
        ("seed", "1e3", "must be an integer"),
        ("n_particles", "many", "must be an integer or none"),
        ("contacts", "maybe", "must be true or false"),
        ("contacts", "2", "must be true or false"),
        ("contacts", "", "must be true or false"),
        ("nonsense", "1", "unknown parameter 'nonsense'"),
    ],
)
def test_wrong_types_are_one_line_parameter_errors(name, text, why):
    with pytest.raises(ParameterError) as e:
        parse_value(name, text)
    assert why in str(e.value) and "\n" not in str(e.value)


def test_every_field_has_a_parseable_type():
    for name, f in FIELDS.items():
        default = f.default
        text = "none" if default is None else str(default).lower()
        assert parse_value(name, text) == default, name


@pytest.mark.parametrize("field", sorted(FIELDS))
def test_wrong_python_types_are_parameter_errors_not_type_errors(field):
    with pytest.raises(ParameterError, match=f"parameter {field}="):
        SiloParams(**{field: "abc"})


@pytest.mark.parametrize(
    ("item", "message"),
    [
        ("friction=abc", "--set friction: parameter friction='abc': must be a finite number"),
        ("contacts=maybe", "--set contacts: parameter contacts='maybe': must be true or false"),
        ("check_every=2.5", "--set check_every: parameter check_every='2.5': must be an integer"),
        ("friction=-1", "friction must be >= 0"),  # the range, checked before LIGGGHTS too
        ("fill_region=abc", "parameter fill_region='abc': must be one of ('slab', 'silo')"),
        ("bogus=1", "--set bogus: unknown parameter 'bogus'"),
        ("friction", "expected NAME=VALUE"),
    ],
)
def test_cli_refuses_before_liggghts_starts(tmp_path, capsys, item, message):
    with mock.patch("subprocess.Popen", side_effect=AssertionError("LIGGGHTS started")), \
            mock.patch("subprocess.run", side_effect=AssertionError("LIGGGHTS started")):
        rc = main(["simulate", str(tmp_path / "run"), "--set", item])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("collisio: error: ") and message in err[0]
    assert not (tmp_path / "run").exists() or not any((tmp_path / "run").iterdir())

"""One owner for every controller setting: the Rust schema's defaults are what the
configuration file, the Python ``MacController``, its type stub and a controller built with
no keywords all use."""

from __future__ import annotations

import ast
import dataclasses
import inspect
from pathlib import Path

import pytest

import mactrack
from mactrack.config import OWNED_SECTIONS, Config, config_from_toml

STUB = Path(mactrack.__file__).with_name("_core.pyi")


def schema() -> dict[str, dict]:
    return {entry["name"]: entry for entry in mactrack.settings_schema()}


def stub_defaults() -> dict[str, object]:
    """The keyword defaults of ``MacController.__new__`` in the stub file, parsed."""
    tree = ast.parse(STUB.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef) and node.name == "MacController":
            new = next(
                n for n in node.body if isinstance(n, ast.FunctionDef) and n.name == "__new__"
            )
            args = new.args
            return {
                a.arg: ast.literal_eval(d)
                for a, d in zip(args.kwonlyargs, args.kw_defaults, strict=True)
                if d is not None
            }
    raise AssertionError("no MacController in the stub")


def test_configuration_sections_are_the_schema_key_for_key() -> None:
    by_section: dict[str, set[str]] = {}
    for name, entry in schema().items():
        by_section.setdefault(entry["section"], set()).add(name)
    assert set(by_section) == set(OWNED_SECTIONS)
    config = Config()
    for section in OWNED_SECTIONS:
        fields = {f.name for f in dataclasses.fields(getattr(config, section))}
        assert fields == by_section[section], section


def test_every_default_agrees_across_toml_python_stub_and_rust() -> None:
    rust = {name: entry["default"] for name, entry in schema().items()}
    config = Config()
    toml_defaults = {
        f.name: getattr(getattr(config, section), f.name)
        for section in OWNED_SECTIONS
        for f in dataclasses.fields(getattr(config, section))
    }
    signature = inspect.signature(mactrack.MacController)
    python = {name: p.default for name, p in signature.parameters.items()}
    stub = stub_defaults()
    assert toml_defaults == rust
    assert python == rust
    assert stub == rust
    # an empty configuration and an empty keyword list build the same controller
    built = mactrack.MacController().settings
    from_config = mactrack.MacController.from_config(config_from_toml("")).settings
    assert built == from_config
    # the lateral correction's default is off while the wheels' lag is not known
    assert rust["wheel_time_constant"] is None
    resolved = dict(rust, lateral_time_constant=0.0)
    assert built == resolved


def test_each_keyword_is_documented_with_its_unit() -> None:
    text = mactrack.MacController.__doc__ or ""
    for name, entry in schema().items():
        assert entry["doc"], name
        assert f"    {name} = " in text, name
        if entry["unit"]:
            assert f"[{entry['unit']}]" in text, name


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        (
            "[controller]\nepsilon = 1.5\n",
            "controller.epsilon = 1.5: expected a number with 0 <= epsilon < 1, or absent for "
            "its default",
        ),
        ("[robot]\nv_max = -1\n", "robot.v_max = -1"),
        ("[estimator]\neta_noise = -0.1\n", "estimator.eta_noise = -0.1"),
        ('[controller]\nskid = "often"\n', "controller.skid = 'often': expected one of"),
    ],
)
def test_configuration_errors_come_from_the_owner_with_the_section(toml: str, message: str) -> None:
    with pytest.raises(mactrack.ConfigError) as caught:
        config_from_toml(toml)
    assert str(caught.value).startswith(message)


def test_unknown_keyword_is_a_type_error_naming_it() -> None:
    with pytest.raises(TypeError, match="unexpected keyword argument 'heading_noise'"):
        mactrack.MacController(heading_noise=0.01)
